"""Speed of the dynamic grid, beside POGEMA 1.4.0 in one run.

    python scripts/bench_gridnav.py [--seconds 5] [--json out.json] [--no-pogema] [--astar]

1. Multi-robot: ``gridnav_v0`` (PettingZoo dict API, and the array API ``step_array``)
   against POGEMA 1.4.0 on equal settings: 64 robots, 64 x 64 random map at static
   density 0.3, 15 x 15 views (POGEMA ``obs_radius`` 7), random actions, robots
   leave at their goal (POGEMA ``on_target="finish"``), no extra moving obstacles.
   POGEMA pins an old numpy, so it runs in its own venv (``--pogema-venv``,
   created with ``pip install pogema==1.4.0`` if absent); reported "missing" where
   that fails. Target: >= 5x POGEMA's agent-steps/s.
2. Single robot: GridNav-v0 at 100 x 100, random map (static 0.15) with 3 % moving
   obstacles (300), random actions: env steps/s with resets as they come, and
   steps alone. Target: >= 20 000 steps/s.
3. ``--astar``: the numba A* here against ``pyastar2d`` (C++) and SciPy's csgraph
   Dijkstra on the same 100 x 100 queries.

Rates are per second of the process's own CPU time (``time.process_time``), so
that a shared, loaded machine still compares the two fairly (POGEMA is timed the
same way in its process); wall-clock rates are printed beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

POGEMA_CODE = r"""
import json, sys, time
import numpy as np
from pogema import pogema_v0, GridConfig
seconds = float(sys.argv[1])
cfg = GridConfig(num_agents=64, size=64, density=0.3, obs_radius=7, seed=0, max_episode_steps=10**9,
                 on_target="finish")
env = pogema_v0(grid_config=cfg)
obs, info = env.reset(seed=0)
rng = np.random.default_rng(0)
for _ in range(5):
    env.step([0] * 64)
n = 0
c0, t0 = time.process_time(), time.perf_counter()
while time.process_time() - c0 < seconds:
    obs, rew, term, trunc, info = env.step(rng.integers(0, 5, 64).tolist())
    n += 1
    if all(term) or all(trunc):
        obs, info = env.reset(seed=n)
cpu, wall = time.process_time() - c0, time.perf_counter() - t0
import pogema
print(json.dumps({"version": pogema.__version__, "agent_steps_per_s": 64 * n / cpu,
                  "agent_steps_per_wall_s": 64 * n / wall}))
