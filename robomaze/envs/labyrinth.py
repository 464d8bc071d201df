"""`robomaze/Labyrinth-v0`: the continuous board with holes, steered along a waypoint path (CyberRunner)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from gymnasium import spaces

from robomaze.envs.ball_maze import BallMazeEnv
from robomaze.maze.labyrinth import (HOLE_CHAR, LabyrinthWorld, PathTracker, check_holes, free_off_path,
                                     ROUTES, labyrinth_path, longest_route, parse_labyrinth, place_holes,
                                     waypoints)
from robomaze.maze.generate import layout_walls
from robomaze.maze.layout import Maze
from robomaze.maze.physics import TIMESTEP


class LabyrinthEnv(BallMazeEnv):
    """
    ## Description

    The BRIO labyrinth as CyberRunner (ETH 2023) plays it: `robomaze/BallMaze-v0`'s
    board in its continuous mode (tilt rates at 20 Hz) with ``holes`` holes in
    free cells beside the shortest path (`robomaze.maze.labyrinth`), never on
    it and never on the start or the goal, so a wrong turn or an overshoot drops
    the ball. A hole is a capture region, not a cutout in the MuJoCo floor: a
    disc of 0.4 cells about the hole cell's centre; the ball falls the moment
    its centre's track over a 6.25 ms physics step meets the disc. A ball in a
    neighbouring path cell stays half a cell from the hole's centre, so it only
    falls after entering the hole's cell. Rendered frames draw each hole as a
    dark purple disc of the capture radius (render-only: the floor is flat).

    ``route="longest"`` (default): on generated mazes the start and the goal
    are the two ends of the layout's longest shortest path (its diameter,
    `robomaze.maze.labyrinth.longest_route`), as the BRIO board's path runs
    across the whole board; ``difficulty`` (a placement by macro tilts on the
    tilt MDP) is then not used. ``route="generator"`` keeps the generator's
    start and goal, placed by ``difficulty`` (often a few cells apart).

    ## Action Space

    ``Box(-1, 1, (2,))``: target tilt rates, BallMaze-v0's continuous mode
    (component 0 lowers the east side, component 1 the north side, at up to
    ``max_tilt_rate`` degrees per second, within the mount's +-10 degree end
    stops); one step lasts ``frame_skip`` physics steps (0.05 s: 20 Hz).

    ## Observation Space

    ``Dict``: BallMaze-v0's state keys (``ball``, ``goal`` cells; ``ball_xy``,
    ``ball_vel``, ``tilt``, ``goal_xy`` in the board frame, m, m/s, rad) and
    ``waypoints``: the next ``lookahead`` waypoints of the path, shape
    ``(lookahead, 2)``, board frame, m (padded with the goal near the end).
    The path is the shortest 4-connected path avoiding the holes, one
    waypoint per cell, numbered from the start, corners cut to the ball's
    radius.

    ``obs_mode="vision"``: the same keys, but ``ball_xy``, ``ball_vel``,
    ``ball`` and ``waypoints`` come from ``vision_width`` x ``vision_height``
    frames of the top camera alone (`robomaze.envs.labyrinth_vision`: issue
    11's pipeline reads the board on the first frame, its Kalman
    `BallTracker` follows the ball); ``tilt`` stays the servos' reading.
    ``info["ball_seen"]`` says whether this frame showed the ball (else the
    filter's prediction stands); reward, falls and ``info``'s other keys are
    the simulator's truth.

    ## Rewards

    Progress along the path: ``reward_progress = (s_t+1 - s_t) / L`` with ``s``
    the arc length of the ball's projection on the waypoint polyline and ``L``
    its length (it sums to 1 from start to goal); ``-time_cost`` (0.001) per
    step; ``goal_reward`` (1.0) on capture; ``-fall_cost`` (1.0) on a fall.
    ``info`` holds the terms (``reward_progress``, ``reward_step``,
    ``reward_goal``, ``reward_fall``).

    ## Starting State

    Board level and at rest, the ball at rest on the start cell's centre.
    Without a fixed ``layout`` each reset generates a maze from
    ``self.np_random`` (``size``, ``kind``, ``difficulty`` as in BallMaze-v0),
    places start and goal by ``route`` and then draws the holes from
    ``self.np_random``.

    ## Episode End

    Terminated when the ball enters the goal pocket (success) or falls into a
    hole (failure, ``info["fell"]`` True, ``info["fell_into"]`` the hole's
    cell). Truncated after ``max_steps`` (1200 steps: 60 simulated seconds),
    and in vision mode when the tracker has lost the ball
    (``info["vision_error"]`` names why).

    ## Arguments

    ``layout`` (None: generated; a `Maze`, or layout text / a file path with
    ``O`` for a hole; a layout with ``O`` cells fixes the holes and ``holes``
    is then not used); ``holes`` (8): the number of holes drawn each reset, or
    a list of (row, col) cells; ``lookahead`` (5): waypoints in the
    observation, >= 1; ``size`` (16), ``kind`` ("perfect"), ``difficulty``
    ("hard") and ``route`` ("longest" or "generator") for generated mazes; ``render_mode`` (None or "rgb_array");
    ``max_tilt_rate`` (40.0 deg/s); ``frame_skip`` (8); ``goal_reward`` (1.0);
    ``fall_cost`` (1.0); ``time_cost`` (0.001); ``board_size`` (0.3 m);
    ``timestep`` (0.00625 s); ``max_steps`` (1200); ``variation`` (False):
    True (or a dict of `robomaze.robot.variation.DEFAULT_SPEC` keys, issue 9's
    ranges) draws per episode from ``self.np_random`` a servo zero bias per
    tilt axis (the board holds target + bias), a Coulomb rolling resistance
    of the ball on top of the board's viscous drag, and the walls'
    restitution (`LabyrinthWorld.apply_variation`); the draw is in
    ``info["variation"]`` (ground truth, for evaluation only). The keys for
    macro tilts, the camera and latency do not apply here (the iCub's 30 ms
    latency is under one 50 ms control step). Off by default for now: the
    page's measurements are on the nominal board. ``obs_mode`` ("state" or
    "vision"), ``vision_width`` (320) and ``vision_height`` (240).

    Bad input raises a one-line ValueError: a hole on a wall, the start or the
    goal; more holes than free cells off the shortest path; ``lookahead`` < 1;
    holes that leave no path from start to goal. ``info`` carries BallMaze-v0's
    keys and ``fell``, ``fell_into``, ``progress`` (s / L), ``path_deviation``
    (m, the ball's distance from the polyline), ``path_length`` (L, m),
    ``holes`` (the cells) and ``variation`` (None when off).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  # one frame per 20 Hz control step
    world_class = LabyrinthWorld

    def __init__(self, layout: Any = None, *, holes: Any = 8, lookahead: int = 5, size: int = 16,
                 kind: str = "perfect", difficulty: str = "hard", route: str = "longest", render_mode: str | None = None,
                 max_tilt_rate: float = 40.0, frame_skip: int = 8, goal_reward: float = 1.0, fall_cost: float = 1.0,
                 time_cost: float = 0.001, board_size: float = 0.30, timestep: float = TIMESTEP,
                 max_steps: int = 1200, variation: Any = False, obs_mode: str = "state",
                 vision_width: int = 320, vision_height: int = 240):
        if isinstance(lookahead, bool) or int(lookahead) != lookahead or lookahead < 1:
            raise ValueError(f"lookahead must be an integer >= 1, got {lookahead!r}")
        if route not in ROUTES:
            raise ValueError(f"unknown route {route!r}: expected one of {ROUTES}")
        self.route = route
        if obs_mode not in ("state", "vision"):
            raise ValueError(f"unknown obs_mode {obs_mode!r}: expected 'state' or 'vision'")
        if obs_mode == "vision" and not (16 <= int(vision_width) <= 1280 and 16 <= int(vision_height) <= 960):
            raise ValueError(f"vision frames must be 16x16 .. 1280x960 pixels, got {vision_width}x{vision_height}")
        self.lab_obs_mode, self.vision_size = obs_mode, (int(vision_width), int(vision_height))
        self._eyes = None
        self._seen: PathTracker | None = None  # the path tracked from what the camera shows (vision mode)
        if fall_cost < 0:
            raise ValueError(f"fall_cost must be >= 0, got {fall_cost}")
        text_holes = None
        if isinstance(layout, (str, os.PathLike)):
            text = str(layout)
            if "\n" not in text and os.path.isfile(text):
                with open(text, encoding="utf-8") as fh:
                    text = fh.read()
            if HOLE_CHAR in text:
                layout, text_holes = parse_labyrinth(text)
        super().__init__(layout, size=size, kind=kind, difficulty=difficulty, action_mode="continuous",
                         obs_mode="state", render_mode=render_mode, max_tilt_rate=max_tilt_rate,
                         frame_skip=frame_skip, goal_reward=goal_reward, time_cost=time_cost,
                         board_size=board_size, timestep=timestep, max_steps=max_steps)
        self.fall_cost, self.lookahead = float(fall_cost), int(lookahead)
        from robomaze.robot.variation import variation_spec

        self.variation = variation if isinstance(variation, dict) else bool(variation)
        self._var_spec = variation_spec(variation) if variation not in (False, None) else None
        self._var_info = None
        self._fixed_holes: tuple | None = text_holes
        if text_holes is None and not isinstance(holes, (int, np.integer)):
            if self.fixed_layout is None:
                raise ValueError("a list of hole cells needs a fixed layout")
            self._fixed_holes = check_holes(self.fixed_layout, holes)
        if self._fixed_holes is None:
            if isinstance(holes, bool) or holes < 0:
                raise ValueError(f"holes must be an integer >= 0 or a list of cells, got {holes!r}")
            if self.fixed_layout is not None:
                room = free_off_path(self.fixed_layout)
                if holes > room:
                    raise ValueError(f"holes={holes} but the layout has only {room} free cells off the "
                                     "shortest path")
        self.n_holes = int(holes) if self._fixed_holes is None else len(self._fixed_holes)
        space = dict(self.observation_space.spaces)
        xy = space["ball_xy"]
        space["waypoints"] = spaces.Box(np.tile(xy.low, (self.lookahead, 1)), np.tile(xy.high, (self.lookahead, 1)),
                                        dtype=np.float64)
        self.observation_space = spaces.Dict(space)
        self.holes: tuple = ()
        self.path_cells: list | None = None
        self.tracker: PathTracker | None = None
        self._path_key = None

    def _episode_maze(self):
        if self.fixed_layout is not None or self.route != "longest":
            return super()._episode_maze()
        # A layout of the generator's kind (no tilt-MDP placement: the route replaces it), its longest route.
        seed = int(self.np_random.integers(2**31 - 1))
        walls = layout_walls(self.shape[0], self.kind, seed)
        maze = longest_route(walls, name=f"{self.kind}-{self.shape[0]}-s{seed}-longest")
        if self.np_random.random() < 0.5:  # which end is the start
            maze = Maze(maze.walls, maze.goal, maze.start, name=maze.name)
        return maze

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        holes = self._fixed_holes if self._fixed_holes is not None else place_holes(self.maze, self.n_holes,
                                                                                     self.np_random)
        key = (self.maze.layout_hash, holes)
        if key != self._path_key:
            self.path_cells = labyrinth_path(self.maze, holes)
            if self.path_cells is None:  # check_holes and place_holes rule this out; kept for reset layouts
                raise ValueError(f"the holes {holes} leave no path from start to goal")
            self.tracker = PathTracker(waypoints(self.path_cells, self.world.geo))
            self._path_key = key
        self.holes = holes
        self.world.set_holes(holes)
        if self._var_spec is not None:
            from robomaze.robot.variation import EpisodeVariation

            var = EpisodeVariation.draw(self.np_random, self._var_spec, control_dt=self.dt)
            self.world.apply_variation(var.servo_bias[:2], var.rolling, var.restitution)
            self._var_info = {"servo_bias_deg": [round(float(np.degrees(b)), 4) for b in var.servo_bias[:2]],
                              "rolling": var.rolling, "restitution": var.restitution}
        self.tracker.reset()
        self.tracker.update(obs["ball_xy"])
        obs["waypoints"] = self.tracker.ahead(self.lookahead)
        info.update(self._lab_info())
        if self.lab_obs_mode == "vision":
            from robomaze.envs.labyrinth_vision import BallEyes

            self._eyes = BallEyes(self.world, *self.vision_size, fps=1.0 / self.dt)
            self._seen = PathTracker(self.tracker.points)
            xy, vel = self._eyes.start()  # a board the pipeline cannot read raises its VisionError here
            self._seen_obs(obs, xy, vel)
            info.update(ball_seen=True, vision_error=None)
        return obs, info

    def _seen_obs(self, obs: dict, xy, vel) -> None:
        # The ball's keys and the waypoints from the camera's estimate; the tilt is proprioception.
        cell = self.world.geo.cell_of(xy)
        self._last_seen = (xy, vel)
        obs["ball_xy"], obs["ball_vel"] = xy, vel
        obs["ball"] = np.array(cell, dtype=np.int64)
        self._seen.update(xy)
        obs["waypoints"] = self._seen.ahead(self.lookahead)

    def step(self, action):
        if self.world is not None and getattr(self.world, "fell", False):
            raise RuntimeError("the episode has ended (the ball fell into a hole): call reset()")
        obs, _, term, trunc, info = super().step(action)
        w, tr = self.world, self.tracker
        s_old = tr.s
        if term:
            tr.snap_to_goal()
        else:
            tr.update(obs["ball_xy"])
        r_prog = (tr.s - s_old) / tr.length
        r_fall = 0.0
        if w.fell:
            term, trunc, r_fall = True, False, -self.fall_cost
        obs["waypoints"] = tr.ahead(self.lookahead)
        info.update(self._lab_info(), reward_progress=r_prog, reward_fall=r_fall)
        if self.lab_obs_mode == "vision":
            from robomaze.envs.labyrinth_vision import VisionError

            try:
                xy, vel, seen = self._eyes.read()
                self._seen_obs(obs, xy, vel)
                info.update(ball_seen=seen, vision_error=None)
            except VisionError as exc:  # the tracker lost the ball: no observation to give, so the episode ends
                trunc = trunc or not term
                self._seen_obs(obs, *self._last_seen)  # the last estimate, never the true position
                info.update(ball_seen=False, vision_error=f"{exc.reason}: {exc}")
        return obs, info["reward_goal"] + info["reward_step"] + r_prog + r_fall, term, trunc, info

    def _lab_info(self) -> dict:
        tr, w = self.tracker, self.world
        return {"fell": bool(w.fell), "fell_into": w.fell_into, "progress": tr.s / tr.length,
                "path_deviation": tr.deviation, "path_length": tr.length, "holes": self.holes,
                "variation": self._var_info}
