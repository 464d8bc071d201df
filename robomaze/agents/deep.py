"""Deep baselines for any Gymnasium env id: stable-baselines3 DQN and PPO on CPU torch.

`run_sb3` is family-agnostic: a family supplies its env keyword arguments, an
optional observation wrapper and an ``evaluate_fn(model) -> metrics``; the
family's catalog runner (e.g. `robomaze.agents.swingy.run_dqn`) is a few lines
around it. Hyperparameters are data (`HYPERPARAMS`, keyed by algorithm and env
id, the RL Baselines3 Zoo habit); a caller's ``hyperparams`` override them.
``budget`` counts environment steps (summed over parallel envs).

torch runs on one CPU thread: these MLPs are tiny, and the machine is shared.
"""

from __future__ import annotations

import time
from typing import Any, Callable

ALGOS = ("dqn", "ppo")

# Per (algorithm, env id) defaults. "n_envs" and "policy_kwargs" are read by run_sb3;
# everything else goes to the SB3 constructor.
HYPERPARAMS: dict[str, dict[str, dict[str, Any]]] = {
    "dqn": {
        "robomaze/SwingyMonkey-v0": dict(
            n_envs=1, learning_rate=5e-4, buffer_size=100_000, learning_starts=5_000, batch_size=64,
            gamma=0.99, train_freq=4, gradient_steps=1, target_update_interval=2_000,
            exploration_fraction=0.2, exploration_initial_eps=0.5, exploration_final_eps=0.0,
            policy_kwargs=dict(net_arch=[64, 64])),
    },
    "ppo": {
        "robomaze/SwingyMonkey-v0": dict(
            n_envs=8, n_steps=256, batch_size=256, n_epochs=4, learning_rate=3e-4, gamma=0.99,
            gae_lambda=0.95, ent_coef=0.01, clip_range=0.2, policy_kwargs=dict(net_arch=[64, 64])),
    },
}
DEFAULT_BUDGET = {"dqn": 200_000, "ppo": 100_000}


def default_hyperparams(algo: str, env_id: str) -> dict:
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}: known algorithms are {ALGOS}")
    return dict(HYPERPARAMS[algo].get(env_id, {"n_envs": 1 if algo == "dqn" else 4}))


def run_sb3(env_id: str, algo: str, *, seed: int, budget: int | None = None, hyperparams: dict | None = None,
            evaluate_fn: Callable[[Any], dict] | None = None, env_kwargs: dict | None = None,
            wrapper: Callable | None = None, policy: str = "MlpPolicy", threads: int = 1) -> dict:
    """Train ``algo`` ("dqn" or "ppo") on ``env_id`` for ``budget`` steps, then ``evaluate_fn(model)``.

    Returns ``{"metrics", "budget", "budget_unit": "steps", "model"}``; ``metrics``
    holds what ``evaluate_fn`` returned plus ``train_s`` and ``train_steps_per_s``.
    """
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.env_util import make_vec_env

    import robomaze  # noqa: F401  (registers the envs)

    if env_id not in gym.registry:
        raise KeyError(f"unknown env id {env_id!r}")
    hp = default_hyperparams(algo, env_id)
    hp.update(hyperparams or {})
    steps = DEFAULT_BUDGET[algo] if budget is None else int(budget)
    if steps < 1:
        raise ValueError(f"budget must be >= 1 environment step, got {steps}")
    n_envs = int(hp.pop("n_envs"))
    torch.set_num_threads(int(threads))
    venv = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=dict(env_kwargs or {}),
                        wrapper_class=wrapper)
    cls = DQN if algo == "dqn" else PPO
    model = cls(policy, venv, seed=seed, device="cpu", verbose=0, **hp)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, progress_bar=False)
    train_s = time.perf_counter() - t0
    venv.close()
    metrics = dict(evaluate_fn(model)) if evaluate_fn is not None else {}
    metrics.update(train_s=round(train_s, 2), train_steps_per_s=round(steps / max(train_s, 1e-9), 1))
    return {"metrics": metrics, "budget": steps, "budget_unit": "steps", "model": model}
