"""stable-baselines3 PPO and DQN on GridNav-v0's observation (the ``deep`` extra, CPU torch).

The same (frames, 4, fov, fov) uint8 view as g2rl, flattened by SB3's MlpPolicy
(64-64 for PPO and DQN, SB3's defaults); the paper's reward; episodes on fresh
``map_kind`` maps with training seeds from the env's own stream (reset seeded
once with ``seed``, below the test seeds). Evaluated greedily (deterministic) by
the family's protocol. ``budget`` counts env steps.
"""

from __future__ import annotations

import numpy as np

from robomaze.agents.gridnav import _pop_common, evaluate_single


# The SB3 settings a preset may state; the leaderboard checks its budget against the
# warm-up they imply (PPO: two rollouts of n_steps x n_envs; DQN: learning_starts + train_freq).
# One env, so n_envs is 1 and is accepted only as that.
_SB3_KEYS = {"ppo": ("n_steps", "batch_size", "learning_rate", "gamma"),
             "dqn": ("learning_starts", "train_freq", "buffer_size", "learning_rate", "gamma")}


def _sb3_kwargs(algo: str, hp: dict) -> dict:
    n_envs = hp.pop("n_envs", 1)
    if int(n_envs) != 1:
        raise ValueError(f"{algo} on GridNav-v0 trains on one env: n_envs must be 1, got {n_envs}")
    kw = {k: hp.pop(k) for k in _SB3_KEYS[algo] if k in hp}
    if algo == "dqn":
        kw.setdefault("buffer_size", 50_000)
    return kw


def _train(algo: str, seed: int, budget, hp: dict, sb3_kw: dict):
    import stable_baselines3 as sb3

    from robomaze.envs.gridnav import GridNavEnv

    steps = int(budget if budget is not None else 5000)
    kind = hp.get("map_kind", "random")
    env = GridNavEnv(map_kind=kind, size=int(hp.get("size", 100)))
    env.reset(seed=int(seed))
    cls = {"ppo": sb3.PPO, "dqn": sb3.DQN}[algo]
    model = cls("MlpPolicy", env, seed=int(seed), device="cpu", verbose=0, **sb3_kw)
    model.learn(total_timesteps=steps)
    return model, steps


def _actor(model):
    def make(env):
        return lambda obs, info: int(model.predict(np.asarray(obs), deterministic=True)[0])

    return make


def _run(algo, env_id, seed, budget, hp):
    hp = dict(hp)
    sb3_kw = _sb3_kwargs(algo, hp)
    c = _pop_common(hp)
    model, steps = _train(algo, seed, budget, {"map_kind": c["map_kind"], "size": c["size"]}, sb3_kw)
    m = evaluate_single(_actor(model), map_kind=c["map_kind"], distances=c["distances"], pairs=c["pairs"],
                        seed=seed, size=c["size"])
    return {"metrics": m, "budget": steps, "budget_unit": "env steps"}


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run("ppo", env_id, seed, budget, hp)


def run_dqn(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run("dqn", env_id, seed, budget, hp)
