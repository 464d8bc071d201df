"""`robomaze/IcubMaze-v0`: the iCub holds the maze board, looks at it and tilts it with its arm."""

from __future__ import annotations

from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robomaze.envs.maze_episodes import apply_reset_options, check_difficulty, episode_maze, episode_step_limit
from robomaze.maze.tilt import AXIS_DIRECTIONS, draw_move, mdp_prediction
from robomaze.maze import (
    ACTION_NAMES,
    KINDS,
    Maze,
    as_maze,
    directions,
    generate,
    optimal_moves,
    roll,
)
from robomaze.robot.planning import MODELS, planning_model
from robomaze.robot.scene import BOARD_SIZE, EYE_FOVY, IcubBoardWorld
from robomaze.robot.variation import EpisodeVariation, add_sensor_noise, variation_spec
from robomaze.vision.blocks import block_cell, planning_maze
from robomaze.vision.errors import VisionError
from robomaze.vision.geometry import BoardLayout, CameraModel
from robomaze.vision.pipeline import DEFAULT_GRID, VisionPipeline

OBS_MODES = ("vision", "pixels")
# Arrow per diagonal action (d_row, d_col) for the policy overlay.
_DIRS = directions("diagonal")


class IcubMazeEnv(gym.Env):
    """
    ## Description

    The thesis's whole system (seeds/001): an iCub humanoid (the ``iCubGazeboV2_7``
    model of icub-models, CC BY-SA 4.0) holds the maze board in its right hand
    by a handle, looks at it with an eye camera and solves the maze by tilting
    the board with its arm (`robomaze.robot`). The board and its steel ball are
    the MuJoCo part of `robomaze.maze.board`; the arm reaches every tilt by
    damped-least-squares IK (Pinocchio) that keeps the board's centre still.
    Each step is one macro action: tilt, wait until the ball rests, level. The
    eye's frames go through the vision pipeline of `robomaze.vision`: once per
    episode offline (the empty board: grid, start, goal), then online after
    every tilt (the ball's cell).

    The thesis's reading: the pipeline reads every board on a ``grid`` x ``grid``
    grid (32 by default, the thesis's choice), whatever the maze; it is never told
    the maze's cell count. The planning grid is that reading reduced to the maze's
    own cells by the block size the reading itself shows (`robomaze.vision.blocks`:
    a 16-cell maze read at 32 shows 2 x 2 blocks; a 32-cell maze keeps its 32).
    Every planner, the refusal and the TD learners' start work on that planning
    grid (``vision_maze``), never on the true layout.

    The world is not exact (`robomaze.robot.variation`, ``variation``): the arm
    carries the board's weight through its joints, torque-limited to the iCub's
    12 N m (`robomaze.robot.model`), with integral-action servos and no gravity
    compensation; each episode draws from the env's RNG a servo bias per joint,
    a tracking error per macro action, a command latency, the ball's rolling
    resistance and the walls' restitution (around the BRIO-like 0.0012 and 0.11,
    no viscous drag) and the eye camera's pose; every eye frame carries sensor
    noise. The planners' twins are the nominal board (`robomaze.robot.planning`).

    ## Action Space

    ``Discrete(5)``: 0 a random tilt, 1 NE, 2 NW, 3 SW, 4 SE (the thesis's
    control space). The random tilt lowers one side of the board, N, E, S or W
    drawn from the env's RNG (``info["executed"]`` names it): a tilt about one
    board axis, a move the four diagonals cannot make (a ball rolling straight
    along a corridor, or stopping in an open room). All three maze worlds
    share this definition (`robomaze.maze.tilt`). Each board axis tilts by
    ``tilt_deg``; an arm motion takes ``move_time`` seconds each way; the wait ends when the ball rests (speed
    under 1 cm/s for 0.1 s) or after ``max_wait`` seconds.

    ## Observation Space

    ``obs_mode="vision"``: what the vision pipeline read, a ``Dict`` with
    ``ball`` (row, col) and ``goal`` (row, col), cells of the planning grid, as
    ``MultiDiscrete([grid, grid])``; ``walls``, the raw ``grid`` x ``grid``
    reading of the empty board, as ``MultiBinary([grid, grid])``; ``block``
    (``Discrete(grid + 1)``), the block size inferred from it (the planning grid
    is ``walls`` reduced by ``block``, by majority); and ``vision_ok``
    (``Discrete(2)``: 0 when this frame could not be read; the ball then keeps
    its last reading). ``obs_mode="pixels"``: the eye camera's
    image, ``Box(0, 255, (height, width, 3), uint8)``.

    ## Rewards

    ``goal_reward`` (1.0) on capture, otherwise ``-step_cost`` (0.01) per tilt,
    as in `robomaze/TiltMaze-v0`; ``info`` holds ``reward_goal`` and
    ``reward_step``.

    ## Starting State

    The arm holds the board level, at rest; the ball rests on the start cell.
    Without a fixed ``layout`` each ``reset`` generates an ``size`` x ``size``
    maze from ``self.np_random`` (labmaze, ``kind``), solvable under tilt
    dynamics unless ``unsolvable=True``.

    ## Episode End

    Terminated when the goal pocket captures the ball (true physics, not the
    vision's reading). Truncated after 3x the maze's ``optimal_moves`` tilts
    (rounded up, at least 10; `robomaze.maze.tilt.step_limit`), or after
    ``max_steps`` tilts when given. The robot refuses (``solvable`` False)
    only when the grid it read has no path from start to goal (the thesis's
    rule); a maze with a path is attempted.

    ## Arguments

    ``layout`` (a square `Maze`, layout text, file path or list map), or
    ``size`` (16) and ``kind`` ("perfect", "rooms", "braided");
    ``unsolvable`` (False); ``obs_mode`` ("vision"); ``render_mode``
    ("rgb_array" or None); ``model`` ("reachable"; or "mdp", "sampled") and
    ``samples`` (1: per cell and tilt, or arrival states per cell for
    "reachable"), see ``tabular_model()``; ``tilt_deg`` (6.0) on the north-south axis and
    ``diagonal_ratio`` (0.8) times that on the east-west axis of a diagonal tilt
    (as `robomaze/BallMaze-v0`: fewer disagreements with the tilt MDP at wall
    corners), ``move_time`` (0.5 s), ``max_wait`` (3.0 s); ``width`` / ``height`` (480 / 360) of the eye camera;
    ``render_width`` / ``render_height`` (320 / 240) of each half of a rendered
    frame (scene camera beside the eye's view with the vision overlay),
    ``render_dt`` (0.25 s: ``render()`` after a step returns the frames taken
    every ``render_dt`` simulated seconds during that tilt); ``goal_reward``,
    ``step_cost``; ``difficulty`` ("hard") and ``min_moves`` (4) of generated
    mazes; ``board_size`` (0.24 m); ``max_steps`` (None: the maze's limit);
    ``grid`` (32): the vision's grid, at least the maze's cell count (a
    smaller one is refused with a ValueError); ``variation`` (True): the
    per-episode deviations of `robomaze.robot.variation` at their documented
    ranges; False for the nominal, exact world; or a dict replacing some of
    them (0 switches one off: ``{"latency_s": 0, "sensor_noise": 0}``).

    ``reset(options=...)`` accepts ``layout`` (same shape), ``kind`` and
    ``unsolvable``. ``info`` carries the ground truth for evaluation only:
    ``ball_cell``, ``ball_xy`` (board frame, m), ``moves``, ``solvable``,
    ``optimal_moves``, ``layout_hash``, ``sim_time``; and what the robot saw:
    ``vision_cell``, ``vision_ok``, ``vision_error``, ``vision_failures`` (this
    episode), ``vision_maze_ok`` (the planning grid equals the true walls, pads
    included), ``vision_block``; and ``variation``, the episode's draw. A step
    adds ``executed``, ``path``, ``settled``, ``tilt_time`` (simulated seconds of
    the macro action), ``mdp_rest_cell`` (the tilt MDP's most likely rest cell),
    ``mdp_agrees``, ``mdp_possible`` (the MDP gives physics' rest cell a non-zero
    probability), ``mdp_rest_p`` and ``mdp_from_rest``
    (True on an episode's first tilt: the ball placed at rest on the start's
    centre). ``env.unwrapped.vision_maze`` is the planning grid the eye read
    (``vision_reading`` the raw reading); ``tabular_model()`` and ``solvable``
    are the planner's view, built on it; they exist in "vision" mode only (in
    "pixels" mode they raise: the agent reads the board itself). ``arm_motions`` counts
    macro actions since reset. ``show_policy(actions)`` adds arrows to the
    rendered eye view (kept until the maze changes).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    # A corner tie is decided by the physics of the ball's approach, so the same tilt from the
    # same rest cell tends to take the same branch (`robomaze.agents.maze.tie_prior_for`).
    corner_ties_repeat = True

    def __init__(self, layout: Any = None, *, size: int = 16, kind: str = "perfect", unsolvable: bool = False,
                 obs_mode: str = "vision", render_mode: str | None = None, model: str = "reachable",
                 samples: int = 1,
                 tilt_deg: float = 6.0, diagonal_ratio: float = 0.8, move_time: float = 0.5, max_wait: float = 3.0, width: int = 480, height: int = 360,
                 render_width: int = 320, render_height: int = 240, render_dt: float = 0.25,
                 goal_reward: float = 1.0, step_cost: float = 0.01, min_moves: int = 4,
                 board_size: float = BOARD_SIZE, max_steps: int | None = None, difficulty: str = "hard",
                 grid: int = DEFAULT_GRID, variation: Any = True):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: expected one of {self.metadata['render_modes']}")
        for label, value, allowed in (("obs_mode", obs_mode, OBS_MODES), ("kind", kind, KINDS),
                                      ("model", model, MODELS)):
            if value not in allowed:
                raise ValueError(f"unknown {label} {value!r}: expected one of {allowed}")
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        self.model_kind, self.samples = model, int(samples)
        self._model_cache = None
        self.model_samples, self.model_random_sampled = 0, False
        self.variation_spec = variation_spec(variation)
        if render_dt <= 0:
            raise ValueError(f"render_dt must be > 0 s, got {render_dt}")
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.difficulty = check_difficulty(difficulty)
        for label, v in (("width", width), ("height", height), ("render_width", render_width),
                         ("render_height", render_height)):
            if int(v) != v or not 32 <= v <= 960:
                raise ValueError(f"{label} must be an integer in [32, 960], got {v!r}")
        self._dirs = directions("diagonal")
        self.fixed_layout = as_maze(layout) if layout is not None else None
        if self.fixed_layout is None:
            generate(size, kind=kind, seed=0, min_moves=min_moves)  # validates size early
        self.shape = self.fixed_layout.shape if self.fixed_layout is not None else (int(size), int(size))
        if self.shape[0] != self.shape[1]:
            raise ValueError(f"the eye's vision pipeline reads square grids; layout has shape {self.shape}")
        if int(grid) != grid or grid < self.shape[0]:
            raise ValueError(f"grid {grid!r} is below the maze's resolution ({self.shape[0]} cells a side): the "
                             f"vision pipeline needs grid >= {self.shape[0]} to see every cell")
        if grid > 128:
            raise ValueError(f"grid must be at most 128 cells a side, got {grid}")
        self.grid = int(grid)
        self.obs_mode, self.kind, self.unsolvable = obs_mode, kind, bool(unsolvable)
        self.goal_reward, self.step_cost, self.min_moves = float(goal_reward), float(step_cost), int(min_moves)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.render_width, self.render_height, self.render_dt = int(render_width), int(render_height), float(render_dt)
        self.max_steps_arg = None if max_steps is None else int(max_steps)
        self.max_steps = self.max_steps_arg if self.max_steps_arg is not None else 100
        # The nominal board and arm: the episode's world draws its deviations from it,
        # the planners' twins are built from it and nothing else.
        spec = self.variation_spec
        self._world_kwargs = dict(tilt_deg=float(tilt_deg), diagonal_ratio=float(diagonal_ratio),
                                  move_time=float(move_time), max_wait=float(max_wait), board_size=float(board_size),
                                  rolling=spec["rolling"], restitution=spec["restitution"])
        # A probe world validates the physical arguments (IK of every tilt included).
        probe = IcubBoardWorld(self.fixed_layout or generate(self.shape[0], kind=kind, seed=0, min_moves=min_moves),
                               **self._world_kwargs)
        for d in self._dirs + AXIS_DIRECTIONS:
            probe.controller.tilt_trajectory(d)
        g = self.grid
        self.action_space = spaces.Discrete(len(self._dirs) + 1)
        if obs_mode == "vision":
            self.observation_space = spaces.Dict({
                "ball": spaces.MultiDiscrete([g, g]),
                "goal": spaces.MultiDiscrete([g, g]),
                "walls": spaces.MultiBinary([g, g]),
                "block": spaces.Discrete(g + 1),
                "vision_ok": spaces.Discrete(2),
            })
        else:
            self.observation_space = spaces.Box(0, 255, (self.height, self.width, 3), dtype=np.uint8)
        self.world: IcubBoardWorld | None = probe if self.fixed_layout is not None else None
        if self.world is None:
            probe.close()
        self.maze: Maze | None = None
        self.vision_maze: Maze | None = None
        self.vision_reading = None
        self.vision_block = 1
        self.episode_variation: EpisodeVariation | None = None
        self.moves = 0
        self.arm_motions = 0
        self._t0 = 0.0
        self._frames: list[np.ndarray] = []
        self._policy_overlay: np.ndarray | None = None

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        apply_reset_options(self, options)
        maze = episode_maze(self, action_set="diagonal")
        if self.world is None or self.world.maze != maze:
            if self.world is not None:
                self.world.close()
            self.world = IcubBoardWorld(maze, **self._world_kwargs)
            self._policy_overlay = None  # a policy drawn for another maze
        self.maze = maze
        self.episode_variation = EpisodeVariation.draw(self.np_random, self.variation_spec,
                                                       control_dt=self.world.control_dt)
        self.world.apply_variation(self.episode_variation)  # resets the world
        self._t0 = self.world.time
        self._optimal = optimal_moves(maze, action_set="diagonal")
        self.max_steps = episode_step_limit(self, self._optimal, maze)
        self.moves = 0
        self.arm_motions = 0
        self._captured = False
        self._frames = []
        self.vision_failures = 0
        self._offline_vision()
        self._read_ball()
        return self._obs(), self._info()

    def step(self, action):
        if self.maze is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r} for {self.action_space}")
        if self._captured:
            raise RuntimeError("the episode has ended (ball captured): call reset()")
        move, name = draw_move(int(action), "diagonal", self.np_random)
        d = move.direction
        w = self.world
        expected, outcomes = mdp_prediction(self.maze, w.ball_cell, d)
        self._frames = []
        on_frame = self._grab if self.render_mode == "rgb_array" else None
        sigma = self.episode_variation.servo_noise
        err = self.np_random.normal(0.0, sigma, 7) if sigma > 0 else None
        res = w.macro_tilt(d, on_frame=on_frame, frame_dt=self.render_dt, joint_error=err)
        self.moves += 1
        self.arm_motions += 1
        self._captured = res.captured
        self._read_ball()
        if on_frame is not None:
            self._grab(w)
        r_goal = self.goal_reward if res.captured else 0.0
        r_step = 0.0 if res.captured else -self.step_cost
        info = self._info()
        info.update(executed=name, path=res.path, settled=res.settled, tilt_time=res.duration,
                    mdp_rest_cell=expected, mdp_agrees=res.rest_cell == expected,
                    mdp_possible=res.rest_cell in outcomes, mdp_rest_p=float(outcomes.get(res.rest_cell, 0.0)),
                    mdp_from_rest=self.moves == 1, reward_goal=r_goal, reward_step=r_step)
        trunc = not res.captured and self.moves >= self.max_steps
        return self._obs(), r_goal + r_step, res.captured, trunc, info

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        if self._frames:
            frames, self._frames = self._frames, []
            return frames
        return self._composite(self.world)

    def close(self):
        if self.world is not None:
            self.world.close()

    # ----------------------------------------------------------------- planner's view
    @property
    def sim_time(self) -> float:
        """Simulated seconds since the last reset."""
        return 0.0 if self.world is None else self.world.time - self._t0

    @property
    def solvable(self) -> bool:
        """Whether the planner sees a path, on the grid the eye read ("vision" mode only): the
        thesis's rule, a grid path from start to goal."""
        self._require_vision_mode("solvable")
        return self.vision_maze is not None and self.vision_maze.connected

    def _require_vision_mode(self, what: str) -> None:
        if self.obs_mode != "vision":
            raise RuntimeError(f"{what} is the planner's view of the maze the eye read, offered only with "
                               "obs_mode='vision'; with obs_mode='pixels' the agent reads the board itself "
                               "(robomaze.vision) and builds its model from that reading "
                               "(robomaze.robot.planning.planning_model)")

    def tabular_model(self):
        """The model the robot plans on, for the maze its eye read (``vision_maze``, on the
        planning grid): `robomaze.robot.planning.planning_model` of ``model`` ("mdp",
        "reachable" or "sampled") on a twin of the *nominal* board, never the episode's
        drawn deviations. Action 0, the random tilt, is the uniform mixture of the four
        axis tilts (N, E, S, W). ``model_samples`` counts the macro tilts sampled,
        ``model_random_sampled`` whether the random tilt was. "vision" mode only.
        """
        self._require_vision_mode("tabular_model()")
        maze = self.vision_maze
        if maze is None:
            raise RuntimeError("the offline vision could not read this board: there is nothing to plan on")
        if self._model_cache is None or self._model_cache[0] is not maze:
            pm = planning_model(maze, kind=self.model_kind, world_kwargs=self._world_kwargs, samples=self.samples,
                                goal_reward=self.goal_reward, step_cost=self.step_cost)
            self.model_samples, self.model_random_sampled = pm.samples, pm.random_sampled
            self._model_cache = (maze, pm.model)
        return self._model_cache[1]

    def show_policy(self, actions) -> None:
        """Draw these per-cell actions (``actions[row, col]``, -1 = none) as arrows on rendered eye views."""
        a = np.asarray(actions)
        shape = self.vision_maze.shape if self.vision_maze is not None else self.shape
        if a.shape != shape:
            raise ValueError(f"policy actions have shape {a.shape}, the planning grid {shape}")
        self._policy_overlay = a.astype(np.int64)

    # ----------------------------------------------------------------- vision
    def _eye(self) -> np.ndarray:
        frame = self.world.render("eye", self.width, self.height)
        var = self.episode_variation
        return add_sensor_noise(frame, var.sensor_noise, self.np_random) if var is not None else frame

    def _offline_vision(self) -> None:
        w = self.world
        lay = BoardLayout.from_board_geometry(w.geo)
        cam = CameraModel.from_fovy(EYE_FOVY, self.width, self.height)
        # The thesis's grid, whatever the maze: the pipeline is not told the cell count.
        self.pipeline = VisionPipeline(self.grid, layout=lay, camera=cam)
        self.vision_maze, self.vision_reading, self._vision_offline_error = None, None, None
        self.vision_block = 1
        ball = w.model.geom("ball").id
        alpha = float(w.model.geom_rgba[ball, 3])
        w.model.geom_rgba[ball, 3] = 0.0  # the thesis reads the empty board before the ball is placed
        try:
            frame = self._eye()
        finally:
            w.model.geom_rgba[ball, 3] = alpha
        try:
            self.vision_reading = self.pipeline.analyse_offline(frame)
            self.vision_maze, self.vision_block = planning_maze(self.vision_reading.grid, self.vision_reading.start,
                                                                self.vision_reading.goal)
        except VisionError as exc:
            self.vision_maze, self.vision_reading = None, None
            self._vision_offline_error = f"{type(exc).__name__}: {exc}"
            self.vision_failures += 1
        self._vision_cell = tuple(self.vision_maze.start) if self.vision_maze is not None else (0, 0)
        self._vision_ok, self._vision_error = self.vision_maze is not None, self._vision_offline_error
        self._last_reading = None

    def _read_ball(self) -> None:
        self._eye_frame = self._eye()
        if self.vision_maze is None:
            self._vision_ok = False
            return
        try:
            reading = self.pipeline.analyse_online(self._eye_frame)
        except VisionError as exc:
            self._vision_ok, self._vision_error = False, f"{type(exc).__name__}: {exc}"
            self.vision_failures += 1
            return
        cell = block_cell(reading.ball_position, self.vision_block, self.vision_maze.shape[0])
        if self.vision_maze.walls[cell]:
            # A reading on a wall cell cannot be right: keep the last good one.
            self._vision_ok, self._vision_error = False, f"ball read on wall cell {cell}"
            self.vision_failures += 1
            return
        self._vision_cell, self._vision_ok, self._vision_error = cell, True, None
        self._last_reading = reading

    # ----------------------------------------------------------------- frames
    def _grab(self, world) -> None:
        self._frames.append(self._composite(world))

    def _overlay(self, eye: np.ndarray) -> np.ndarray:
        """The eye's view with the vision's grid, the ball it read and the policy's arrows."""
        img = eye if eye.shape[:2] == (self.render_height, self.render_width) else \
            cv2.resize(eye, (self.render_width, self.render_height), interpolation=cv2.INTER_AREA)
        reading = self._last_reading if self._last_reading is not None else self.pipeline.offline
        if reading is None:
            return img
        sx, sy = self.render_width / self.width, self.render_height / self.height
        to_img = np.linalg.inv(reading.homography)
        k = self.vision_block
        n = self.grid // k  # grid lines of the planning cells, in reading-grid units times k

        def px(points):
            p = cv2.perspectiveTransform(np.asarray(points, dtype=np.float64).reshape(-1, 1, 2), to_img)
            return (p.reshape(-1, 2) * [sx, sy]).round().astype(np.int32)

        for i in range(n + 1):
            for seg in (((0, i * k), (n * k, i * k)), ((i * k, 0), (i * k, n * k))):
                a, b = px(seg)
                cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), (40, 40, 40), 1, cv2.LINE_AA)
        if self._policy_overlay is not None and self.vision_maze is not None:
            for r in range(self._policy_overlay.shape[0]):
                for c in range(self._policy_overlay.shape[1]):
                    a = int(self._policy_overlay[r, c])
                    if a < 1 or self.vision_maze.walls[r, c]:
                        continue
                    dr, dc = _DIRS[a - 1]
                    p0, p1 = px([((c + 0.5 - 0.3 * dc) * k, (r + 0.5 - 0.3 * dr) * k),
                                 ((c + 0.5 + 0.3 * dc) * k, (r + 0.5 + 0.3 * dr) * k)])
                    cv2.arrowedLine(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), (30, 60, 200), 1,
                                    cv2.LINE_AA, tipLength=0.4)
        if self._last_reading is not None and self._vision_ok:
            r, c = self._vision_cell
            centre = px([((c + 0.5) * k, (r + 0.5) * k)])[0]
            cv2.circle(img, tuple(int(v) for v in centre), max(3, int(0.6 * self.render_width / n)),
                       (255, 255, 255), 2, cv2.LINE_AA)
        return img

    def _composite(self, world) -> np.ndarray:
        scene = world.render("scene", self.render_width, self.render_height)
        # The video's eye half is rendered at its own size, not at the vision's resolution
        # and then shrunk: the same camera and projection (the overlay scales the vision's
        # pixel coordinates by render/vision size either way), 0.44x the pixels. Off-screen
        # rendering was 70 % of the README command's time (profiled). Frames only: the
        # vision still reads full-size eye frames (`_eye`).
        eye = world.render("eye", self.render_width, self.render_height)
        return np.concatenate([scene, self._overlay(eye)], axis=1)

    # ----------------------------------------------------------------- obs / info
    def _obs(self):
        if self.obs_mode == "pixels":
            return self._eye_frame.copy()
        vm, reading = self.vision_maze, self.vision_reading
        g = self.grid
        return {
            "ball": np.array(self._vision_cell, dtype=np.int64),
            "goal": np.array(vm.goal if vm is not None else (0, 0), dtype=np.int64),
            "walls": (reading.grid if reading is not None else np.ones((g, g), dtype=bool)).astype(np.int8),
            "block": int(self.vision_block),
            "vision_ok": int(self._vision_ok),
        }

    def _info(self):
        w, vm = self.world, self.vision_maze
        maze_ok = vm is not None and vm.shape == self.maze.shape and \
            bool(np.array_equal(vm.walls, self.maze.walls)) and \
            tuple(vm.start) == tuple(self.maze.start) and tuple(vm.goal) == tuple(self.maze.goal)
        return {"ball_cell": tuple(w.ball_cell), "ball_xy": w.ball_xy, "moves": self.moves,
                "solvable": self.maze.connected, "optimal_moves": self._optimal, "max_steps": self.max_steps,
                "layout_hash": self.maze.layout_hash, "sim_time": self.sim_time,
                "vision_cell": tuple(self._vision_cell), "vision_ok": bool(self._vision_ok),
                "vision_error": self._vision_error, "vision_failures": self.vision_failures,
                "vision_maze_ok": maze_ok, "vision_block": int(self.vision_block),
                "variation": self.episode_variation.as_info() if self.episode_variation is not None else None}

