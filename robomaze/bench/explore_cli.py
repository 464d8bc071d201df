"""`robomaze explore`: one exploration episode of an explorer, on a drawn map or a map file."""

from __future__ import annotations

import json
import math


def add_parser(sub) -> None:
    p = sub.add_parser("explore", help="one exploration episode of an explorer on a drawn map or a map file")
    p.add_argument("--agent", default="nearest-frontier",
                   choices=("nearest-frontier", "information-gain", "cost-utility", "random-frontier", "frontier-tour"))
    p.add_argument("--kind", default="cave", help="map kind when no --map: cave, rooms, office, open")
    p.add_argument("--map", default=None, metavar="FILE", help="a PNG (dark = wall) or a text map (# wall, . free)")
    p.add_argument("--map-scale", type=int, default=1, help="cells per map character or pixel")
    p.add_argument("--cell-size", type=float, default=0.2)
    p.add_argument("--beams", type=int, default=10)
    p.add_argument("--z-max", type=float, default=5.0)
    p.add_argument("--p-sat", type=float, default=0.05)
    p.add_argument("--start", default=None, metavar="ROW,COL")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--map-seed", type=int, default=None)
    p.add_argument("--json", action="store_true")


def explore(args) -> int:
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import EXPLORERS, RandomFrontier, run_episode

    start = None
    if args.start is not None:
        try:
            start = tuple(int(v) for v in args.start.split(","))
        except ValueError:
            raise ValueError(f"--start must be ROW,COL, got {args.start!r}") from None
        if len(start) != 2:
            raise ValueError(f"--start must be ROW,COL, got {args.start!r}")
    env = gym.make("robomaze/Explore-v0", map_kind=args.kind, map=args.map, map_scale=args.map_scale,
                   cell_size=args.cell_size, beams=args.beams, z_max=args.z_max, p_sat=args.p_sat, start=start)
    if args.agent == "frontier-tour":
        from robomaze.agents.explore_tour import FrontierTour as cls
    else:
        cls = EXPLORERS[args.agent]
    policy = cls(seed=args.seed) if cls is RandomFrontier else cls()
    row = run_episode(policy, env, seed=args.seed,
                      map_seed=args.map_seed if args.map_seed is not None else 1_000_000)
    row = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
    if args.json:
        print(json.dumps(row))
    else:
        for k, v in row.items():
            print(f"{k:>24}: {v}")
    return 0
