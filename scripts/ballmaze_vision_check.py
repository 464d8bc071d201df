"""BallMaze-v0 with ``obs_mode="vision"``: how far the ball the camera reads is from the simulator's.

Runs ``--episodes`` episodes of ``--steps`` continuous-control steps (a new
random tilt-rate action every 10 steps, 20 Hz, the env's default dt of 0.05 s)
and compares the observation's ``ball_xy`` (read from 640x480 frames of
``--camera`` by `robomaze.vision.track.BallTracker`) with ``info["ball_xy"]``
(the simulator's). Prints one JSON line: RMS and max error in mm, the share of
frames that showed the ball, vision failures, the ball's mean speed.

    MUJOCO_GL=egl python scripts/ballmaze_vision_check.py [--episodes 3] [--steps 200] [--camera top]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import robomaze  # noqa: E402,F401


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--camera", default="top", choices=("top", "eye"))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.episodes < 1 or args.steps < 1:
        print("error: --episodes and --steps must be >= 1", file=sys.stderr)
        return 2
    env = gym.make("robomaze/BallMaze-v0", action_mode="continuous", obs_mode="vision", camera=args.camera)
    rng = np.random.default_rng(args.seed)
    errors, measured, speeds, failures = [], [], [], []
    t0, c0 = time.perf_counter(), time.process_time()
    steps = 0
    for ep in range(args.episodes):
        env.reset(seed=args.seed + ep)
        prev = None
        for k in range(args.steps):
            if k % 10 == 0:
                action = rng.uniform(-1, 1, 2).astype(np.float32)
            obs, _, term, trunc, info = env.step(action)
            steps += 1
            errors.append(float(np.hypot(*(obs["ball_xy"] - info["ball_xy"]))))
            measured.append(bool(info["vision_measured"]))
            if prev is not None:
                speeds.append(float(np.hypot(*(info["ball_xy"] - prev))) / env.unwrapped.dt)
            prev = np.array(info["ball_xy"])
            if info.get("vision_failure"):
                failures.append(info["vision_failure"])
            if term or trunc:
                break
    env.close()
    e = np.array(errors)
    print(json.dumps({"camera": args.camera, "episodes": args.episodes, "frames": len(e),
                      "fps_simulated": round(1.0 / env.unwrapped.dt, 1),
                      "rms_mm": round(1e3 * float(np.sqrt(np.mean(e ** 2))), 3), "max_mm": round(1e3 * float(e.max()), 3),
                      "measured_share": round(float(np.mean(measured)), 4), "vision_failures": failures,
                      "ball_speed_mean_m_s": round(float(np.mean(speeds)), 3) if speeds else None,
                      "cpu_ms_per_step": round(1e3 * (time.process_time() - c0) / steps, 1),
                      "load_average": round(os.getloadavg()[0], 2)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
