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


def _train(algo: str, seed: int, budget, hp: dict):
    import stable_baselines3 as sb3

    from robomaze.envs.gridnav import GridNavEnv

    steps = int(budget if budget is not None else 5000)
    kind = hp.get("map_kind", "random")
    env = GridNavEnv(map_kind=kind, size=int(hp.get("size", 100)))
    env.reset(seed=int(seed))
    cls = {"ppo": sb3.PPO, "dqn": sb3.DQN}[algo]
    kw = {"learning_starts": min(1000, steps // 2), "buffer_size": 50_000} if algo == "dqn" else {}
    model = cls("MlpPolicy", env, seed=int(seed), device="cpu", verbose=0, **kw)
    model.learn(total_timesteps=steps)
    return model, steps


def _actor(model):
    def make(env):
        return lambda obs, info: int(model.predict(np.asarray(obs), deterministic=True)[0])

    return make


def _run(algo, env_id, seed, budget, hp):
    c = _pop_common(dict(hp))
    model, steps = _train(algo, seed, budget, {"map_kind": c["map_kind"], "size": c["size"]})
    m = evaluate_single(_actor(model), map_kind=c["map_kind"], distances=c["distances"], pairs=c["pairs"],
                        seed=seed, size=c["size"])
    return {"metrics": m, "budget": steps, "budget_unit": "env steps"}


def run_ppo(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run("ppo", env_id, seed, budget, hp)


def run_dqn(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run("dqn", env_id, seed, budget, hp)
