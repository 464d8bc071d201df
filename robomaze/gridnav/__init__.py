"""The dynamic grid of G2RL (Wang, Liu, Li, Prorok, RA-L 2020): maps, moving obstacles,
A* guidance, the robot's local view, and the planners of the paper's baselines.

No Gymnasium here: `robomaze.envs.gridnav` and `robomaze.envs.gridnav_v0` wrap these.
"""

from robomaze.gridnav.maps import (DYNAMIC_DENSITY, MAP_KINDS, MAP_SETS, MULTI_STATIC_DENSITY, STATIC_DENSITY,
                                   load_map, make_map, map_set, parse_map)
from robomaze.gridnav.search import astar, bfs_distances
from robomaze.gridnav.world import GridWorld, check_pair, manhattan, sample_pair

__all__ = ["DYNAMIC_DENSITY", "MAP_KINDS", "MAP_SETS", "MULTI_STATIC_DENSITY", "STATIC_DENSITY", "GridWorld",
           "astar", "bfs_distances", "check_pair", "load_map", "make_map", "manhattan", "map_set", "parse_map",
           "sample_pair"]
