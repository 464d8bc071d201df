"""Speed of one crowd step, side by side in one run: robomaze's pedestrian env
through its two interfaces (``step_array``: arrays in and out, kinematic step +
every agent's observation; PettingZoo ``step``: dicts in and out, infos
included), pysocialforce's step and JuPedSim's iteration for the same 90
starting positions in the same room. The physics is the env's default
(agent-neutral: mutual rigid contact, no pushing option, no keep-right).

    pip install pysocialforce jupedsim      # by hand; the tests never need them
    python scripts/bench_crowd.py [--steps 300] [--repeats 3]

Printed: ms per step (best of ``repeats``, after an untimed warm-up of every
engine, so neither robomaze's nor pysocialforce's numba compile is counted),
simulated seconds per step, simulated seconds per wall-clock second, and how
long robomaze's kernels take to compile (empty cache) and to load (cached). robomaze's decision is dt = 0.2 s;
pysocialforce's default step is its config's step_width (1.0 s); JuPedSim's
is the dt given (0.01 s, its usual). Speed goals of issue 15: ``step_array``
<= 0.25 ms per 90-agent step with observations (>= 50x pysocialforce), PettingZoo
``step`` <= 0.5 ms.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore", message="ignoring unknown reset option")


def _best(fn, steps, repeats):
    # warm-up, untimed: robomaze's numba kernels and pysocialforce's (numba too)
    # compile or load on their first calls, which must not count as stepping
    fn(fn(None))
    for _ in range(5):
        fn(True)
    best = np.inf
    for _ in range(repeats):
        reset = fn(None)
        t0 = time.perf_counter()
        for _ in range(steps):
            fn(reset)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def bench_robomaze(pos0, steps, repeats, policy):
    from robomaze.crowd import greedy_from_obs
    from robomaze.envs.pedestrians_v0 import parallel_env

    env = parallel_env("room", len(pos0))
    rng = np.random.default_rng(0)
    state = {}

    def fn(arg):
        if arg is None:
            env.reset(seed=0, options={"positions": pos0})
            state["obs"] = env._last_obs
            return True
        a = greedy_from_obs(state["obs"]) if policy == "greedy" else rng.integers(0, 5, len(pos0))
        state["obs"], *_ = env.step_array(a)

    t = _best(fn, steps, repeats)
    return t, env.world.dt


def bench_pettingzoo(pos0, steps, repeats):
    """The PettingZoo ``step`` alone: a dict of actions in, five dicts out (infos
    with every reward term). The greedy actions are computed between the timed
    calls (a user's policy), and only ``env.step`` is timed."""
    from robomaze.crowd import greedy_from_obs
    from robomaze.envs.pedestrians_v0 import parallel_env

    env = parallel_env("room", len(pos0))
    best = np.inf
    for rep in range(repeats + 1):  # the first pass warms up, untimed
        obs, _ = env.reset(seed=0, options={"positions": pos0})
        spent = 0.0
        for _ in range(steps):
            if not env.agents:
                obs, _ = env.reset(seed=0, options={"positions": pos0})
            names = env.agents
            act = dict(zip(names, greedy_from_obs(np.stack([obs[k] for k in names])).tolist()))
            t0 = time.perf_counter()
            obs, *_ = env.step(act)
            spent += time.perf_counter() - t0
        if rep:
            best = min(best, spent / steps)
    return best, env.world.dt


def bench_pysocialforce(pos0, steps, repeats):
    import logging

    import pysocialforce as psf

    logging.getLogger().setLevel(logging.WARNING)
    n = len(pos0)
    state = np.zeros((n, 6))
    state[:, :2] = pos0
    state[:, 4:6] = [15.5, 7.5]
    # walls as pysocialforce line obstacles (x1, x2, y1, y2); the door gap stays open
    obstacles = [[0, 15, 0, 0], [0, 15, 15, 15], [0, 0, 0, 15], [15, 15, 0, 7.1], [15, 15, 7.9, 15]]
    holder = {}

    def fn(arg):
        if arg is None:
            holder["s"] = psf.Simulator(state.copy(), groups=None, obstacles=obstacles)
            return True
        holder["s"].step(1)

    t = _best(fn, steps, repeats)
    return t, float(holder["s"].scene_config("step_width", 1.0))


def bench_jupedsim(pos0, steps, repeats, dt=0.01, radius=0.3):
    import jupedsim as jps
    import shapely

    room = shapely.union(shapely.box(0, 0, 15, 15), shapely.box(15, 7.1, 17, 7.9))
    holder = {}

    def fn(arg):
        if arg is None:
            sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=room, dt=dt)
            exit_id = sim.add_exit_stage(shapely.box(16.5, 7.1, 17, 7.9))
            jid = sim.add_journey(jps.JourneyDescription([exit_id]))
            for p in pos0:
                sim.add_agent(jps.CollisionFreeSpeedModelAgentParameters(
                    journey_id=jid, stage_id=exit_id, position=(float(p[0]), float(p[1])), radius=radius))
            holder["s"] = sim
            return True
        holder["s"].iterate()

    return _best(fn, steps, repeats), dt


