"""Offline and online analysis time per 640x480 frame of the MuJoCo board (top camera, clean, by default).

Renders a few scenes, then times each stage warm (the online analysis runs once
per frame in a control loop): median over repeats, wall-clock and process CPU
time, with the machine's load average printed alongside (on a shared machine
wall-clock figures move with other people's work; CPU time moves less).

Run:  MUJOCO_GL=egl python scripts/vision_timing.py [--scenes 8] [--repeats 200] [--camera eye --conditions real]

Scenes the pipeline refuses are left out of the timing (and counted).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from robomaze.maze.camera_scenes import MujocoScenes  # noqa: E402
from robomaze.maze import generate  # noqa: E402
from robomaze.vision import VisionError, VisionPipeline  # noqa: E402


def timed(fn, repeats):
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--grid", type=int, default=32)
    ap.add_argument("--camera", default="top")
    ap.add_argument("--conditions", default="clean")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    src = MujocoScenes(camera=args.camera, conditions=args.conditions)
    jitter = 5.0 if args.conditions == "clean" else None
    scenes = [src.render(generate(16, seed=i), rng, jitter_deg=jitter, hide_marker=False) for i in range(args.scenes)]
    load0 = os.getloadavg()[0]
    rows = []
    refused = 0
    for sc in scenes:
        pipe = VisionPipeline(args.grid, layout=sc.layout, camera=sc.camera)
        try:
            pipe.analyse_offline(sc.offline)
            pipe.analyse_online(sc.online)
        except VisionError:
            refused += 1
            continue
        off = timed(lambda: pipe.analyse_offline(sc.offline), max(5, args.repeats // 20))
        on = timed(lambda: pipe.analyse_online(sc.online), args.repeats)
        rows.append((*off, *on))
    r = np.array(rows)
    print(f"{'stage':>8} {'wall ms':>9} {'cpu ms':>8}   (median per scene, mean of {len(scenes)} scenes)")
    print(f"{'offline':>8} {r[:, 0].mean():9.2f} {r[:, 1].mean():8.2f}")
    print(f"{'online':>8} {r[:, 2].mean():9.2f} {r[:, 3].mean():8.2f}   worst scene {r[:, 2].max():.2f} ms")
    print(f"{args.camera} camera, {args.conditions} conditions, {refused} of {len(scenes)} scenes refused (not timed)")
    print(f"grid {args.grid}, 640x480, {os.cpu_count()} CPUs, load average {load0:.2f} -> {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
