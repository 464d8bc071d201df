"""robomaze: a physics-based robotics benchmark suite.

Importing the package registers its environments with Gymnasium
(``gym.make("robomaze/TiltMaze-v0")``); nothing else happens at import time.
"""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("robomaze")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

from robomaze.registry import register_all as _register_all

_register_all()
