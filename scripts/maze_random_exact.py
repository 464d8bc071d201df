"""The random agent's exact solve probability on generated mazes (grid world), no sampling.

The random agent of `robomaze.agents.maze` draws actions 1..n-1 uniformly; its
probability of capturing the ball within the maze's step limit is a finite-horizon
recursion on the tilt MDP. Prints the mean over ``--mazes`` mazes (seeds
``--seed`` .. ``--seed + mazes - 1``) per size.

    python scripts/maze_random_exact.py --mazes 30 --sizes 16 32 --difficulty hard
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from robomaze.maze import generate, optimal_moves, step_limit, tilt_model


def random_solve_probability(maze) -> float:
    model = tilt_model(maze)
    limit = step_limit(optimal_moves(maze), maze)
    f = model.terminal.astype(float)
    for _ in range(limit):
        f = np.where(model.terminal, 1.0, (model.prob[:, 1:] * f[model.succ[:, 1:]]).sum(axis=2).mean(axis=1))
    return float(f[model.state(maze.start)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", type=int, default=30)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32])
    ap.add_argument("--difficulty", default="hard")
    ap.add_argument("--seed", type=int, default=10_000)
    args = ap.parse_args()
    for size in args.sizes:
        t0 = time.perf_counter()
        mazes = [generate(size, seed=args.seed + i, difficulty=args.difficulty) for i in range(args.mazes)]
        ps = [random_solve_probability(m) for m in mazes]
        opts = [optimal_moves(m) for m in mazes]
        print(f"{size}x{size} {args.difficulty}: random agent solves {np.mean(ps):.3f} (max {np.max(ps):.3f}) "
              f"of {args.mazes} mazes; optimal_moves mean {np.mean(opts):.2f}; "
              f"{(time.perf_counter() - t0) / args.mazes:.2f} s / maze", flush=True)


if __name__ == "__main__":
    main()
