"""The whole-maze observation: a ``(C, H, W)`` uint8 array, one channel per thing.

Channels (`GRID_CHANNELS`): 0 walls, 1 ball, 2 goal, 3 start (1 = present, else 0).
TiltMaze-v0 returns it with ``obs_mode="grid"``; the learners of
`robomaze.agents.generalise` act on it. `grid_from_reading` builds the same array
from what a camera world read (the vision pipeline's wall grid, ball cell and
goal), reduced to maze cells by the block size the vision inferred, so a learner
trained on the grid world can act on what the iCub's eye saw.
"""

from __future__ import annotations

import numpy as np

GRID_CHANNELS = ("walls", "ball", "goal", "start")


def grid_array(walls, ball, goal, start) -> np.ndarray:
    """``(4, H, W)`` uint8 from a wall grid (True = wall) and three ``(row, col)`` cells."""
    walls = np.asarray(walls)
    if walls.ndim != 2:
        raise ValueError(f"walls must be a 2-D grid, got shape {walls.shape}")
    h, w = walls.shape
    out = np.zeros((len(GRID_CHANNELS), h, w), dtype=np.uint8)
    out[0] = walls.astype(bool)
    for ch, cell in ((1, ball), (2, goal), (3, start)):
        r, c = (int(v) for v in cell)
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"{GRID_CHANNELS[ch]} cell {(r, c)} lies outside the {h}x{w} grid")
        out[ch, r, c] = 1
    return out


def reduce_blocks(walls: np.ndarray, block: int) -> np.ndarray:
    """A vision grid of ``n`` x ``n`` read cells -> maze cells of ``block`` x ``block`` read cells.

    A maze cell is a wall when most of its read cells are (ties count as wall:
    a ball cannot pass a half-read wall). ``n`` must be a multiple of ``block``.
    """
    walls = np.asarray(walls, dtype=bool)
    block = int(block)
    if block < 1:
        raise ValueError(f"block size must be >= 1, got {block}")
    h, w = walls.shape
    if h % block or w % block:
        raise ValueError(f"a {h}x{w} vision grid does not split into {block}x{block} blocks")
    if block == 1:
        return walls.copy()
    frac = walls.reshape(h // block, block, w // block, block).mean(axis=(1, 3))
    return frac >= 0.5


def grid_from_reading(walls, ball, goal, start, *, block: int = 1) -> np.ndarray:
    """The grid array from a camera world's reading.

    ``walls`` is the vision's wall grid (e.g. ``obs["walls"]`` of IcubMaze-v0 in
    its "vision" mode, or ``env.unwrapped.vision_maze.walls``), ``ball``, ``goal``
    and ``start`` cells in the same read grid; ``block`` is the number of read
    cells per maze cell (1 when the vision reads at the maze's own resolution;
    the block size vision infers otherwise).
    """
    cells = [tuple(int(v) // int(block) for v in cell) for cell in (ball, goal, start)]
    return grid_array(reduce_blocks(walls, block), *cells)
