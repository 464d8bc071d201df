"""MDP/physics agreement on the iCub's board, and candidate corner rules scored on the same tilts.

Runs random macro tilts (80 % diagonals, 20 % axis tilts) along episodes on the
nominal iCub board (no per-episode variation: this measures the rule, not the
noise), records where physics left the ball, and scores the tilt MDP's `roll`
and a few variants of its diagonal rule on those very transitions:

* ``R0``: `robomaze.maze.tilt.roll` as it is;
* ``R1``: momentum on both axes (a ball sliding along an axis keeps going while it can);
* ``R4``: momentum on the dominant north-south axis only;
* ``R6``: momentum on the weaker east-west axis only.

    MUJOCO_GL=egl python scripts/icub_agreement.py --size 32 --mazes 3 --steps 70 --seed 5
    MUJOCO_GL=egl python scripts/icub_agreement.py --size 32 --diagonal-ratio 1.0 --tilt-deg 3

Prints one JSON object: agreement per rule for diagonal and axis tilts, and the
first tilt of each maze (the ball at rest on the start's centre).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from robomaze.maze import generate, roll
from robomaze.maze.tilt import AXIS_DIRECTIONS, DIAGONAL_DIRECTIONS
from robomaze.robot.scene import IcubBoardWorld


def roll_variant(maze, cell, direction, rule: str):
    """A variant of `roll`'s diagonal rule (axis tilts roll straight, as in `roll`)."""
    walls = maze.walls
    h, w = walls.shape
    dr, dc = direction

    def free(r, c):
        return 0 <= r < h and 0 <= c < w and not walls[r, c]

    r, c = cell
    if (r, c) == maze.goal:
        return (r, c)
    last = None
    for _ in range(4 * (h + w)):
        v = dr != 0 and free(r + dr, c)
        hz = dc != 0 and free(r, c + dc)
        if dr == 0 or dc == 0:
            if v:
                r += dr
            elif hz:
                c += dc
            else:
                break
        else:
            dg = free(r + dr, c + dc)
            keep_v = last == "v" and v and rule in ("R1", "R4")
            keep_h = last == "h" and hz and rule in ("R1", "R6")
            if keep_v:
                r += dr
            elif keep_h:
                c += dc
            elif v and hz and dg:
                r, c = r + dr, c + dc
                last = None if rule == "R1" else last
            elif v and hz:
                if last == "h":
                    c += dc
                else:
                    r += dr
                    last = "v"
            elif v:
                r += dr
                last = "v"
            elif hz:
                c += dc
                last = "h"
            else:
                break
        if (r, c) == maze.goal:
            return (r, c)
    return (r, c)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--mazes", type=int, default=3)
    ap.add_argument("--steps", type=int, default=70, help="macro tilts per maze")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--maze-seed", type=int, default=200)
    ap.add_argument("--diagonal-ratio", type=float, default=0.8)
    ap.add_argument("--tilt-deg", type=float, default=6.0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = []
    for m in range(args.mazes):
        maze = generate(args.size, seed=args.maze_seed + m)
        world = IcubBoardWorld(maze, diagonal_ratio=args.diagonal_ratio, tilt_deg=args.tilt_deg)
        first = True
        for _ in range(args.steps):
            cell = world.ball_cell
            diag = rng.random() < 0.8
            d = DIAGONAL_DIRECTIONS[rng.integers(4)] if diag else AXIS_DIRECTIONS[rng.integers(4)]
            res = world.macro_tilt(d)
            rows.append((maze, cell, d, res.rest_cell, diag, first))
            first = False
            if res.captured:
                world.reset()
                first = True
        world.close()
    out = {"size": args.size, "tilts": len(rows), "diagonal_ratio": args.diagonal_ratio, "tilt_deg": args.tilt_deg}
    for rule in ("R0", "R1", "R4", "R6"):
        def agree(sel):
            picked = [x for x in rows if sel(x)]
            if not picked:
                return None
            hits = sum((roll(x[0], x[1], x[2])[0] if rule == "R0" else roll_variant(x[0], x[1], x[2], rule)) == x[3]
                       for x in picked)
            return round(hits / len(picked), 4)
        out[rule] = {"all": agree(lambda x: True), "diagonal": agree(lambda x: x[4]),
                     "axis": agree(lambda x: not x[4]), "from_rest": agree(lambda x: x[5])}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
