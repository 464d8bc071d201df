"""Camera-only solving vs the state version on the MuJoCo board, side by side.

For each maze (generated from the seed, plus K sealed unsolvable ones) two
episodes run on `robomaze/BallMaze-v0` (macro tilts): the *state* agent plans on
the env's exact tilt MDP and acts on ``obs['ball']``; the *camera* agent
(`robomaze.agents.camera.CameraAgent`) sees only 640x480 frames of the top
camera, extracts the grid (32 x 32 by default), plans on the extracted maze's
tilt MDP and reads the ball's cell each step. Prints solve rate, moves over
optimal, refusals on sealed mazes and vision failures for both.

Run:  MUJOCO_GL=egl python scripts/vision_solve_compare.py --mazes 20 --unsolvable 4
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import gymnasium as gym  # noqa: E402

import robomaze  # noqa: E402,F401  (registers the envs)
from robomaze.agents.camera import camera_episode, state_episode  # noqa: E402
from robomaze.bench.vision_score import FRAME_SIZE  # noqa: E402
from robomaze.maze import generate  # noqa: E402


def summarize(rows):
    solv = [r for r in rows if r["solvable"]]
    uns = [r for r in rows if not r["solvable"]]
    solved = [r for r in solv if r["solved"]]
    ratio = [r["moves"] / r["optimal_moves"] for r in solved if r["optimal_moves"]]
    return {"solvable_n": len(solv), "solve_rate": len(solved) / len(solv) if solv else None,
            "moves_over_optimal": float(np.mean(ratio)) if ratio else None,
            "mean_moves": float(np.mean([r["moves"] for r in solved])) if solved else None,
            "unsolvable_n": len(uns), "refusal_rate": (sum(r["refused"] for r in uns) / len(uns)) if uns else None,
            "vision_failures": sum(1 for r in rows if r.get("vision_failure"))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", type=int, default=20)
    ap.add_argument("--unsolvable", type=int, default=4)
    ap.add_argument("--size", type=int, default=16)
    ap.add_argument("--grid", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    kinds = ("perfect", "rooms", "braided")
    mazes = [generate(args.size, kind=kinds[i % 3], seed=args.seed * 1000 + i) for i in range(args.mazes)]
    mazes += [generate(args.size, kind=kinds[i % 3], seed=args.seed * 1000 + 500 + i, unsolvable=True)
              for i in range(args.unsolvable)]
    rows = {"state": [], "camera": []}
    t0 = time.perf_counter()
    for i, maze in enumerate(mazes):
        env = gym.make("robomaze/BallMaze-v0", layout=maze)
        rows["state"].append(state_episode(env, seed=i))
        env.close()
        env = gym.make("robomaze/BallMaze-v0", layout=maze, obs_mode="pixels", camera="top", width=FRAME_SIZE[0],
                       height=FRAME_SIZE[1])
        rows["camera"].append(camera_episode(env, seed=i, grid=args.grid))
        env.close()
    out = {k: summarize(v) for k, v in rows.items()}
    out["config"] = {"mazes": args.mazes, "unsolvable": args.unsolvable, "size": args.size, "grid": args.grid,
                     "seed": args.seed, "wall_time_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps(out))
        return 0
    keys = list(out["state"])
    print(f"{'':>20} {'state':>10} {'camera':>10}")
    for k in keys:
        f = lambda v: "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))  # noqa: E731
        print(f"{k:>20} {f(out['state'][k]):>10} {f(out['camera'][k]):>10}")
    print(out["config"])
    for a, b, maze in zip(rows["state"], rows["camera"], mazes):
        if a["solved"] != b["solved"] or b.get("vision_failure"):
            print(f"  differs on {maze.name}: state {a['solved']} in {a['moves']}, camera {b['solved']} in "
                  f"{b['moves']} ({b.get('vision_failure') or ''} {b.get('message', '')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
