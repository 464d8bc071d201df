"""The vision pipeline's track mode against the simulator: RMS ball-position error while the board tilts.

A `BallMazeWorld` board (the physics world of BallMaze-v0) is tilted to a new
random diagonal (or axis) target every ``--hold`` seconds (up to the world's
6 degree macro tilt, servoed as in the env), the ball rolls, and every
1/``--fps`` simulated seconds a 640x480 frame is rendered from the chosen
camera, given Gaussian sensor noise of ``--noise`` grey levels and read by

* ``tracker``: `robomaze.vision.track.BallTracker` (markers looked for where they
  were, the ball in a window around the Kalman prediction, predictions kept
  and flagged when a frame shows no ball);
* ``per-frame``: `VisionPipeline.analyse_online` on each frame alone (the
  peer: no memory), same frames.

Both are compared with the simulator's ball centre (board frame, metres).
Printed side by side: frames, share measured, RMS and max error in mm over
the frames each reports a position for, milliseconds per frame (wall and CPU).
Frames are rendered without motion blur (the evaluation's scenes have it).

    MUJOCO_GL=egl python scripts/bench_vision_track.py [--camera top|eye] [--seconds 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from robomaze.maze import generate  # noqa: E402
from robomaze.maze.physics import BallMazeWorld  # noqa: E402
from robomaze.vision import VisionError, VisionPipeline  # noqa: E402
from robomaze.vision.geometry import BoardLayout, CameraModel  # noqa: E402
from robomaze.vision.track import BallTracker  # noqa: E402

W, H = 640, 480


def to_board_m(pipe: VisionPipeline, pos) -> np.ndarray:
    x0, y0, x1, y1 = pipe.layout.maze_rect
    n = pipe.grid_size
    # Layout frame: y south; the simulator's board frame: y north.
    return np.array([x0 + pos[1] / n * (x1 - x0), -(y0 + pos[0] / n * (y1 - y0))])


def run(args) -> dict:
    rng = np.random.default_rng(args.seed)
    maze = generate(args.size, seed=args.seed)
    world = BallMazeWorld(maze)
    m = world.model
    ball = m.geom("ball").id
    m.geom_rgba[ball, 3] = 0.0
    empty = world.render(args.camera, W, H)
    m.geom_rgba[ball, 3] = 1.0
    fovy = float(m.cam_fovy[m.camera(args.camera).id])
    layout, cam = BoardLayout.from_board_geometry(world.geo), CameraModel.from_fovy(fovy, W, H)

    def noisy(f):
        return np.clip(f + rng.normal(0, args.noise, f.shape), 0, 255).astype(np.uint8) if args.noise > 0 else f

    pipe = VisionPipeline(args.grid, layout=layout, camera=cam)
    pipe.analyse_offline(noisy(empty))
    plain = VisionPipeline(args.grid, layout=layout, camera=cam)
    plain.analyse_offline(noisy(empty))
    tracker = BallTracker(pipe, fps=args.fps)
    steps_per_frame = max(1, int(round(1.0 / (args.fps * m.opt.timestep))))
    frame_dt = steps_per_frame * m.opt.timestep
    hold_frames = max(1, int(round(args.hold / frame_dt)))
    n_frames = int(round(args.seconds / frame_dt))
    dirs = [(-1, 1), (-1, -1), (1, -1), (1, 1), (-1, 0), (0, 1), (1, 0), (0, -1)]
    err = {"tracker": [], "per-frame": []}
    measured = {"tracker": 0, "per-frame": 0}
    ms = {"tracker": [], "per-frame": []}
    cpu = {"tracker": [], "per-frame": []}
    failures: dict = {}
    speeds = []
    for i in range(n_frames):
        if i % hold_frames == 0:
            world.set_tilt_target(*world.tilt_for(dirs[int(rng.integers(len(dirs)))]))
        world.step(steps_per_frame)
        frame = noisy(world.render(args.camera, W, H))
        truth = world.ball_xy
        speeds.append(float(np.hypot(*world.ball_vel)))
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            r = tracker.update(frame)
        except VisionError as exc:
            failures[f"tracker:{exc.reason}"] = failures.get(f"tracker:{exc.reason}", 0) + 1
            tracker = BallTracker(pipe, fps=args.fps)  # start over on the next frame
        else:
            err["tracker"].append(float(np.hypot(*(to_board_m(pipe, r.position) - truth))))
            measured["tracker"] += int(r.measured)
        ms["tracker"].append(1e3 * (time.perf_counter() - t0))
        cpu["tracker"].append(1e3 * (time.process_time() - c0))
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            now = plain.analyse_online(frame)
        except VisionError as exc:
            failures[f"per-frame:{exc.reason}"] = failures.get(f"per-frame:{exc.reason}", 0) + 1
        else:
            err["per-frame"].append(float(np.hypot(*(to_board_m(plain, now.ball_position) - truth))))
            measured["per-frame"] += 1
        ms["per-frame"].append(1e3 * (time.perf_counter() - t0))
        cpu["per-frame"].append(1e3 * (time.process_time() - c0))
    world.close()
    out = {"camera": args.camera, "size": args.size, "grid": args.grid, "fps": round(1.0 / frame_dt, 2),
           "simulated_s": round(n_frames * frame_dt, 2), "frames": n_frames, "noise_sigma": args.noise,
           "ball_speed_mean_m_s": round(float(np.mean(speeds)), 4),
           "ball_speed_max_m_s": round(float(np.max(speeds)), 4), "failures": failures,
           "load_average": round(os.getloadavg()[0], 2)}
    for k in err:
        e = np.array(err[k])
        out[k] = {"reported_rate": round(len(e) / n_frames, 4), "measured_rate": round(measured[k] / n_frames, 4),
                  "rms_mm": round(1e3 * float(np.sqrt(np.mean(e ** 2))), 3) if len(e) else None,
                  "max_mm": round(1e3 * float(e.max()), 3) if len(e) else None,
                  "ms_median": round(float(np.median(ms[k])), 3), "cpu_ms_median": round(float(np.median(cpu[k])), 3)}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--camera", choices=("top", "eye"), default="top")
    p.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (default 10)")
    p.add_argument("--fps", type=float, default=30.0, help="camera frames per simulated second (default 30)")
    p.add_argument("--hold", type=float, default=1.0, help="seconds between new tilt targets (default 1)")
    p.add_argument("--noise", type=float, default=4.0, help="sensor noise sigma, grey levels (default 4)")
    p.add_argument("--size", type=int, default=16)
    p.add_argument("--grid", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.fps <= 0 or args.hold <= 0 or args.noise < 0:
        print("error: --seconds, --fps and --hold must be > 0 and --noise >= 0", file=sys.stderr)
        return 2
    out = run(args)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{out['camera']} camera, {out['size']}x{out['size']} maze read at {out['grid']}, {out['frames']} frames "
          f"at {out['fps']} fps ({out['simulated_s']} simulated s), noise sigma {out['noise_sigma']}, ball speed "
          f"mean {out['ball_speed_mean_m_s']} max {out['ball_speed_max_m_s']} m/s, load {out['load_average']}")
    print(f"{'':>12} {'reported':>9} {'measured':>9} {'RMS mm':>8} {'max mm':>8} {'ms/frame':>9} {'CPU ms':>7}")
    for k in ("tracker", "per-frame"):
        r = out[k]
        print(f"{k:>12} {r['reported_rate']:>9} {r['measured_rate']:>9} {r['rms_mm']!s:>8} {r['max_mm']!s:>8} "
              f"{r['ms_median']:>9} {r['cpu_ms_median']:>7}")
    if out["failures"]:
        print("failures:", out["failures"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
