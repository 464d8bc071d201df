"""The labyrinth world: layouts, generation, solvability and the tilt MDP.

No Gymnasium and no learning in here (see DESIGN.md, "Imports run one way").
"""

from .generate import KINDS, generate
from .layout import Cell, Maze, MazeFormatError, as_maze, bfs_distances, load_layouts, rasterize
from .tilt import (ACTION_NAMES, ACTION_SETS, TabularModel, can_reach_goal, directions, moves_to_goal, optimal_moves,
                   roll, roll_all, solvable, tilt_model)

__all__ = [
    "ACTION_NAMES", "ACTION_SETS", "Cell", "KINDS", "Maze", "MazeFormatError", "TabularModel", "as_maze",
    "bfs_distances", "can_reach_goal", "directions", "generate", "load_layouts", "moves_to_goal", "optimal_moves",
    "rasterize", "roll", "roll_all", "solvable", "tilt_model",
]
