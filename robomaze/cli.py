"""The `robomaze` command line.

Every subcommand reports bad input as one line on stderr and exits with 2 (no
traceback); set ROBOMAZE_DEBUG=1 to see the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from robomaze.maze import KINDS, MazeFormatError


class UsageError(Exception):
    """A problem with what the user asked for (reported without a traceback)."""


# Errors that describe the user's input rather than a bug in robomaze.
_USER_ERRORS = (MazeFormatError, UsageError, ValueError, KeyError, FileNotFoundError)


_MAZE_AGENTS = ("value-iteration", "sarsa", "q-learning")


def _add_maze_args(p: argparse.ArgumentParser, *, layout: bool = True, agents: tuple = _MAZE_AGENTS) -> None:
    if layout:
        p.add_argument("--layout", default="random", help="layout file, or 'random' to generate (default)")
    p.add_argument("--size", type=int, default=16, help="grid size of generated mazes (default 16)")
    p.add_argument("--kind", choices=KINDS, default="perfect", help="generator kind (default perfect)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--agent", default="value-iteration", choices=agents)
    p.add_argument("--budget", type=int, default=None, help="simulated tilts for SARSA / Q-learning")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--action-set", dest="action_set", choices=("diagonal", "all", "pulse"), default="diagonal",
                   help="diagonal: the thesis's 5 actions (default); all: 9; pulse: 13 (adds axis pulses)")
    p.add_argument("--difficulty", default="hard", help="easy, medium or hard (default) generated mazes")
    p.add_argument("--corner-tie", dest="corner_tie", choices=("stochastic", "deterministic"), default="stochastic",
                   help="the grid world's corner tie: drawn from the law fitted to the board (default) or the "
                        "old deterministic rule (--world grid only)")


def build_parser() -> argparse.ArgumentParser:
    from robomaze.bench.maze_cli import WORLDS

    parser = argparse.ArgumentParser(prog="robomaze", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("solve", help="solve one maze and print the path")
    _add_maze_args(p)
    p.add_argument("--world", choices=sorted(WORLDS), default="grid")
    p.add_argument("--unsolvable", action="store_true", help="generate a maze whose goal is sealed off")
    p.add_argument("--figures", metavar="DIR", help="write the value-function and policy PNGs here")
    p.add_argument("--video", metavar="FILE.mp4", help="render the solve off-screen to an mp4")
    p.add_argument("--report", metavar="FILE.json", help="also write the JSON result to this file")
    p.add_argument("--observe", choices=("state", "camera"), default="state",
                   help="camera: plan and act only on the vision pipeline's reading of the top camera "
                        "(needs --world physics)")
    p.add_argument("--grid", type=int, default=32,
                   help="vision grid size n for --observe camera and --world icub (default 32)")

    p = sub.add_parser("eval", help="solve many mazes and report solve and refusal rates")
    # random: the floor, scored by the same loop on the same mazes (it never refuses)
    _add_maze_args(p, layout=False, agents=_MAZE_AGENTS + ("random",))
    p.add_argument("--world", choices=sorted(WORLDS), default="grid")
    p.add_argument("--mazes", type=int, default=20, help="number of generated solvable mazes")
    p.add_argument("--unsolvable", type=int, default=0, metavar="K", help="add K generated unsolvable mazes")
    p.add_argument("--layouts", metavar="DIR", help="evaluate every *.txt layout in DIR instead")
    p.add_argument("--rows", metavar="FILE.jsonl", help="also write one JSON row per maze")
    p.add_argument("--resume", action="store_true",
                   help="keep the mazes already in --rows FILE and run only the rest (a chunked eval)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="start no new maze after this many minutes; rows go to --rows as they finish")
    p.add_argument("--grid", type=int, default=32, help="the iCub eye's vision grid n (--world icub; default 32)")
    p.add_argument("--model", choices=("mdp", "reachable", "sampled"), default=None,
                   help="the planner's model in the physical worlds (default: the env's own)")

    p = sub.add_parser("run", help="one train-then-evaluate run of an agent on an env")
    p.add_argument("--env", required=True)
    p.add_argument("--agent", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=int, default=None)
    p.add_argument("--train-mazes", type=int, default=None, metavar="N",
                   help="maze learners (imitation, linear-q, vin, ppo): train on N mazes, test on unseen ones")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("leaderboard", help="score every agent on every env over seeds; write pages and videos")
    p.add_argument("--preset", default="quick", help="quick (a smoke test), full or long "
                                                     "(robomaze/bench/presets/presets.toml)")
    p.add_argument("--envs", default="*", metavar="PATTERN", help="fnmatch pattern of env ids")
    p.add_argument("--agents", default="*", metavar="PATTERN", help="fnmatch pattern of agent names")
    p.add_argument("--seeds", type=int, default=None, help="override the preset's number of seeds")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--ray-address", default=None, help="address of a running Ray cluster (default: start one)")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: all cores)")
    p.add_argument("--out", default="out/leaderboard", metavar="DIR")
    p.add_argument("--pages", default="envs", metavar="DIR",
                   help="write <family>/results.md and plots here (default: envs); 'none' to skip")
    p.add_argument("--no-videos", action="store_true", help="do not film the best agent of each env")
    p.add_argument("--fresh", action="store_true",
                   help="move DIR/results.jsonl aside and run every task again (needed after a code change)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--dry-run", action="store_true",
                   help="print the matrix and its estimated time (from --timings and DIR's rows); run nothing")
    p.add_argument("--timings", action="append", metavar="FILE.jsonl",
                   help="result rows of earlier runs to estimate --dry-run's time from (repeatable)")

    p = sub.add_parser("video", help="film one episode of an agent on an env (off-screen)")
    p.add_argument("--env", required=True)
    p.add_argument("--agent", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=int, default=None)
    p.add_argument("--out", required=True, metavar="FILE.mp4")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("perf", help="throughput of every family side by side with its peers")
    p.add_argument("--json", action="store_true")
    p.add_argument("--only", default="*", metavar="PATTERN", help="fnmatch pattern of benchmark names")

    p = sub.add_parser("list", help="list registered envs and the agents that run on them")
    p.add_argument("--json", action="store_true")

    from robomaze.bench.vision_cli import add_parsers as add_vision_parsers

    add_vision_parsers(sub)
    from robomaze.bench.explore_cli import add_parser as add_explore_parser

    add_explore_parser(sub)
    return parser


def _run(args) -> int:
    if args.command == "solve" and args.observe == "camera":
        from robomaze.bench import vision_cli

        return vision_cli.solve_camera(args)
    if args.command in ("solve", "eval"):
        from robomaze.bench import maze_cli

        if args.command == "eval" and (args.mazes < 0 or args.unsolvable < 0):
            raise UsageError("--mazes and --unsolvable must be >= 0")
        from robomaze.maze.generate import DIFFICULTIES

        if args.difficulty not in DIFFICULTIES:
            raise UsageError(f"unknown difficulty {args.difficulty!r}: expected one of {', '.join(DIFFICULTIES)}")
        return maze_cli.solve(args) if args.command == "solve" else maze_cli.eval_command(args)
    if args.command == "run":
        from robomaze.bench.run import run_one

        hp = {}
        if args.train_mazes is not None:
            from robomaze.agents.generalise import uses_train_mazes

            if args.train_mazes < 1:
                raise UsageError(f"--train-mazes must be >= 1, got {args.train_mazes}")
            if not uses_train_mazes(args.agent):
                raise UsageError(f"--train-mazes applies to the maze learners that train across mazes "
                                 f"(imitation, linear-q, vin, ppo), not to {args.agent!r}")
            hp["train_mazes"] = args.train_mazes
        row = run_one(args.env, args.agent, args.seed, args.budget, **hp)
        if args.json:
            print(json.dumps(row))
        else:
            print(f"{row['env']}  {row['agent']}  seed {row['seed']}  ({row['wall_time_s']} s)")
            for k, v in row["metrics"].items():
                print(f"  {k:>22}: {v}")
        return 0
    if args.command == "leaderboard":
        from robomaze.bench.leaderboard_cli import leaderboard

        return leaderboard(args)
    if args.command == "video":
        from robomaze.bench.video import record_agent_video

        info = record_agent_video(args.env, args.agent, args.seed, args.out, budget=args.budget)
        print(json.dumps(info) if args.json else f"wrote {info['video']} ({info['frames']} frames, "
              f"{info['steps']} steps, return {info['return']:.3f})")
        return 0
    if args.command == "perf":
        from robomaze.bench.perf import perf

        return perf(args)
    if args.command in ("vision", "vision-eval"):
        from robomaze.bench import vision_cli

        return vision_cli.image_command(args) if args.command == "vision" else vision_cli.eval_command(args)
    if args.command == "explore":
        from robomaze.bench.explore_cli import explore

        return explore(args)
    if args.command == "list":
        import robomaze  # noqa: F401  (registers the envs)
        from robomaze.agents.catalog import agents_for
        from robomaze.registry import ENVS

        table = {e.id: [a.name for a in agents_for(e.id)] for e in ENVS}
        if args.json:
            print(json.dumps(table))
        else:
            for env_id, names in table.items():
                print(f"{env_id:<34} {', '.join(names)}")
        return 0
    raise UsageError(f"unknown command {args.command!r}")


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except _USER_ERRORS as exc:
        if os.environ.get("ROBOMAZE_DEBUG"):
            raise
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        print(f"robomaze {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
