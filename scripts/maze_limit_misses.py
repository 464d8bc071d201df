"""Why value iteration misses grid mazes: the optimum's exact chance of finishing within the step limit.

Replays ``robomaze eval --world grid --mazes N --seed 0`` maze by maze (same seeds,
same agent, same episodes) and prints, beside each miss, the exact probability
that the optimal policy finishes within the maze's step limit and that of the
best time-aware policy (finite-horizon DP), and their expected misses summed.
``--old-generator`` restores the generator's previous bar (reliability 0.95,
hard >= 8 over one batch of 8 goals), which draws the same mazes as before it
changed; this is how the 5 misses of the old 500-maze check were explained
(robomaze/maze/generate.py).

    python scripts/maze_limit_misses.py --mazes 500 --old-generator
"""

from __future__ import annotations

import argparse
import importlib
import time

import gymnasium as gym
import numpy as np

import robomaze  # noqa: F401  (registers the envs)
from robomaze.agents.maze import _make_policy_fn, run_episode
from robomaze.maze.tilt import expected_moves_model, finish_probability, greedy_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", type=int, default=500)
    ap.add_argument("--old-generator", action="store_true")
    args = ap.parse_args()
    if args.old_generator:
        gen = importlib.import_module("robomaze.maze.generate")
        gen._RELIABLE, gen._HARD_BATCHES, gen.MIN_MOVES = 0.95, 1, {"easy": 4, "medium": 6, "hard": 8}
    env = gym.make("robomaze/TiltMaze-v0", size=16, kind="perfect", difficulty="hard")
    t0 = time.perf_counter()
    rows = []
    for i in range(args.mazes):  # evaluate()'s maze seeds for --seed 0
        env.reset(seed=i, options={"unsolvable": False})
        inner = env.unwrapped
        model, limit = inner.tabular_model(), inner.max_steps
        s0 = model.state(inner.maze.start)
        value = expected_moves_model(model)
        p_opt = float(finish_probability(model, greedy_policy(model, value), limit)[limit, s0])
        f = model.terminal.astype(float)
        for _ in range(limit):
            f = np.where(model.terminal, 1.0, (model.prob * f[model.succ]).sum(axis=2).max(axis=1))
        row = run_episode(env, _make_policy_fn(env, "value-iteration", budget=None, seed=i), seed=i,
                          options={"unsolvable": False})
        rows.append((i, float(value[s0]), limit, p_opt, float(f[s0]), row["solved"], row["moves"]))
    solved = [r for r in rows if r[5]]
    print(f"{args.mazes} mazes: solved {len(solved)}; expected misses of the optimum "
          f"{sum(1 - r[3] for r in rows):.2f}, of the best time-aware policy {sum(1 - r[4] for r in rows):.2f}; "
          f"moves / optimum over the solved {np.mean([r[6] / r[1] for r in solved]):.3f}; "
          f"{time.perf_counter() - t0:.0f} s")
    for i, opt, limit, p_opt, p_max, ok, moves in rows:
        if not ok:
            print(f"miss: maze {i}, optimum {opt:.2f} tilts, limit {limit}, P(optimum in time) {p_opt:.4f}, "
                  f"P(best time-aware) {p_max:.4f}")


if __name__ == "__main__":
    main()
