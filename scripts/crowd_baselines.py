"""The pedestrian baselines (greedy walk-to-goal, random, social force) at every
crowd size, on the same episodes as scripts/train_crowd_vq.py evaluates the
learners (seed + 77, the same start positions), without training anything:

    python scripts/crowd_baselines.py [--episodes 5] [--seed 0]

Writes envs/pedestrians/baselines.md and baselines.json (generated, never typed).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore", message="ignoring unknown reset option")

from robomaze.agents.crowd import evaluate, run_social_force  # noqa: E402
from robomaze.crowd import greedy_from_obs  # noqa: E402

OUT = os.path.join(os.path.dirname(__file__), "..", "envs", "pedestrians")
SCENARIOS = {"room": ("robomaze/PedestrianRoom-v0", [18, 36, 54, 72, 90]),
             "corridor": ("robomaze/PedestrianCorridor-v0", [4, 8, 12])}
KEYS = ("arrived_fraction", "arrived_fraction_min", "crossing_success", "evacuation_time_s", "exit_flow_pps",
        "mean_path_length_m", "crashes")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    res = {"episodes": args.episodes, "seed": args.seed, "scenarios": {}}
    for scen, (env_id, sizes) in SCENARIOS.items():
        rows = {}
        rng = np.random.default_rng(args.seed + 5)
        for name, pol in (("greedy", greedy_from_obs), ("random", lambda o: rng.integers(0, 5, len(o)))):
            rows[name] = {}
            for n in sizes:
                t0 = time.perf_counter()
                rows[name][str(n)] = evaluate(env_id, pol, seed=args.seed + 77, episodes=args.episodes, n_agents=n)
                print(scen, name, n, round(rows[name][str(n)]["arrived_fraction"], 3),
                      f"{time.perf_counter() - t0:.1f} s", flush=True)
        rows["social-force"] = {}
        for n in sizes:
            rows["social-force"][str(n)] = run_social_force(env_id, seed=args.seed + 77, episodes=args.episodes,
                                                            n_agents=n)["metrics"]
            print(scen, "social-force", n, round(rows["social-force"][str(n)]["arrived_fraction"], 3), flush=True)
        res["scenarios"][scen] = {"env_id": env_id, "policies": rows}
    with open(os.path.join(OUT, "baselines.json"), "w") as f:
        json.dump(res, f, indent=1, default=float)
    lines = [f"Pedestrian baselines, seed {args.seed} (episodes drawn as in train_crowd_vq.py: seed + 77), "
             f"{args.episodes} episodes per cell; `python scripts/crowd_baselines.py --episodes {args.episodes}`.",
             "Budgets: 700 decisions (140 s) room, 80 (16 s) corridor. `arrived_fraction_min`: the worst episode; "
             "`crossing_success`: fraction of episodes in which every agent arrived.", ""]
    for scen, block in res["scenarios"].items():
        lines += [f"### {block['env_id']}", "", "| policy | agents | " + " | ".join(KEYS) + " |",
                  "|---|---|" + "---|" * len(KEYS)]
        for name, row in block["policies"].items():
            for n, m in row.items():
                lines.append(f"| {name} | {n} | " + " | ".join(f"{m[k]:.3g}" for k in KEYS) + " |")
        lines.append("")
    with open(os.path.join(OUT, "baselines.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
