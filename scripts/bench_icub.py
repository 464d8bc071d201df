"""Time per macro tilt, physics and render cost of the iCub holding the board,
side by side with the physics board on its two-axis mount (robomaze.maze.physics).

    MUJOCO_GL=egl python scripts/bench_icub.py [--mazes 3] [--size 16] [--json]
    MUJOCO_GL=egl python scripts/bench_icub.py --figures envs/maze/figures   # the page's pictures

Simulated seconds per tilt are the same for both worlds by design only if the
arm's motions take as long as the mount's servo moves; the figures show it.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from robomaze.maze import generate  # noqa: E402
from robomaze.maze.physics import BallMazeWorld  # noqa: E402
from robomaze.maze.tilt import ACTION_NAMES, DIAGONAL_DIRECTIONS  # noqa: E402
from robomaze.robot.scene import IcubBoardWorld  # noqa: E402


RATIO = 0.8  # the envs' default diagonal_ratio (IcubMaze-v0, BallMaze-v0)


def bench(make, mazes, seed, size, tilts):
    rows = {"build_s": [], "sim_s_per_tilt": [], "wall_s_per_tilt": [], "steps_per_s": [], "eye_ms": [],
            "scene_ms": []}
    rng = np.random.default_rng(seed)
    for i in range(mazes):
        maze = generate(size, seed=seed + i)
        t = time.perf_counter()
        w = make(maze)
        rows["build_s"].append(time.perf_counter() - t)
        t0, w0 = w.time, time.perf_counter()
        for _ in range(tilts):
            w.macro_tilt(DIAGONAL_DIRECTIONS[int(rng.integers(4))])
        wall, sim = time.perf_counter() - w0, w.time - t0
        rows["sim_s_per_tilt"].append(sim / tilts)
        rows["wall_s_per_tilt"].append(wall / tilts)
        rows["steps_per_s"].append(sim / w.model.opt.timestep / wall)
        for cam, key, size_px in (("eye", "eye_ms", (320, 240)), (None, "scene_ms", (480, 360))):
            name = cam or ("scene" if isinstance(w, IcubBoardWorld) else "top")
            w.render(name, *size_px)
            t = time.perf_counter()
            for _ in range(5):
                w.render(name, *size_px)
            rows[key].append(1e3 * (time.perf_counter() - t) / 5)
        w.close()
    return {k: float(np.mean(v)) for k, v in rows.items()}


def figures(out_dir: str, seed: int = 6) -> list[str]:
    """The iCub page's pictures: scene and eye view (with the vision overlay and the
    policy's arrows), and the joint trajectories of the four tilts."""
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robomaze.agents.maze import plan
    from robomaze.envs.icub_maze import IcubMazeEnv
    from robomaze.robot.model import ARM_JOINTS

    os.makedirs(out_dir, exist_ok=True)
    env = IcubMazeEnv(layout=generate(16, seed=seed), render_mode="rgb_array", render_width=480, render_height=360)
    env.reset(seed=seed)
    policy = plan(env.tabular_model(), env.vision_maze, "value-iteration", budget=None, seed=seed)
    env.show_policy(policy.actions)
    paths = [os.path.join(out_dir, "icub_scene_and_eye.png")]
    imageio.imwrite(paths[0], env.render())
    ctl = env.world.controller
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2), sharey=True)
    for ax, d in zip(axes, DIAGONAL_DIRECTIONS):
        out, back = ctl.tilt_trajectory(d), ctl.level_trajectory(d)
        ts, qo = out.sample(101)
        _, qb = back.sample(101)
        t = np.concatenate([ts, ts + out.duration + 0.5])
        q = np.vstack([qo, qb])
        for j, name in enumerate(ARM_JOINTS):
            ax.plot(t, np.degrees(q[:, j] - ctl.q_level[j]), label=name[2:])
        ax.set_title(f"{ACTION_NAMES[1 + DIAGONAL_DIRECTIONS.index(d)]}: tilt, hold 0.5 s, level")
        ax.set_xlabel("s")
    axes[0].set_ylabel("joint angle - level pose [deg]")
    axes[-1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "icub_tilt_trajectories.png"))
    fig.savefig(paths[-1], dpi=90)
    env.close()
    return paths


