"""Static maps: G2RL's three kinds, POGEMA-style map sets, and maps read from text.

A map is a ``(H, W)`` bool array, True = static obstacle.

* ``regular`` -- square blocks on a lattice with corridors ``REGULAR_CORRIDOR`` = 3
  cells wide; the block side is ``round(3 sqrt(rho) / (1 - sqrt(rho)))`` so that the
  block share of a lattice tile is close to ``rho`` (0.392 -> 5 x 5 blocks on a pitch
  of 8, 0.391 of the tiles; the realised density of the whole map is in
  ``info["static_density"]``). The lattice starts with a corridor at the top left.
* ``random`` -- exactly ``round(rho H W)`` cells drawn without replacement.
* ``free`` -- no static obstacles.

Map sets (``map_set(name, index)``), after POGEMA's benchmark; the parameters are
robomaze's, POGEMA's generators are not reproduced:

* ``random`` -- side drawn from 17..21, ``random`` kind at density 0.2;
* ``maze`` -- labmaze corridor mazes, 21 x 21 cells (corridors 1 wide) with a
  little extra openness (``extra_connection_probability`` 0.3, so that robots can
  pass each other), walls as obstacles;
* ``warehouse`` -- 33 x 46 (`warehouse_map`): shelves 1 x 10 on every other row
  (1-row aisles), 2-column aisles between shelf columns, free margins of 2 rows
  and at least 4 columns for the robots' stations.

Text maps (``parse_map``): robomaze's maze layout format (``#``/``*`` wall,
``.``/space free, ``S``/``G`` ignored as free; `robomaze.maze.layout`) and the
MovingAI ``.map`` format (``type`` / ``height`` / ``width`` / ``map`` header;
``.``, ``G``, ``S`` passable, ``@``, ``O``, ``T``, ``W`` blocked).
"""

from __future__ import annotations

import math
import os

import numpy as np
from scipy import ndimage

MAP_KINDS = ("regular", "random", "free")
MAP_SETS = ("random", "maze", "warehouse")
STATIC_DENSITY = {"regular": 0.392, "random": 0.15, "free": 0.0}
DYNAMIC_DENSITY = {"regular": 0.03, "random": 0.05, "free": 0.1}
MULTI_STATIC_DENSITY = {"regular": 0.45, "random": 0.15, "free": 0.0}
REGULAR_CORRIDOR = 3

_MOVINGAI_FREE = set(".GS")
_MOVINGAI_BLOCKED = set("@OTW")


