"""`robomaze/PedestrianRoom-v0`, `robomaze/PedestrianCorridor-v0`: one shared policy for the whole crowd."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from robomaze.envs.pedestrians_v0 import PedestrianParallelEnv

_RESET_OPTIONS = {"positions", "headings"}


class PedestrianGymEnv(gym.Env):
    """
    ## Description

    The pedestrian crowd of `robomaze.envs.pedestrians_v0` (seeds/000) seen
    through one shared policy, so single-agent learners (stable-baselines3) can
    train on it. The env visits the agents in turn: each ``step`` shows one
    agent's deictic observation and takes that agent's action; once every agent
    in the scene has chosen, the whole crowd moves one decision (``dt`` = 0.2 s).
    All agents are therefore moved by the same policy. An agent that reached its
    goal gets one last visit (its action is ignored) that delivers its arrival
    reward, then leaves the rotation.

    ## Action Space

    ``Discrete(5)``: 0 speed up (+0.3 m/s), 1 slow down, 2 turn clockwise
    (pi/8), 3 turn counter-clockwise, 4 keep (robomaze's increments).

    ## Observation Space

    ``Box(float32, (10 + 4k,))``: the visited agent's egocentric deictic view,
    exactly as in the PettingZoo env (own speed, heading, goal direction and
    distance, two nearest walls, k nearest neighbours: k = 2 room, 3 corridor).

    ## Rewards

    The per-agent rewards of the PettingZoo env (robomaze's choices: +1 goal,
    -0.01 per crash with a wall or an agent, -0.005 per decision, +0.1 per metre
    gained towards the goal). The reward returned by a step is the *visited
    agent's* reward for its previous decision (decisions resolve together at the
    end of a round, so it arrives one round late); the first visit pays 0.
    ``info`` holds ``agent`` (index of the agent whose view is returned),
    ``cycle`` (decisions so far), ``arrived`` (how many have left) and the reward
    terms of the paid reward.

    ## Starting State

    As the PettingZoo env: room agents uniform inside the room with uniform
    headings, corridor groups in their start areas; speeds 0.

    ## Episode End

    Terminated once every agent has arrived and been paid. Truncated after
    ``max_cycles`` decisions (700 room, 80 corridor: the source's simulation
    budgets).

    ## Arguments

    ``scenario`` ("room" / "corridor", set by the id), ``n_agents`` (90 room, 8
    corridor), ``max_cycles``, ``render_mode`` (None; "rgb_array" draws the top view) and every keyword of
    `PedestrianParallelEnv` (``dt``, ``dv``, ``dtheta``, ``sensing``,
    ``rewards``, ``physics``, ``scenario_kwargs``). The physics is
    agent-neutral by default (no pushing, no keep-right: see the PettingZoo
    env). ``env.unwrapped.env_options`` is every option it runs with, defaults
    filled in. ``reset(options=...)`` accepts
    ``positions`` and ``headings``. ``env.unwrapped.crowd`` is the PettingZoo env
    underneath (its ``step_array`` moves every agent at once, for batched
    evaluation of the same policy).

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scenario: str = "room", n_agents: int | None = None, *, render_mode: str | None = None,
                 **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}: expected one of {self.metadata['render_modes']}")
        self.crowd = PedestrianParallelEnv(scenario, n_agents, render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.env_options = self.crowd.env_options
        self.observation_space = self.crowd.observation_space(self.crowd.possible_agents[0])
        self.action_space = self.crowd.action_space(self.crowd.possible_agents[0])
        n = self.crowd.world.n
        self._actions = np.full(n, 4, dtype=np.int64)
        self._pending = np.zeros(n)
        self._queue: list[int] = []
        self._final: set[int] = set()
        self._cursor = 0
        self._obs = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - _RESET_OPTIONS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}: expected some of {sorted(_RESET_OPTIONS)}")
        self.crowd.np_random = self.np_random
        obs, _ = self.crowd.reset(options=options)
        self._obs = np.stack([obs[a] for a in self.crowd.possible_agents])
        n = self.crowd.world.n
        self._actions[:] = 4
        self._pending = np.zeros(n)
        self._terms = {}
        self._queue = list(range(n))
        self._final = set()
        self._cursor = 0
        return self._obs[0].copy(), self._info(0, {})

    def _info(self, agent: int, terms: dict) -> dict:
        return {"agent": int(agent), "cycle": int(self.crowd.cycles),
                "arrived": int((self.crowd.world.arrival_step >= 0).sum()), **terms}

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r} for {self.action_space}")
        i = self._queue[self._cursor]
        if i not in self._final:
            self._actions[i] = int(action)
        self._cursor += 1
        terminated = truncated = False
        if self._cursor >= len(self._queue):
            w = self.crowd.world
            obs, rew, arrived, trunc, res = self.crowd.step_array(self._actions)
            self._obs = obs.copy()
            live = np.flatnonzero(w.active | arrived)
            self._pending[live] += rew[live]
            self._terms = {k: v.copy() for k, v in res.terms.items()}
            self._final = set(np.flatnonzero(arrived).tolist())
            self._queue = np.flatnonzero(w.active).tolist() + sorted(self._final)
            self._cursor = 0
            truncated = bool(trunc) and bool(w.active.any())
            terminated = not self._queue
        nxt = self._queue[self._cursor] if self._queue else i
        r = float(self._pending[nxt])
        self._pending[nxt] = 0.0
        terms = {f"reward_{k}": float(v[nxt]) for k, v in self._terms.items()}
        if nxt in self._final and self._cursor == len(self._queue) - 1 and len(self._queue) == len(self._final):
            # the last visit of the last agent ends the episode
            terminated = True
        return self._obs[nxt].copy(), r, terminated, truncated, self._info(nxt, terms)

    def render(self):
        return self.crowd.render()

    def close(self):
        self.crowd.close()
