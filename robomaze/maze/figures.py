"""The thesis's figures 17-19 as PNG files: log value function, raw and smoothed policy.

Inputs are plain arrays (a value per cell, an action per cell), so any learner's
output or any grid the vision pipeline extracted can be drawn.
"""

from __future__ import annotations

import os

import numpy as np

from .layout import Maze
from .tilt import ACTION_NAMES, MOVES

# Arrow (dx, dy) in image coordinates (y down) for each action id.
# (dx, dy) per action, from the one control space (pulses draw half-length arrows).
_ARROWS = {a: (mv.direction[1] * (0.5 if mv.pulse else 1.0), mv.direction[0] * (0.5 if mv.pulse else 1.0))
           for a, mv in enumerate(MOVES, start=1)}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def normalised_log_value(value: np.ndarray) -> np.ndarray:
    """The value function on a log scale, 1 = best cell, 0 = worst (NaN stays NaN).

    Values of a discounted shortest-path task crowd near their maximum, so the
    figure shows the log of each cell's shortfall from the best value,
    ``log(max V - V + eps)``, flipped and scaled to [0, 1].
    """
    v = np.asarray(value, dtype=float)
    finite = np.isfinite(v)
    if not finite.any():
        raise ValueError("the value array has no finite entries")
    # Cells at the floor value (never reaching the goal) would stretch the scale
    # over one outlier: they are drawn at 0 and left out of the normalisation.
    floor = np.nanmin(v)
    live = finite & (v > floor + 1e-12)
    if not live.any():
        return np.where(finite, 1.0, np.nan)
    gap = np.nanmax(v) - v
    pos = gap[live & (gap > 0)]
    eps = 0.5 * pos.min() if pos.size else 1.0
    lg = np.log(gap + eps)
    lo, hi = np.nanmin(lg[live]), np.nanmax(lg[live])
    out = 1.0 - (lg - lo) / (hi - lo) if hi > lo else np.ones_like(v)
    out[finite & ~live] = 0.0
    return np.where(finite, out, np.nan)


def value_figure(maze: Maze, value: np.ndarray, path: str, *, title: str = "normalised log value") -> str:
    plt = _plt()
    value = np.array(value, dtype=float)
    # The goal is absorbing (its own value is 0 by convention): draw it as the best cell.
    value[maze.goal] = np.nanmax(np.where(maze.walls, np.nan, value))
    img = normalised_log_value(np.where(maze.walls, np.nan, value))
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
