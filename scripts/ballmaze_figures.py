#!/usr/bin/env python
"""Pictures of the MuJoCo ball-maze board for envs/maze/README.md.

    MUJOCO_GL=egl python scripts/ballmaze_figures.py [--out envs/maze/figures]

Writes ballmaze_cameras.png (the top and eye cameras side by side, level board,
ball on the start cell) and ballmaze_solve.png (top-camera frames, mid-tilt, of a physical
solve, first 8 tilts: value iteration on the tilt MDP, executed by robomaze/BallMaze-v0 on the
32 x 32 maze `robomaze solve --world physics --size 32 --seed 0` uses).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import imageio.v2 as imageio  # noqa: E402
import numpy as np  # noqa: E402

import robomaze  # noqa: E402,F401
from robomaze.agents.maze import plan  # noqa: E402
from robomaze.maze import generate  # noqa: E402
from robomaze.maze.physics import BallMazeWorld  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="envs/maze/figures")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    maze = generate(args.size, seed=args.seed)

    world = BallMazeWorld(maze)
    pair = np.concatenate([world.render("top", 480, 360), world.render("eye", 480, 360)], axis=1)
    path = os.path.join(args.out, "ballmaze_cameras.png")
    imageio.imwrite(path, pair)
    print(path)

    env = gym.make("robomaze/BallMaze-v0", layout=maze, render_mode="rgb_array", render_camera="top",
                   render_width=300, render_height=300)
    obs, info = env.reset(seed=args.seed)
    policy = plan(env.unwrapped.tabular_model(), maze, "value-iteration", budget=None, seed=args.seed)
    frames = [env.render()]
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(policy.act(obs))
        tilt = env.render()
        frames.append(tilt[len(tilt) // 3])  # mid-tilt: the board visibly tilted
        done = term or trunc
    frames.append(tilt[-1])
    frames = frames[:8] + [np.zeros_like(frames[0])] * max(0, 8 - len(frames))
    grid = np.concatenate([np.concatenate(frames[:4], axis=1), np.concatenate(frames[4:8], axis=1)], axis=0)
    path = os.path.join(args.out, "ballmaze_solve.png")
    imageio.imwrite(path, grid)
    print(path, f"solved={bool(term)} moves={info['moves']} sim_time={env.unwrapped.sim_time:.1f}s")


if __name__ == "__main__":
    main()
