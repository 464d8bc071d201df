"""`robomaze/GridNav-v0`: one robot among moving obstacles on a grid (G2RL, seeds/003)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robomaze.gridnav import DYNAMIC_DENSITY, STATIC_DENSITY, GridWorld, check_pair, load_map, make_map, sample_pair
from robomaze.gridnav.draw import draw_world
from robomaze.gridnav.maps import check_density, check_kind

R_STEP, R_CONFLICT, R_GUIDE = -0.01, -0.1, 0.1
_RESET_OPTIONS = {"start", "goal", "distance"}


def check_distance(distance) -> int | None:
    if distance is None:
        return None
    if isinstance(distance, bool) or not isinstance(distance, (int, np.integer)) or distance < 1:
        raise ValueError(f"distance must be None or a positive integer (Manhattan cells), got {distance!r}")
    return int(distance)


def build_map(map_kind, size, static_density, map_arg, rng):
    """The episode's static map: the fixed ``map`` if given, else a fresh ``map_kind`` map."""
    if map_arg is not None:
        return map_arg
    return make_map(map_kind, size, static_density, rng)


def check_common(map_kind, size, static_density, dynamic_density, map_arg, fov, frames, render_mode, metadata,
                 default_static):
    check_kind(map_kind)
    sd = default_static[map_kind] if static_density is None else check_density("static_density", static_density)
    dd = DYNAMIC_DENSITY[map_kind] if dynamic_density is None else check_density("dynamic_density",
                                                                                dynamic_density)
    fixed = None
    if map_arg is not None:
        fixed = load_map(map_arg)
        H, W = fixed.shape
    else:
        if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 2:
            raise ValueError(f"size must be an integer >= 2, got {size!r}")
        H = W = int(size)
    if isinstance(fov, bool) or not isinstance(fov, (int, np.integer)) or fov < 1 or fov % 2 == 0:
        raise ValueError(f"fov must be an odd positive integer (the robot sits at its centre), got {fov!r}")
    if fov > min(H, W):
        raise ValueError(f"fov {fov} is larger than the {H}x{W} map")
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 1:
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ValueError(f"render_mode must be None or one of {metadata['render_modes']}, got {render_mode!r}")
    return sd, dd, fixed, H, W


