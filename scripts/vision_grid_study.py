"""Grid-size study (the thesis's figure 9 argument): 16 vs 32 vs 50 cells.

The thesis chose a 32 x 32 grid: 16 x 16 "loses the ball's position and opens
false paths", 50 x 50 makes learning too slow. This script renders scenes of the
MuJoCo board (32 x 32 mazes: the shipped 32 layouts plus generated ones; so 16 and 50
do not divide the maze's own cells, as on the thesis's real board), reads each with grids of 16, 32 and 50, and prints, per grid:

* cell accuracy against the maze resampled to that grid, exact-grid rate;
* connectivity preserved: the extracted maze is 4-connected start-to-goal iff
  the true maze is; tilt-solvable preserved likewise (the tilt MDP);
* wall area read open: true-wall area inside cells read as free (cells per
  scene; at 50 much of it is the misalignment of 32 maze cells on 50 grid cells);
* ball cell: accuracy, and the ball's position loss (distance from the ball's
  centre to its cell's centre, in ball radii) and the number of cells its disc
  overlaps (ambiguity: which one is "the" cell);
* value iteration time (and sweeps) on the extracted maze's tilt MDP, median;
* failures by reason: with 16 cells a pad often falls in a cell the majority
  vote makes a wall, and the pipeline refuses rather than move it.

Run:  MUJOCO_GL=egl python scripts/vision_grid_study.py --scenes 24 [--markdown]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from robomaze.agents.tabular import value_iteration  # noqa: E402
from robomaze.bench.vision_score import truth_cell  # noqa: E402
from robomaze.maze.camera_scenes import MujocoScenes  # noqa: E402
from robomaze.maze import Maze, generate, load_layouts, solvable, tilt_model  # noqa: E402
from robomaze.vision import VisionError, VisionPipeline  # noqa: E402

GRIDS = (16, 32, 50)
LAYOUT_DIR = os.path.join(os.path.dirname(__file__), "..", "robomaze", "assets", "layouts")


def disc_cells(centre, radius, n, size):
    """Grid cells (at n) that a disc (maze-cell units) overlaps, by 16x16 supersampling of its box."""
    s = n / size
    r, c = centre[0] * s, centre[1] * s
    rad = radius * s
    yy, xx = np.mgrid[-1:1:33j, -1:1:33j]
    inside = yy ** 2 + xx ** 2 <= 1
    cells = {(int(np.floor(r + rad * y)), int(np.floor(c + rad * x))) for y, x in zip(yy[inside], xx[inside])}
    return len(cells)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    shipped = [m for m in load_layouts(LAYOUT_DIR) if m.shape == (32, 32)]
    kinds = ("perfect", "rooms", "braided")
    mazes: list[Maze] = list(shipped)
    i = 0
    while len(mazes) < args.scenes:
        mazes.append(generate(32, kind=kinds[i % 3], seed=args.seed * 1000 + i))
        i += 1
    mazes = mazes[: args.scenes]
    rng = np.random.default_rng(args.seed)
    source = MujocoScenes(camera="top", conditions="clean")
    stats = {n: {"acc": [], "exact": [], "conn": [], "tilt": [], "false_open": [], "ball": [], "loss": [],
                 "cover": [], "vi_ms": [], "vi_iters": [], "fail": {}} for n in GRIDS}
    t0 = time.perf_counter()
    for maze in mazes:
        sc = source.render(maze, rng, jitter_deg=5.0, hide_marker=False)
        radius = sc.layout.ball_radius / ((sc.layout.maze_rect[2] - sc.layout.maze_rect[0]) / maze.shape[1])
        truth_solv = solvable(maze)
        for n in GRIDS:
            st = stats[n]
            pipe = VisionPipeline(n, layout=sc.layout, camera=sc.camera)
            try:
                res = pipe.analyse_offline(sc.offline)
                now = pipe.analyse_online(sc.online)
                seen = res.maze
            except VisionError as exc:
                st["fail"][exc.reason] = st["fail"].get(exc.reason, 0) + 1
                continue
            truth = maze.rasterize(n)
            st["acc"].append(float((res.grid == truth).mean()))
            st["exact"].append(bool((res.grid == truth).all()))
            st["conn"].append(seen.connected == maze.connected)
            st["tilt"].append(solvable(seen) == truth_solv)
            # true wall area read as open, in grid cells: resample the truth finely
            fine = maze.rasterize(n * 4) if n * 4 <= 400 else maze.rasterize(400)
            k = fine.shape[0] // n
            wall_frac = fine[: n * k, : n * k].reshape(n, k, n, k).mean(axis=(1, 3))
            st["false_open"].append(float((wall_frac * ~res.grid).sum()))
            tb = truth_cell(sc.ball_grid, maze.shape, n)
            st["ball"].append(now.ball_cell == tb)
            centre = ((tb[0] + 0.5) * maze.shape[0] / n, (tb[1] + 0.5) * maze.shape[1] / n)
            st["loss"].append(float(np.hypot(centre[0] - sc.ball_grid[0], centre[1] - sc.ball_grid[1]) / radius))
            st["cover"].append(disc_cells(sc.ball_grid, radius, n, maze.shape[0]))
            model = tilt_model(seen)
            t1 = time.perf_counter()
            pol = value_iteration(model)
            st["vi_ms"].append(1e3 * (time.perf_counter() - t1))
            st["vi_iters"].append(pol.info["iterations"])
    wall = time.perf_counter() - t0
    head = ("grid", "cell acc", "exact", "connectivity kept", "tilt-solvable kept", "wall area read open (cells)",
            "ball cell", "ball pos. loss (radii)", "cells under ball", "value iteration ms (iterations)", "failures")
    rows = []
    for n in GRIDS:
        st = stats[n]
        m = lambda k: float(np.mean(st[k])) if st[k] else float("nan")  # noqa: E731
        rows.append((f"{n}x{n}", f"{100 * m('acc'):.2f} %", f"{100 * m('exact'):.0f} %", f"{100 * m('conn'):.0f} %",
                     f"{100 * m('tilt'):.0f} %", f"{m('false_open'):.1f}", f"{100 * m('ball'):.1f} %",
                     f"{m('loss'):.2f}", f"{m('cover'):.2f}",
                     f"{np.median(st['vi_ms']):.1f} ({int(np.median(st['vi_iters']))})",
                     ", ".join(f"{k} {v}" for k, v in sorted(st["fail"].items())) or "0"))
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        for r in [head, *rows]:
            print("  ".join(f"{v:>12}" for v in r))
    print(f"\n{len(mazes)} scenes of 32x32 mazes ({len(shipped)} shipped layouts), MuJoCo top camera 640x480, "
          f"jitter 5 deg, seed {args.seed}; {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
