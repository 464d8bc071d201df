"""`robomaze/TiltMaze-v0`: the thesis's tilt MDP on a grid."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from robomaze.envs.maze_episodes import (apply_reset_options, check_difficulty, check_unsolvable, episode_maze,
                                         episode_step_limit)
from robomaze.maze import KINDS, Maze, as_maze, optimal_moves, roll, tilt_model
from robomaze.maze.generate import validate
from robomaze.maze.tilt import CORNER_TIES, draw_move, n_actions
from robomaze.maze.draw import draw_maze
from robomaze.maze.grid_obs import GRID_CHANNELS, grid_array

OBS_MODES = ("dict", "grid")


class TiltMazeEnv(gym.Env):
    """
    ## Description

    The control problem of the maze thesis (seeds/001, chapter 4) on a grid: a
    ball lies in a maze of ``H`` x ``W`` cells; each action tilts the board, the
    ball rolls (sliding along walls) until it rests against walls, in a corner of
    the maze, and the board is levelled again. The goal cell is a pocket: the ball
    is captured as soon as it rolls over it.

    The rolling rule (`robomaze.maze.tilt`, the same rule the physical board is
    checked against): cells outside the grid are walls; north is row - 1. An
    axis tilt rolls the ball straight until the next cell is a wall. A diagonal
    tilt ``(dr, dc)`` looks at the vertical neighbour V, the horizontal one H and
    the diagonal one D: all three free -> move to D; only V (or only H) free ->
    slide along the wall to it; V and H free but D a wall (a wall corner met head
    on, a *corner tie*) -> vertical or horizontal, drawn from ``self.np_random``
    with the probabilities fitted to the MuJoCo board, which depend on what the
    ball did before in the same roll (from rest 0.845 vertical, after only
    diagonal moves 0.772, after a vertical move 0.969, after a horizontal one
    0.104: `robomaze.maze.tilt.CORNER_TIE_P_VERTICAL`, fitted by
    `robomaze.maze.tie`); ``corner_tie="deterministic"`` keeps the rule before
    the fit (the previous orthogonal direction, vertical if there is none yet);
    V and H both walls -> rest (a corner of the maze). So the ball never squeezes
    diagonally between two touching wall cells and never cuts a wall's corner.
    A diagonal tilt may therefore end in one of several cells: the tilt MDP,
    ``optimal_moves`` and ``solvable`` carry the distribution.

    ## Action Space

    ``Discrete(5)``: 0 random tilt, 1 NE, 2 NW, 3 SW, 4 SE (the thesis's control
    space). The random tilt is an axis tilt N, E, S or W drawn from
    ``self.np_random`` (``info["executed"]`` names it), the same in every maze
    world (`robomaze.maze.tilt` says why). With ``action_set="all"``,
    ``Discrete(9)`` adds 5 N, 6 E, 7 S, 8 W; ``action_set="pulse"``,
    ``Discrete(13)``, adds 9..12 the axis pulses pN, pE, pS, pW: the ball rolls
    at most one cell (`robomaze.maze.tilt.PULSE_CELLS`), so it can stop
    mid-corridor.

    ## Observation Space

    ``Dict``: ``ball`` (row, col) and ``goal`` (row, col) as ``MultiDiscrete([H, W])``
    and ``walls`` as ``MultiBinary([H, W])`` (1 = wall). The wall grid is part of
    the observation because ``reset`` may draw a new maze each episode.

    With ``obs_mode="grid"``: one ``Box(0, 1, (4, H, W), uint8)`` array, channels
    0 walls, 1 ball, 2 goal, 3 start (1 where present; `robomaze.maze.grid_obs`),
    the input of learners that carry knowledge from maze to maze
    (`robomaze.agents.generalise`).

    ## Rewards

    ``goal_reward`` (1.0) on capture, otherwise ``-step_cost`` (0.01) per tilt.
    With ``gamma < 1`` the return is largest for the fewest tilts. ``info`` holds
    the terms: ``reward_goal`` and ``reward_step``.

    ## Starting State

    The ball rests on the maze's start cell. Without a fixed ``layout`` each
    ``reset`` generates a maze from ``self.np_random`` (``kind``; start and goal
    placed by ``difficulty``, `robomaze.maze.generate`), which some policy
    solves with probability 1 unless ``unsolvable`` ("sealed" / True: the goal
    walled in; "cut": a wall segment separates it from the start).

    ## Episode End

    Terminated when the ball is captured by the goal pocket. Truncated after
    3x the maze's ``optimal_moves`` tilts, rounded up and at least 10 (100 when
    the maze is unsolvable; `robomaze.maze.tilt.step_limit`), or after
    ``max_steps`` tilts when given. An unsolvable maze only ends by truncation:
    an agent that checks ``info["solvable"]`` should refuse to start. Here the
    MDP is the world, so "solvable" means some policy reaches the goal with
    probability 1.

    ## Arguments

    ``layout``: a `Maze`, layout text, a layout file path or a list map (fixed
    maze); ``size`` (16) and ``kind`` ("perfect", "rooms", "braided", "kruskal",
    "division") for generated mazes; ``difficulty`` ("hard"; or "medium",
    "easy") and ``min_moves`` (None: the difficulty's floor) of the generated
    start and goal; ``unsolvable`` (False; True or "sealed", "cut");
    ``action_set`` ("diagonal", "all" or "pulse"); ``slip`` (0.0): probability
    that a tilt is replaced by the random tilt (action 0); ``corner_tie``
    ("stochastic": the fitted tie above; "deterministic": the rule before the
    fit; the generator places start and goal on the same rule); ``goal_reward``,
    ``step_cost``; ``max_steps`` (None: the maze's step limit);
    ``render_mode`` (None), or "rgb_array"; ``cell_px`` (16) pixels per cell;
    ``obs_mode`` ("dict"): "dict" or "grid" (see Observation Space).

    ``reset(options=...)`` accepts ``layout`` (same shape as the env's), ``kind``,
    ``difficulty`` and ``unsolvable`` for that episode and later ones.

    ``info`` always carries ``ball_cell``, ``moves``, ``solvable``,
    ``optimal_moves`` (the optimal policy's expected tilts from the start, a
    float; None when unsolvable), ``max_steps`` (this episode's limit) and
    ``layout_hash``; after a step also ``executed`` (the tilt that happened) and
    ``path`` (the cells rolled through).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    # Each corner tie is a fresh draw from np_random (with corner_tie="stochastic"): a planner's
    # look at one says nothing about the next (`robomaze.agents.maze.tie_prior_for`).
    corner_ties_repeat = False

    def __init__(self, layout: Any = None, *, size: int = 16, kind: str = "perfect", unsolvable: bool | str = False,
                 difficulty: str = "hard", action_set: str = "diagonal", slip: float = 0.0,
                 corner_tie: str = "stochastic", goal_reward: float = 1.0, step_cost: float = 0.01, min_moves: int | None = None,
                 max_steps: int | None = None, render_mode: str | None = None, cell_px: int = 16,
                 obs_mode: str = "dict"):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: expected one of {self.metadata['render_modes']}")
        if kind not in KINDS:
            raise ValueError(f"unknown kind {kind!r}: expected one of {KINDS}")
        if not 0.0 <= slip <= 1.0:
            raise ValueError(f"slip must lie in [0, 1], got {slip}")
        if obs_mode not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {obs_mode!r}: expected one of {OBS_MODES}")
        if corner_tie not in CORNER_TIES:
            raise ValueError(f"unknown corner_tie {corner_tie!r}: expected one of {CORNER_TIES}")
        self.corner_tie = corner_tie
        self.obs_mode = obs_mode
        if cell_px < 2:
            raise ValueError(f"cell_px must be >= 2, got {cell_px}")
        if max_steps is not None and (int(max_steps) != max_steps or max_steps < 1):
            raise ValueError(f"max_steps must be an integer >= 1, got {max_steps!r}")
        self.action_set = action_set
        n_act = n_actions(action_set)
        self.difficulty = check_difficulty(difficulty)
        self.unsolvable = check_unsolvable(unsolvable)
        self.min_moves = None if min_moves is None else int(min_moves)
        self.fixed_layout = as_maze(layout) if layout is not None else None
        if self.fixed_layout is None:  # validates size and difficulty early
            validate(size, kind=kind, difficulty=self.difficulty, min_moves=self.min_moves)
        self.shape = self.fixed_layout.shape if self.fixed_layout is not None else (int(size), int(size))
        self.kind, self.slip = kind, float(slip)
        self.max_steps_arg = None if max_steps is None else int(max_steps)
        self.max_steps = self.max_steps_arg
        self.goal_reward, self.step_cost = float(goal_reward), float(step_cost)
        self.render_mode, self.cell_px = render_mode, int(cell_px)
        h, w = self.shape
        self.action_space = spaces.Discrete(n_act)
        self.observation_space = spaces.Dict({
            "ball": spaces.MultiDiscrete([h, w]),
            "goal": spaces.MultiDiscrete([h, w]),
            "walls": spaces.MultiBinary([h, w]),
        }) if obs_mode == "dict" else spaces.Box(0, 1, (len(GRID_CHANNELS), h, w), dtype=np.uint8)
        self.maze: Maze | None = None
        self.ball = (0, 0)
        self.moves = 0
        self._last_path: list = []

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        apply_reset_options(self, options)
        self.maze = episode_maze(self, action_set=self.action_set, corner_tie=self.corner_tie)
        self._optimal = optimal_moves(self.maze, action_set=self.action_set, slip=self.slip,
                                      corner_tie=self.corner_tie)
        self.max_steps = episode_step_limit(self, self._optimal, self.maze)
        self.ball = self.maze.start
        self.moves = 0
        self._last_path = [self.ball]
        return self._obs(), self._info()

    def step(self, action):
        if self.maze is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r} for {self.action_space}")
        move, name = draw_move(int(action), self.action_set, self.np_random, self.slip)
        rest, path, captured = roll(self.maze, self.ball, move, corner_tie=self.corner_tie, rng=self.np_random)
        self.ball = rest
        self.moves += 1
        self._last_path = path
        r_goal = self.goal_reward if captured else 0.0
        r_step = 0.0 if captured else -self.step_cost
        info = self._info()
        info.update(executed=name, path=path, reward_goal=r_goal, reward_step=r_step)
        trunc = not captured and self.moves >= self.max_steps
        return self._obs(), r_goal + r_step, captured, trunc, info

    def render(self):
        if self.render_mode != "rgb_array" or self.maze is None:
            return None
        return draw_maze(self.maze, ball=self.ball, trail=self._last_path, cell_px=self.cell_px)

    # ----------------------------------------------------------------- helpers
    def tabular_model(self):
        """The exact tilt model of the current maze (what a planner may know)."""
        return tilt_model(self.maze, action_set=self.action_set, slip=self.slip, corner_tie=self.corner_tie,
                          goal_reward=self.goal_reward, step_cost=self.step_cost)

    @property
    def solvable(self) -> bool:
        """Whether the current maze can be solved (what the agent is told before it moves)."""
        return self._optimal is not None

    def _obs(self):
        if self.obs_mode == "grid":
            return grid_array(self.maze.walls, self.ball, self.maze.goal, self.maze.start)
        return {
            "ball": np.array(self.ball, dtype=np.int64),
            "goal": np.array(self.maze.goal, dtype=np.int64),
            "walls": self.maze.walls.astype(np.int8),
        }

    def _info(self):
        return {"ball_cell": tuple(self.ball), "moves": self.moves, "solvable": self._optimal is not None,
                "optimal_moves": self._optimal, "max_steps": self.max_steps, "layout_hash": self.maze.layout_hash}
