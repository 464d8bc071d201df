"""The thesis's figures 17-19 as PNG files: log value function, raw and smoothed policy.

Inputs are plain arrays (a value per cell, an action per cell), so any learner's
output or any grid the vision pipeline extracted can be drawn.
"""

from __future__ import annotations

import os

import numpy as np

from .layout import Maze
from .tilt import ACTION_NAMES

# Arrow (dx, dy) in image coordinates (y down) for each action id.
_ARROWS = {1: (1, -1), 2: (-1, -1), 3: (-1, 1), 4: (1, 1), 5: (0, -1), 6: (1, 0), 7: (0, 1), 8: (-1, 0)}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def normalised_log_value(value: np.ndarray) -> np.ndarray:
    """log(V - min V + eps), scaled to [0, 1] over free cells (NaN stays NaN)."""
    v = np.asarray(value, dtype=float)
    finite = np.isfinite(v)
    if not finite.any():
        raise ValueError("the value array has no finite entries")
    lo = np.nanmin(v)
    lv = np.log(v - lo + 1e-3)
    lv_lo, lv_hi = np.nanmin(lv), np.nanmax(lv)
    return (lv - lv_lo) / (lv_hi - lv_lo) if lv_hi > lv_lo else np.where(finite, 1.0, np.nan)


def value_figure(maze: Maze, value: np.ndarray, path: str, *, title: str = "normalised log value") -> str:
    plt = _plt()
    img = normalised_log_value(value)
    img = np.where(maze.walls, np.nan, img)
    fig, ax = plt.subplots(figsize=(5, 5))
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad((0.15, 0.45, 0.2))
    im = ax.imshow(img, cmap=cmap, vmin=0, vmax=1, interpolation="nearest")
    ax.plot(maze.start[1], maze.start[0], "o", color="white", ms=6, label="start")
    ax.plot(maze.goal[1], maze.goal[0], "*", color="red", ms=10, label="goal")
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="upper right", fontsize=7)
    return _save(fig, path)


def policy_figure(maze: Maze, actions: np.ndarray, path: str, *, title: str = "policy") -> str:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 5))
    base = np.where(maze.walls[..., None], np.array([0.16, 0.55, 0.24]), np.array([0.9, 0.78, 0.16]))
    ax.imshow(base, interpolation="nearest")
    colours = plt.get_cmap("tab10")
    for a, (dx, dy) in _ARROWS.items():
        rr, cc = np.nonzero(actions == a)
        if rr.size:
            ax.quiver(cc, rr, np.full(rr.size, dx * 0.35), np.full(rr.size, -dy * 0.35), color=colours(a),
                      angles="xy", scale_units="xy", scale=1, width=0.006, label=ACTION_NAMES[a])
    rr, cc = np.nonzero(actions == 0)
    if rr.size:
        ax.plot(cc, rr, "x", color="k", ms=3, label="random")
    ax.plot(maze.start[1], maze.start[0], "o", color="blue", ms=6)
    ax.plot(maze.goal[1], maze.goal[0], "*", color="red", ms=10)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="upper right", fontsize=6, ncol=2)
    return _save(fig, path)


def _save(fig, path: str) -> str:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
