"""Agents on `robomaze/Labyrinth-v0`: the cascaded ``path-pd`` controller, the ``random`` floor and the
shared `evaluate` (``mpc``: `robomaze.agents.labyrinth_mpc`; ``sac``, ``ppo``: `robomaze.agents.labyrinth_sb3`).

Every agent is measured by `evaluate` on the same mazes: episode ``i`` of run
``seed`` resets with ``EVAL_SEED0 + 1000 * seed + i``. Training (the learners
sac and ppo) draws its mazes from ``TRAIN_SEEDS``, a range
disjoint from every evaluation seed.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import gymnasium as gym
import numpy as np

import robomaze  # noqa: F401  (registers the envs)

G = 9.81
ROLL = 5.0 / 7.0  # a solid ball rolling without slip: a = 5/7 g sin(tilt)
EVAL_SEED0 = 1_000_000
TRAIN_SEEDS = range(0, 1_000_000)  # for learners; never an evaluation maze

# path-pd gains (tuned by hand on training mazes, reset seeds 0..9, scripts/labyrinth_results.py measures them on
# evaluation seeds). Outer loop: a_des = KP (target - p) - KD v, |a_des| <= A_MAX; target: the first
# observed waypoint at least CARROT cells from the ball. Inner loop: tilt rate = K_TILT (tilt_des - tilt).
PD_GAINS = {"kp": 36.0, "kd": 10.0, "a_max": 1.0, "carrot": 0.9, "k_tilt": 8.0}


def path_pd(env, *, kp: float = PD_GAINS["kp"], kd: float = PD_GAINS["kd"], a_max: float = PD_GAINS["a_max"],
            carrot: float = PD_GAINS["carrot"], k_tilt: float = PD_GAINS["k_tilt"]) -> Callable:
    """A cascaded controller that reads only the observation (ball, tilt, the next waypoints).

    Outer loop: the position error to the target waypoint -> a desired acceleration
    (``kp`` 1/s^2, ``kd`` 1/s, clipped to ``a_max`` m/s^2). Inverse rolling model:
    tilt_des = asin(a_des / (5/7 g)) per axis, inside the tilt limit. Inner loop:
    the tilt error -> tilt rate ``k_tilt`` (1/s), as a fraction of the env's
    ``max_tilt_rate``, clipped to [-1, 1].
    """
    u = env.unwrapped
    cell, rate, lim = u.world.geo.cell, u.max_tilt_rate, u.world.tilt_limit
    s_lim = math.sin(lim)

    def act(obs, info=None):
        p, v, wps = obs["ball_xy"], obs["ball_vel"], obs["waypoints"]
        d = np.hypot(*(wps - p).T)
        far = np.nonzero(d >= carrot * cell)[0]
        target = wps[far[0]] if len(far) else wps[-1]
        a = kp * (target - p) - kd * v
        n = float(np.hypot(*a))
        if n > a_max:
            a *= a_max / n
        ty = math.asin(max(-s_lim, min(s_lim, a[0] / (ROLL * G))))  # +tilt_y rolls the ball east (+x)
        tx = -math.asin(max(-s_lim, min(s_lim, a[1] / (ROLL * G))))  # -tilt_x rolls it north (+y)
        tilt_x, tilt_y = float(obs["tilt"][0]), float(obs["tilt"][1])
        u0 = k_tilt * (ty - tilt_y) / rate  # component 0 raises tilt_y
        u1 = -k_tilt * (tx - tilt_x) / rate  # component 1 lowers tilt_x
        return np.clip(np.array([u0, u1], dtype=np.float32), -1.0, 1.0)

    return act


def random_policy(env, *, seed: int = 0) -> Callable:
    rng = np.random.default_rng(seed)

    def act(obs, info=None):
        return rng.uniform(-1.0, 1.0, 2).astype(np.float32)

    return act


POLICIES = {"path-pd": path_pd, "random": random_policy}


def evaluate(make_policy: Callable, env_id: str = "robomaze/Labyrinth-v0", *, seed: int = 0, episodes: int = 5,
             env_kwargs: dict | None = None) -> dict:
    """Run ``episodes`` evaluation mazes; the metrics every Labyrinth agent is ranked by.

    ``lower_bound_s``: the median of sqrt(2 L / a) (L the path length, a = 5/7 g sin(tilt
    limit)) over the same completed episodes. ``completion_time_s``: the median simulated time of the completed episodes (None when
    none completed: n/a, not 0). ``path_deviation_m``: the mean distance of the ball from
    the waypoint polyline over every step of every episode.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = gym.make(env_id, **(env_kwargs or {}))
    done, fell, times, devs, seeds, bounds, lengths = [], [], [], [], [], [], []
    t0 = time.perf_counter()
    for i in range(episodes):
        s = EVAL_SEED0 + 1000 * int(seed) + i
        seeds.append(s)
        obs, info = env.reset(seed=s)
        act = make_policy(env)
        while True:
            obs, _, term, trunc, info = env.step(act(obs, info))
            devs.append(info["path_deviation"])
            if term or trunc:
                break
        ok = bool(term and not info["fell"])
        lengths.append(info["path_length"])
        done.append(ok)
        fell.append(bool(info["fell"]))
        if ok:
            times.append(info["sim_time"])
            lim = env.unwrapped.world.tilt_limit
            bounds.append(math.sqrt(2.0 * info["path_length"] / (ROLL * G * math.sin(lim))))
    env.close()
    return {"completion_rate": float(np.mean(done)), "fell_rate": float(np.mean(fell)),
            "completion_time_s": float(np.median(times)) if times else None,
            "path_deviation_m": float(np.mean(devs)),
            # sqrt(2 L / a), a = 5/7 g sin(tilt limit): the median over the completed episodes
            "lower_bound_s": float(np.median(bounds)) if bounds else None,
            "path_length_m": float(np.median(lengths)), "episodes": episodes, "eval_seeds": [seeds[0], seeds[-1]],
            "wall_s": time.perf_counter() - t0}


def run_path_pd(env_id: str, *, seed: int, budget: int | None = None, episodes: int = 5, **gains) -> dict:
    """path-pd (no learning; budget 0): `evaluate` with the gains of `PD_GAINS` (overridable)."""
    m = evaluate(lambda env: path_pd(env, **gains), env_id, seed=seed, episodes=episodes)
    return {"metrics": m, "budget": 0, "budget_unit": "env steps"}


def run_random(env_id: str, *, seed: int, budget: int | None = None, episodes: int = 5, **hp) -> dict:
    """Uniformly random tilt rates (the floor; no learning)."""
    m = evaluate(lambda env: random_policy(env, seed=seed), env_id, seed=seed, episodes=episodes)
    return {"metrics": m, "budget": 0, "budget_unit": "env steps"}


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """Video hook: the policy of ``agent`` on the env already reset with ``seed``."""
    if agent == "path-pd":
        return path_pd(env, **hyperparameters)
    if agent == "random":
        return random_policy(env, seed=seed)
    if agent == "mpc":
        from robomaze.agents.labyrinth_mpc import mpc_policy

        return mpc_policy(env, seed=seed, **hyperparameters)
    raise ValueError(f"no video policy for labyrinth agent {agent!r}")
