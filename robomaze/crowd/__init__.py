"""Pedestrian world (seeds/000): geometry, kinematic crowd, social force, metrics.

NumPy / SciPy only; nothing here knows Gymnasium or any learner.
"""

from robomaze.crowd.geometry import RADIUS, V_MAX, Goal, Group, Scenario, corridor, make_scenario, rimea_test1, room
from robomaze.crowd.world import (ACTIONS, PHYSICS_DEFAULTS, CrowdWorld, Rewards, greedy_from_obs, obs_dim, obs_names,
                                  physics_options)

__all__ = ["RADIUS", "V_MAX", "Goal", "Group", "Scenario", "corridor", "make_scenario", "rimea_test1", "room",
           "ACTIONS", "PHYSICS_DEFAULTS", "physics_options", "CrowdWorld", "Rewards", "greedy_from_obs", "obs_dim", "obs_names"]
