"""Top-view pictures of a maze as uint8 RGB arrays (NumPy only)."""

from __future__ import annotations

import numpy as np

from .layout import Maze

# The thesis's colours: yellow path, green walls, red ball. Start and goal pads
# use colours that are none of those, so a camera can tell them apart.
PATH_RGB = (230, 200, 40)
WALL_RGB = (40, 140, 60)
BALL_RGB = (210, 30, 30)
START_RGB = (40, 90, 220)
GOAL_RGB = (30, 30, 30)
TRAIL_RGB = (245, 150, 120)
# The four corner markers: the same red as the ball (the thesis finds both by one
# HSV threshold and tells them apart by geometry and size).
MARKER_RGB = BALL_RGB


def draw_maze(maze: Maze, *, ball=None, trail=(), cell_px: int = 16) -> np.ndarray:
    h, w = maze.shape
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = PATH_RGB
    img[maze.walls] = WALL_RGB
    for cell in trail:
        if not maze.walls[cell]:
            img[cell] = TRAIL_RGB
    img[maze.start] = START_RGB
    img[maze.goal] = GOAL_RGB
    big = np.repeat(np.repeat(img, cell_px, axis=0), cell_px, axis=1)
    if ball is not None:
        r, c = ball
        yy, xx = np.mgrid[0:cell_px, 0:cell_px]
        centre = (cell_px - 1) / 2.0
        disc = (yy - centre) ** 2 + (xx - centre) ** 2 <= (0.4 * cell_px) ** 2
        patch = big[r * cell_px:(r + 1) * cell_px, c * cell_px:(c + 1) * cell_px]
        patch[disc] = BALL_RGB
    return big
