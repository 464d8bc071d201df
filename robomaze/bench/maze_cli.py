"""`robomaze solve` and `robomaze eval`: the ball-maze family on any of its worlds."""

from __future__ import annotations

import json
import os
import time

import gymnasium as gym

from robomaze.agents.maze import evaluate, known_maze, plan, replanner, run_episode
from robomaze.maze import ACTION_NAMES, Maze, generate, load_layouts

# --world NAME -> the env id that world is. Later worlds (physics, icub) add rows.
WORLDS: dict[str, str] = {"grid": "robomaze/TiltMaze-v0", "physics": "robomaze/BallMaze-v0",
                          "icub": "robomaze/IcubMaze-v0"}
TABULAR_AGENTS = ("value-iteration", "sarsa", "q-learning")


def world_env(world: str) -> str:
    try:
        return WORLDS[world]
    except KeyError:
        raise ValueError(f"unknown world {world!r}: expected one of {sorted(WORLDS)}") from None


def _maze_for(args) -> Maze:
    if args.layout in (None, "random"):
        return generate(args.size, kind=args.kind, seed=args.seed, unsolvable=args.unsolvable,
                        difficulty=args.difficulty, action_set=args.action_set,
                        corner_tie=getattr(args, "corner_tie", "stochastic"))
    if args.unsolvable:
        raise ValueError("--unsolvable only applies to generated mazes (--layout random)")
    return Maze.from_file(args.layout)


def _path_text(maze: Maze, cells: list) -> str:
    rows = [list(line) for line in maze.to_text().splitlines()]
    for r, c in cells[1:-1]:
        if rows[r][c] == ".":
            rows[r][c] = "o"
    return "\n".join("".join(r) for r in rows)


def solve(args) -> int:
    maze = _maze_for(args)
    t0 = time.perf_counter()
    env = gym.make(world_env(args.world), layout=maze, **_world_kwargs(args))
    inner = env.unwrapped
    env.reset(seed=args.seed)
    policy = policy_fn = None
    if inner.solvable:
        if args.agent == "value-iteration":  # the same replanning agent `robomaze eval` scores
            policy_fn = replanner(inner)
            policy = policy_fn.policy
        else:
            policy = plan(inner.tabular_model(), known_maze(inner), args.agent, budget=args.budget, seed=args.seed)
            policy_fn = lambda obs, info: policy.act(obs)  # noqa: E731
        if hasattr(inner, "show_policy"):  # the iCub's video overlays the policy's arrows
            inner.show_policy(policy.actions)
    recorder = _video_recorder(args)
    result = run_episode(env, policy_fn, seed=args.seed, on_step=recorder)
    if recorder is not None:
        recorder.close()
    result["actions"] = [ACTION_NAMES[a] for a in result["actions"]]
    result.update(agent=args.agent, seed=args.seed, world=args.world, size=list(maze.shape),
                  wall_time_s=round(time.perf_counter() - t0, 4))
    if hasattr(inner, "sim_time"):
        result["sim_time_s"] = round(float(inner.sim_time), 4)
    if hasattr(inner, "vision_block"):  # the iCub's eye: the grid it read at and the block it inferred
        result.update(vision_grid=inner.grid, vision_block=inner.vision_block,
                      planning_grid=list(inner.vision_maze.shape) if inner.vision_maze is not None else None)
    if args.video:
        result["video"] = args.video
    if args.figures and policy is not None:
        result["figures"] = _figures(known_maze(inner), policy, args.figures, args)
    env.close()
    if getattr(args, "report", None):
        os.makedirs(os.path.dirname(os.path.abspath(args.report)), exist_ok=True)
        with open(args.report, "w") as fh:
            json.dump(result, fh, indent=1)
    if args.json:
        print(json.dumps(result))
    else:
        print(_path_text(maze, [tuple(c) for c in result["rest_cells"]]))
        if result["refused"]:
            print("no path from start to goal: refusing to move" if args.world != "grid" else
                  "no policy reaches the goal with probability 1 under tilt dynamics: refusing to move")
        else:
            opt = result["optimal_moves"]
            print(f"{'solved' if result['solved'] else 'NOT solved'} in {result['moves']} tilts "
                  f"(optimal {'n/a' if opt is None else f'{opt:.2f}'} expected): {' '.join(result['actions'])}")
    return 0 if (result["solved"] or result["refused"]) else 1


