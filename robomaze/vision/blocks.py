"""The maze's own cells in a vision reading: the block size, inferred from the reading alone.

The thesis reads every board on a fixed 32 x 32 grid, whatever the maze. A maze
of m x m cells read at n = 32 shows as k x k blocks of equal grid cells with
k = n / m (a 16-cell maze: k = 2). Planning on the n-grid would be wrong for the
tilt dynamics (a two-cell-wide corridor lets a diagonal tilt stop half-way, and
the goal pocket is one n-cell of a k x k pad), so the reading is reduced to its
blocks, one cell per block, by majority. Nothing here is told the maze's size:
`infer_block` looks only at the grid the camera read.

A camera misreads a few cells (a wall face, a shadow, sensor noise), so the block
test tolerates a small share of mixed blocks (``tolerance``, 3 % by default);
a true one-cell-corridor maze read at its own resolution has far more (about
half of its 2 x 2 blocks mix wall and path), so it keeps k = 1.
"""

from __future__ import annotations

import numpy as np

from robomaze.maze import Maze

from .errors import BoardNotFoundError

DEFAULT_TOLERANCE = 0.03


def mixed_fraction(grid: np.ndarray, k: int) -> float:
    """Share of the aligned k x k blocks of ``grid`` that hold both wall and path cells."""
    n = grid.shape[0]
    blocks = np.asarray(grid, dtype=bool).reshape(n // k, k, n // k, k)
    mixed = blocks.any(axis=(1, 3)) & ~blocks.all(axis=(1, 3))
    return float(mixed.mean())


def infer_block(grid: np.ndarray, *, tolerance: float = DEFAULT_TOLERANCE) -> int:
    """The largest k > 1 dividing the grid's side for which at most ``tolerance`` of the
    aligned k x k blocks are mixed; 1 when no such k exists."""
    g = np.asarray(grid, dtype=bool)
    if g.ndim != 2 or g.shape[0] != g.shape[1]:
        raise ValueError(f"a block size needs a square grid, got shape {g.shape}")
    if not 0.0 <= tolerance < 0.5:
        raise ValueError(f"tolerance must lie in [0, 0.5), got {tolerance}")
    n = g.shape[0]
    for k in range(n // 2, 1, -1):
        if n % k == 0 and mixed_fraction(g, k) <= tolerance:
            return k
    return 1


def reduce_grid(grid: np.ndarray, k: int) -> np.ndarray:
    """One cell per k x k block: a wall where at least half of the block reads wall."""
    g = np.asarray(grid, dtype=bool)
    n = g.shape[0]
    if k < 1 or n % k:
        raise ValueError(f"block size {k} does not divide the grid's side {n}")
    if k == 1:
        return g.copy()
    return g.reshape(n // k, k, n // k, k).mean(axis=(1, 3)) >= 0.5


def snap_to_blocks(margin: np.ndarray, *, tolerance: float = DEFAULT_TOLERANCE) -> tuple[np.ndarray, int]:
    """Per-cell vote margins (> 0 wall) -> each k x k block's mean margin on all its cells, and k
    (`infer_block` of the margins' walls; k = 1: unchanged). A reading made of blocks (a
    16-maze read at 32) has one true value per block: one misread cell is outvoted by its
    block, and a block split evenly has a mean near 0, too close to call."""
    m = np.asarray(margin, dtype=np.float32)
    k = infer_block(m >= 0, tolerance=tolerance)
    if k == 1:
        return m.copy(), 1
    n = m.shape[0]
    mean = m.reshape(n // k, k, n // k, k).mean(axis=(1, 3))
    return np.repeat(np.repeat(mean, k, axis=0), k, axis=1).astype(np.float32), k


def block_cell(position, k: int, side: int) -> tuple[int, int]:
    """The planning-grid cell of a (row, col) position in reading-grid units."""
    r, c = (int(np.floor(float(v) / k)) for v in position)
    return min(side - 1, max(0, r)), min(side - 1, max(0, c))


def planning_maze(grid: np.ndarray, start, goal, *, block: int | None = None,
                  tolerance: float = DEFAULT_TOLERANCE, name: str = "vision") -> tuple[Maze, int]:
    """The maze to plan on from a reading (walls, start and goal pads on the n-grid):
    ``(maze, k)`` with k the inferred block size (or ``block``, when given)."""
    k = infer_block(grid, tolerance=tolerance) if block is None else int(block)
    walls = reduce_grid(grid, k)
    side = walls.shape[0]
    s = (int(start[0]) // k, int(start[1]) // k)
    g = (int(goal[0]) // k, int(goal[1]) // k)
    for label, cell in (("start", s), ("goal", g)):
        if walls[cell]:
            raise BoardNotFoundError(f"the {label} pad's block {cell} reads as wall on the {side}x{side} "
                                     f"planning grid (block {k})")
    try:
        return Maze(walls, s, g, name=f"{name}-{side}"), k
    except ValueError as exc:
        raise BoardNotFoundError(f"the reduced grid is not a valid maze: {exc}") from exc


__all__ = ["DEFAULT_TOLERANCE", "block_cell", "infer_block", "mixed_fraction", "planning_maze", "reduce_grid",
           "snap_to_blocks"]
