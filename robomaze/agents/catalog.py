"""Which agents exist, which envs they run on, and the function that runs them.

A runner is ``fn(env_id, *, seed, budget, **hyperparameters) -> dict`` that trains
(or plans) and then evaluates, returning ``{"metrics": {...}, "budget": int,
"budget_unit": str}``. Runners are referenced by string so that an agent's
heavy dependencies (torch, pettingzoo) load only when it runs.
"""

from __future__ import annotations

import fnmatch
import importlib
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class AgentEntry:
    name: str
    runner: str  # "module:function"
    envs: tuple[str, ...]  # env ids or fnmatch patterns
    extra: str | None = None  # pip extra the agent needs, if any
    summary: str = ""
    # "module:function" returning a policy for videos:
    # fn(env, agent_name, *, seed, budget, **hyperparameters) -> policy_fn(obs, info) -> action,
    # called on an env already reset with ``seed``.
    policy: str | None = None

    def supports(self, env_id: str) -> bool:
        return any(fnmatch.fnmatchcase(env_id, pat) for pat in self.envs)

    def load(self) -> Callable[..., dict]:
        return _resolve(self.runner)

    def load_policy(self) -> Callable:
        if self.policy is None:
            raise ValueError(f"agent {self.name!r} has no policy hook, so it cannot be filmed")
        return _resolve(self.policy)


def _resolve(ref: str) -> Callable:
    module, fn = ref.split(":")
    return getattr(importlib.import_module(module), fn)


# Every world of the ball-maze family speaks the same env protocol (robomaze.agents.maze).
_MAZE_GRID = ("robomaze/TiltMaze-v0", "robomaze/BallMaze-v0", "robomaze/IcubMaze-v0")
_MAZE_POLICY = "robomaze.agents.maze:make_policy"
_CROWD_POLICY = "robomaze.agents.crowd:make_policy"

_PEDESTRIANS = ("robomaze/PedestrianRoom-v0", "robomaze/PedestrianCorridor-v0")