def _world_kwargs(args) -> dict:
    tie = getattr(args, "corner_tie", "stochastic")
    if tie != "stochastic" and args.world != "grid":
        # The physical worlds roll the ball by physics; the rule is the grid world's dynamics.
        raise ValueError(f"--corner-tie {tie} applies to --world grid only; the {args.world} world's ball "
                         "takes a corner by physics")
    if args.world == "icub":
        # The iCub's arm moves through the thesis's five actions only (its IK is planned per tilt).
        if args.action_set != "diagonal":
            raise ValueError(f"--action-set {args.action_set} applies to --world grid and physics; "
                             f"the iCub world has the thesis's 5 actions (diagonal)")
        kw = {}
    else:
        kw = {"action_set": args.action_set}
    if args.world == "grid":
        kw["corner_tie"] = tie
    if getattr(args, "video", None):
        kw["render_mode"] = "rgb_array"
    if getattr(args, "world", None) == "icub" and getattr(args, "grid", None) is not None:
        kw["grid"] = args.grid  # the eye's vision grid (default 32, whatever the maze)
    if getattr(args, "world", None) in ("physics", "icub") and getattr(args, "model", None) is not None:
        kw["model"] = args.model  # the plain tilt MDP or a physics-sampled model
    return kw


def _video_recorder(args):
    if not getattr(args, "video", None):
        return None
    from robomaze.bench.video import VideoRecorder

    return VideoRecorder(args.video)


def _figures(maze, policy, directory, args) -> list[str]:
    from robomaze.agents.tabular import smooth_policy
    from robomaze.maze.figures import policy_figure, value_figure

    raw = policy.info.get("raw_actions", policy.actions)
    out = [value_figure(maze, policy.value, os.path.join(directory, "value_log.png")),
           policy_figure(maze, raw, os.path.join(directory, "policy_raw.png"), title=f"{args.agent}: raw policy"),
           policy_figure(maze, smooth_policy(policy).actions, os.path.join(directory, "policy_smoothed.png"),
                         title=f"{args.agent}: smoothed policy")]
    return out


def eval_command(args) -> int:
    layouts = load_layouts(args.layouts) if args.layouts else None
    env_kwargs = {} if layouts is not None else {"size": args.size, "kind": args.kind,
                                                 "difficulty": args.difficulty}
    env_kwargs.update(_world_kwargs(args))

    def progress(done, total):
        if not args.json and (done == total or done % max(1, total // 10) == 0):
            print(f"  {done}/{total} mazes", flush=True)

    resume = getattr(args, "resume", False)
    max_minutes = getattr(args, "max_minutes", None)
    if (resume or max_minutes is not None) and not args.rows:
        raise ValueError("--resume and --max-minutes need --rows FILE.jsonl (where a chunked run keeps its mazes)")
    if max_minutes is not None and not max_minutes > 0:
        raise ValueError(f"--max-minutes must be > 0, got {max_minutes}")
    chunked = resume or max_minutes is not None
    done_rows = []
    if resume and os.path.exists(args.rows):
        with open(args.rows) as fh:
            done_rows = [json.loads(line) for line in fh if line.strip()]
    elif chunked:
        open(args.rows, "w").close()

    def append_row(row):  # a chunked run keeps every finished maze, even if it is stopped
        with open(args.rows, "a") as fh:
            fh.write(json.dumps(row) + "\n")

    summary, rows = evaluate(world_env(args.world), args.agent, seed=args.seed, budget=args.budget,
                             mazes=args.mazes, unsolvable=args.unsolvable, layouts=layouts,
                             env_kwargs=env_kwargs, progress=progress, done_rows=done_rows,
                             on_row=append_row if chunked else None,
                             max_seconds=None if max_minutes is None else 60.0 * max_minutes)
    summary.update(world=args.world, agent=args.agent, seed=args.seed, action_set=args.action_set)
    if args.json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            print(f"{k:>20}: {v}")
    if args.rows and not chunked:
        with open(args.rows, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    return 0

