"""Swingy Monkey (Harvard CS181 Practical 4): the game in NumPy, one game or a batch.

No Gymnasium here: `robomaze.envs.swingy_monkey` wraps these classes.
"""

from robomaze.swingy.batch import TREE_SLOTS, SwingyBatch
from robomaze.swingy.game import DEFAULT, EVENT_EDGE, EVENT_NONE, EVENT_TREE, SwingyConfig, SwingyGame
from robomaze.swingy.policies import random_jumps, simple_rule

__all__ = ["DEFAULT", "EVENT_EDGE", "EVENT_NONE", "EVENT_TREE", "TREE_SLOTS", "SwingyBatch", "SwingyConfig",
           "SwingyGame", "random_jumps", "simple_rule"]
