"""`robomaze/IcubMaze-v0`: the iCub holds the maze board, looks at it and tilts it with its arm."""

from __future__ import annotations

from collections import deque
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robomaze.envs.maze_episodes import apply_reset_options, check_difficulty, episode_maze, episode_step_limit
from robomaze.maze.tilt import AXIS_DIRECTIONS, draw_move
from robomaze.maze import (
    ACTION_NAMES,
    KINDS,
    Maze,
    TabularModel,
    as_maze,
    directions,
    generate,
    optimal_moves,
    roll,
    tilt_model,
)
from robomaze.robot.scene import BOARD_SIZE, EYE_FOVY, IcubBoardWorld
from robomaze.vision.errors import VisionError
from robomaze.vision.geometry import BoardLayout, CameraModel
from robomaze.vision.pipeline import VisionPipeline

OBS_MODES = ("vision", "pixels")
MODELS = ("mdp", "sampled", "reachable")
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
    ``ball`` (row, col) and ``goal`` (row, col) as ``MultiDiscrete([n, n])``,
    ``walls`` as ``MultiBinary([n, n])`` (the grid read offline) and
    ``vision_ok`` (``Discrete(2)``: 0 when this frame could not be read; the
    ball then keeps its last reading). ``obs_mode="pixels"``: the eye camera's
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
    mazes; ``board_size`` (0.24 m); ``max_steps`` (None: the maze's limit).

    ``reset(options=...)`` accepts ``layout`` (same shape), ``kind`` and
    ``unsolvable``. ``info`` carries the ground truth for evaluation only:
    ``ball_cell``, ``ball_xy`` (board frame, m), ``moves``, ``solvable``,
    ``optimal_moves``, ``layout_hash``, ``sim_time``; and what the robot saw:
    ``vision_cell``, ``vision_ok``, ``vision_error``, ``vision_failures`` (this
    episode), ``vision_maze_ok`` (offline grid equals the true walls, pads
    included). A step adds ``executed``, ``path``, ``settled``, ``tilt_time``
    (simulated seconds of the macro action), ``mdp_rest_cell`` and
    ``mdp_agrees``. ``env.unwrapped.vision_maze`` is the offline reading;
    ``tabular_model()`` and ``solvable`` are the planner's view, built on it in
    "vision" mode (on the true maze in "pixels" mode). ``arm_motions`` counts
    macro actions since reset. ``show_policy(actions)`` adds arrows to the
    rendered eye view (kept until the maze changes).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, layout: Any = None, *, size: int = 16, kind: str = "perfect", unsolvable: bool = False,
                 obs_mode: str = "vision", render_mode: str | None = None, model: str = "reachable",
                 samples: int = 1,
                 tilt_deg: float = 6.0, diagonal_ratio: float = 0.8, move_time: float = 0.5, max_wait: float = 3.0, width: int = 480, height: int = 360,
                 render_width: int = 320, render_height: int = 240, render_dt: float = 0.25,
                 goal_reward: float = 1.0, step_cost: float = 0.01, min_moves: int = 4,
                 board_size: float = BOARD_SIZE, max_steps: int | None = None, difficulty: str = "hard"):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: expected one of {self.metadata['render_modes']}")
        for label, value, allowed in (("obs_mode", obs_mode, OBS_MODES), ("kind", kind, KINDS),
                                      ("model", model, MODELS)):
            if value not in allowed:
                raise ValueError(f"unknown {label} {value!r}: expected one of {allowed}")
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        self.model_kind, self.samples = model, int(samples)
        self.reach_states = int(samples)
        self._model_cache = None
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
        self.obs_mode, self.kind, self.unsolvable = obs_mode, kind, bool(unsolvable)
        self.goal_reward, self.step_cost, self.min_moves = float(goal_reward), float(step_cost), int(min_moves)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.render_width, self.render_height, self.render_dt = int(render_width), int(render_height), float(render_dt)
        self.max_steps_arg = None if max_steps is None else int(max_steps)
        self.max_steps = self.max_steps_arg if self.max_steps_arg is not None else 100
        self._world_kwargs = dict(tilt_deg=float(tilt_deg), diagonal_ratio=float(diagonal_ratio),
                                  move_time=float(move_time), max_wait=float(max_wait), board_size=float(board_size))
        # A probe world validates the physical arguments (IK of every tilt included).
        probe = IcubBoardWorld(self.fixed_layout or generate(self.shape[0], kind=kind, seed=0, min_moves=min_moves),
                               **self._world_kwargs)
        for d in self._dirs + AXIS_DIRECTIONS:
            probe.controller.tilt_trajectory(d)
        n = self.shape[0]
        self.action_space = spaces.Discrete(len(self._dirs) + 1)
        if obs_mode == "vision":
            self.observation_space = spaces.Dict({
                "ball": spaces.MultiDiscrete([n, n]),
                "goal": spaces.MultiDiscrete([n, n]),
                "walls": spaces.MultiBinary([n, n]),
                "vision_ok": spaces.Discrete(2),
            })
        else:
            self.observation_space = spaces.Box(0, 255, (self.height, self.width, 3), dtype=np.uint8)
        self.world: IcubBoardWorld | None = probe if self.fixed_layout is not None else None
        if self.world is None:
            probe.close()
        self.maze: Maze | None = None
        self.vision_maze: Maze | None = None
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
        self.world.reset()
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
        expected, _, _ = roll(self.maze, w.ball_cell, d)
        self._frames = []
        on_frame = self._grab if self.render_mode == "rgb_array" else None
        res = w.macro_tilt(d, on_frame=on_frame, frame_dt=self.render_dt)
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
                    mdp_rest_cell=expected, mdp_agrees=res.rest_cell == expected, reward_goal=r_goal,
                    reward_step=r_step)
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
        """Whether the planner sees a path: on the vision's grid in "vision" mode."""
        if self.obs_mode == "vision":
            return self.vision_maze is not None and self.vision_maze.connected
        return self.maze.connected

    def tabular_model(self):
        """The model the robot plans on, for the maze it knows: the one its eye read
        ("vision" mode) or the true one ("pixels"). Action 0, the random tilt, is
        the uniform mixture of the four axis tilts (N, E, S, W).

        ``model="mdp"``: the tilt MDP. ``model="reachable"``: the thesis's
        sample-based model where it matters: on a simulated twin of that maze (the
        same arm and board), macro tilts are run from the start and, breadth first,
        from the state each new rest cell was first reached in (the simulation
        continues from there: arm, ball and time as they were); one sample per
        cell and tilt, about 0.1 s each. If no sampled diagonal route reaches the
        goal, the random tilt is sampled too: its four outcomes (N, E, S, W) from
        every state explored so far, and all eight tilts from the cells that
        reveals, so the planner sees what the random tilt can do where the
        diagonals cannot (~0.1 s per extra sample, only on those mazes;
        ``model_random_sampled`` says whether it ran, ``model_samples`` counts all).
        Where the random tilt was not sampled from a sampled cell, the model keeps
        the ball where it is (the planner does not count on an untried move). Cells
        never reached keep the MDP's transitions. In simulation the twin of a
        correctly read maze is exact, so this model is optimistic about how well it
        transfers (a real board would not repeat itself).
        ``model="sampled"``: `robomaze.maze.sampled.sample_model` on the twin,
        ``samples`` runs of all eight tilts from every free cell (slow: ~1000
        tilts per 16x16 maze).
        """
        maze = self.vision_maze if self.obs_mode == "vision" else self.maze
        if maze is None:
            raise RuntimeError("the offline vision could not read this board: there is nothing to plan on")
        # Actions 1..4 are the diagonals, 5..8 the axis tilts of which action 0 draws one.
        exact = tilt_model(maze, action_set="all", goal_reward=self.goal_reward, step_cost=self.step_cost)
        if self.model_kind == "mdp":
            return _random_axis_model(exact, self.goal_reward, self.step_cost)
        if self._model_cache is None or self._model_cache[0] is not maze:
            twin = IcubBoardWorld(maze, **self._world_kwargs)  # the episode's world stays untouched
            try:
                if self.model_kind == "sampled":
                    from robomaze.maze.sampled import sample_model

                    model = _random_axis_model(sample_model(twin, action_set="all", samples=self.samples,
                                                            goal_reward=self.goal_reward, step_cost=self.step_cost),
                                               self.goal_reward, self.step_cost)
                else:
                    model = self._reachable_model(twin, exact)
            finally:
                twin.close()
            self._model_cache = (maze, model)
        return self._model_cache[1]

    def _reachable_model(self, twin: IcubBoardWorld, exact):
        maze = twin.maze
        goal = tuple(maze.goal)
        all_dirs = tuple(self._dirs) + AXIS_DIRECTIONS
        observed: dict = {}  # (cell, direction) -> {rest cell: count}
        explored: list = []  # (cell, state) of every arrival state tilted from
        twin.reset()
        arrivals = {tuple(maze.start): 1}
        samples = 0

        def sample(cell, state, d, queue):
            nonlocal samples
            twin.set_state(state)
            res = twin.macro_tilt(d)
            samples += 1
            rest = tuple(int(v) for v in res.rest_cell)
            if exact.index[rest] < 0:
                raise RuntimeError(f"physics left the ball in wall or off-board cell {rest}")
            counts = observed.setdefault((cell, d), {})
            counts[rest] = counts.get(rest, 0) + 1
            # Where a ball rests within its cell changes what the next tilt does:
            # each cell is explored from up to `reach_states` arrival states.
            if arrivals.get(rest, 0) < self.reach_states:
                arrivals[rest] = arrivals.get(rest, 0) + 1
                queue.append((rest, twin.get_state()))

        def expand(queue, dirs):
            while queue:
                cell, state = queue.popleft()
                if cell == goal:
                    continue
                explored.append((cell, state))
                for d in dirs:
                    sample(cell, state, d, queue)

        expand(deque([(tuple(maze.start), twin.get_state())]), self._dirs)
        self.model_random_sampled = goal not in arrivals
        if self.model_random_sampled:
            # No diagonal route in the samples: what can the random tilt reach?
            queue: deque = deque()
            for cell, state in list(explored):
                for d in AXIS_DIRECTIONS:
                    sample(cell, state, d, queue)
            expand(queue, all_dirs)
        self.model_samples = samples
        n = exact.n_states
        det = exact.succ[:, 1, :]  # (S, 8): with slip 0 each action lists direction k's successor at k
        tried = {cell for cell, _ in explored}
        per_sa = []
        for s in range(n):
            cell = tuple(int(v) for v in exact.cells[s])
            dirs = []
            for k, d in enumerate(all_dirs):
                counts = observed.get((cell, d))
                if counts:
                    total = float(sum(counts.values()))
                    dirs.append({int(exact.index[c2]): n2 / total for c2, n2 in counts.items()})
                elif cell in tried:
                    # A cell whose diagonals were sampled but not the random tilt: the
                    # planner does not count on an untried move (the MDP's axis rolls would
                    # lead it into cells whose optimistic MDP routes physics never checked).
                    dirs.append({s: 1.0})
                else:
                    dirs.append({int(det[s, k]): 1.0})
            per_sa.append([_mix(dirs[len(self._dirs):])] + dirs[:len(self._dirs)])
        return _tabular(per_sa, exact, self.goal_reward, self.step_cost)

    def show_policy(self, actions) -> None:
        """Draw these per-cell actions (``actions[row, col]``, -1 = none) as arrows on rendered eye views."""
        a = np.asarray(actions)
        if a.shape != self.shape:
            raise ValueError(f"policy actions have shape {a.shape}, the maze {self.shape}")
        self._policy_overlay = a.astype(np.int64)

    # ----------------------------------------------------------------- vision
    def _eye(self) -> np.ndarray:
        return self.world.render("eye", self.width, self.height)

    def _offline_vision(self) -> None:
        w = self.world
        lay = BoardLayout.from_board_geometry(w.geo)
        cam = CameraModel.from_fovy(EYE_FOVY, self.width, self.height)
        self.pipeline = VisionPipeline(self.shape[0], layout=lay, camera=cam)
        self.vision_maze, self._vision_offline_error = None, None
        ball = w.model.geom("ball").id
        alpha = float(w.model.geom_rgba[ball, 3])
        w.model.geom_rgba[ball, 3] = 0.0  # the thesis reads the empty board before the ball is placed
        try:
            frame = self._eye()
        finally:
            w.model.geom_rgba[ball, 3] = alpha
        try:
            self.vision_maze = self.pipeline.analyse_offline(frame).maze
        except VisionError as exc:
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
        cell = tuple(int(v) for v in reading.ball_cell)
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
        img = cv2.resize(eye, (self.render_width, self.render_height), interpolation=cv2.INTER_AREA)
        reading = self._last_reading if self._last_reading is not None else self.pipeline.offline
        if reading is None:
            return img
        sx, sy = self.render_width / self.width, self.render_height / self.height
        to_img = np.linalg.inv(reading.homography)
        n = self.shape[0]

        def px(points):
            p = cv2.perspectiveTransform(np.asarray(points, dtype=np.float64).reshape(-1, 1, 2), to_img)
            return (p.reshape(-1, 2) * [sx, sy]).round().astype(np.int32)

        for i in range(n + 1):
            for seg in (((0, i), (n, i)), ((i, 0), (i, n))):
                a, b = px(seg)
                cv2.line(img, tuple(int(v) for v in a), tuple(int(v) for v in b), (40, 40, 40), 1, cv2.LINE_AA)
        if self._policy_overlay is not None and self.vision_maze is not None:
            for r in range(n):
                for c in range(n):
                    a = int(self._policy_overlay[r, c])
                    if a < 1 or self.vision_maze.walls[r, c]:
                        continue
                    dr, dc = _DIRS[a - 1]
                    p0, p1 = px([(c + 0.5 - 0.3 * dc, r + 0.5 - 0.3 * dr), (c + 0.5 + 0.3 * dc, r + 0.5 + 0.3 * dr)])
                    cv2.arrowedLine(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), (30, 60, 200), 1,
                                    cv2.LINE_AA, tipLength=0.4)
        if self._last_reading is not None and self._vision_ok:
            r, c = self._vision_cell
            centre = px([(c + 0.5, r + 0.5)])[0]
            cv2.circle(img, tuple(int(v) for v in centre), max(3, int(0.6 * self.render_width / n)),
                       (255, 255, 255), 2, cv2.LINE_AA)
        return img

    def _composite(self, world) -> np.ndarray:
        scene = world.render("scene", self.render_width, self.render_height)
        eye = world.render("eye", self.width, self.height)
        return np.concatenate([scene, self._overlay(eye)], axis=1)

    # ----------------------------------------------------------------- obs / info
    def _obs(self):
        if self.obs_mode == "pixels":
            return self._eye_frame.copy()
        vm = self.vision_maze
        n = self.shape[0]
        return {
            "ball": np.array(self._vision_cell, dtype=np.int64),
            "goal": np.array(vm.goal if vm is not None else (0, 0), dtype=np.int64),
            "walls": (vm.walls if vm is not None else np.ones((n, n), dtype=bool)).astype(np.int8),
            "vision_ok": int(self._vision_ok),
        }

    def _info(self):
        w, vm = self.world, self.vision_maze
        maze_ok = vm is not None and bool(np.array_equal(vm.walls, self.maze.walls)) and \
            tuple(vm.start) == tuple(self.maze.start) and tuple(vm.goal) == tuple(self.maze.goal)
        return {"ball_cell": tuple(w.ball_cell), "ball_xy": w.ball_xy, "moves": self.moves,
                "solvable": self.maze.connected, "optimal_moves": self._optimal, "max_steps": self.max_steps,
                "layout_hash": self.maze.layout_hash, "sim_time": self.sim_time,
                "vision_cell": tuple(self._vision_cell), "vision_ok": bool(self._vision_ok),
                "vision_error": self._vision_error, "vision_failures": self.vision_failures,
                "vision_maze_ok": maze_ok}



