"""robomaze.vision.blocks: the maze's cells inferred from a 32 x 32 reading alone."""

import numpy as np
import pytest

from robomaze.maze import generate
from robomaze.vision.blocks import block_cell, infer_block, planning_maze, reduce_grid, snap_to_blocks
from robomaze.vision.errors import BoardNotFoundError


@pytest.mark.parametrize("size,block", [(16, 2), (8, 4), (32, 1)])
def test_a_maze_rasterised_at_32_gives_back_its_cells(size, block):
    maze = generate(size, seed=4)
    read = maze.rasterize(32)
    assert infer_block(read) == block
    np.testing.assert_array_equal(reduce_grid(read, block), maze.walls)
    k = block
    got, kk = planning_maze(read, (maze.start[0] * k, maze.start[1] * k + k - 1), (maze.goal[0] * k, maze.goal[1] * k))
    assert kk == k and got.start == maze.start and got.goal == maze.goal


def test_a_few_misread_cells_keep_the_block_and_are_outvoted():
    maze = generate(16, seed=5)
    read = maze.rasterize(32)
    rng = np.random.default_rng(0)
    flips = rng.choice(32 * 32, 5, replace=False)
    noisy = read.copy().ravel()
    noisy[flips] = ~noisy[flips]
    noisy = noisy.reshape(32, 32)
    assert infer_block(noisy) == 2
    # one flipped cell of four does not change a block's majority; ties read as wall
    assert (reduce_grid(noisy, 2) != maze.walls).sum() <= 5


def test_block_cell_and_bad_input():
    assert block_cell((5.9, 3.1), 2, 16) == (2, 1)
    assert block_cell((40.0, -1.0), 2, 16) == (15, 0)
    with pytest.raises(ValueError, match="square"):
        infer_block(np.zeros((4, 6), bool))
    with pytest.raises(ValueError, match="does not divide"):
        reduce_grid(np.zeros((32, 32), bool), 3)
    walls = np.ones((32, 32), bool)
    walls[2:4, 2:4] = False
    with pytest.raises(BoardNotFoundError, match="goal pad"):
        planning_maze(walls, (2, 2), (10, 10), block=2)


def test_snapping_votes_outvotes_one_misread_cell_and_leaves_a_split_block_unclear():
    maze = generate(16, seed=5)
    margin = np.where(maze.rasterize(32), 0.8, -0.8).astype(np.float32)
    free = np.argwhere(~maze.walls)[0] * 2  # a free block's top-left cell
    margin[tuple(free)] = 1.0  # one of its four cells misread as a confident wall
    wall = np.argwhere(maze.walls)[0] * 2
    margin[wall[0], wall[1]:wall[1] + 2] = -0.8  # a wall block read half free: split 2:2
    snapped, k = snap_to_blocks(margin)
    assert k == 2
    r, c = free
    assert (snapped[r:r + 2, c:c + 2] < -0.25).all()  # (1 - 0.8 * 3) / 4 = -0.35: free, clearly
    assert np.abs(snapped[wall[0]:wall[0] + 2, wall[1]:wall[1] + 2]).max() < 1e-6  # too close to call
    # a true 32-maze reading has no blocks: unchanged
    m32 = np.where(generate(32, seed=1).rasterize(32), 0.7, -0.7).astype(np.float32)
    same, k32 = snap_to_blocks(m32)
    assert k32 == 1 and np.array_equal(same, m32)
