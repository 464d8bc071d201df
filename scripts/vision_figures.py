"""The vision pipeline's figures 11-19 from a frame of the MuJoCo board (for envs/maze/vision.md).

Renders the board's top camera at 640x480 (a generated 16x16 maze, the ball at
a rest position, camera jitter and lighting drawn from the seed), saves the
frames, reads them with the pipeline (board layout + camera intrinsics) and
writes figures 11-19 next to them.

Run:  MUJOCO_GL=egl python scripts/vision_figures.py [--out envs/maze/vision] [--seed 3]
"""

from __future__ import annotations

import argparse
import os
import sys

import cv2
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from robomaze.bench.vision_cli import write_figures  # noqa: E402
from robomaze.maze.camera_scenes import MujocoScenes  # noqa: E402
from robomaze.maze import generate  # noqa: E402
from robomaze.vision import VisionPipeline  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "envs", "maze", "vision"))
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--grid", type=int, default=32)
    args = ap.parse_args()
    maze = generate(16, kind="perfect", seed=args.seed)
    # Noise-free frames keep the page's PNGs small; `robomaze vision-eval` adds sensor noise.
    sc = MujocoScenes(noise=(0.0, 0.0), camera="top", conditions="clean").render(maze, np.random.default_rng(args.seed), jitter_deg=5.0,
                                               hide_marker=False)
    os.makedirs(args.out, exist_ok=True)
    cv2.imwrite(os.path.join(args.out, "frame_online.png"), cv2.cvtColor(sc.online, cv2.COLOR_RGB2BGR))
    pipe = VisionPipeline(args.grid, layout=sc.layout, camera=sc.camera, keep_images=True)
    res = pipe.analyse_offline(sc.offline)
    now = pipe.analyse_online(sc.online)
    for path in write_figures(pipe, res, args.out, online=now):
        print("wrote", os.path.relpath(path))
    exact = bool((res.grid == maze.rasterize(args.grid)).all())
    print(f"grid exact: {exact}; ball cell {now.ball_cell} (Hough {'confirmed' if now.ball_confirmed else 'no'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