AGENTS: tuple[AgentEntry, ...] = (
    AgentEntry("value-iteration", "robomaze.agents.maze:run_value_iteration", _MAZE_GRID,
               summary="value iteration on the maze's tilt model, then policy smoothing", policy=_MAZE_POLICY),
    AgentEntry("sarsa", "robomaze.agents.maze:run_sarsa", _MAZE_GRID,
               summary="SARSA (epsilon-greedy) on simulated tilts of the maze's model", policy=_MAZE_POLICY),
    AgentEntry("q-learning", "robomaze.agents.maze:run_q_learning", _MAZE_GRID,
               summary="Q-learning on simulated tilts of the maze's model", policy=_MAZE_POLICY),
    AgentEntry("random", "robomaze.agents.maze:run_random", _MAZE_GRID,
               summary="uniformly random tilts (a floor)", policy=_MAZE_POLICY),
    AgentEntry("tabular", "robomaze.agents.swingy:run_tabular", ("robomaze/SwingyMonkey-v0",),
               summary="write-up's Q table: 5 bins per variable + inferred gravity (budget: games)",
               policy="robomaze.agents.swingy:make_policy"),
    AgentEntry("linear", "robomaze.agents.swingy:run_linear", ("robomaze/SwingyMonkey-v0",),
               summary="write-up's linear Q: sklearn SGDRegressor.partial_fit, (Bm-Bt)^2, Vm(Bm-Bt) (games)",
               policy="robomaze.agents.swingy:make_policy"),
    AgentEntry("dqn", "robomaze.agents.swingy:run_dqn", ("robomaze/SwingyMonkey-v0",), extra="deep",
               summary="stable-baselines3 DQN, CPU torch (budget: env steps)"),
    AgentEntry("ppo", "robomaze.agents.swingy:run_ppo", ("robomaze/SwingyMonkey-v0",), extra="deep",
               summary="stable-baselines3 PPO, CPU torch (budget: env steps)"),
    AgentEntry("planner", "robomaze.agents.swingy_plan:run_planner", ("robomaze/SwingyMonkey-v0",),
               summary="lookahead DP over the tree cycle with the game's true model (no learning; budget 0)",
               policy="robomaze.agents.swingy_plan:make_policy"),
    AgentEntry("model-based", "robomaze.agents.swingy_plan:run_model_based", ("robomaze/SwingyMonkey-v0",),
               summary="learns gravity, jump impulse and gap histograms from play, plans by the cycle DP (games)",
               policy="robomaze.agents.swingy_plan:make_policy"),
    AgentEntry("social-force", "robomaze.agents.crowd:run_social_force", _PEDESTRIANS,
               summary="Helbing-Farkas-Vicsek 2000 social force at 0.01 s on the same starts (no learning)"),
    AgentEntry("random", "robomaze.agents.crowd:run_random", _PEDESTRIANS,
               summary="uniformly random actions for every pedestrian (a floor)", policy=_CROWD_POLICY),
    AgentEntry("greedy", "robomaze.agents.crowd:run_greedy", _PEDESTRIANS,
               summary="walk to the goal: turn towards it, hold 1.34 m/s, ignore everyone", policy=_CROWD_POLICY),
    AgentEntry("vqql", "robomaze.agents.crowd:run_vqql", _PEDESTRIANS,
               summary="GLA vector quantization + shared Q-learning (budget: training episodes)",
               policy=_CROWD_POLICY),
    AgentEntry("itvqql", "robomaze.agents.crowd:run_itvqql", _PEDESTRIANS,
               summary="iterated VQQL with policy and value-function transfer (budget: episodes per iteration)",
               policy=_CROWD_POLICY),
    AgentEntry("invqql", "robomaze.agents.crowd:run_invqql", _PEDESTRIANS,
               summary="incremental VQQL: agents and neighbours added per iteration, prototypes carried over",
               policy=_CROWD_POLICY),
    AgentEntry("ppo", "robomaze.agents.crowd:run_ppo", _PEDESTRIANS, extra="deep",
               summary="stable-baselines3 PPO shared policy, CPU torch (budget: agent decisions)"),
    # Learners across mazes (robomaze.agents.generalise): trained on a split's train mazes, tested on unseen ones.
    AgentEntry("imitation", "robomaze.agents.generalise:run_imitation", _MAZE_GRID,
               summary="HistGradientBoosting on local features fit to value-iteration labels of the train "
                       "mazes, greedy on unseen ones (budget: boosting iterations)"),
    AgentEntry("linear-q", "robomaze.agents.generalise:run_linear_q", _MAZE_GRID,
               summary="linear SGD Q (sklearn partial_fit) on the ball's neighbourhood and the goal direction, "
                       "Q-learning over the train mazes (budget: tilts)"),
    AgentEntry("vin", "robomaze.agents.generalise_vin:run_vin", _MAZE_GRID, extra="deep",
               summary="value-iteration network with a learned roll kernel, imitation of VI labels on the "
                       "train mazes (budget: gradient steps)"),
    AgentEntry("ppo", "robomaze.agents.generalise_ppo:run_ppo", ("robomaze/TiltMaze-v0",), extra="deep",
               summary="stable-baselines3 PPO, small CNN on obs_mode='grid', over the train mazes (budget: tilts)"),
)


def get_agent(name: str, env_id: str | None = None) -> AgentEntry:
    """The entry called ``name``; with ``env_id``, the one of that name that runs
    on it (several families have a "random" or a "ppo")."""
    named = [a for a in AGENTS if a.name == name]
    if not named:
        raise KeyError(f"unknown agent {name!r}: known agents are {sorted({a.name for a in AGENTS})}")
    if env_id is not None:
        for a in named:
            if a.supports(env_id):
                return a
    return named[0]


def agents_for(env_id: str) -> list[AgentEntry]:
    return [a for a in AGENTS if a.supports(env_id)]
