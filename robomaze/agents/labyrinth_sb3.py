"""stable-baselines3 ``sac`` and ``ppo`` on `robomaze/Labyrinth-v0` (the ``deep`` extra, CPU torch).

Observation (`features`, 66 floats): the ball's velocity (/ 0.3 m/s), the
tilt (/ the tilt limit), the ball's offset inside its cell (/ cell), the
next ``lookahead`` waypoints relative to the ball (/ 5 cells), and a 5x5
patch of the board around the ball's cell (walls, then holes; 1 or 0):
CyberRunner's state plus a local crop of the board, here read from the
layout a camera shows (`env.unwrapped.maze`, `.holes`), not from pixels.
Actions and rewards are the env's (tilt rates; progress, time, goal, fall).

Training episodes reset with the seeds ``TRAIN_SEEDS.start + 100000 * seed``
onwards, one per episode (`robomaze.agents.labyrinth.TRAIN_SEEDS`, disjoint
from every evaluation seed); the first and last are returned under
``split``. Evaluated deterministically by `robomaze.agents.labyrinth.evaluate`
on the same mazes as every other agent. ``budget`` counts env steps.
``curve_every`` > 0 also evaluates the policy on ``curve_episodes``
evaluation mazes every ``curve_every`` steps (the learning curve, against
env steps and simulated hours).
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from robomaze.agents.labyrinth import TRAIN_SEEDS, evaluate

ENV_ID = "robomaze/Labyrinth-v0"
PATCH = 2  # cells each side of the ball's cell: a 5x5 patch
N_FEATURES = 2 + 2 + 2 + 2 * 5 + 2 * (2 * PATCH + 1) ** 2
_SB3_KEYS = {"sac": ("learning_starts", "train_freq", "gradient_steps", "batch_size", "buffer_size",
                     "learning_rate", "gamma", "tau"),
             "ppo": ("n_steps", "batch_size", "n_epochs", "learning_rate", "gamma", "gae_lambda", "ent_coef")}


def features(env, obs) -> np.ndarray:
    """The learners' observation vector of ``obs`` on ``env`` (module docstring)."""
    u = env.unwrapped
    geo = u.world.geo
    cell = geo.cell
    p = np.asarray(obs["ball_xy"], dtype=float)
    wps = np.asarray(obs["waypoints"], dtype=float)
    if wps.shape != (5, 2):
        raise ValueError(f"features need lookahead=5 waypoints, got shape {wps.shape}")
    r, c = geo.cell_of(p)
    centre = geo.cell_center((r, c))
    grid = _patches(u)
    patch = grid[:, r:r + 2 * PATCH + 1, c:c + 2 * PATCH + 1]  # grid is padded by PATCH
    return np.concatenate([np.asarray(obs["ball_vel"]) / 0.3, np.asarray(obs["tilt"]) / u.world.tilt_limit,
                           (p - centre) / cell, ((wps - p) / (5 * cell)).ravel(),
                           patch.ravel()]).astype(np.float32)


def _patches(u) -> np.ndarray:
    key = (u.maze.layout_hash, u.holes)
    cached = getattr(u, "_sb3_patch", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    h, w = u.maze.shape
    grid = np.zeros((2, h + 2 * PATCH, w + 2 * PATCH), dtype=np.float32)
    grid[0] = 1.0  # outside the board reads as wall
    grid[0, PATCH:PATCH + h, PATCH:PATCH + w] = u.maze.walls
    for hr, hc in u.holes:
        grid[1, hr + PATCH, hc + PATCH] = 1.0
    u._sb3_patch = (key, grid)
    return grid


class LearnerView(gym.Wrapper):
    """The training env: `features` as a Box observation, each reset on the next training seed."""

    def __init__(self, env, first_seed: int):
        super().__init__(env)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (N_FEATURES,), dtype=np.float32)
        self.next_seed = self.first_seed = int(first_seed)
        self.episodes = 0

    def reset(self, *, seed=None, options=None):
        if self.next_seed >= TRAIN_SEEDS.stop:
            raise RuntimeError("ran out of training seeds")
        obs, info = self.env.reset(seed=self.next_seed, options=options)
        self.next_seed += 1
        self.episodes += 1
        return features(self.env, obs), info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(np.asarray(action, dtype=np.float32))
        return features(self.env, obs), r, term, trunc, info


