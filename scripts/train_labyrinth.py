"""Train sac or ppo on robomaze/Labyrinth-v0's training mazes, record its learning curve, evaluate it.

    python scripts/train_labyrinth.py [--algo sac] [--budget 100000] [--curve-every 20000]
        [--curve-episodes 4] [--max-wall-s 780] [--seed 0]

The hyperparameters are the `full` preset's (robomaze/bench/presets/labyrinth.toml). The
trained policy is evaluated by `robomaze.agents.labyrinth.evaluate` on the same evaluation
mazes as every other agent (seeds 0..4 x 2 episodes, as scripts/labyrinth_results.py);
the row, the curve and the training split go into envs/maze/labyrinth_results.json, and
`python scripts/labyrinth_results.py --page-only` puts them on the page.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
from pathlib import Path

import robomaze
from robomaze.agents.labyrinth import evaluate
from robomaze.agents.labyrinth_sb3 import _policy, train

ROWS = Path("envs/maze/labyrinth_results.json")


def preset_hp(algo: str) -> dict:
    path = Path(robomaze.__file__).parent / "bench" / "presets" / "labyrinth.toml"
    hp = dict(tomllib.loads(path.read_text())[algo]["robomaze/Labyrinth-v0"]["full"])
    for k in ("budget", "episodes"):
        hp.pop(k)
    return hp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algo", choices=("sac", "ppo"), default="sac")
    ap.add_argument("--budget", type=int, default=100_000)
    ap.add_argument("--curve-every", type=int, default=20_000)
    ap.add_argument("--curve-episodes", type=int, default=4)
    ap.add_argument("--max-wall-s", type=float, default=None, help="stop training after this long (stated)")
    ap.add_argument("--seed", type=int, default=0, help="training seed")
    ap.add_argument("--eval-seeds", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=2)
    a = ap.parse_args()
    if a.budget < 1 or a.curve_every < 0:
        ap.error("--budget must be >= 1 and --curve-every >= 0")
    hp = preset_hp(a.algo)
    load = os.getloadavg()[0]
    model, info = train(a.algo, seed=a.seed, budget=a.budget, hp=hp, curve_every=a.curve_every,
                        curve_episodes=a.curve_episodes, max_wall_s=a.max_wall_s,
                        log=lambda row: print(json.dumps(row), flush=True))
    t0 = time.perf_counter()
    runs = [evaluate(_policy(model), seed=s, episodes=a.episodes) for s in range(a.eval_seeds)]
    row = {"runs": runs, "wall_s": time.perf_counter() - t0, "seeds": a.eval_seeds, "episodes": a.episodes,
           "learns": True, "load_1min": load, "hp": hp, "train_seed": a.seed,
           "command": "python scripts/train_labyrinth.py " + " ".join(sys.argv[1:]), **info}
    rows = json.loads(ROWS.read_text()) if ROWS.exists() else {}
    rows[a.algo] = row
    ROWS.write_text(json.dumps(rows, indent=1))
    print(a.algo, info["steps"], "steps", f"{info['train_wall_s']:.0f} s", [(r["completion_rate"], r["fell_rate"])
                                                                           for r in runs])


if __name__ == "__main__":
    main()
