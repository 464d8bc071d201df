"""`robomaze/BallMaze-v0`: the maze board in MuJoCo, tilted by a two-axis mount."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robomaze.envs.maze_episodes import (apply_reset_options, check_difficulty, check_unsolvable, episode_maze,
                                         episode_step_limit)
from robomaze.maze import KINDS, Maze, as_maze, optimal_moves, roll, tilt_model
from robomaze.maze.generate import validate
from robomaze.maze.physics import CAMERAS, TIMESTEP, BallMazeWorld
from robomaze.maze.tilt import draw_move, mdp_prediction, n_actions

ACTION_MODES = ("macro", "continuous")
OBS_MODES = ("state", "pixels", "vision")
MODELS = ("mdp", "reachable", "sampled")


class BallMazeEnv(gym.Env):
    """
    ## Description

    The thesis's labyrinth as a physical board (seeds/001): a steel ball rolls in
    a MuJoCo maze built from any `robomaze.maze.Maze` (`robomaze.maze.board`),
    on a mount that tilts the board about two axes with position servos
    (`robomaze.maze.physics`). The goal cell is a pocket; the episode ends when
    the ball's centre enters it. Walls are merged boxes, a rim and an invisible
    lid keep the ball on the board. The ball meets BRIO-like rolling resistance
    (0.00118, MuJoCo dry friction on its slides) and no viscous drag, so on a
    level board it coasts to the next wall; walls return 0.05-0.4 of a head-on
    impact's speed (BRIO-like 0.11 at 0.2 m/s on a 16 x 16 board;
    `robomaze.maze.board` gives the measured spread). At
    the fastest rolls extreme random tilts produce (0.5-0.6 m/s) the soft wall
    contact at the 6.25 ms time step lets the ball's centre dip just inside a
    wall cell for a step or two; it never passes a wall (tested over 10^5 steps
    of random tilts) and never rests in one.

    ## Action Space

    ``action_mode="macro"`` (default): ``Discrete(5)``, the thesis's control
    space, 0 a random tilt (an axis tilt N, E, S or W drawn from
    ``self.np_random``, as in every maze world: `robomaze.maze.tilt`), 1 NE,
    2 NW, 3 SW, 4 SE (``action_set="all"``: ``Discrete(9)`` adds 5 N, 6 E,
    7 S, 8 W; ``action_set="pulse"``: ``Discrete(13)`` adds 9..12 the axis
    pulses pN, pE, pS, pW). One step tilts the board by ``tilt_deg`` per axis
    (diagonals: ``diagonal_ratio`` times that on the east-west axis), waits
    until the ball rests (speed below 1 cm/s for 0.1 s) or ``max_wait``
    seconds pass, and levels the board. A pulse (`robomaze.maze.pulse`) tilts
    by half ``tilt_deg`` along half a sine of a fixed duration calibrated once
    per board so that a ball at rest rolls one cell, then brakes the ball (tilts
    against its velocity until it is still) and levels: the ball can stop
    mid-corridor.

    ``action_mode="continuous"``: ``Box(-1, 1, (2,))``, target tilt rates
    (CyberRunner-style): component 0 lowers the east side, component 1 the north
    side, at up to ``max_tilt_rate`` degrees per second; the servo targets are
    integrated and held inside the +-10 degree tilt limits (the mount's end
    stops). One step lasts ``frame_skip`` physics steps of 6.25 ms (``dt`` =
    0.05 s: 20 Hz control).

    ## Observation Space

    ``obs_mode="state"``: ``Dict`` with ``ball`` (row, col) and ``goal`` (row,
    col) as ``MultiDiscrete([H, W])``, ``ball_xy`` (board frame, m), ``ball_vel``
    (m/s), ``tilt`` (servo angles about x and y, rad) and ``goal_xy`` (m).
    ``obs_mode="pixels"``: ``Box(0, 255, (height, width, 3), uint8)`` from
    ``camera`` ("top" or "eye"), shadows off.
    ``obs_mode="vision"`` (``action_mode="continuous"`` only): ``Dict`` with
    ``ball_xy`` and ``ball_vel`` as the camera read them (a 640x480 frame of
    ``camera`` per step through `robomaze.vision`'s `BallTracker`, a Kalman
    filter; ``width`` / ``height`` are not used), ``measured`` (1 if this
    frame showed the ball, 0 if the position is the filter's prediction),
    ``tilt`` (servo angles, rad) and ``goal_xy`` (the goal pad the camera read
    at reset on the empty board): `robomaze.envs.ball_maze_vision`. Frames
    carry no sensor noise (a simplification; `robomaze vision-eval` measures
    real conditions); a ball lost for 15 frames truncates the episode with
    ``info["vision_failure"]``, an offline reading refused makes ``reset``
    raise the `VisionError`.

    ## Rewards

    Macro: ``goal_reward`` (1.0) on capture, otherwise ``-step_cost`` (0.01) per
    tilt, as in `robomaze/TiltMaze-v0`. Continuous: a dense progress term along
    the shortest path, ``reward_progress = (d(cell_t) - d(cell_t+1)) / d(start)``
    with ``d`` the 4-connected path distance to the goal in cells (a potential
    difference: it sums to 1 from start to goal and does not change the optimal
    policy), ``-time_cost`` (0.001) per step, and ``goal_reward`` on capture.
    ``info`` holds the terms (``reward_goal``, ``reward_step``,
    ``reward_progress``).

    ## Starting State

    Board level and at rest; the ball at rest on the centre of the start cell.
    Without a fixed ``layout`` each ``reset`` generates a maze from
    ``self.np_random`` (``kind``, start and goal placed by ``difficulty`` on
    the tilt MDP, `robomaze.maze.generate`); ``unsolvable`` ("sealed" / True,
    or "cut") draws one with no grid path.

    ## Episode End

    Terminated when the ball enters the goal pocket. Truncated in macro mode
    after 3x the maze's ``optimal_moves`` tilts (rounded up, at least 10; 3x
    the grid path's length in cells when the tilt MDP has no optimum, 100
    without a path: `robomaze.maze.tilt.step_limit`), in continuous mode after
    1500 steps (30 s); ``max_steps`` overrides both. The registry adds no other
    limit.

    ``solvable`` (and ``info["solvable"]``) is the thesis's rule for a
    physical board: a grid path joins start and goal. A robot cannot know
    whether physics will get the ball there, so a maze with a path is
    attempted and a physical failure is a failure, not a refusal.
    ``optimal_moves`` is the tilt MDP's optimal expected tilts (None when the
    MDP reaches the goal with probability below 1).

    ## Arguments

    ``layout`` (a `Maze`, layout text, a file path or a list map), or ``size``
    (16) and ``kind`` ("perfect", "rooms", "braided", "kruskal", "division")
    for generated mazes; ``difficulty`` ("hard") and ``min_moves`` (None);
    ``unsolvable`` (False); ``action_mode`` ("macro"); ``obs_mode`` ("state");
    ``render_mode`` ("rgb_array" or None); ``action_set`` ("diagonal", "all"
    or "pulse");
    ``model`` ("mdp": `tabular_model()` is the exact tilt MDP; "reachable":
    the tilt MDP with every transition the ball can physically make from the
    start measured on a noise-free copy of this board,
    `robomaze.maze.sampled.reachable_model`; "sampled": a model estimated
    from ``samples`` physics runs per cell and tilt,
    `robomaze.maze.sampled.sample_model`; with ``obs_mode="pixels"``
    ``tabular_model()`` and ``solvable`` raise: the agent reads the board from
    its frames); ``tilt_noise`` (0.5 degrees):
    standard deviation of the servo-target error added to both axes in each
    macro tilt, drawn from ``self.np_random`` (a real wrist is not exact; the
    noise also keeps a policy from looping forever where physics and the MDP
    disagree); ``tilt_deg`` (6.0), ``diagonal_ratio`` (0.8),
    ``max_wait`` (3.0 s); ``max_tilt_rate`` (40 deg/s), ``frame_skip`` (8);
    ``camera`` ("top"), ``width`` / ``height`` (84) for pixel observations;
    ``render_camera`` ("eye"), ``render_width`` / ``render_height`` (480 / 360),
    ``render_dt`` (1/8 s: in macro mode ``render()`` returns the frames taken
    every ``render_dt`` simulated seconds during the last tilt);
    ``goal_reward``, ``step_cost``, ``time_cost``;
    ``board_size`` (0.30 m); ``timestep`` (0.00625 s); ``max_steps`` (None).

    ``reset(options=...)`` accepts ``layout`` (same shape), ``kind``,
    ``difficulty`` and ``unsolvable``. ``info`` always carries ``ball_cell``,
    ``ball_xy``, ``moves``, ``solvable``, ``optimal_moves``, ``max_steps``,
    ``layout_hash`` and ``sim_time``; a macro step adds ``executed``, ``path``, ``settled``,
    ``mdp_rest_cell`` (the tilt MDP's most likely rest cell: a diagonal tilt
    that meets a corner tie may end in several), ``mdp_agrees`` (physics rested
    there), ``mdp_possible`` (physics rested in a cell the MDP gives a non-zero
    probability), ``mdp_rest_p`` (that probability) and ``mdp_from_rest`` (the
    episode's first tilt: the ball at rest on the start cell's centre; eval's
    ``mdp_agreement_rest``).
    ``env.unwrapped.sim_time`` is the simulated time since reset and
    ``env.unwrapped.dt`` the simulated time of a continuous step.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}
    # A corner tie is decided by the physics of the ball's approach, so the same tilt from the
    # same rest cell tends to take the same branch (`robomaze.agents.maze.tie_prior_for`).
    corner_ties_repeat = True
    world_class = BallMazeWorld  # a subclass may step a world with more rules (robomaze.envs.labyrinth)

    def __init__(self, layout: Any = None, *, size: int = 16, kind: str = "perfect", unsolvable: bool | str = False,
                 difficulty: str = "hard",
                 action_mode: str = "macro", obs_mode: str = "state", render_mode: str | None = None,
                 action_set: str = "diagonal", model: str = "mdp", samples: int = 1, tilt_deg: float = 6.0,
                 diagonal_ratio: float = 0.8, max_wait: float = 3.0, tilt_noise: float = 0.5,
                 max_tilt_rate: float = 40.0,
                 frame_skip: int = 8, camera: str = "top", width: int = 84, height: int = 84,
                 render_camera: str = "eye", render_width: int = 480, render_height: int = 360,
                 render_dt: float = 1 / 8, goal_reward: float = 1.0, step_cost: float = 0.01,
                 time_cost: float = 0.001, min_moves: int | None = None, board_size: float = 0.30,
                 timestep: float = TIMESTEP, max_steps: int | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: expected one of {self.metadata['render_modes']}")
        for label, value, allowed in (("action_mode", action_mode, ACTION_MODES), ("obs_mode", obs_mode, OBS_MODES),
                                      ("kind", kind, KINDS), ("model", model, MODELS),
                                      ("camera", camera, tuple(CAMERAS)),
                                      ("render_camera", render_camera, tuple(CAMERAS))):
            if value not in allowed:
                raise ValueError(f"unknown {label} {value!r}: expected one of {allowed}")
        if obs_mode == "vision" and action_mode != "continuous":
            raise ValueError("obs_mode='vision' reads the ball per frame for continuous control: it needs "
                             "action_mode='continuous' (macro mode: obs_mode='pixels')")
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise ValueError(f"frame_skip must be an integer >= 1, got {frame_skip!r}")
        if max_tilt_rate <= 0:
            raise ValueError(f"max_tilt_rate must be > 0 deg/s, got {max_tilt_rate}")
        if render_dt <= 0:
            raise ValueError(f"render_dt must be > 0 s, got {render_dt}")
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        if not 0.0 <= tilt_noise <= 3.0:
            raise ValueError(f"tilt_noise must lie in [0, 3] degrees, got {tilt_noise}")
        self.tilt_noise = float(np.radians(tilt_noise))
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self._n_actions = n_actions(action_set)
        self.action_set, self.action_mode, self.obs_mode, self.model_kind = action_set, action_mode, obs_mode, model
        self.samples = int(samples)
        self.fixed_layout = as_maze(layout) if layout is not None else None
        self.difficulty = check_difficulty(difficulty)
        self.min_moves = None if min_moves is None else int(min_moves)
        if self.fixed_layout is None:  # validates size and difficulty early
            validate(size, kind=kind, difficulty=self.difficulty, min_moves=self.min_moves)
        self.shape = self.fixed_layout.shape if self.fixed_layout is not None else (int(size), int(size))
        self.kind, self.unsolvable = kind, check_unsolvable(unsolvable)
        self.goal_reward, self.step_cost, self.time_cost = float(goal_reward), float(step_cost), float(time_cost)
        self.render_mode = render_mode
        self.camera, self.width, self.height = camera, int(width), int(height)
        self.render_camera, self.render_width, self.render_height = render_camera, int(render_width), int(render_height)
        self.render_dt = float(render_dt)
        self.frame_skip = int(frame_skip)
        self.max_tilt_rate = float(np.radians(max_tilt_rate))
        self.max_steps_arg = None if max_steps is None else int(max_steps)
        if self.max_steps_arg is None and action_mode == "continuous":
            self.max_steps_arg = 1500
        self.max_steps = self.max_steps_arg if self.max_steps_arg is not None else 100
        self._world_kwargs = dict(timestep=float(timestep), tilt_deg=float(tilt_deg), max_wait=float(max_wait),
                                  diagonal_ratio=float(diagonal_ratio), board_size=float(board_size))
        self.dt = float(timestep) * self.frame_skip
        # A probe world validates the physical arguments and sizes the spaces.
        probe = self.world_class(self.fixed_layout or _open_board(self.shape), **self._world_kwargs)
        h, w = self.shape
        hx, hy = probe.geo.half_extent
        lim = probe.tilt_limit
        if action_mode == "macro":
            self.action_space = spaces.Discrete(self._n_actions)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        if obs_mode == "state":
            xy = spaces.Box(np.array([-hx, -hy]), np.array([hx, hy]), dtype=np.float64)
            self.observation_space = spaces.Dict({
                "ball": spaces.MultiDiscrete([h, w]),
                "ball_xy": xy,
                "ball_vel": spaces.Box(-10.0, 10.0, (2,), dtype=np.float64),
                "tilt": spaces.Box(-lim - 0.05, lim + 0.05, (2,), dtype=np.float64),
                "goal": spaces.MultiDiscrete([h, w]),
                "goal_xy": xy,
            })
        elif obs_mode == "vision":
            from robomaze.envs.ball_maze_vision import VisionObserver

            self.observation_space = VisionObserver.space(hx, hy, probe.geo.rim, lim)
        else:
            self.observation_space = spaces.Box(0, 255, (self.height, self.width, 3), dtype=np.uint8)
        self._vision = None
        self.world: BallMazeWorld | None = probe if self.fixed_layout is not None else None
        self.maze: Maze | None = None
        self.moves = 0
        self._t0 = 0.0
        self._frames: list[np.ndarray] = []
        self._model_cache = None

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        apply_reset_options(self, options)
        maze = self._episode_maze()
        if self.world is None or self.world.maze != maze or self.maze is None:
            if self.world is None or self.world.maze != maze:
                if self.world is not None:
                    self.world.close()
                self.world = self.world_class(maze, **self._world_kwargs)
                self._model_cache = None
            # Per-maze quantities, computed once per layout (not per reset or step).
            self._optimal = optimal_moves(maze, action_set=self.action_set)
            self._path_exists = maze.connected  # the thesis's rule for refusing: no grid path
            self._dist = maze.bfs_distances(maze.goal)
            self._dist_rows = self._dist.tolist()  # Python ints: the per-step lookups skip numpy
            # Every cell's (row, col) as int64: copying one beats building one from a tuple.
            self._cell_arrays = np.stack(np.indices(maze.shape), axis=-1).astype(np.int64)
            self._layout_hash = maze.layout_hash
            self._d0 = max(1, int(self._dist[maze.start]))
            self._goal = np.array(maze.goal, dtype=np.int64)
            self._goal_xy = self.world.geo.cell_center(maze.goal)
        self.maze = maze
        self.max_steps = episode_step_limit(self, self._optimal, maze)
        self.world.reset()
        self._t0 = self.world.time
        self._bind_world()
        self.moves = 0
        self._captured = False
        self._frames = []
        if self.obs_mode == "vision":
            from robomaze.envs.ball_maze_vision import VisionObserver

            self._vision = VisionObserver(self.camera, self.dt)
            self._vision.calibrate(self.world)  # a refused reading raises: the episode cannot be seen
            obs, extra = self._vision.observe(self.world, self.world._q[self.world._sqt])
            return obs, dict(self._info(), **extra)
        return self._obs(), self._info()

    def step(self, action):
        if self.maze is None:
            raise RuntimeError("call reset() before step()")
        if self.action_mode == "macro":
            if not self.action_space.contains(action):
                raise ValueError(f"invalid action {action!r} for {self.action_space}")
        else:
            # Box.contains costs more than the rest of the step's Python; same test by hand.
            a = np.asarray(action)
            if a.shape != (2,):
                raise ValueError(f"invalid action {action!r} for {self.action_space}")
            a0, a1 = float(a[0]), float(a[1])
            if not (-1.0 <= a0 <= 1.0 and -1.0 <= a1 <= 1.0):  # NaN fails too
                raise ValueError(f"invalid action {action!r} for {self.action_space}")
        if self._captured:
            raise RuntimeError("the episode has ended (ball captured): call reset()")
        self.moves += 1
        return self._step_macro(int(action)) if self.action_mode == "macro" else self._step_continuous(a0, a1)

    def _step_macro(self, a: int):
        w = self.world
        move, name = draw_move(a, self.action_set, self.np_random)
        start = w.ball_cell
        expected, outcomes = mdp_prediction(self.maze, start, move)
        self._frames = []
        on_frame = self._grab if self.render_mode == "rgb_array" else None
        offset = self.np_random.normal(0.0, self.tilt_noise, 2) if self.tilt_noise > 0 else (0.0, 0.0)
        if move.pulse:
            from robomaze.maze.pulse import pulse_hold, pulse_tilt

            res = pulse_tilt(w, move.direction, hold=pulse_hold(w), on_frame=on_frame, frame_dt=self.render_dt,
                             offset=offset)
        else:
            res = w.macro_tilt(move.direction, on_frame=on_frame, frame_dt=self.render_dt, offset=offset)
        if on_frame is not None:
            self._grab(w)
        self._captured = res.captured
        r_goal = self.goal_reward if res.captured else 0.0
        r_step = 0.0 if res.captured else -self.step_cost
        info = self._info()
        info.update(executed=name, path=res.path, settled=res.settled, mdp_rest_cell=expected,
                    mdp_agrees=res.rest_cell == expected, mdp_from_rest=self.moves == 1,
                    mdp_possible=res.rest_cell in outcomes, mdp_rest_p=float(outcomes.get(res.rest_cell, 0.0)),
                    reward_goal=r_goal, reward_step=r_step,
                    reward_progress=0.0)
        trunc = not res.captured and self.moves >= self.max_steps
        return self._obs(), r_goal + r_step, res.captured, trunc, info

    def _step_continuous(self, a0: float, a1: float):
        # The hot path of the speed benchmark: plain floats, the world's cached
        # arrays and the observation and info built inline (what `_obs` and
        # `_info` build), no numpy temporaries beyond the returned arrays.
        w = self.world
        # Component 0 lowers the east side (+tilt_y), component 1 the north side (-tilt_x);
        # the integrated targets stop at the mount's end stops (tilt limits).
        ctrl, ax, ay = self._ctrl, self._ax, self._ay
        step = self._tilt_step
        lim = w.tilt_limit
        ctrl[ax] = min(lim, max(-lim, float(ctrl[ax]) - a1 * step))
        ctrl[ay] = min(lim, max(-lim, float(ctrl[ay]) + a0 * step))
        captured, before, cell = w.advance(self.frame_skip)
        self._captured = captured
        dist = self._dist_rows
        d_before, d_after = dist[before[0]][before[1]], dist[cell[0]][cell[1]]
        r_prog = (d_before - d_after) / self._d0 if d_before >= 0 and d_after >= 0 else 0.0
        r_goal = self.goal_reward if captured else 0.0
        r_step = -self.time_cost
        q = w._q.copy()  # one copy, sliced: views of a private copy
        xy = q[self._sqb]
        obs = {"ball": self._cell_arrays[cell].copy(), "ball_xy": xy, "ball_vel": w._v[self._svb].copy(),
               "tilt": q[self._sqt], "goal": self._goal.copy(), "goal_xy": self._goal_xy.copy()}
        info = {"ball_cell": cell, "ball_xy": xy.copy(), "moves": self.moves, "solvable": self._path_exists,
                "optimal_moves": self._optimal, "max_steps": self.max_steps, "layout_hash": self._layout_hash,
                "sim_time": float(w.data.time) - self._t0,
                "reward_goal": r_goal, "reward_step": r_step, "reward_progress": r_prog}
        trunc = not captured and self.moves >= self.max_steps
        if self._vision is not None:
            obs, extra = self._vision.observe(w, obs["tilt"])
            info.update(extra)
            trunc = trunc or (not captured and extra["vision_failure"] is not None)
        return obs, r_goal + r_step + r_prog, captured, trunc, info

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        if self.action_mode == "macro" and self._frames:
            frames, self._frames = self._frames, []
            return frames
        return self.world.render(self.render_camera, self.render_width, self.render_height)

    def close(self):
        if self.world is not None:
            self.world.close()

    # ----------------------------------------------------------------- helpers
    def _episode_maze(self) -> Maze:
        """This episode's maze (a subclass may re-place start and goal: robomaze.envs.labyrinth)."""
        return episode_maze(self, action_set=self.action_set)

    def _bind_world(self) -> None:
        w = self.world
        self._ctrl = w.data.ctrl  # one view, not a new one per step
        self._ax, self._ay = (int(i) for i in w._act)
        self._sqb, self._svb, self._sqt = w._sqb, w._svb, w._sqt
        self._tilt_step = self.max_tilt_rate * self.dt

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_ctrl", None)  # a pickled view would be a detached copy
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.world is not None and self.maze is not None:
            self._bind_world()

    def _grab(self, world) -> None:
        self._frames.append(world.render(self.render_camera, self.render_width, self.render_height))

    @property
    def sim_time(self) -> float:
        """Simulated seconds since the last reset."""
        return 0.0 if self.world is None else self.world.time - self._t0

    @property
    def solvable(self) -> bool:
        """Whether the robot attempts the current maze: a grid path joins start and goal (the thesis's
        rule; ``obs_mode="state"`` only)."""
        self._require_state_mode("solvable")
        return self._path_exists

    def _require_state_mode(self, what: str) -> None:
        # With pixels the agent sees only frames: the true layout is not its to plan on.
        if self.obs_mode != "state":
            raise RuntimeError(f"{what} plans on the true layout and is offered only with obs_mode='state'; with "
                               "obs_mode='pixels' the agent reads the board from its frames (robomaze.vision) "
                               "and builds its model from that reading")

    def tabular_model(self):
        """A model to plan on: the exact tilt MDP, or one sampled from this board's physics
        (``obs_mode="state"`` only)."""
        self._require_state_mode("tabular_model()")
        if self.model_kind == "mdp":
            return tilt_model(self.maze, action_set=self.action_set, goal_reward=self.goal_reward,
                              step_cost=self.step_cost)
        if self._model_cache is None:
            from robomaze.maze.sampled import reachable_model, sample_model

            probe = BallMazeWorld(self.maze, **self._world_kwargs)  # keeps the episode's world untouched
            if self.model_kind == "sampled":
                self._model_cache = sample_model(probe, action_set=self.action_set, samples=self.samples,
                                                 goal_reward=self.goal_reward, step_cost=self.step_cost)
            else:
                self._model_cache = reachable_model(probe, action_set=self.action_set, goal_reward=self.goal_reward,
                                                    step_cost=self.step_cost)
        return self._model_cache

    def _obs(self, cell=None):
        w = self.world
        if self.obs_mode == "pixels":
            return w.render(self.camera, self.width, self.height)
        # The rim keeps the ball's centre inside the grid (tested), so the
        # state lies in the observation space without clipping.
        # One copy of qpos, sliced: views of a private copy, cheaper than a copy each.
        q = w._q.copy()
        return {
            "ball": np.array(w.ball_cell if cell is None else cell, dtype=np.int64),
            "ball_xy": q[w._sqb],
            "ball_vel": w._v[w._svb].copy(),
            "tilt": q[w._sqt],
            "goal": self._goal.copy(),
            "goal_xy": self._goal_xy.copy(),
        }

    def _info(self, cell=None, ball_xy=None):
        w = self.world
        return {"ball_cell": w.ball_cell if cell is None else cell, "ball_xy": w.ball_xy if ball_xy is None else ball_xy,
                "moves": self.moves, "solvable": self._path_exists, "optimal_moves": self._optimal,
                "max_steps": self.max_steps, "layout_hash": self._layout_hash, "sim_time": float(w.data.time) - self._t0}


def _open_board(shape) -> Maze:
    """A walled box of ``shape``: the probe world that sizes the spaces before a maze is drawn."""
    h, w = shape
    walls = np.zeros((h, w), dtype=bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return Maze(walls, (1, 1), (h - 2, w - 2))