def compile_times() -> dict:
    """Seconds robomaze's kernels take to compile from scratch (empty numba cache,
    fresh process) and to load from the on-disk cache (second fresh process)."""
    import os
    import subprocess
    import sys
    import tempfile

    code = "from robomaze.crowd.kernels import warm_up; print(warm_up())"
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for key in ("compile_s", "cache_load_s"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out[key] = float(res.stdout.strip().splitlines()[-1])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--agents", type=int, default=90)
    ap.add_argument("--json", action="store_true", help="print one JSON object (for robomaze perf)")
    ap.add_argument("--no-compile-time", action="store_true", help="skip timing the kernels' compile")
    ap.add_argument("--kkt-tol", type=float, default=None,
                    help="the contact solver's KKT stopping tolerance, m (default: the kernels'; 0: the move test "
                         "alone, the solver before issue 15's fourth pass)")
    args = ap.parse_args()
    from robomaze.crowd import kernels

    if args.kkt_tol is not None:
        kernels.KKT_TOL = args.kkt_tol
    jit = {} if args.no_compile_time else compile_times()
    from robomaze.envs.pedestrians_v0 import parallel_env

    env = parallel_env("room", args.agents)
    env.reset(seed=0)
    pos0 = env.world.pos.copy()
    rows = []
    for name, fn in (("robomaze step_array (random actions)", lambda: bench_robomaze(pos0, args.steps, args.repeats, "random")),
                     ("robomaze step_array (greedy actions)", lambda: bench_robomaze(pos0, args.steps, args.repeats, "greedy")),
                     ("robomaze PettingZoo step (greedy, dicts)", lambda: bench_pettingzoo(pos0, args.steps, args.repeats)),
                     ("pysocialforce Simulator.step", lambda: bench_pysocialforce(pos0, max(20, args.steps // 10), args.repeats)),
                     ("JuPedSim CollisionFreeSpeedModel.iterate", lambda: bench_jupedsim(pos0, args.steps, args.repeats))):
        try:
            t, sim_dt = fn()
        except ImportError as e:
            rows.append((name, None, None, f"not installed ({e.name})"))
            continue
        rows.append((name, t, sim_dt, ""))
    psf_t = next((r[1] for r in rows if r[0].startswith("pysocialforce") and r[1]), None)
    if args.json:
        import json

        out = {"agents": args.agents, "goal_ms_per_step": {"step_array": 0.25, "PettingZoo step": 0.5},
               "engines": {}, "robomaze_jit": jit, "kkt_tol_m": kernels.KKT_TOL}
        for name, t, dt, note in rows:
            out["engines"][name] = ({"missing": note} if t is None else
                                    {"ms_per_step": t * 1e3, "sim_s_per_step": dt, "sim_s_per_s": dt / t,
                                     "speedup_vs_pysocialforce": (psf_t / t) if psf_t else None})
        print(json.dumps(out))
        return
    print(f"{args.agents} agents, same room (15 x 15 m, 0.8 m door), same start positions; best of {args.repeats}; "
          f"contact solver KKT tolerance {kernels.KKT_TOL:g} m")
    print(f"{'engine':44s} {'ms/step':>9s} {'sim s/step':>10s} {'sim s per s':>12s} {'vs pysocialforce':>17s}")
    for name, t, dt, note in rows:
        if t is None:
            print(f"{name:44s} {note}")
            continue
        ratio = f"{psf_t / t:.1f}x" if psf_t else "-"
        print(f"{name:44s} {t * 1e3:9.3f} {dt:10.3f} {dt / t:12.0f} {ratio:>17s}")
    if jit:
        print(f"robomaze numba kernels (outside the timed loops): compile {jit['compile_s']:.1f} s from scratch, "
              f"{jit['cache_load_s']:.2f} s to load from the cache")


if __name__ == "__main__":
    main()
