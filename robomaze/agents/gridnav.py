"""Dynamic-grid agents (G2RL, seeds/003): the paper's planners, the evaluation protocol and its metrics.

Single robot (``robomaze/GridNav-v0``), the paper's test protocol: start-goal
Manhattan distance groups 50 / 100 / 150 on 100 x 100 maps, a time limit of 2 x
the Manhattan distance, fixed instances per (seed, group, index): instance
``k`` of group ``d`` at seed ``s`` is ``env.reset(seed=instance_seed(s, d, k))``
on an env made with ``distance=d``, the same map, pair and obstacles for every
agent. Test seeds start at ``TEST_SEED`` = 10**9; training (``g2rl``, SB3) draws
its episodes from seeds below 10**8 (disjoint, recorded in each row).

Metrics (the paper's): ``moving_cost`` = steps / Manhattan distance and
``detour_pct`` = 100 (steps - A* length) / A* length, both over the successful
episodes; ``success_rate`` (goal within the limit); ``step_ms``, the agent's
compute per step; per group with a ``_d50`` / ``_d100`` / ``_d150`` suffix,
and their means over the groups without one.

Multi-robot (`evaluate_multi`, ``gridnav_v0``): ``csr`` (share of instances
where every robot arrived), ``isr`` (share of robots arrived), ``flowtime`` (sum
over robots of arrival step, ``max_steps`` for those that did not arrive),
``makespan`` (last arrival, ``max_steps`` if some did not) and ``collisions``
(conflicts per robot), means over instances.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from robomaze.gridnav.planners import PLANNERS

TEST_SEED = 10**9
DISTANCES = (50, 100, 150)
DEFAULT_PAIRS = 100  # the paper's pairs per distance group
ENV_ID = "robomaze/GridNav-v0"


def instance_seed(seed: int, distance: int, k: int) -> int:
    return TEST_SEED + 1_000_000 * int(seed) + 1000 * int(distance) + int(k)


# -- actors: fn(env) -> policy(obs, info) -> action, fresh per episode ----------------------------------
def planner_actor(name: str) -> Callable:
    cls = PLANNERS[name]

    def make(env):
        w = env.unwrapped.world
        kw = {"fov": w.fov} if name == "local-replan" else {}
        p = cls(w.static, int(w.start[0]), int(w.goal[0]), w.paths[0], **kw)
        W = w.W

        def act(obs, info):
            r, c = info["pos"]
            return p.act(obs[-1], r * W + c)

        act.planner = p
        return act

    return make


def random_actor(seed: int) -> Callable:
    rng = np.random.default_rng(seed + 17)

    def make(env):
        return lambda obs, info: int(rng.integers(5))

    return make


def run_episode(env, act, obs, info) -> dict:
    steps, compute, term, trunc = 0, 0.0, False, False
    while not (term or trunc):
        t0 = time.perf_counter()
        a = act(obs, info)
        compute += time.perf_counter() - t0
        obs, _, term, trunc, info = env.step(a)
        steps += 1
    return {"success": bool(term), "steps": steps, "manhattan": info["manhattan"],
            "astar_length": info["astar_length"], "collisions": info["collisions"],
            "step_ms": 1000.0 * compute / max(1, steps)}


def evaluate_single(make_actor: Callable, *, map_kind: str = "random", distances=DISTANCES,
                    pairs: int = DEFAULT_PAIRS, seed: int = 0, size: int = 100, env_kwargs: dict | None = None,
                    episodes_out: list | None = None, first: int = 0) -> dict:
    """The paper's single-robot protocol (module docstring); ``episodes_out`` collects the
    per-episode rows; ``first`` skips the instances before it (a rerun adding pairs)."""
    from robomaze.envs.gridnav import GridNavEnv

    metrics: dict = {"map_kind": map_kind, "pairs_per_group": int(pairs), "size": int(size)}
    groups = []
    for d in distances:
        env = GridNavEnv(map_kind=map_kind, size=size, distance=int(d), **dict(env_kwargs or {}))
        rows = []
        for k in range(int(first), pairs):
            obs, info = env.reset(seed=instance_seed(seed, d, k))
            act = make_actor(env)
            row = run_episode(env, act, obs, info)
            row.update(distance=int(d), instance=k, seed=int(seed), map_kind=map_kind)
            rows.append(row)
        if episodes_out is not None:
            episodes_out.extend(rows)
        g = summarise_single(rows)
        groups.append(g)
        for key, v in g.items():
            metrics[f"{key}_d{d}"] = v
    for key in ("moving_cost", "detour_pct", "success_rate", "step_ms", "collisions"):
        vals = [g[key] for g in groups if g[key] is not None]
        metrics[key] = float(np.mean(vals)) if vals else None
    return metrics


def summarise_single(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["success"]]
    mc = [r["steps"] / r["manhattan"] for r in ok]
    dp = [100.0 * (r["steps"] - r["astar_length"]) / r["astar_length"] for r in ok]
    return {"success_rate": float(np.mean([r["success"] for r in rows])),
            "moving_cost": float(np.mean(mc)) if mc else None,  # None: no success, not measured
            "detour_pct": float(np.mean(dp)) if dp else None,
            "step_ms": float(np.mean([r["step_ms"] for r in rows])),
            "collisions": float(np.mean([r["collisions"] for r in rows])), "episodes": len(rows)}


# -- multi-robot ------------------------------------------------------------------------------------
MULTI_SEED = 2 * 10**9


def evaluate_multi(make_team: Callable, *, n_agents: int = 64, map_kind: str = "random", instances: int = 10,
                   seed: int = 0, size: int = 40, env_kwargs: dict | None = None, rows_out: list | None = None
                   ) -> dict:
    """``make_team(env) -> act(obs_dict, infos) -> actions dict``, fresh per instance; instance
    ``k`` at seed ``s`` is ``reset(seed=MULTI_SEED + 10**6 s + 1000 n_agents + k)``."""
    from robomaze.envs.gridnav_v0 import GridNavParallelEnv

    env = GridNavParallelEnv(n_agents=n_agents, map_kind=map_kind, size=size, **dict(env_kwargs or {}))
    rows = []
    for k in range(instances):
        obs, infos = env.reset(seed=MULTI_SEED + 1_000_000 * int(seed) + 1000 * int(n_agents) + k)
        t0 = time.perf_counter()
        act = make_team(env)
        plan_s = time.perf_counter() - t0
        compute, steps = 0.0, 0
        while env.agents:
            t0 = time.perf_counter()
            actions = act(obs, infos)
            compute += time.perf_counter() - t0
            obs, _, _, _, infos = env.step(actions)
            steps += 1
        arr = env.arrival
        done = arr >= 0
        T = env.max_steps
        rows.append({"csr": float(done.all()), "isr": float(done.mean()),
                     "flowtime": float(np.where(done, arr, T).sum()),
                     "makespan": float(arr.max() if done.all() else T),
                     "collisions": float(env.collisions.mean()), "plan_s": plan_s,
                     "step_ms": 1000.0 * compute / max(1, steps), "instance": k, "seed": int(seed),
                     "n_agents": int(n_agents), "map_kind": map_kind,
                     "failed_plan": float(getattr(act, "failed", 0))})
    if rows_out is not None:
        rows_out.extend(rows)
    m = {k: float(np.mean([r[k] for r in rows])) for k in ("csr", "isr", "flowtime", "makespan", "collisions",
                                                         "step_ms", "plan_s", "failed_plan")}
    m.update(n_agents=int(n_agents), map_kind=map_kind, instances=int(instances))
    return m


def decentralised_team(make_actor_for_robot: Callable) -> Callable:
    """A team of independent robots: ``make_actor_for_robot(world, i) -> act(frame_stack, pos)``."""

    def make(env):
        w = env.world
        actors = {a: make_actor_for_robot(w, env.agent_index[a]) for a in env.agents}

        def act(obs, infos):
            return {a: actors[a](obs[a], w.rpos[env.agent_index[a]]) for a in env.agents}

        return act

    return make


def planner_robot(name: str) -> Callable:
    cls = PLANNERS[name]

    def make(world, i):
        kw = {"fov": world.fov} if name == "local-replan" else {}
        p = cls(world.static, int(world.start[i]), int(world.goal[i]), world.paths[i], **kw)
        return lambda stack, pos: p.act(stack[-1], int(pos))

    return make


# -- runners -------------------------------------------------------------------------------------
def _pop_common(hp: dict) -> dict:
    out = {"map_kind": hp.pop("map_kind", "random"), "pairs": int(hp.pop("pairs", DEFAULT_PAIRS)),
           "size": int(hp.pop("size", 100)), "distances": tuple(hp.pop("distances", DISTANCES))}
    if hp:
        raise ValueError(f"unknown hyperparameters {sorted(hp)}")
    return out


def _run_actor(make_actor, seed, hp, budget=0, unit="episodes") -> dict:
    c = _pop_common(dict(hp))
    m = evaluate_single(make_actor, map_kind=c["map_kind"], distances=c["distances"], pairs=c["pairs"], seed=seed,
                        size=c["size"])
    return {"metrics": m, "budget": budget, "budget_unit": unit}


def _planner_runner(name: str):
    def run(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
        return _run_actor(planner_actor(name), seed, hp)

    run.__name__ = f"run_{name.replace('-', '_')}"
    return run


run_astar = _planner_runner("astar")
run_global_replan = _planner_runner("global-replan")
run_local_replan = _planner_runner("local-replan")
run_dstar_lite = _planner_runner("dstar-lite")


def run_random(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run_actor(random_actor(seed), seed, hp)


def make_policy(env, agent: str, *, seed: int, budget: int | None = None, **hyperparameters):
    """Video hook: a planner (or random) that acts on the env already reset with ``seed``."""
    if agent == "random":
        return random_actor(seed)(env)
    if agent in PLANNERS:
        return planner_actor(agent)(env)
    raise ValueError(f"no video policy for gridnav agent {agent!r}")


# -- multi-robot teams -------------------------------------------------------------------------------
def plan_team(kind: str, **kw) -> Callable:
    """A centralised team: ``kind`` "prioritised" (HCA*) or "cbs" plans every robot's path at reset
    (horizon ``max_steps``); each robot then walks its path (waiting when blocked, which only a
    failed plan causes). A CBS that gives up leaves every robot waiting: the instance fails."""
    from robomaze.gridnav.mapf import cbs, prioritised

    def make(env):
        w = env.world
        if kind == "prioritised":
            paths, failed = prioritised(w.static, w.start, w.goal, env.max_steps)
            n_failed = int(failed.sum())
        else:
            paths = cbs(w.static, w.start, w.goal, env.max_steps, **kw)
            n_failed = 0 if paths is not None else w.R
            if paths is None:
                paths = [np.array([s]) for s in w.start]
        def act(obs, infos):
            # time-indexed: at step t a robot on its plan's cell p[t] moves to p[t + 1] (a wait
            # when they are equal); a robot held up off its plan tries the cell it should be in
            t = env.steps
            out = {}
            for a in env.agents:
                i = env.agent_index[a]
                p, pos = paths[i], int(w.rpos[i])
                nxt = int(p[min(t + 1, p.size - 1)])
                d = abs(nxt // w.W - pos // w.W) + abs(nxt % w.W - pos % w.W)
                out[a] = 0 if d != 1 else {-w.W: 1, w.W: 2, -1: 3, 1: 4}[nxt - pos]
            return out

        act.failed = n_failed / w.R
        return act

    return make


def random_team(seed: int) -> Callable:
    rng = np.random.default_rng(seed + 17)

    def make(env):
        return lambda obs, infos: {a: int(rng.integers(5)) for a in env.agents}

    return make


def _pop_multi(hp: dict) -> dict:
    out = {"n_agents": int(hp.pop("n_agents", 64)), "map_kind": hp.pop("map_kind", "random"),
           "instances": int(hp.pop("instances", 10)), "size": int(hp.pop("size", 40))}
    return out


def _run_team(make_team, seed, hp) -> dict:
    hp = dict(hp)
    c = _pop_multi(hp)
    if hp:
        raise ValueError(f"unknown hyperparameters {sorted(hp)}")
    m = evaluate_multi(make_team, n_agents=c["n_agents"], map_kind=c["map_kind"], instances=c["instances"],
                       seed=seed, size=c["size"])
    return {"metrics": m, "budget": 0, "budget_unit": "instances"}


def run_prioritised(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    return _run_team(plan_team("prioritised"), seed, hp)


def run_cbs(env_id: str, *, seed: int, budget: int | None = None, **hp) -> dict:
    hp = dict(hp)
    kw = {k: hp.pop(k) for k in ("max_nodes", "time_limit_s") if k in hp}
    return _run_team(plan_team("cbs", **kw), seed, hp)
