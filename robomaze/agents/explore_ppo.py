"""PPO on `robomaze/Explore-v0` in ``mode="step"`` (8 headings): stable-baselines3,
CPU torch, ``MultiInputPolicy`` with its NatureCNN on the robot-centred map crop
(2 x 64 x 64, probability and known channels) and an MLP on the pose.

Training maps are drawn with map seeds below `TEST_MAP_SEED`, the kind cycling
over cave, rooms, office and open (one env each); evaluation is the
explorers' `evaluate` on the test maps, in step mode, with the same stop rule.
``budget`` counts env steps (one cell move or refused move each).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from robomaze.agents.explore import DEFAULT_MAPS, ENV_ID, TEST_MAP_SEED, evaluate, summarise
from robomaze.explore import KINDS

DEFAULT_BUDGET = 20_000
_KEYS = ("crop", "pose")


class _TrainMaps(gym.Wrapper):
    """Only the crop and the pose; every reset a fresh training map (seed below the test maps)."""

    def __init__(self, env, seed: int):
        super().__init__(env)
        self.observation_space = gym.spaces.Dict({k: env.observation_space[k] for k in _KEYS})
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options={"map_seed": int(self._rng.integers(TEST_MAP_SEED))})
        return {k: obs[k] for k in _KEYS}, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        return {k: obs[k] for k in _KEYS}, r, term, trunc, info


def train(*, seed: int = 0, budget: int = DEFAULT_BUDGET, n_steps: int = 256, n_envs: int = len(KINDS), **hp):
    # One training env per map kind: n_envs is stated (for the leaderboard's warm-up check),
    # not free.
    if int(n_envs) != len(KINDS):
        raise ValueError(f"ppo on Explore-v0 trains one env per map kind: n_envs must be {len(KINDS)}, got {n_envs}")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)

    def factory(i):
        return lambda: _TrainMaps(gym.make(ENV_ID, map_kind=KINDS[i % len(KINDS)], mode="step"), seed * 100 + i)

    venv = DummyVecEnv([factory(i) for i in range(len(KINDS))])
    venv.seed(seed)
    model = PPO("MultiInputPolicy", venv, n_steps=int(n_steps), batch_size=256, learning_rate=3e-4, gamma=0.99,
                ent_coef=0.01, seed=seed, device="cpu", verbose=0, **hp)
    model.learn(total_timesteps=int(budget))
    venv.close()
    return model


class PPOPolicy:
    def __init__(self, model):
        self.model = model

    def __call__(self, obs, info) -> int:
        return int(self.model.predict({k: obs[k] for k in _KEYS}, deterministic=True)[0])


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, n_maps: int = DEFAULT_MAPS, kinds=KINDS,
            **hp) -> dict:
    if env_id != ENV_ID:
        raise ValueError(f"ppo runs on {ENV_ID}, got {env_id!r}")
    budget = DEFAULT_BUDGET if budget is None else int(budget)
    model = train(seed=seed, budget=budget, **hp)
    rows = evaluate(lambda: PPOPolicy(model), seed=seed, kinds=tuple(kinds), n_maps=int(n_maps),
                    env_kwargs={"mode": "step"})
    return {"metrics": summarise(rows), "budget": budget, "budget_unit": "env steps"}


def make_policy(env, agent_name: str, *, seed: int = 0, budget: int | None = None, **hp):
    """Video hook: train as `run_ppo` does, then act on the filmed env (which must be in step mode)."""
    if env.unwrapped.mode != "step":
        raise ValueError("ppo acts in mode='step'; film it on gym.make('robomaze/Explore-v0', mode='step')")
    return PPOPolicy(train(seed=seed, budget=DEFAULT_BUDGET if budget is None else int(budget), **hp))
