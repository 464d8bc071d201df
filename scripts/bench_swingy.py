"""Swingy Monkey speed, side by side with flappy-bird-gymnasium's FlappyBird-v0 in one run.

    pip install flappy-bird-gymnasium       # the peer (not a robomaze dependency)
    python scripts/bench_swingy.py [--steps 200000] [--batch 4096] [--repeats 3]

Single game: ``gym.make`` of each env (default wrappers: order enforcing, env
checker, time limit), a pre-drawn action sequence (jump on 10 % of steps, the
random baseline of both games), reset when an episode ends; steps per second
counts steps including resets; repeats alternate between the two envs. FlappyBird-v0 runs in its 12-feature mode
(``use_lidar=False``). Batched: `SwingyMonkeyVectorEnv` through
``gym.make_vec(..., vectorization_mode="vector_entry_point")`` with ``--batch``
games, NEXT_STEP autoreset, and for scale gymnasium's SyncVectorEnv over the
single env. Best of ``--repeats`` runs each. Targets (issue 6): single-game
>= 2x FlappyBird, batched >= 1 M steps/s.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import gymnasium as gym  # noqa: E402

import robomaze  # noqa: E402,F401


def single(env, actions) -> float:
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return len(actions) / (time.perf_counter() - t0)


def batched(venv, actions) -> float:
    venv.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return actions.size / (time.perf_counter() - t0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--batch-ticks", type=int, default=500)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", action="store_true", help="print one JSON object (for robomaze perf)")
    args = p.parse_args(argv)
    rng = np.random.default_rng(0)
    acts = (rng.random(args.steps) < 0.1).astype(np.int64).tolist()
    rows = []

    swingy = gym.make("robomaze/SwingyMonkey-v0")
    try:
        import flappy_bird_gymnasium  # noqa: F401
    except ImportError:
        flappy = None
        if not args.json:
            print("flappy-bird-gymnasium is not installed: pip install flappy-bird-gymnasium")
    else:
        flappy = gym.make("FlappyBird-v0", use_lidar=False)
    # Interleaved repeats: on a shared machine both envs then see the same load.
    swingy_runs, flappy_runs = [], []
    for _ in range(args.repeats):
        swingy_runs.append(single(swingy, acts))
        if flappy is not None:
            flappy_runs.append(single(flappy, acts))
    rows.append(("robomaze/SwingyMonkey-v0 (single)", max(swingy_runs)))
    flappy_sps = max(flappy_runs) if flappy_runs else None
    if flappy_sps:
        rows.append(("FlappyBird-v0, 12 features (single)", flappy_sps))

    vacts = (rng.random((args.batch_ticks, args.batch)) < 0.1).astype(np.int64)
    venv = gym.make_vec("robomaze/SwingyMonkey-v0", num_envs=args.batch, vectorization_mode="vector_entry_point")
    batch_sps = max(batched(venv, vacts) for _ in range(args.repeats))
    rows.append((f"SwingyMonkeyVectorEnv, {args.batch} games", batch_sps))
    sync = gym.make_vec("robomaze/SwingyMonkey-v0", num_envs=64, vectorization_mode="sync")
    rows.append(("SyncVectorEnv(64 x SwingyMonkey-v0)", batched(sync, vacts[:200, :64])))

    if args.json:
        import json

        swingy_sps = rows[0][1]
        print(json.dumps({"steps_per_s": dict(rows), "flappy_bird": flappy_sps if flappy_sps else "missing",
                          "single_ratio_vs_flappy": swingy_sps / flappy_sps if flappy_sps else None,
                          "target_single_ratio": 2.0, "batched_steps_per_s": batch_sps,
                          "target_batched": 1e6}))
        return 0
    print(f"# bench_swingy on {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"numpy {np.__version__}, gymnasium {gym.__version__}")
    print(f"{'env':45s} {'steps/s':>12s}")
    for name, sps in rows:
        print(f"{name:45s} {sps:12,.0f}")
    swingy_sps = rows[0][1]
    if flappy_sps:
        print(f"single-game ratio Swingy / FlappyBird: {swingy_sps / flappy_sps:.2f}x (target >= 2x)")
    print(f"batched: {batch_sps / 1e6:.2f} M steps/s (target >= 1 M)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
