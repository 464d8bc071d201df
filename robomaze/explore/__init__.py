"""The exploration world (seeds/002): maps, a range sensor with the beam model's noise,
log-odds occupancy mapping, frontiers, expected information gain and the
map-entropy stop rule. NumPy, OpenCV and numba; no Gymnasium."""

from robomaze.explore.maps import KINDS, MapFormatError, generate, load_map
from robomaze.explore.world import L_FREE, L_OCC, MOVES, ExploreWorld, SensorModel, entropy, logit

__all__ = ["KINDS", "MapFormatError", "generate", "load_map", "ExploreWorld", "SensorModel", "MOVES", "L_FREE",
           "L_OCC", "entropy", "logit"]