def _mix(dists: list[dict]) -> dict:
    """The uniform mixture of successor distributions (the random tilt's draw)."""
    out: dict = {}
    for dist in dists:
        for s2, p in dist.items():
            out[s2] = out.get(s2, 0.0) + p / len(dists)
    return out


def _tabular(per_sa: list[list[dict]], like: TabularModel, goal_reward: float, step_cost: float) -> TabularModel:
    """A `TabularModel` from per-(state, action) successor distributions, on ``like``'s states."""
    n, na = len(per_sa), len(per_sa[0])
    width = max(len(d) for row in per_sa for d in row)
    succ = np.zeros((n, na, width), dtype=np.int64)
    prob = np.zeros((n, na, width))
    for s in range(n):
        for a in range(na):
            succ[s, a, :] = s  # padding entries carry zero probability
            for j, (s2, p) in enumerate(sorted(per_sa[s][a].items())):
                succ[s, a, j], prob[s, a, j] = s2, p
    terminal = like.terminal.copy()
    reward = np.where(terminal[succ], goal_reward, -step_cost)
    g = np.flatnonzero(terminal)
    succ[g] = g[:, None, None]
    reward[g] = 0.0
    return TabularModel(succ=succ, prob=prob, reward=reward, terminal=terminal, cells=like.cells, index=like.index)


def _random_axis_model(model9: TabularModel, goal_reward: float, step_cost: float) -> TabularModel:
    """The env's five actions from a model of all eight tilts (actions 1..8: NE, NW, SW, SE, N, E, S, W):
    1..4 as they are, 0 the uniform mixture of the four axis tilts (the env's random tilt)."""
    n = model9.n_states
    per_sa = []
    for s in range(n):
        dists = []
        for a in range(1, 9):
            dist: dict = {}
            for s2, p in zip(model9.succ[s, a], model9.prob[s, a]):
                if p > 0:
                    dist[int(s2)] = dist.get(int(s2), 0.0) + float(p)
            dists.append(dist)
        per_sa.append([_mix(dists[4:])] + dists[:4])
    return _tabular(per_sa, model9, goal_reward, step_cost)
