"""Why does a greedy g2rl policy stall? Its choices where the answer is plain (~10 s a checkpoint).

    python scripts/gridnav_g2rl_diagnose.py /tmp/gridnav-g2rl.pt --episodes 8

Plays the greedy policy on the first ``--episodes`` test instances of a distance
group (random maps, the agents module's `instance_seed`, seed 0) and prints: the
successes and, for each failed episode, the guidance cells it left unreached (the
goal among them); at every step where a cell of the remaining guidance is next to
the robot and free of moving obstacles, how often the policy takes such a cell or
idles, and the learned advantage Q(best guidance move) - Q(idle); where a static
obstacle (or the map's edge) is next to the robot, how often it moves into it and
the learned Q(idle) - Q(into the wall).

Moving into a wall is a sure conflict: -0.11 against idling's -0.01, to the same
next state, so the true difference is 0.1 under any discount. Stepping onto the
next guidance cell pays r1 + r3 = +0.09 now against -0.01; with discount gamma
its true advantage over idling on a path is about 0.1 - gamma (0.09 - (1 - gamma)
V'), V' the value after the move: 0.011 + 0.0099 V' at gamma = 0.99 (small until
V' has grown to several units, which takes many target updates), 0.019 + 0.09 V'
at gamma = 0.9 (0.1 once V' is near its 0.9).

``--trace K`` prints instead the greedy policy's last steps (at most 3 guidance
cells left) on test instance K: position, goal, action and the five Q values.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

MOVES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))


def trace_end(checkpoint: str, instance: int, distance: int = 50, left_at_most: int = 3) -> list[dict]:
    """The greedy policy's steps on test instance ``instance`` once at most ``left_at_most``
    guidance cells (the goal among them) remain: position, goal, action and the five Q values."""
    import torch

    from robomaze.agents.gridnav import instance_seed
    from robomaze.agents.gridnav_g2rl import load
    from robomaze.envs.gridnav import GridNavEnv

    torch.set_num_threads(1)
    net, _ = load(checkpoint)
    net.eval()
    env = GridNavEnv(map_kind="random", distance=distance)
    obs, info = env.reset(seed=instance_seed(0, distance, instance))
    w = env.unwrapped.world
    out, t, term, trunc = [], 0, False, False
    while not (term or trunc):
        with torch.no_grad():
            q = net(torch.from_numpy(obs[None]))[0].numpy()
        a = int(q.argmax())
        left = int(w.paths[0].size - w.ptr[0])
        if left <= left_at_most:
            out.append({"t": t, "left": left, "pos": list(info["pos"]), "goal": list(info["goal"]), "action": a,
                        "q": [round(float(x), 3) for x in q]})
        obs, _, term, trunc, info = env.step(a)
        t += 1
    out.append({"t": t, "success": bool(term)})
    return out


def diagnose(checkpoint: str, episodes: int = 8, distance: int = 50) -> dict:
    import torch

    from robomaze.agents.gridnav import instance_seed
    from robomaze.agents.gridnav_g2rl import load
    from robomaze.envs.gridnav import GridNavEnv

    torch.set_num_threads(1)
    net, meta = load(checkpoint)
    net.eval()
    env = GridNavEnv(map_kind="random", distance=distance)
    c = env.fov // 2
    n = took = idled = wall_steps = wall_moves = steps = 0
    gaps, wall_gaps, left = [], [], []
    for k in range(episodes):
        obs, info = env.reset(seed=instance_seed(0, distance, k))
        w = env.unwrapped.world
        term = trunc = False
        while not (term or trunc):
            with torch.no_grad():
                q = net(torch.from_numpy(obs[None]))[0].numpy()
            a = int(q.argmax())
            f = obs[-1]
            good = [m for m in range(1, 5) if f[3, c + MOVES[m][0], c + MOVES[m][1]]
                    and not f[1, c + MOVES[m][0], c + MOVES[m][1]]]
            wall = [m for m in range(1, 5) if f[0, c + MOVES[m][0], c + MOVES[m][1]]]
            if good:
                n += 1
                took += a in good
                idled += a == 0
                gaps.append(float(max(q[m] for m in good) - q[0]))
            if wall:
                wall_steps += 1
                wall_moves += a in wall
                wall_gaps.append(float(q[0] - max(q[m] for m in wall)))
            steps += 1
            obs, _, term, trunc, info = env.step(a)
        left.append(0 if term else int(w.paths[0].size - w.ptr[0]))  # guidance cells not reached, goal included
    g = np.asarray(gaps)
    return {"checkpoint": checkpoint, "train_steps": meta.get("steps_done"), "gamma": meta.get("gamma"),
            "episodes": episodes, "distance": distance, "steps": steps, "guidance_next_to_robot": n,
            "took_it": round(took / max(1, n), 3), "idled": round(idled / max(1, n), 3),
            "successes": int(sum(x == 0 for x in left)), "guidance_left_at_failure": [x for x in left if x],
            "wall_next_to_robot": wall_steps, "moved_into_wall": round(wall_moves / max(1, wall_steps), 3),
            "idle_minus_wall_move_mean": round(float(np.mean(wall_gaps)), 4) if wall_gaps else None,
            "advantage_mean": round(float(g.mean()), 4) if g.size else None,
            "advantage_median": round(float(np.median(g)), 4) if g.size else None,
            "advantage_below_0": round(float((g < 0).mean()), 3) if g.size else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--distance", type=int, default=50)
    ap.add_argument("--trace", type=int, default=None, metavar="K",
                    help="instead: the last steps (<= 3 guidance cells left) of test instance K")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        print("gridnav_g2rl_diagnose: error: --episodes must be at least 1", file=sys.stderr)
        return 2
    for ck in args.checkpoints:
        if args.trace is not None:
            for row in trace_end(ck, args.trace, args.distance):
                print(json.dumps(row), flush=True)
        else:
            print(json.dumps(diagnose(ck, args.episodes, args.distance)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
