"""`robomaze/SwingyMonkey-v0`: the CS181 Swingy Monkey game, one game or a NumPy batch."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from robomaze.swingy import DEFAULT, EVENT_EDGE, SwingyBatch, SwingyGame
from robomaze.swingy.draw import draw_frame

GRAVITY_OBS = ("hidden", "inferred", "revealed")
MAX_EPISODE_STEPS = 100_000  # ticks; a tree every ~24 ticks -> about 4 100 trees
_RESET_OPTIONS = {"gravity"}
_MAX_GRAVITY = 20

_LOW = np.array([-1000.0, -1000.0, -500.0, 0.0, 0.0], np.float32)
_HIGH = np.array([1000.0, 1400.0, 500.0, 200.0, float(_MAX_GRAVITY)], np.float32)


def _check_args(gravity, gravity_obs, render_mode, metadata) -> None:
    if gravity is not None and (isinstance(gravity, bool) or not isinstance(gravity, (int, np.integer))
                                or not 1 <= int(gravity) <= _MAX_GRAVITY):
        raise ValueError(f"gravity must be None (drawn per game from {DEFAULT.gravities}) or an integer in "
                         f"1..{_MAX_GRAVITY}, got {gravity!r}")
    if gravity_obs not in GRAVITY_OBS:
        raise ValueError(f"gravity_obs must be one of {GRAVITY_OBS}, got {gravity_obs!r}")
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ValueError(f"render_mode must be None or one of {metadata['render_modes']}, got {render_mode!r}")


def _check_options(options) -> dict:
    options = dict(options or {})
    unknown = set(options) - _RESET_OPTIONS
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}: known options are {sorted(_RESET_OPTIONS)}")
    return options


class SwingyMonkeyEnv(gym.Env):
    """
    ## Description

    Swingy Monkey, the Harvard CS181 Practical 4 game (a Flappy-Bird-like side
    scroller; seeds/004 is the write-up that compares tabular and linear
    Q-learning on it). A monkey 62 x 57 px sits at the middle of a 600 x 400
    screen; trees scroll towards it at 25 px per tick, a new one about every 24
    ticks, each a trunk 115 px wide with a 200 px gap at a random height. Each
    tick the monkey either swings down on its vine or jumps: a jump *sets* its
    upward velocity to a Poisson(15) draw. Gravity is drawn once per game from
    {1, 4} and is not shown to the player by default. The game is
    `robomaze.swingy.SwingyGame` (constants and tick order of the original,
    pure Python/NumPy, no pygame).

    ## Action Space

    ``Discrete(2)``: 0 no jump (swing down), 1 jump.

    ## Observation Space

    ``Box(float32)`` of the write-up's four quantities: monkey velocity ``Vm``
    (px/tick, up positive), monkey bottom ``Bm`` (px above the screen bottom),
    distance to the next tree ``Dt`` (px from the monkey's right edge to the
    trunk's left edge; negative while they overlap) and the bottom of that tree's
    gap ``Bt``. With ``gravity_obs="inferred"`` a fifth entry holds the gravity
    the player can infer (0 until a tick without a jump has shown it, then
    ``Vm(t) - Vm(t+1)``); with ``"revealed"`` the true gravity. Bounds:
    ``[-1000, 1000] x [-1000, 1400] x [-500, 500] x [0, 200] (x [0, 20])``.
    With ``original_offsets=True`` the tree fields follow the original's
    ``get_state()`` quirk (legacy trunk offsets: a tree stays "next" until
    x + 290 < monkey left, and dist = x + 215 - monkey right).

    ## Rewards

    The game's: +1 on the tick a tree is passed, -5 and game over on hitting a
    trunk, -10 and game over on leaving the screen, 0 otherwise. ``info`` holds
    ``reward_tree`` and ``reward_crash`` (the terms), ``score`` (trees passed),
    ``tick`` and, at the end, ``crash`` ("edge" or "tree").

    ## Starting State

    The monkey at rest with its centre at screen row 171.5 (the original's start),
    the first tree just off the right edge, gravity drawn from ``self.np_random``
    unless fixed.

    ## Episode End

    Terminated when the monkey hits a trunk or leaves the screen (the original has
    no time limit). Truncated by the registry's ``max_episode_steps`` =
    100 000 ticks (about 4 100 trees), far above the write-up's agents (~40) and
    above what the scripted rule in REFERENCES.md reaches (mean ~400 at g = 4):
    evaluations report if any game was cut short.

    ## Arguments

    ``gravity`` (None: drawn per game from {1, 4}; an integer 1..20 fixes it);
    ``gravity_obs`` ("hidden", "inferred", "revealed"); ``original_offsets``
    (False); ``render_mode`` (None), or "rgb_array"; ``render_scale`` (1.0).
    ``reset(options={"gravity": g})`` fixes gravity for that game only
    (None draws it). ``env.unwrapped.game.state()`` is the original's state
    dictionary. The batched form is `SwingyMonkeyVectorEnv`
    (``gym.make_vec("robomaze/SwingyMonkey-v0", num_envs=N,
    vectorization_mode="vector_entry_point")``).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, gravity: int | None = None, gravity_obs: str = "hidden", original_offsets: bool = False,
                 render_mode: str | None = None, render_scale: float = 1.0):
        _check_args(gravity, gravity_obs, render_mode, self.metadata)
        if not isinstance(original_offsets, (bool, np.bool_)):
            raise ValueError(f"original_offsets must be a bool, got {original_offsets!r}")
        if not render_scale > 0:
            raise ValueError(f"render_scale must be positive, got {render_scale!r}")
        self.gravity = None if gravity is None else int(gravity)
        self.gravity_obs = gravity_obs
        self.original_offsets = bool(original_offsets)
        self.render_mode = render_mode
        self.render_scale = float(render_scale)
        dim = 4 if gravity_obs == "hidden" else 5
        self.observation_space = spaces.Box(_LOW[:dim], _HIGH[:dim], dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.game: SwingyGame | None = None
        self._g_seen = 0.0

    def _obs(self) -> np.ndarray:
        f = self.game.features()
        if self.gravity_obs == "hidden":
            return np.array(f, dtype=np.float32)
        g = float(self.game.gravity) if self.gravity_obs == "revealed" else self._g_seen
        return np.array((*f, g), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = _check_options(options)
        gravity = options.get("gravity", self.gravity)
        if "gravity" in options:
            _check_args(gravity, self.gravity_obs, self.render_mode, self.metadata)
        if self.game is None:
            self.game = SwingyGame(self.np_random, gravity=gravity, original_offsets=self.original_offsets)
        else:
            self.game.rng = self.np_random  # a new Generator after reset(seed=...)
            self.game.fixed_gravity = None if gravity is None else int(gravity)
            self.game.reset()
        # an option's gravity holds for this game only
        self.game.fixed_gravity = self.gravity
        self._g_seen = 0.0
        return self._obs(), {"score": 0, "tick": 0}

    def step(self, action):
        if self.game is None:
            raise RuntimeError("call reset() before step()")
        # Discrete.contains costs more than a whole game tick: check Python/NumPy integers directly.
        if isinstance(action, (int, np.integer)) and not isinstance(action, bool) and (action == 0 or action == 1):
            action = int(action)
        elif self.action_space.contains(action):
            action = int(action)
        else:
            raise ValueError(f"action must be 0 (no jump) or 1 (jump), got {action!r}")
        game = self.game
        v0 = game.vel
        reward = game.step(action)
        if not action and not self._g_seen:
            self._g_seen = float(v0 - game.vel)
        info = {"score": game.score, "tick": game.tick, "reward_tree": reward if reward > 0 else 0.0,
                "reward_crash": reward if reward < 0 else 0.0}
        if game.over:
            info["crash"] = "edge" if game.event == EVENT_EDGE else "tree"
        return self._obs(), float(reward), game.over, False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        g = self.game
        return draw_frame(g.config, g.loc, g.vel, [(t[0], t[1]) for t in g.trees], g.score, g.gravity,
                          self.render_scale)


class SwingyMonkeyVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` Swingy Monkey games stepped as NumPy arrays (`robomaze.swingy.SwingyBatch`).

    Same observation, action, reward and arguments as `SwingyMonkeyEnv`.
    Autoreset is Gymnasium's default ``NEXT_STEP``: the step after a game ends
    starts a new one for that index (its action ignored, reward 0). Truncation
    after ``max_episode_steps`` ticks. ``infos`` holds ``score`` and ``tick``
    arrays.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1024, gravity: int | None = None, gravity_obs: str = "hidden",
                 original_offsets: bool = False, max_episode_steps: int = MAX_EPISODE_STEPS,
                 render_mode: str | None = None):
        _check_args(gravity, gravity_obs, render_mode, self.metadata)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if not isinstance(max_episode_steps, (int, np.integer)) or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps!r}")
        self.num_envs = int(num_envs)
        self.gravity, self.gravity_obs = gravity, gravity_obs
        self.original_offsets = bool(original_offsets)
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        dim = 4 if gravity_obs == "hidden" else 5
        self.single_observation_space = spaces.Box(_LOW[:dim], _HIGH[:dim], dtype=np.float32)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.batch: SwingyBatch | None = None
        self._obs = np.zeros((self.num_envs, dim), np.float32)
        self._g_seen = np.zeros(self.num_envs, np.float32)
        self._needs_reset = np.zeros(self.num_envs, bool)

    def _fill(self) -> np.ndarray:
        self._obs[:, :4] = self.batch.features()
        if self.gravity_obs == "revealed":
            self._obs[:, 4] = self.batch.gravity
        elif self.gravity_obs == "inferred":
            self._obs[:, 4] = self._g_seen
        return self._obs.copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = _check_options(options)
        gravity = options.get("gravity", self.gravity)
        if "gravity" in options:
            _check_args(gravity, self.gravity_obs, self.render_mode, self.metadata)
        self.batch = SwingyBatch(self.num_envs, self.np_random, gravity=gravity,
                                 original_offsets=self.original_offsets)
        self._g_seen[:] = 0
        self._needs_reset[:] = False
        return self._fill(), {"score": self.batch.score.copy(), "tick": self.batch.tick.copy()}

    def step(self, actions):
        if self.batch is None:
            raise RuntimeError("call reset() before step()")
        b = self.batch
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not ((actions == 0) | (actions == 1)).all():
            raise ValueError(f"actions must be {self.num_envs} values in {{0, 1}}, got shape {actions.shape}")
        restart = self._needs_reset.copy()
        if restart.any():
            b.reset(restart)
            self._g_seen[restart] = 0
        v0 = b.vel.copy()
        reward = b.step(actions, active=~restart)
        learn = (actions == 0) & (self._g_seen == 0) & ~restart
        self._g_seen[learn] = (v0 - b.vel)[learn]
        reward[restart] = 0.0
        terminated = b.over & ~restart
        truncated = (b.tick >= self.max_episode_steps) & ~terminated & ~restart
        self._needs_reset = terminated | truncated
        infos = {"score": b.score.copy(), "tick": b.tick.copy()}
        return self._fill(), reward.astype(np.float64), terminated, truncated, infos

    def render(self):
        if self.render_mode != "rgb_array" or self.batch is None:
            return None
        b = self.batch
        trees = [(b.tx[0, k], b.ty[0, k]) for k in range(b.tx.shape[1]) if b.alive[0, k]]
        return draw_frame(b.config, b.loc[0], b.vel[0], trees, int(b.score[0]), int(b.gravity[0]))
