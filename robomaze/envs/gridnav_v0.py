"""`gridnav_v0`: many robots on the dynamic grid (G2RL's multi-robot test) as a PettingZoo ParallelEnv."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from robomaze.envs.parallel_options import reset_options
from robomaze.envs.gridnav import R_CONFLICT, R_GUIDE, R_STEP, build_map, check_common
from robomaze.gridnav import GridWorld
from robomaze.gridnav.draw import draw_world
from robomaze.gridnav.maps import MULTI_STATIC_DENSITY

_RESET_OPTIONS = {"starts", "goals"}


class GridNavParallelEnv(ParallelEnv):
    """
    ## Description

    ``n_agents`` robots on one grid, each with its own start, goal and global A*
    guidance (G2RL's multi-robot test: 40 x 40 maps, static density 0.45 / 0.15 /
    0 for regular / random / free, 32 / 64 / 128 robots, 100 steps). The other
    robots are each robot's moving obstacles; extra moving obstacles on A* paths
    are optional (``dynamic_density``). Same world, step order and conflict rules
    as ``robomaze/GridNav-v0`` (`robomaze.gridnav.GridWorld`); robots move at once,
    vertex conflicts and swaps between robots leave the robots involved in place. A
    robot that reaches its goal leaves the grid (and the agent list).

    ## Action Space

    ``Discrete(5)`` per robot: 0 idle, 1 up, 2 down, 3 left, 4 right.

    ## Observation Space

    ``Box(0, 1, (frames, 4, fov, fov), uint8)`` per robot: static obstacles,
    moving obstacles, other robots, own remaining guidance (see GridNav-v0).

    ## Rewards

    Per robot, as in GridNav-v0: -0.01 per step, -0.1 on a conflict, +0.1 per
    guidance cell reached (skipped ones included). ``infos[agent]`` holds
    ``conflict`` (0 none, 1 static or edge, 2 moving obstacle, 3 robot) and ``pos``.

    ## Starting State

    Distinct starts and distinct goals drawn from the map's largest free region
    (no robot starts on its goal); ``reset(options={"starts": [...], "goals": [...]})``
    fixes them (lists of (row, col)). More robots than free cells is a ValueError.

    ## Episode End

    A robot terminates on reaching its goal; all truncate after ``max_steps``.

    ## Arguments

    ``n_agents`` (64): robots.
    ``map_kind`` ("random"): "regular", "random" or "free".
    ``size`` (40): side of a generated map.
    ``static_density`` (None): None takes the multi-robot paper value (0.45 / 0.15 / 0).
    ``dynamic_density`` (0.0): extra moving obstacles per map cell.
    ``map`` (None): a fixed static map (array, text or file, as in GridNav-v0).
    ``fov`` (15): side of each robot's view, odd.
    ``frames`` (4): views stacked.
    ``p_wait`` (0.9): an obstacle's probability of waiting on a conflict.
    ``max_steps`` (100): the step limit.
    ``render_mode`` (None), or "rgb_array".

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "name": "gridnav_v0", "render_fps": 8}

    def __init__(self, n_agents: int = 64, map_kind: str = "random", size: int = 40,
                 static_density: float | None = None, dynamic_density: float = 0.0, map: Any = None,
                 fov: int = 15, frames: int = 4, p_wait: float = 0.9, max_steps: int = 100,
                 render_mode: str | None = None):
        sd, dd, fixed, H, W = check_common(map_kind, size, static_density, dynamic_density, map, fov, frames,
                                           render_mode, self.metadata, MULTI_STATIC_DENSITY)
        if isinstance(n_agents, bool) or not isinstance(n_agents, (int, np.integer)) or n_agents < 1:
            raise ValueError(f"n_agents must be a positive integer, got {n_agents!r}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        if 2 * n_agents > H * W:
            raise ValueError(f"{n_agents} robots need {n_agents} distinct starts and goals, more than the "
                             f"{H * W} cells of a {H}x{W} map can hold")
        self.map_kind, self.size, self.static_density, self.dynamic_density = map_kind, size, sd, dd
        self.fixed_map, self.H, self.W = fixed, H, W
        self.n_agents, self.fov, self.frames, self.p_wait = int(n_agents), int(fov), int(frames), float(p_wait)
        self.max_steps, self.render_mode = int(max_steps), render_mode
        self.possible_agents = [f"robot_{i}" for i in range(self.n_agents)]
        self.agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self._obs_space = spaces.Box(0, 1, (self.frames, 4, self.fov, self.fov), np.uint8)
        self._act_space = spaces.Discrete(5)
        self.np_random, _ = seeding.np_random(None)
        self.world: GridWorld | None = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._obs_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._act_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        options = reset_options(options, _RESET_OPTIONS)
        seeds = self.np_random.integers(2**63 - 1, size=4)
        map_rng, pair_rng, obst_rng = (np.random.default_rng(int(s)) for s in seeds[:3])
        self._world_rng = np.random.default_rng(int(seeds[3]))
        static = build_map(self.map_kind, self.size, self.static_density, self.fixed_map, map_rng)
        world = GridWorld(static, fov=self.fov, frames=self.frames, p_wait=self.p_wait, leave_at_goal=True)
        R = self.n_agents
        if "starts" in options or "goals" in options:
            from robomaze.gridnav import check_pair

            st, gl = list(options.get("starts", [])), list(options.get("goals", []))
            if len(st) != R or len(gl) != R:
                raise ValueError(f"options 'starts' and 'goals' need {R} cells each")
            pairs = [check_pair(world, s, g) for s, g in zip(st, gl)]
            starts = np.array([p[0] for p in pairs])
            goals = np.array([p[1] for p in pairs])
            if len(set(starts.tolist())) != R or len(set(goals.tolist())) != R:
                raise ValueError("starts must be distinct and goals must be distinct")
        else:
            starts, goals = sample_multi(world, R, pair_rng)
        n_obst = int(round(self.dynamic_density * self.H * self.W))
        world.reset(starts, goals, n_obst, obst_rng)
        self.world = world
        self.steps = 0
        self.collisions = np.zeros(R, np.int64)
        self.arrival = np.full(R, -1, np.int64)
        self.arrival[~world.active] = 0
        self.agents = [a for a, act in zip(self.possible_agents, world.active) if act]
        return ({a: world.view(self.agent_index[a]) for a in self.agents},
                {a: {"pos": world.cell(world.rpos[self.agent_index[a]])} for a in self.agents})

    def step_array(self, actions: np.ndarray) -> None:
        """Step the world with ``actions`` over all possible robots (entries of departed robots
        ignored); the results stay in ``self.world`` (code, gain, reached, ring)."""
        w = self.world
        was = w.active.copy()
        w.step(np.asarray(actions, np.int64), self._world_rng)
        self.steps += 1
        self.collisions += (w.code > 0) & was
        self.arrival[(w.reached > 0) & was] = self.steps

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("all robots are done: call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions missing for live robots {missing[:5]}{'...' if len(missing) > 5 else ''}")
        idx = self.agent_index
        act = np.zeros(self.n_agents, np.int64)
        try:
            ii = [idx[a] for a in actions]
        except KeyError as exc:
            raise ValueError(f"unknown agent {exc.args[0]!r}") from None
        vals = np.asarray(list(actions.values()))
        if vals.size and vals.dtype.kind not in "iu":  # floats, bools, strings: not actions
            raise ValueError(f"invalid actions {vals[:5]!r}: expected integers in 0..4")
        act[ii] = vals
        if ((act < 0) | (act > 4)).any():
            raise ValueError(f"invalid action {int(act[(act < 0) | (act > 4)][0])}: expected an integer in 0..4")
        live = self.agents
        self.step_array(act)
        w = self.world
        trunc = self.steps >= self.max_steps
        li = [idx[a] for a in live]
        stack = w.views(li)  # a fresh copy: each robot's entry is a view into it
        code = w.code[li]
        rew = (R_STEP + np.where(code > 0, R_CONFLICT, 0.0) + R_GUIDE * w.gain[li]).tolist()
        reached = w.reached[li].astype(bool).tolist()
        codes = code.tolist()
        pos = w.rpos[li].tolist()
        W = self.W
        obs = dict(zip(live, stack))
        rews = dict(zip(live, rew))
        terms = dict(zip(live, reached))
        truncs = {a: trunc and not r for a, r in zip(live, reached)}
        infos = {a: {"conflict": c, "pos": divmod(p, W)} for a, c, p in zip(live, codes, pos)}
        self.agents = [a for a, r in zip(live, reached) if not (r or trunc)]
        return obs, rews, terms, truncs, infos

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        return draw_world(self.world, focus=0)

    def close(self):
        return None

    def state(self):
        w = self.world
        return np.stack([w.static, w.obstacle_grid(), (w.occ_r > 0).reshape(w.H, w.W)]).astype(np.uint8)


def sample_multi(world: GridWorld, R: int, rng: np.random.Generator):
    """Distinct starts and distinct goals in the largest free region, no robot on its own goal."""
    cells = world.free_cells
    if R > cells.size or (R == cells.size and R < 2):
        raise ValueError(f"{R} robots do not fit in the {cells.size} free cells of the map's largest region")
    starts = rng.choice(cells, size=R, replace=False)
    goals = rng.choice(cells, size=R, replace=False)
    for _ in range(100):
        same = np.flatnonzero(starts == goals)
        if same.size == 0:
            break
        # swap the clashing goals with random others (keeps goals distinct)
        for i in same:
            j = int(rng.integers(R))
            goals[i], goals[j] = goals[j], goals[i]
    else:
        raise ValueError("could not draw starts and goals with no robot on its own goal")
    return starts.astype(np.int64), goals.astype(np.int64)


def parallel_env(n_agents: int = 64, map_kind: str = "random", size: int = 40, **kwargs) -> GridNavParallelEnv:
    return GridNavParallelEnv(n_agents=n_agents, map_kind=map_kind, size=size, **kwargs)
