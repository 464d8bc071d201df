"""Why PPO scores 0 % on Explore-v0 (issue 17): a small check, not a tuning run.

    python scripts/explore_ppo_check.py [--budget 3072] [--steps 1000]

The page's PPO episodes drove 0-2 m in 4000 steps. In step mode a move the map does not allow
leaves the robot in place *without a scan*, so the observation does not change; a policy
acted deterministically (``predict(deterministic=True)``, as the evaluation does) then picks
the same refused move again, for ever. This trains the quick preset's PPO (``--budget`` env
steps, the same `train`) and plays it on the first cave and office test maps for ``--steps``
steps, deterministic and sampled, counting the moves made, the refused ones, the longest run
of one repeated refused move and the coverage. A uniformly random heading is the floor beside
it. Prints one JSON line and keeps it in envs/explore/ppo_check.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "envs", "explore", "ppo_check.json")


def play(act, kind, steps):
    import gymnasium as gym

    from robomaze.agents.explore import TEST_MAP_SEED

    env = gym.make("robomaze/Explore-v0", map_kind=kind, mode="step")
    obs, info = env.reset(seed=0, options={"map_seed": TEST_MAP_SEED})
    moved = refused = run = longest = 0
    last = None
    for _ in range(steps):
        a = act(obs)
        obs, _, term, trunc, info = env.step(a)
        if info["move"] == "moved":
            moved, run = moved + 1, 0
        else:
            refused += 1
            run = run + 1 if a == last else 1
            longest = max(longest, run)
        last = a
        if term or trunc:
            break
    env.close()
    return {"moved": moved, "refused": refused, "longest_repeat_refused": longest,
            "coverage": round(float(info["coverage"]), 3)}


def main(argv=None):
    import robomaze  # noqa: F401
    from robomaze.agents.explore_ppo import _KEYS, train

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--budget", type=int, default=3072)
    p.add_argument("--steps", type=int, default=1000)
    args = p.parse_args(argv)
    t0 = time.time()
    model = train(seed=0, budget=args.budget)
    train_s = time.time() - t0
    rng = np.random.default_rng(0)
    acts = {
        "ppo deterministic": lambda o: int(model.predict({k: o[k] for k in _KEYS}, deterministic=True)[0]),
        "ppo sampled": lambda o: int(model.predict({k: o[k] for k in _KEYS}, deterministic=False)[0]),
        "random heading": lambda o: int(rng.integers(8)),
    }
    out = {"budget": args.budget, "steps": args.steps, "train_s": round(train_s, 1),
           "load": round(os.getloadavg()[0], 1), "rows": {}}
    for name, act in acts.items():
        for kind in ("cave", "office"):
            out["rows"][f"{name}, {kind}"] = play(act, kind, args.steps)
            print(name, kind, out["rows"][f"{name}, {kind}"], flush=True)
    with open(OUT, "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