class GridNavEnv(gym.Env):
    """
    ## Description

    One robot crosses a grid among moving obstacles, as in G2RL (Wang, Liu, Li,
    Prorok, "Mobile robot path planning in dynamic environments through globally
    guided reinforcement learning", RA-L 2020; seeds/003 surveys it). The static
    map is known and gives the *global guidance*: an A* path from start to goal
    on the static map, computed once per episode. Moving obstacles walk their own
    A* paths between random cells back and forth; on a conflict they wait with
    probability 0.9, else step back. The robot sees only a ``fov`` x ``fov``
    window around it. The world is `robomaze.gridnav.GridWorld` (numba); its
    docstring gives the step order and the conflict rules. Each ``reset`` draws a
    new map of ``map_kind`` (unless ``map`` fixes one), a start and goal in the
    map's largest free region, and the obstacles.

    ## Action Space

    ``Discrete(5)``: 0 idle, 1 up (row - 1), 2 down, 3 left (col - 1), 4 right.

    ## Observation Space

    ``Box(0, 1, (frames, 4, fov, fov), uint8)``: the last ``frames`` views, oldest
    first, each with four channels centred on the robot: static obstacles (cells
    off the map count as static), moving obstacles, other robots (always empty
    here; used by the multi-robot env), and the *local guidance*: the cells of the
    global path not yet reached that fall inside the view (the goal among them
    once in view).

    ## Rewards

    The paper's: r1 = -0.01 every step; a conflict (a move into a static or
    moving obstacle, or off the map; the robot then stays) adds r2 = -0.1;
    stepping onto a cell of the remaining global path adds N r3, r3 = 0.1, with N
    the number of path cells skipped + 1, and the path list is cut there.
    ``info`` holds the terms (``reward_step``, ``reward_conflict``,
    ``reward_guidance``), ``conflict`` (0 none, 1 static or edge, 2 moving
    obstacle), ``collisions`` so far, ``pos`` and ``goal`` (row, col),
    ``manhattan``, ``astar_length`` (moves of the global path), ``time_limit``
    and ``static_density`` (realised).

    ## Starting State

    A start and a goal drawn uniformly from the largest 4-connected free region
    (``distance`` cells apart in Manhattan distance if set), moving obstacles on
    distinct other cells, each with its A* path to a random cell of that region,
    all from ``self.np_random``. ``reset(options={"start": (r, c), "goal": (r, c)})``
    fixes the pair (a map with no free path between them is a ValueError);
    ``options={"distance": d}`` sets the distance for that episode.

    ## Episode End

    Terminated when the robot reaches its goal. Truncated at the paper's time
    limit, ``time_limit_factor`` x the start-goal Manhattan distance (rounded
    up). The paper's training-time stops (Nm = 50 + 10 Ne steps, or no guidance
    cell left in view) are options of the ``g2rl`` trainer, not of this env.

    ## Arguments

    ``map_kind`` ("random"): "regular", "random" or "free".
    ``size`` (100): side of a generated map.
    ``static_density`` (None): None takes the kind's paper value (0.392 / 0.15 / 0);
    else in [0, 1).
    ``dynamic_density`` (None): moving obstacles per map cell (times H W, rounded);
    None takes the kind's paper value (0.03 / 0.05 / 0.1).
    ``map`` (None): a fixed static map: a bool array, a text map (``#`` wall,
    ``.`` free; robomaze's maze layout format or MovingAI ``.map``) or a file path;
    then ``size`` and ``static_density`` are ignored.
    ``distance`` (None): the start-goal Manhattan distance (None: any pair).
    ``fov`` (15): side of the view, odd, at most the map's side.
    ``frames`` (4): views stacked.
    ``p_wait`` (0.9): an obstacle's probability of waiting on a conflict.
    ``time_limit_factor`` (2.0): the step limit over the Manhattan distance.
    ``render_mode`` (None), or "rgb_array": the whole map with the obstacles, the
    remaining guidance, the goal and the view's outline.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, map_kind: str = "random", size: int = 100, static_density: float | None = None,
                 dynamic_density: float | None = None, map: Any = None, distance: int | None = None,
                 fov: int = 15, frames: int = 4, p_wait: float = 0.9, time_limit_factor: float = 2.0,
                 render_mode: str | None = None):
        sd, dd, fixed, H, W = check_common(map_kind, size, static_density, dynamic_density, map, fov, frames,
                                           render_mode, self.metadata, STATIC_DENSITY)
        if not 0.0 <= float(p_wait) <= 1.0:
            raise ValueError(f"p_wait must lie in [0, 1], got {p_wait!r}")
        if not float(time_limit_factor) > 0:
            raise ValueError(f"time_limit_factor must be positive, got {time_limit_factor!r}")
        self.map_kind, self.size, self.static_density, self.dynamic_density = map_kind, size, sd, dd
        self.fixed_map = fixed
        self.H, self.W = H, W
        self.distance = check_distance(distance)
        self.fov, self.frames, self.p_wait = int(fov), int(frames), float(p_wait)
        self.time_limit_factor = float(time_limit_factor)
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0, 1, (self.frames, 4, self.fov, self.fov), np.uint8)
        self.action_space = spaces.Discrete(5)
        self.world: GridWorld | None = None
        self._act = np.zeros(1, np.int64)
        self._world_rng: np.random.Generator | None = None

    @property
    def n_obstacles(self) -> int:
        return int(round(self.dynamic_density * self.H * self.W))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - _RESET_OPTIONS
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}: known options are {sorted(_RESET_OPTIONS)}")
        if ("start" in options) != ("goal" in options):
            raise ValueError("reset options 'start' and 'goal' go together")
        # three independent streams: the map, the pair and the obstacles, so that fixing the
        # pair by options leaves the map and the obstacles of a seed unchanged
        seeds = self.np_random.integers(2**63 - 1, size=4)
        map_rng, pair_rng, obst_rng = (np.random.default_rng(int(s)) for s in seeds[:3])
        self._world_rng = np.random.default_rng(int(seeds[3]))
        static = build_map(self.map_kind, self.size, self.static_density, self.fixed_map, map_rng)
        world = GridWorld(static, fov=self.fov, frames=self.frames, p_wait=self.p_wait)
        if "start" in options:
            s, g = check_pair(world, options["start"], options["goal"])
        else:
            s, g = sample_pair(world, pair_rng, check_distance(options.get("distance", self.distance)))
        world.reset([s], [g], self.n_obstacles, obst_rng)
        self.world = world
        self.manhattan = abs(s // self.W - g // self.W) + abs(s % self.W - g % self.W)
        self.time_limit = max(1, math.ceil(self.time_limit_factor * self.manhattan))
        self.collisions = 0
        self._density = float(static.mean())
        self._astar_len = int(world.paths[0].size - 1)
        return world.view(0), self._info(0, 0.0, 0.0)

    def _info(self, conflict: int, r_conf: float, r_guide: float) -> dict:
        w = self.world
        return {"pos": divmod(int(w.rpos[0]), self.W), "goal": divmod(int(w.goal[0]), self.W), "t": w.t, "conflict": int(conflict),
                "collisions": self.collisions, "reward_step": R_STEP if w.t else 0.0, "reward_conflict": r_conf,
                "reward_guidance": r_guide, "manhattan": self.manhattan,
                "astar_length": self._astar_len, "time_limit": self.time_limit,
                "static_density": self._density}

    def step(self, action):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        if isinstance(action, (int, np.integer)) and not isinstance(action, bool) and 0 <= action < 5:
            a = int(action)
        elif self.action_space.contains(action):
            a = int(action)
        else:
            raise ValueError(f"action must be an integer in 0..4 (idle, up, down, left, right), got {action!r}")
        w = self.world
        self._act[0] = a
        w.step(self._act, self._world_rng)
        code = int(w.code[0])
        r_conf = R_CONFLICT if code else 0.0
        if code:
            self.collisions += 1
        r_guide = R_GUIDE * int(w.gain[0])
        reward = R_STEP + r_conf + r_guide
        terminated = bool(w.reached[0])
        truncated = not terminated and w.t >= self.time_limit
        return w.view(0), float(reward), terminated, truncated, self._info(code, r_conf, r_guide)

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        return draw_world(self.world)