def loop_study(mazes: int, seed: int) -> dict:
    """The thesis loop on ``mazes`` generated mazes (the eval protocol's seeds), three ways:
    acting on the vision's ball cell; the same, answering an unreadable frame
    (``vision_ok == 0``) with the thesis's action 0 (a random tilt) instead of
    re-using the stale reading; and acting on the true cell (vision bypassed)."""
    from robomaze.agents.maze import plan
    from robomaze.envs.icub_maze import IcubMazeEnv

    env = IcubMazeEnv()
    out = {}
    for mode in ("vision", "vision+random-on-failure", "true-cell"):
        solved, moves, ratio, failures, t0 = 0, [], [], 0, time.perf_counter()
        for i in range(mazes):
            maze_seed = seed * 100_003 + i  # robomaze.agents.maze.evaluate's seeds
            obs, info = env.reset(seed=maze_seed)
            if not env.solvable:
                failures += info["vision_failures"]
                continue
            policy = plan(env.tabular_model(), env.vision_maze, "value-iteration", budget=None, seed=maze_seed)
            term = trunc = False
            n = 0
            while not (term or trunc):
                if mode == "true-cell":
                    a = policy(info["ball_cell"])
                elif mode == "vision+random-on-failure" and not obs["vision_ok"]:
                    a = 0
                else:
                    a = policy.act(obs)
                obs, _, term, trunc, info = env.step(a)
                n += 1
            failures += info["vision_failures"]
            solved += bool(term)
            if term:
                moves.append(n)
                ratio.append(n / info["optimal_moves"])
        out[mode] = {"solved": solved, "mazes": mazes, "mean_moves": float(np.mean(moves)) if moves else None,
                     "moves_over_optimal": float(np.mean(ratio)) if ratio else None, "vision_failures": failures,
                     "wall_s": time.perf_counter() - t0}
    env.close()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mazes", type=int, default=3)
    ap.add_argument("--size", type=int, default=16)
    ap.add_argument("--tilts", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--figures", metavar="DIR", help="write the iCub page's pictures to DIR and exit")
    ap.add_argument("--loop", type=int, metavar="N", help="run the loop study on N mazes and exit")
    args = ap.parse_args(argv)
    if args.loop:
        print(json.dumps(loop_study(args.loop, args.seed if args.seed else 1000)))
        return
    if args.figures:
        for p in figures(args.figures):
            print(p)
        return
    icub = bench(lambda m: IcubBoardWorld(m, diagonal_ratio=RATIO), args.mazes, args.seed, args.size, args.tilts)
    world = IcubBoardWorld(generate(args.size, seed=args.seed), diagonal_ratio=RATIO)
    per_direction = {}
    for d in DIAGONAL_DIRECTIONS:
        world.reset()
        world.macro_tilt(d)
        per_direction[str(d)] = {k: round(v, 4) if isinstance(v, float) else v for k, v in world.last_stats.items()}
    world.close()
    mount = bench(lambda m: BallMazeWorld(m, diagonal_ratio=RATIO), args.mazes, args.seed, args.size, args.tilts)
    out = {"icub_arm": icub, "physics_mount": mount, "icub_tilt_phases": per_direction,
           "note": "scene_ms: icub 'scene' camera (whole robot) vs the mount's 'top' camera; eye 320x240"}
    if args.json:
        print(json.dumps(out))
        return
    print(f"{'':>16} {'iCub arm':>12} {'2-axis mount':>12}")
    for k in icub:
        print(f"{k:>16} {icub[k]:>12.4g} {mount[k]:>12.4g}")
    print("per-tilt phases of the iCub (s): tilt / wait / level+settle, centre drift, max tilt")
    for d, st in per_direction.items():
        print(f"  {d:>8}: {st['tilt_s']:.2f} / {st['wait_s']:.2f} / {st['level_s']:.2f}  "
              f"drift {1e3 * st['centre_drift_m']:.2f} mm  tilt {st['max_tilt_deg']:.2f} deg")


if __name__ == "__main__":
    main()
