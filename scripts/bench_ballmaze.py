"""Speed and fidelity of robomaze/BallMaze-v0, side by side with gymnasium-robotics PointMaze.

Prints, in one run:

* simulated seconds per wall-clock second and env steps/s of BallMaze-v0 (state
  observations, continuous actions, random actions, a 32 x 32 maze) and of
  gymnasium-robotics ``PointMaze_Large-v3`` (needs ``pip install gymnasium-robotics``;
  skipped with a note when missing), with the number of steps whose ball centre
  lay in a wall cell or off the board;
* the raw ``mj_step`` rate of the same maze model and the env's overhead above it;
* camera frames per second at 128 x 128 and 640 x 480 (both cameras, shadows off);
* the MDP/physics agreement: over ``--agreement-mazes`` generated mazes, the
  fraction of macro tilts (every free cell x every diagonal tilt, ball at rest on
  the cell centre, no actuation noise) whose physical rest cell is the one the
  tilt MDP (`robomaze.maze.tilt`) predicts.

    MUJOCO_GL=egl python scripts/bench_ballmaze.py [--seconds 5] [--size 32] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import robomaze  # noqa: E402,F401  (registers the envs)
from robomaze.maze import generate  # noqa: E402
from robomaze.maze.board import merge_rectangles  # noqa: E402
from robomaze.maze.physics import BallMazeWorld  # noqa: E402
from robomaze.maze.sampled import agreement  # noqa: E402


def _random_run(env, seconds: float, dt: float, check=None) -> dict:
    env.action_space.seed(0)
    env.reset(seed=0)
    n = bad = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        n += 1
        if check is not None and check():
            bad += 1
        if term or trunc:
            env.reset()
    wall = time.perf_counter() - t0
    return {"env_steps_per_s": n / wall, "sim_s_per_wall_s": n * dt / wall, "steps": n, "dt": dt,
            "ball_in_wall_steps": bad if check is not None else None}


def bench_ballmaze(size: int, seconds: float) -> dict:
    maze = generate(size, kind="perfect", seed=0)
    env = gym.make("robomaze/BallMaze-v0", layout=maze, action_mode="continuous", obs_mode="state",
                   max_steps=10**9)
    inner = env.unwrapped
    out = _random_run(env, seconds, inner.dt, check=lambda: inner.world.ball_in_wall())
    w = inner.world
    out.update(walls=int(maze.walls.sum()), wall_boxes=len(merge_rectangles(maze.walls)), ngeom=int(w.model.ngeom),
               timestep=float(w.model.opt.timestep), frame_skip=inner.frame_skip)
    # Raw mj_step on the same model under the same kind of schedule (random
    # tilt rates integrated into servo targets), with the Python loop kept bare.
    world = BallMazeWorld(maze)
    rng = np.random.default_rng(0)
    lim, rate = world.tilt_limit, inner.max_tilt_rate * inner.dt
    rates = rng.uniform(-1.0, 1.0, (4096, 2)) * rate
    ctrl = world.data.ctrl
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for k in range(256):
            r = rates[(n // inner.frame_skip + k) % 4096]
            ctrl[0] = min(lim, max(-lim, ctrl[0] + r[0]))
            ctrl[1] = min(lim, max(-lim, ctrl[1] + r[1]))
            mujoco.mj_step(world.model, world.data, nstep=inner.frame_skip)
        n += 256 * inner.frame_skip
    raw = n / (time.perf_counter() - t0)
    out["raw_mj_steps_per_s"] = raw
    out["raw_sim_s_per_wall_s"] = raw * world.model.opt.timestep
    physics_share = (out["env_steps_per_s"] * inner.frame_skip) / raw
    out["env_overhead_fraction"] = 1.0 - physics_share
    env.close()
    return out


def bench_pointmaze(seconds: float) -> dict | None:
    try:
        import gymnasium_robotics
    except ImportError:
        return None
    gym.register_envs(gymnasium_robotics)
    env = gym.make("PointMaze_Large-v3", continuing_task=True, max_episode_steps=10**9)
    pe = env.unwrapped.point_env
    dt = float(pe.model.opt.timestep) * int(pe.frame_skip)
    out = _random_run(env, seconds, dt)
    maze_map = np.array(env.unwrapped.maze.maze_map)
    out.update(walls=int((maze_map == 1).sum()), ngeom=int(pe.model.ngeom), timestep=float(pe.model.opt.timestep),
               frame_skip=int(pe.frame_skip))
    env.close()
    return out


def bench_camera(size: int, frames: int = 30) -> dict:
    world = BallMazeWorld(generate(size, seed=0))
    out = {}
    for cam in ("top", "eye"):
        for w, h in ((128, 128), (640, 480)):
            world.render(cam, w, h)  # context creation is not a frame
            t0 = time.perf_counter()
            for _ in range(frames):
                world.step(10)
                world.render(cam, w, h)
            out[f"{cam}_{w}x{h}_fps"] = frames / (time.perf_counter() - t0)
    world.close()
    return out


def bench_agreement(mazes: int, size: int) -> dict:
    n = agree = 0
    for seed in range(mazes):
        res = agreement(BallMazeWorld(generate(size, seed=seed), diagonal_ratio=0.8))
        n += res["n"]
        agree += res["agree"]
    return {"mazes": mazes, "size": size, "macro_tilts": n, "agree": agree, "fraction": agree / n if n else None}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="wall seconds per throughput measurement")
    p.add_argument("--size", type=int, default=32, help="maze size of the BallMaze throughput run")
    p.add_argument("--agreement-mazes", type=int, default=3)
    p.add_argument("--agreement-size", type=int, default=16)
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = p.parse_args()
    ours = bench_ballmaze(args.size, args.seconds)
    peer = bench_pointmaze(args.seconds)
    cams = bench_camera(args.size)
    agr = bench_agreement(args.agreement_mazes, args.agreement_size) if args.agreement_mazes > 0 else None

    print(f"{'':34}{'BallMaze-v0 ' + str(args.size) + 'x' + str(args.size):>22}{'PointMaze_Large-v3':>22}")
    rows = [("sim s / wall s", "sim_s_per_wall_s", "{:.1f}"), ("env steps / s", "env_steps_per_s", "{:.0f}"),
            ("env dt (s)", "dt", "{:.3f}"), ("physics timestep (s)", "timestep", "{:.3f}"),
            ("wall cells", "walls", "{}"), ("geoms", "ngeom", "{}"), ("ball-in-wall steps", "ball_in_wall_steps", "{}")]
    for label, key, fmt in rows:
        a = fmt.format(ours[key]) if ours.get(key) is not None else "-"
        b = fmt.format(peer[key]) if peer and peer.get(key) is not None else ("not installed" if peer is None
                                                                              else "-")
        print(f"{label:34}{a:>22}{b:>22}")
    if peer:
        print(f"{'speed ratio (sim s/s)':34}{ours['sim_s_per_wall_s'] / peer['sim_s_per_wall_s']:>21.2f}x")
    print(f"wall boxes after merging: {ours['wall_boxes']} for {ours['walls']} wall cells")
    print(f"raw mj_step: {ours['raw_mj_steps_per_s']:.0f} steps/s ({ours['raw_sim_s_per_wall_s']:.1f} sim s/s); "
          f"env overhead above it: {100 * ours['env_overhead_fraction']:.1f} %")
    print("camera fps: " + ", ".join(f"{k[:-4]} {v:.0f}" for k, v in cams.items()))
    if agr:
        print(f"MDP/physics agreement: {agr['fraction']:.3f} of {agr['macro_tilts']} macro tilts "
              f"({agr['mazes']} mazes {agr['size']}x{agr['size']})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"ballmaze": ours, "pointmaze": peer, "camera": cams, "agreement": agr}, fh, indent=1)


if __name__ == "__main__":
    main()
