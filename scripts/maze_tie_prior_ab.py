"""The replanner's corner-tie prior on the BallMaze board, A/B on the same mazes.

``world``: the prior each world chooses (`robomaze.agents.maze.tie_prior_for`:
the one-look prior on a physical board, whose ties repeat); ``random-prior``:
the random prior for every tie split (the rule before, right for the grid
world's fresh draws). Same mazes, same seeds, same loop as ``robomaze eval``.

    MUJOCO_GL=egl python scripts/maze_tie_prior_ab.py --size 16 --mazes 50
"""

from __future__ import annotations

import argparse
import json

import robomaze  # noqa: F401  (registers the envs)
import robomaze.agents.maze as agents_maze


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--mazes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    world_rule = agents_maze.tie_prior_for
    per_arm = {}
    for arm, rule in (("world", world_rule), ("random-prior", lambda inner: None)):
        agents_maze.tie_prior_for = rule
        summary, rows = agents_maze.evaluate("robomaze/BallMaze-v0", "value-iteration", seed=args.seed,
                                             mazes=args.mazes, env_kwargs={"size": args.size})
        per_arm[arm] = rows
        print(json.dumps({"arm": arm, "size": args.size, "mazes": args.mazes, "seed": args.seed,
                          **{k: v for k, v in summary.items() if not isinstance(v, (list, dict))}}), flush=True)
    agents_maze.tie_prior_for = world_rule
    a, b = ([bool(r["solved"]) for r in per_arm[k]] for k in ("world", "random-prior"))
    print(json.dumps({"solved_by_world_only": sum(x and not y for x, y in zip(a, b)),
                      "solved_by_random_prior_only": sum(y and not x for x, y in zip(a, b))}))


if __name__ == "__main__":
    main()
