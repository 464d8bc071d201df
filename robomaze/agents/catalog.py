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
    oracle: bool = False  # given the true model or an exact copy of the world: shown apart, never ranked

    def is_oracle(self, env_id: str) -> bool:
        """``oracle`` is True/False for every env, or a tuple of env ids / fnmatch
        patterns on which the agent is handed the exact world (value iteration is
        exact on TiltMaze's tabular model, an approximation of the physical boards)."""
        if isinstance(self.oracle, (tuple, list)):
            return any(fnmatch.fnmatchcase(env_id, pat) for pat in self.oracle)
        return bool(self.oracle)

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
_GRIDNAV = ("robomaze/GridNav-v0",)
_GRIDNAV_POLICY = "robomaze.agents.gridnav:make_policy"
_EXPLORE = ("robomaze/Explore-v0",)
_EXPLORE_POLICY = "robomaze.agents.explore:make_policy"
_LABYRINTH = ("robomaze/Labyrinth-v0",)
_LABYRINTH_POLICY = "robomaze.agents.labyrinth:make_policy"

AGENTS: tuple[AgentEntry, ...] = (
    AgentEntry("value-iteration", "robomaze.agents.maze:run_value_iteration", _MAZE_GRID,
               summary="value iteration on the maze's tilt model, then policy smoothing (on TiltMaze that model is "
                       "the env itself: the computed optimum, an oracle)", policy=_MAZE_POLICY,
               oracle=("robomaze/TiltMaze-v0",)),
    AgentEntry("sarsa", "robomaze.agents.maze:run_sarsa", _MAZE_GRID,
               summary="SARSA (epsilon-greedy) on simulated tilts of the maze's model", policy=_MAZE_POLICY),
    AgentEntry("q-learning", "robomaze.agents.maze:run_q_learning", _MAZE_GRID,
               summary="Q-learning on simulated tilts of the maze's model", policy=_MAZE_POLICY),
    AgentEntry("random", "robomaze.agents.maze:run_random", _MAZE_GRID,
               summary="uniformly random tilts (a floor)", policy=_MAZE_POLICY),
    AgentEntry("tabular", "robomaze.agents.swingy:run_tabular", ("robomaze/SwingyMonkey-v0",),
               summary="tabular (tuned bins): the write-up's 5-bin Q table, bin edges tuned to the gaps, "
                       "+ inferred gravity (budget: games)",
               policy="robomaze.agents.swingy:make_policy"),
    AgentEntry("linear", "robomaze.agents.swingy:run_linear", ("robomaze/SwingyMonkey-v0",),
               summary="linear (tuned: replay, scaler, per-gravity averaged SGD): the write-up's features "
                       "(Bm-Bt)^2, Vm(Bm-Bt) with sklearn SGDRegressor.partial_fit (games)",
               policy="robomaze.agents.swingy:make_policy"),
    AgentEntry("dqn", "robomaze.agents.swingy:run_dqn", ("robomaze/SwingyMonkey-v0",), extra="deep",
               summary="stable-baselines3 DQN, CPU torch (budget: env steps)"),
    AgentEntry("ppo", "robomaze.agents.swingy:run_ppo", ("robomaze/SwingyMonkey-v0",), extra="deep",
               summary="stable-baselines3 PPO, CPU torch (budget: env steps)"),
    AgentEntry("planner", "robomaze.agents.swingy_plan:run_planner", ("robomaze/SwingyMonkey-v0",),
               summary="lookahead DP over the tree cycle with the game's true model (no learning; budget 0)",
               policy="robomaze.agents.swingy_plan:make_policy", oracle=True),
    AgentEntry("model-based", "robomaze.agents.swingy_plan:run_model_based", ("robomaze/SwingyMonkey-v0",),
               summary="learns gravity, jump impulse and gap histograms from play, plans by the cycle DP (games)",
               policy="robomaze.agents.swingy_plan:make_policy"),
    AgentEntry("random", "robomaze.agents.swingy:run_random", ("robomaze/SwingyMonkey-v0",),
               summary="jump with probability 1/2 every tick (a floor; no training)"),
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
    AgentEntry("astar", "robomaze.agents.gridnav:run_astar", _GRIDNAV,
               summary="A* once on the static map, wait while the next cell is taken (no learning)",
               policy=_GRIDNAV_POLICY),
    AgentEntry("global-replan", "robomaze.agents.gridnav:run_global_replan", _GRIDNAV,
               summary="G2RL's global re-planning: A* from here to the goal around obstacles in view when blocked",
               policy=_GRIDNAV_POLICY),
    AgentEntry("local-replan", "robomaze.agents.gridnav:run_local_replan", _GRIDNAV,
               summary="G2RL's local re-planning: A* in the view to the farthest guidance cell when blocked",
               policy=_GRIDNAV_POLICY),
    AgentEntry("dstar-lite", "robomaze.agents.gridnav:run_dstar_lite", _GRIDNAV,
               summary="D* Lite (hand-written) on the static map plus obstacles seen in view",
               policy=_GRIDNAV_POLICY),
    AgentEntry("random", "robomaze.agents.gridnav:run_random", _GRIDNAV,
               summary="uniformly random moves (a floor)", policy=_GRIDNAV_POLICY),
    AgentEntry("g2rl", "robomaze.agents.gridnav_g2rl:run_g2rl", _GRIDNAV, extra="deep",
               summary="G2RL: Double DQN + prioritised replay, CNN + LSTM(512) + 2xFC(512), torch (env steps)",
               policy="robomaze.agents.gridnav_g2rl:make_policy"),
    AgentEntry("g2rl-naive", "robomaze.agents.gridnav_g2rl:run_g2rl_naive", _GRIDNAV, extra="deep",
               summary="G2RL's ablation: the same learner on the naive reward (no guidance term) (env steps)",
               policy="robomaze.agents.gridnav_g2rl:make_policy"),
    AgentEntry("ppo", "robomaze.agents.gridnav_sb3:run_ppo", _GRIDNAV, extra="deep",
               summary="stable-baselines3 PPO on the same view, MlpPolicy, CPU torch (env steps)"),
    AgentEntry("dqn", "robomaze.agents.gridnav_sb3:run_dqn", _GRIDNAV, extra="deep",
               summary="stable-baselines3 DQN on the same view, MlpPolicy, CPU torch (env steps)"),
    AgentEntry("prioritised", "robomaze.agents.gridnav:run_prioritised", _GRIDNAV,
               summary="multi-robot (gridnav_v0): HCA* space-time A* with a reservation table; centralised"),
    AgentEntry("cbs", "robomaze.agents.gridnav:run_cbs", _GRIDNAV,
               summary="multi-robot (gridnav_v0): Conflict-Based Search, centralised reference (30 s cap)"),
    AgentEntry("nearest-frontier", "robomaze.agents.explore:run_nearest_frontier", _EXPLORE,
               summary="Yamauchi 1997: the frontier with the shortest path on the known map (no learning)",
               policy=_EXPLORE_POLICY),
    AgentEntry("information-gain", "robomaze.agents.explore:run_information_gain", _EXPLORE,
               summary="the frontier whose scan has the largest expected entropy reduction (ray cast on the belief)",
               policy=_EXPLORE_POLICY),
    AgentEntry("cost-utility", "robomaze.agents.explore:run_cost_utility", _EXPLORE,
               summary="the frontier maximising gain - lambda * path length (lambda = 1 bit/m)",
               policy=_EXPLORE_POLICY),
    AgentEntry("random-frontier", "robomaze.agents.explore:run_random_frontier", _EXPLORE,
               summary="a uniformly random reachable frontier (a floor)", policy=_EXPLORE_POLICY),
    AgentEntry("frontier-tour", "robomaze.agents.explore_tour:run_frontier_tour", _EXPLORE,
               summary="cost-utility over an ordered tour of the frontier clusters (exact Held-Karp, belief only)",
               policy="robomaze.agents.explore_tour:make_policy"),
    AgentEntry("ppo", "robomaze.agents.explore_ppo:run_ppo", _EXPLORE, extra="deep",
               summary="stable-baselines3 PPO, step mode (8 headings), CNN on the map crop (budget: env steps)",
               policy="robomaze.agents.explore_ppo:make_policy"),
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
    AgentEntry("path-pd", "robomaze.agents.labyrinth:run_path_pd", _LABYRINTH,
               summary="cascaded PD: waypoint error -> desired acceleration -> tilt rates (gains in "
                       "robomaze.agents.labyrinth.PD_GAINS; no learning)", policy=_LABYRINTH_POLICY),
    AgentEntry("random", "robomaze.agents.labyrinth:run_random", _LABYRINTH,
               summary="uniformly random tilt rates (a floor)", policy=_LABYRINTH_POLICY),
    AgentEntry("mpc", "robomaze.agents.labyrinth_mpc:run_mpc", _LABYRINTH,
               summary="cross-entropy MPC on a nominal point-ball model (fitted servo, walls as boxes; never the "
                       "episode's MuJoCo world), parameters in robomaze.agents.labyrinth_mpc.MPC_PARAMS",
               policy=_LABYRINTH_POLICY),
    AgentEntry("sac", "robomaze.agents.labyrinth_sb3:run_sac", _LABYRINTH, extra="deep",
               summary="stable-baselines3 SAC on the ball state, the next waypoints and a 5x5 board patch, "
                       "trained on training mazes (budget: env steps)", policy="robomaze.agents.labyrinth_sb3:make_policy"),
    AgentEntry("ppo", "robomaze.agents.labyrinth_sb3:run_ppo", _LABYRINTH, extra="deep",
               summary="stable-baselines3 PPO, the same observation as sac (budget: env steps)",
               policy="robomaze.agents.labyrinth_sb3:make_policy"),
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