def _policy(model):
    def make(env):
        return lambda obs, info=None: model.predict(features(env, obs), deterministic=True)[0].astype(np.float32)

    return make


def train(algo: str, *, seed: int, budget: int, hp: dict, env_kwargs: dict | None = None,
          curve_every: int = 0, curve_episodes: int = 4, log=None, max_wall_s: float | None = None):
    """Train ``algo`` ("sac" or "ppo") for ``budget`` env steps; returns (model, info).

    ``max_wall_s``: stop early once training has run that long (``info["steps"]`` then says how
    many steps were taken, ``info["stopped_early"]`` True)."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    if algo not in _SB3_KEYS:
        raise ValueError(f"unknown algo {algo!r}: expected one of {sorted(_SB3_KEYS)}")
    hp = dict(hp)
    n_envs = int(hp.pop("n_envs", 1))
    if n_envs != 1:
        raise ValueError(f"{algo} on Labyrinth-v0 trains on one env: n_envs must be 1, got {n_envs}")
    kw = {k: hp.pop(k) for k in _SB3_KEYS[algo] if k in hp}
    net = hp.pop("net_arch", None)
    if hp:
        raise ValueError(f"unknown {algo} hyperparameter(s) {sorted(hp)}")
    if "train_freq" in kw and isinstance(kw["train_freq"], list):
        kw["train_freq"] = tuple(kw["train_freq"])
    torch.set_num_threads(1)
    first = TRAIN_SEEDS.start + 100_000 * int(seed)
    env = LearnerView(gym.make(ENV_ID, **(env_kwargs or {})), first)
    cls = {"sac": sb3.SAC, "ppo": sb3.PPO}[algo]
    policy_kwargs = {"net_arch": list(net)} if net is not None else None
    model = cls("MlpPolicy", env, seed=int(seed), device="cpu", verbose=0, policy_kwargs=policy_kwargs, **kw)
    dt = env.unwrapped.dt
    curve: list[dict] = []
    t0 = time.perf_counter()

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            n = self.num_timesteps
            if curve_every and n % curve_every == 0:
                m = evaluate(_policy(self.model), ENV_ID, seed=seed, episodes=curve_episodes,
                             env_kwargs=env_kwargs)
                row = {"steps": n, "sim_hours": n * dt / 3600.0, "wall_s": time.perf_counter() - t0,
                       "completion_rate": m["completion_rate"], "fell_rate": m["fell_rate"],
                       "episodes": curve_episodes}
                curve.append(row)
                if log is not None:
                    log(row)
            return max_wall_s is None or time.perf_counter() - t0 < max_wall_s

    model.learn(total_timesteps=int(budget), callback=Curve())
    steps = int(model.num_timesteps)
    info = {"train_wall_s": time.perf_counter() - t0, "steps": steps, "sim_hours": steps * dt / 3600.0,
            "stopped_early": steps < int(budget),
            "train_episodes": env.episodes, "split": {"train_seeds": [first, env.next_seed - 1]}, "curve": curve}
    env.close()
    return model, info


def _run(algo: str, env_id: str, seed: int, budget, episodes: int, hp: dict) -> dict:
    if env_id != ENV_ID:
        raise ValueError(f"{algo} here trains on {ENV_ID}, not {env_id}")
    steps = int(budget if budget is not None else 20_000)
    model, info = train(algo, seed=seed, budget=steps, hp=hp)
    m = evaluate(_policy(model), env_id, seed=seed, episodes=episodes)
    return {"metrics": m, "budget": steps, "budget_unit": "env steps", "train_wall_s": info["train_wall_s"],
            "split": info["split"]}


def run_sac(env_id: str, *, seed: int, budget: int | None = None, episodes: int = 5, **hp) -> dict:
    return _run("sac", env_id, seed, budget, episodes, hp)


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, episodes: int = 5, **hp) -> dict:
    return _run("ppo", env_id, seed, budget, episodes, hp)


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hp):
    """Video hook: train ``agent`` with ``budget`` steps, then its deterministic policy on ``env``."""
    model, _ = train(agent, seed=seed, budget=int(budget if budget is not None else 20_000), hp=hp)
    return _policy(model)(env)
