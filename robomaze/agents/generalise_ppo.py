"""``ppo``: stable-baselines3 PPO with a small CNN on TiltMaze-v0's ``obs_mode="grid"``, over train mazes.

The standard deep-RL baseline of maze generalisation (as in Procgen): PPO plays
episodes on the train set only -- each reset draws one of the split's train
mazes (`TrainMazes`) -- with the env's reward (goal 1, step -0.01) and the
env's five actions, the random tilt and the four diagonals, as its actions
(`TiltActions`, in `robomaze.agents.generalise.ACT_NAMES` order, as every learner). The policy is `SmallGridCNN`: three 3x3 convolutions and a linear layer
on the ``(4, H, W)`` grid (SB3's NatureCNN needs images of 36+ pixels), so it runs
only on mazes of its training size. ``budget`` counts env steps summed over
``n_envs``; torch runs on one CPU thread.

Acting on a test maze: the policy is a function of the observation, and the
observation of a maze differs only in the ball channel from cell to cell, so
the greedy tilt of every cell is read from the policy in one batch (the same
score table every learner of `robomaze.agents.generalise` is acted on with).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from robomaze.agents.generalise import policy_actions, protocol_runner


class TrainMazes(gym.Wrapper):
    """Each reset plays a train maze drawn from ``mazes`` (by the reset seed's generator)."""

    def __init__(self, env, mazes):
        super().__init__(env)
        if not mazes:
            raise ValueError("TrainMazes needs at least one maze")
        self.mazes = list(mazes)
        self._rng = np.random.default_rng(0)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        m = self.mazes[int(self._rng.integers(len(self.mazes)))]
        return self.env.reset(seed=seed, options=dict(options or {}, layout=m))


class TiltActions(gym.ActionWrapper):
    """``Discrete(5)``: the random tilt and the four diagonals (`ACT_NAMES`), mapped by name to the env's ids."""

    def __init__(self, env):
        super().__init__(env)
        self._map = policy_actions()
        self.action_space = gym.spaces.Discrete(len(self._map))

    def action(self, action):
        return int(self._map[int(action)])


def _extractor():
    import torch
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from torch import nn

    class SmallGridCNN(BaseFeaturesExtractor):
        def __init__(self, observation_space, features_dim: int = 256):
            super().__init__(observation_space, features_dim)
            c, h, w = observation_space.shape
            self.cnn = nn.Sequential(nn.Conv2d(c, 32, 3, padding=1), nn.ReLU(), nn.Conv2d(32, 64, 3, padding=1),
                                     nn.ReLU(), nn.Conv2d(64, 64, 3, padding=1), nn.ReLU(), nn.Flatten())
            with torch.no_grad():
                n = self.cnn(torch.zeros(1, c, h, w)).shape[1]
            self.linear = nn.Sequential(nn.Linear(n, features_dim), nn.ReLU())

        def forward(self, obs):
            return self.linear(self.cnn(obs.float()))

    return SmallGridCNN


class PPOLearner:
    def __init__(self, model, shape):
        self.model, self.shape = model, tuple(shape)

    def scores(self, grids: np.ndarray) -> np.ndarray:
        import torch

        b, c, h, w = grids.shape
        if (h, w) != self.shape:
            raise ValueError(f"this PPO policy was trained on {self.shape[0]}x{self.shape[1]} grids; its CNN "
                             f"cannot read {h}x{w}")
        out = np.full((b, len(policy_actions()), h, w), -np.inf)
        pol = self.model.policy
        for i, g in enumerate(grids):
            cells = np.argwhere(g[0] == 0)
            obs = np.repeat(g[None], len(cells), axis=0)
            obs[:, 1] = 0
            obs[np.arange(len(cells)), 1, cells[:, 0], cells[:, 1]] = 1
            with torch.no_grad():
                dist = pol.get_distribution(torch.as_tensor(obs))
                logp = torch.log(dist.distribution.probs.clamp(min=1e-12)).numpy()
            out[i][:, cells[:, 0], cells[:, 1]] = logp.T
        return np.nan_to_num(out, neginf=-1e9)


def fit_ppo(train, *, budget: int, seed: int, n_envs: int = 8, n_steps: int = 128, batch_size: int = 256,
            n_epochs: int = 4, learning_rate: float = 3e-4, gamma: float = 0.99, ent_coef: float = 0.01,
            threads: int = 1) -> PPOLearner:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    import robomaze  # noqa: F401  (registers the envs)

    torch.set_num_threads(int(threads))

    def wrap(env):
        return TiltActions(TrainMazes(env, train))

    venv = make_vec_env("robomaze/TiltMaze-v0", n_envs=int(n_envs), seed=seed, wrapper_class=wrap,
                        env_kwargs={"layout": train[0], "obs_mode": "grid"})
    model = PPO("CnnPolicy", venv, seed=seed, device="cpu", verbose=0, n_steps=int(n_steps),
                batch_size=int(batch_size), n_epochs=int(n_epochs), learning_rate=learning_rate, gamma=gamma,
                ent_coef=ent_coef, policy_kwargs=dict(features_extractor_class=_extractor(),
                                                      normalize_images=False))
    model.learn(total_timesteps=int(budget), progress_bar=False)
    venv.close()
    return PPOLearner(model, train[0].shape)


run_ppo = protocol_runner("ppo", fit_ppo, budget_unit="env steps (tilts)", default_budget=200_000)
