"""The exploration lecture's explorers (seeds/002) and the family's evaluation.

Every explorer acts in ``mode="goal"``: it picks one of the env's frontier
candidates (reachable targets, nearest first) from what the robot has mapped
(``obs["candidates"]``, ``info["belief"]``, ``info["targets"]``); the env's
planner drives there. None of them sees the true map.

* `NearestFrontier` (Yamauchi 1997): the candidate with the shortest path.
* `InformationGain`: the candidate whose full-circle scan has the largest
  expected entropy reduction, by ray casting on the belief
  (`robomaze.explore.kernels.expected_gain`, 36 rays; an unknown cell blocks a
  ray with the share of known cells that are occupied, not the prior 0.5, which
  would make unknown space nearly opaque).
* `CostUtility`: u = gain - lambda * cost, gain in bits, cost in metres of path;
  ``lam`` (bits per metre, default 1.0) is swept by scripts/explore_results.py.
* `RandomFrontier`: a uniformly random candidate (a floor).

Following Yamauchi, frontier clusters smaller than ``min_size`` cells (10 cells,
2 m of frontier) are passed over while larger ones exist; they are
mostly sensor noise in mapped space.

The stop rule is the env's, the same for every explorer. `evaluate` runs a
policy on the fixed test maps (map seeds from ``TEST_MAP_SEED``; PPO trains on
maps drawn below it) and is what every runner reports.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import gymnasium as gym
import numpy as np

from robomaze.explore import KINDS, L_FREE, L_OCC, SensorModel, logit
from robomaze.explore import kernels as K
from robomaze.explore.world import occupied_fraction

TEST_MAP_SEED = 1_000_000  # test maps are map seeds TEST_MAP_SEED + i; training maps are drawn below it
ENV_ID = "robomaze/Explore-v0"
DEFAULT_MAPS = 2  # maps per kind of a plain `robomaze run` (the page uses 20)


class _Explorer:
    def __init__(self, *, min_size: int = 10, n_rays: int = 36, sensor: SensorModel = SensorModel()):
        self.min_size, self.n_rays = int(min_size), int(n_rays)
        self.l_free, self.l_occ = logit(sensor.p_free), logit(sensor.p_occ)
        self.l_min, self.l_max = logit(sensor.p_min), -logit(sensor.p_min)

    def _valid(self, obs) -> np.ndarray:
        n = int(obs["mask"].sum())
        idx = np.arange(n)
        big = idx[obs["candidates"][:n, 3] >= self.min_size]
        return big if big.size else idx[:1]  # only small ones left: the nearest

    def gains(self, info, idx) -> np.ndarray:
        """Expected entropy reduction in bits of a scan at each candidate ``idx``."""
        belief = info["belief"]
        stamp = np.zeros(belief.shape, np.int64)
        cell = float(info["cell_size"])
        pu = occupied_fraction(belief)
        out = np.empty(len(idx))
        for j, i in enumerate(idx):
            r, c = info["targets"][i]
            out[j] = K.expected_gain(belief, stamp, j + 1, (c + 0.5) * cell, (r + 0.5) * cell, self.n_rays,
                                     float(info["z_max"]), cell, self.l_free, self.l_occ, self.l_min, self.l_max,
                                     L_FREE, L_OCC, pu)
        return out / math.log(2.0)

    def __call__(self, obs, info) -> int:
        idx = self._valid(obs)
        if idx.size == 0:
            return 0  # no candidate: the env scans in place (and ends the episode: no frontier)
        return int(idx[self.pick(obs, info, idx)])


class NearestFrontier(_Explorer):
    def pick(self, obs, info, idx):
        return int(np.argmin(obs["candidates"][idx, 2]))


class InformationGain(_Explorer):
    def pick(self, obs, info, idx):
        return int(np.argmax(self.gains(info, idx)))


class CostUtility(_Explorer):
    def __init__(self, *, lam: float = 1.0, **kw):
        super().__init__(**kw)
        if not lam >= 0:
            raise ValueError(f"lam must be >= 0, got {lam!r}")
        self.lam = float(lam)

    def pick(self, obs, info, idx):
        return int(np.argmax(self.gains(info, idx) - self.lam * obs["candidates"][idx, 2]))


class RandomFrontier(_Explorer):
    def __init__(self, *, seed: int = 0, **kw):
        super().__init__(**kw)
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs, info) -> int:
        n = int(obs["mask"].sum())
        return int(self.rng.integers(n)) if n else 0


EXPLORERS = {"nearest-frontier": NearestFrontier, "information-gain": InformationGain,
             "cost-utility": CostUtility, "random-frontier": RandomFrontier}


# -- evaluation ------------------------------------------------------------------------------
def run_episode(policy: Callable, env: gym.Env, *, seed: int, map_seed: int, keep_curve: bool = False) -> dict:
    obs, info = env.reset(seed=seed, options={"map_seed": map_seed})
    decide = 0.0
    while True:
        t0 = time.perf_counter()
        a = policy(obs, info)
        decide += time.perf_counter() - t0
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    row = dict(info["metrics"], truncated=bool(trunc), decide_s=decide, map_seed=int(map_seed), seed=int(seed))
    if keep_curve:
        row["curve"] = info["curve"]
    if "metrics_at_stop" in info:  # an env with run_past_stop=True
        row["at_stop"] = info["metrics_at_stop"]
    return row


def evaluate(make_policy: Callable[[], Callable], *, seed: int = 0, kinds=KINDS, n_maps: int = DEFAULT_MAPS,
             env_kwargs: dict | None = None, keep_curve: bool = False) -> list[dict]:
    """One episode per (kind, test map) with sensor noise and start from ``seed``."""
    rows = []
    for kind in kinds:
        env = gym.make(ENV_ID, map_kind=kind, **(env_kwargs or {}))
        for i in range(n_maps):
            row = run_episode(make_policy(), env, seed=seed * 7919 + i, map_seed=TEST_MAP_SEED + i,
                              keep_curve=keep_curve)
            rows.append(dict(row, kind=kind))
        env.close()
    return rows


def summarise(rows: list[dict]) -> dict:
    """Leaderboard metrics: means over episodes, and per map kind."""
    def agg(rs, suffix=""):
        cov = np.array([r["coverage"] for r in rs])
        t90 = np.array([r["t90_m"] for r in rs], float)
        return {f"auc{suffix}": float(np.mean([r["auc"] for r in rs])),
                f"coverage{suffix}": float(cov.mean()),
                f"t90_m{suffix}": float(np.nanmean(t90)) if np.isfinite(t90).any() else None,
                f"reached90{suffix}": float(np.isfinite(t90).mean()),
                f"ended_95{suffix}": float((cov >= 0.95).mean()),
                f"premature_stop{suffix}": float(np.mean([r["premature_stop"] for r in rs])),
                f"map_accuracy{suffix}": float(np.mean([r["map_accuracy"] for r in rs])),
                f"path_m{suffix}": float(np.mean([r["path_m"] for r in rs]))}
    out = agg(rows)
    for kind in sorted({r["kind"] for r in rows}):
        out.update(agg([r for r in rows if r["kind"] == kind], f"_{kind}"))
    out["episodes"] = len(rows)
    return out


def _runner(name: str):
    def run(env_id: str, *, seed: int, budget: int | None = None, n_maps: int = DEFAULT_MAPS,
            kinds=KINDS, **hp) -> dict:
        if env_id != ENV_ID:
            raise ValueError(f"{name} runs on {ENV_ID}, got {env_id!r}")
        cls = EXPLORERS[name]
        extra = {"seed": seed} if cls is RandomFrontier else {}
        rows = evaluate(lambda: cls(**hp, **extra), seed=seed, kinds=tuple(kinds), n_maps=int(n_maps))
        return {"metrics": summarise(rows), "budget": 0, "budget_unit": "no training"}
    run.__name__ = f"run_{name.replace('-', '_')}"
    return run


run_nearest_frontier = _runner("nearest-frontier")
run_information_gain = _runner("information-gain")
run_cost_utility = _runner("cost-utility")
run_random_frontier = _runner("random-frontier")


def make_policy(env, agent_name: str, *, seed: int = 0, budget: int | None = None, **hp):
    """Policy hook for videos: the explorer called ``agent_name``, acting on obs and info."""
    cls = EXPLORERS[agent_name]
    return cls(**hp, seed=seed) if cls is RandomFrontier else cls(**hp)