"""


def pogema(venv: str, seconds: float) -> dict:
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        try:
            subprocess.run([sys.executable, "-m", "venv", venv], check=True, capture_output=True)
            subprocess.run([py, "-m", "pip", "install", "-q", "pogema==1.4.0"], check=True, capture_output=True,
                           timeout=900)
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as exc:
            return {"missing": f"could not install pogema 1.4.0 into {venv}: {exc}"}
    try:
        out = subprocess.run([py, "-c", POGEMA_CODE, str(seconds)], check=True, capture_output=True, text=True,
                             timeout=600)
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
        return {"missing": f"pogema run failed: {getattr(exc, 'stderr', exc)}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def ours_multi(seconds: float, api: str) -> dict:
    from robomaze.envs.gridnav_v0 import GridNavParallelEnv

    env = GridNavParallelEnv(n_agents=64, size=64, map_kind="random", static_density=0.3, fov=15,
                             max_steps=10**9)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(5):  # numba warm-up
        env.step({a: 0 for a in env.agents})
    n, c0, t0 = 0, time.process_time(), time.perf_counter()
    while time.process_time() - c0 < seconds:
        if api == "dict":
            acts = rng.integers(0, 5, len(env.agents))
            env.step({a: int(v) for a, v in zip(env.agents, acts)})
        else:
            env.step_array(rng.integers(0, 5, 64))
        n += 1
        if not env.world.active.any():
            env.reset(seed=n)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    return {"agent_steps_per_s": 64 * n / cpu, "agent_steps_per_wall_s": 64 * n / wall}


def ours_single(seconds: float) -> dict:
    from robomaze.envs.gridnav import GridNavEnv

    env = GridNavEnv(map_kind="random", size=100, dynamic_density=0.03)
    rng = np.random.default_rng(0)
    out = {}
    for mode in ("with_resets", "steps_only"):
        env.reset(seed=0)
        for _ in range(5):
            env.step(0)
        n, resets, c0 = 0, 0, time.process_time()
        acts = rng.integers(0, 5, 1 << 16)
        while time.process_time() - c0 < seconds:
            _, _, term, trunc, _ = env.step(int(acts[n & 0xFFFF]))
            n += 1
            if term or trunc:
                if mode == "with_resets":
                    env.reset()
                    resets += 1
                else:
                    env.time_limit = 10**9  # keep stepping the same episode
        out[mode] = n / (time.process_time() - c0)
        if mode == "with_resets":
            out["resets"] = resets
    out["obstacles"] = env.n_obstacles
    return out


def astar_bench(queries: int = 200) -> dict:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from robomaze.gridnav import astar, make_map
    from robomaze.gridnav.search import astar_pyastar2d

    rng = np.random.default_rng(0)
    grid = make_map("random", 100, 0.15, rng)
    free = np.argwhere(~grid)
    pairs = [tuple(map(tuple, free[rng.choice(len(free), 2, replace=False)])) for _ in range(queries)]
    astar(grid, pairs[0][0], pairs[0][1])
    out = {}
    t0 = time.perf_counter()
    la = [len(astar(grid, s, g) or []) for s, g in pairs]
    out["numba_ms"] = 1000 * (time.perf_counter() - t0) / queries
    try:
        t0 = time.perf_counter()
        lb = [len(astar_pyastar2d(grid, s, g) or []) for s, g in pairs]
        out["pyastar2d_ms"] = 1000 * (time.perf_counter() - t0) / queries
        out["same_lengths"] = la == lb
    except ImportError:
        out["pyastar2d_ms"] = "missing"
    H, W = grid.shape
    idx = np.arange(H * W).reshape(H, W)
    fr = ~grid
    rows, cols = [], []
    for a, b in ((idx[:, :-1], idx[:, 1:]), (idx[:-1], idx[1:])):
        m = fr.ravel()[a.ravel()] & fr.ravel()[b.ravel()]
        rows += [a.ravel()[m], b.ravel()[m]]
        cols += [b.ravel()[m], a.ravel()[m]]
    g = csr_matrix((np.ones(sum(len(r) for r in rows)), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(H * W, H * W))
    t0 = time.perf_counter()
    for s, t in pairs:
        dijkstra(g, indices=s[0] * W + s[1], return_predecessors=True, min_only=True)
    out["scipy_dijkstra_ms"] = 1000 * (time.perf_counter() - t0) / queries
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--pogema-venv", default="/tmp/gridnav-pogema")
    ap.add_argument("--no-pogema", action="store_true")
    ap.add_argument("--astar", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    if args.seconds <= 0:
        print("bench_gridnav: error: --seconds must be positive", file=sys.stderr)
        return 2
    res = {"machine": f"{os.cpu_count()} cpus, load {os.getloadavg()[0]:.1f}"}
    res["ours_multi_dict"] = ours_multi(args.seconds, "dict")
    res["ours_multi_array"] = ours_multi(args.seconds, "array")
    res["pogema"] = {"missing": "--no-pogema"} if args.no_pogema else pogema(args.pogema_venv, args.seconds)
    res["ours_single"] = ours_single(args.seconds)
    if args.astar:
        res["astar"] = astar_bench()
    res["load_after"] = os.getloadavg()[0]
    p = res["pogema"].get("agent_steps_per_s")
    print(f"machine: {res['machine']} (load after: {res['load_after']:.1f})")
    print("multi-robot, 64 robots, 64x64, density 0.3, FOV 15x15, random actions "
          "(agent-steps per CPU-second; per wall-second in brackets):")
    for label, r in (("robomaze gridnav_v0 (dict API)  ", res["ours_multi_dict"]),
                     ("robomaze gridnav_v0 (step_array)", res["ours_multi_array"])):
        print(f"  {label} {r['agent_steps_per_s']:>10,.0f}  ({r['agent_steps_per_wall_s']:,.0f})")
    if p:
        print(f"  POGEMA {res['pogema'].get('version', '')}                    {p:>10,.0f}  "
              f"({res['pogema']['agent_steps_per_wall_s']:,.0f})")
    else:
        print(f"  POGEMA: missing ({res['pogema'].get('missing')})")
    if p:
        print(f"  ratio to POGEMA: dict API {res['ours_multi_dict']['agent_steps_per_s'] / p:.2f}x, step_array "
              f"{res['ours_multi_array']['agent_steps_per_s'] / p:.2f}x  (target >= 5x)")
    s = res["ours_single"]
    print(f"single robot, 100x100 random, {s['obstacles']} moving obstacles (3 %): "
          f"{s['with_resets']:,.0f} steps per CPU-s with resets ({s['resets']} resets), "
          f"{s['steps_only']:,.0f} stepping alone (target >= 20 000)")
    if args.astar:
        print(f"A* per query on 100x100 random 0.15: {res['astar']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
