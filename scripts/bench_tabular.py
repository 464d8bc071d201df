#!/usr/bin/env python
"""Value-iteration time on 32x32 and 50x50 tilt mazes, and SARSA episodes per second.

Goal (issue 2): value iteration <= 5 ms on a 32x32 maze on the reference 2-core CPU.
Model building (the vectorised roll of every cell) is timed separately: a
planner pays it once per maze. Prints a table; --json for one object.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from robomaze.agents.tabular import q_learning, sarsa, value_iteration
from robomaze.maze import generate, tilt_model


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for size in (16, 32, 50):
        vi_med, model_med, iters, slip_med = [], [], [], []
        for seed in range(args.mazes):
            m = generate(size, seed=seed)
            model_med.append(_best_of(lambda: tilt_model(m), 5)[0])
            model = tilt_model(m)
            vi_med.append(_best_of(lambda: value_iteration(model), args.repeats)[0])
            iters.append(value_iteration(model).info["iterations"])
            noisy = tilt_model(m, slip=0.1)
            slip_med.append(_best_of(lambda: value_iteration(noisy, tol=1e-8), 5)[0])
        rows.append({"size": size, "states": int((~m.walls).sum()), "vi_ms": 1e3 * float(np.median(vi_med)),
                     "vi_iterations": float(np.mean(iters)), "vi_slip0.1_ms": 1e3 * float(np.median(slip_med)),
                     "model_build_ms": 1e3 * float(np.median(model_med))})
    td = []
    for name, learn in (("sarsa", sarsa), ("q-learning", q_learning)):
        for size in (16, 32):
            m = generate(size, seed=0)
            model = tilt_model(m)
            t0 = time.perf_counter()
            pol = learn(model, model.state(m.start), episodes=2000, seed=0)
            dt = time.perf_counter() - t0
            td.append({"agent": name, "size": size, "episodes_per_s": pol.info["episodes"] / dt,
                       "tilts_per_s": pol.info["steps"] / dt})
    out = {"value_iteration": rows, "td": td, "goal_vi_32_ms": 5.0}
    if args.json:
        print(json.dumps(out))
        return
    print(f"{'size':>5} {'states':>7} {'VI ms':>8} {'iters':>6} {'VI ms (slip .1)':>16} {'model ms':>9}")
    for r in rows:
        print(f"{r['size']:>5} {r['states']:>7} {r['vi_ms']:>8.3f} {r['vi_iterations']:>6.1f} "
              f"{r['vi_slip0.1_ms']:>16.3f} {r['model_build_ms']:>9.3f}")
    r32 = next(r for r in rows if r["size"] == 32)
    print(f"goal: VI <= 5 ms on 32x32 -> {r32['vi_ms']:.3f} ms ({'met' if r32['vi_ms'] <= 5 else 'NOT met'})")
    print(f"{'agent':>11} {'size':>5} {'episodes/s':>11} {'tilts/s':>9}")
    for r in td:
        print(f"{r['agent']:>11} {r['size']:>5} {r['episodes_per_s']:>11.0f} {r['tilts_per_s']:>9.0f}")


if __name__ == "__main__":
    main()
