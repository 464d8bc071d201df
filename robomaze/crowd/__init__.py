"""Pedestrian world (seeds/000): geometry, kinematic crowd, social force, metrics.

NumPy / SciPy only; nothing here knows Gymnasium or any learner.
"""

from robomaze.crowd.geometry import RADIUS, V_MAX, Goal, Group, Scenario, corridor, make_scenario, rimea_test1, room
from robomaze.crowd.world import ACTIONS, CrowdWorld, Rewards, greedy_from_obs, obs_dim, obs_names

__all__ = ["RADIUS", "V_MAX", "Goal", "Group", "Scenario", "corridor", "make_scenario", "rimea_test1", "room",
           "ACTIONS", "CrowdWorld", "Rewards", "greedy_from_obs", "obs_dim", "obs_names"]