def check_density(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number in [0, 1), got {value!r}")
    v = float(value)
    if not 0.0 <= v < 1.0:
        raise ValueError(f"{name} must lie in [0, 1), got {value!r}")
    return v


def check_kind(kind) -> str:
    if kind not in MAP_KINDS:
        raise ValueError(f"unknown map kind {kind!r}: expected one of {MAP_KINDS} (or pass map=...)")
    return kind


def regular_block(density: float) -> int:
    s = math.sqrt(density)
    return int(round(REGULAR_CORRIDOR * s / (1.0 - s))) if density > 0 else 0


def make_map(kind: str, size, density: float, rng: np.random.Generator) -> np.ndarray:
    """A ``kind`` map of ``size`` (int or (H, W)) at static ``density``, drawn from ``rng``."""
    check_kind(kind)
    density = check_density("static_density", density)
    H, W = (size, size) if np.isscalar(size) else size
    H, W = int(H), int(W)
    grid = np.zeros((H, W), bool)
    if kind == "free" or density == 0:
        return grid
    if kind == "random":
        k = int(round(density * H * W))
        grid.ravel()[rng.choice(H * W, size=k, replace=False)] = True
        return grid
    b = regular_block(density)
    pitch = b + REGULAR_CORRIDOR
    for r0 in range(REGULAR_CORRIDOR, H, pitch):
        for c0 in range(REGULAR_CORRIDOR, W, pitch):
            grid[r0:min(r0 + b, H), c0:min(c0 + b, W)] = True
    return grid


def largest_component(blocked: np.ndarray) -> np.ndarray:
    """Bool mask of the largest 4-connected free region (scipy.ndimage.label)."""
    labels, n = ndimage.label(~blocked)
    if n == 0:
        return np.zeros_like(blocked)
    counts = np.bincount(labels.ravel())
    counts[0] = 0
    return labels == int(np.argmax(counts))


def warehouse_map(height: int = 33, width: int = 46) -> np.ndarray:
    """Shelves 1 x 10 on every other row, 2-column aisles between shelf columns, free margins."""
    grid = np.zeros((height, width), bool)
    shelf_len, gap_c = 10, 2
    c0 = 4
    while c0 + shelf_len <= width - 4:
        for r in range(2, height - 2, 2):
            grid[r, c0:c0 + shelf_len] = True
        c0 += shelf_len + gap_c
    return grid


def maze_map(rng: np.random.Generator, size: int = 21, extra: float = 0.3) -> np.ndarray:
    import labmaze

    m = labmaze.RandomMaze(height=size, width=size, max_rooms=0, room_min_size=3, room_max_size=3,
                           spawns_per_room=0, objects_per_room=0, simplify=False,
                           extra_connection_probability=extra, random_seed=int(rng.integers(2**31 - 1)))
    text = str(m.entity_layer)
    rows = [r for r in text.split("\n") if r]
    return np.array([[ch == "*" for ch in r] for r in rows], bool)


def map_set(name: str, rng: np.random.Generator) -> np.ndarray:
    """One map of the set ``name`` (see the module docstring), drawn from ``rng``."""
    if name == "random":
        side = int(rng.integers(17, 22))
        return make_map("random", side, 0.2, rng)
    if name == "maze":
        return maze_map(rng)
    if name == "warehouse":
        return warehouse_map()
    raise ValueError(f"unknown map set {name!r}: expected one of {MAP_SETS}")


def parse_map(text: str, source: str = "map") -> np.ndarray:
    """A map from text: the MovingAI ``.map`` format (header first) or robomaze's layout format."""
    lines = text.replace("\r", "").split("\n")
    if lines and lines[0].strip().startswith("type"):
        header = {}
        i = 0
        while i < len(lines) and lines[i].strip() != "map":
            parts = lines[i].split()
            if len(parts) == 2:
                header[parts[0]] = parts[1]
            i += 1
        if i == len(lines) or "height" not in header or "width" not in header:
            raise ValueError(f"{source}: a MovingAI map needs 'type', 'height', 'width' and 'map' lines")
        H, W = int(header["height"]), int(header["width"])
        rows = [r for r in lines[i + 1:] if r != ""]
        if len(rows) != H or any(len(r) != W for r in rows):
            raise ValueError(f"{source}: expected {H} rows of {W} characters after 'map'")
        grid = np.zeros((H, W), bool)
        for r, row in enumerate(rows):
            for c, ch in enumerate(row):
                if ch in _MOVINGAI_BLOCKED:
                    grid[r, c] = True
                elif ch not in _MOVINGAI_FREE:
                    raise ValueError(f"{source}: line {i + 2 + r}, column {c + 1}: unknown MovingAI "
                                     f"character {ch!r}")
        return grid
    from robomaze.maze.layout import FREE_CHARS, GOAL_CHARS, START_CHARS, WALL_CHARS

    rows = [r for r in lines if r.strip() != ""]
    if not rows:
        raise ValueError(f"{source}: empty map")
    width = max(len(r) for r in rows)
    grid = np.zeros((len(rows), width), bool)
    for r, row in enumerate(rows):
        row = row.ljust(width)
        for c, ch in enumerate(row):
            if ch in WALL_CHARS:
                grid[r, c] = True
            elif ch not in FREE_CHARS | START_CHARS | GOAL_CHARS:
                raise ValueError(f"{source}: line {r + 1}, column {c + 1}: unknown map character {ch!r} "
                                 f"(walls '#', free '.')")
    return grid


def load_map(map_arg) -> np.ndarray:
    """``map=`` as given to the envs: a bool array, a text map (contains a newline) or a file path."""
    if isinstance(map_arg, np.ndarray):
        grid = np.asarray(map_arg)
        if grid.ndim != 2 or not np.isin(grid, (0, 1)).all():
            raise ValueError(f"map array must be 2-D of 0/1 or bool, got shape {grid.shape}")
        return grid.astype(bool)
    if not isinstance(map_arg, str):
        raise ValueError(f"map must be an array, a text map or a file path, got {type(map_arg).__name__}")
    if "\n" in map_arg:
        return parse_map(map_arg)
    if not os.path.exists(map_arg):
        raise ValueError(f"map file {map_arg!r} does not exist (a text map needs at least one newline)")
    with open(map_arg) as fh:
        return parse_map(fh.read(), source=map_arg)
