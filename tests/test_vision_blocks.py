"""robomaze.vision.blocks: the maze's cells inferred from a 32 x 32 reading alone."""

import numpy as np
import pytest

from robomaze.maze import generate
from robomaze.vision.blocks import block_cell, infer_block, planning_maze, reduce_grid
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
