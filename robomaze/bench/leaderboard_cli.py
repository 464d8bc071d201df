"""`robomaze leaderboard`: run the matrix, film the best agents, write the pages."""

from __future__ import annotations

import json
import os
import sys

from robomaze.bench.leaderboard import build_matrix, read_results, run_matrix


def leaderboard(args) -> int:
    tasks, skipped = build_matrix(args.preset, envs=args.envs, agents=args.agents, seeds=args.seeds)
    print(f"{len(tasks)} runs in preset '{args.preset}' -> {args.out}/results.jsonl", file=sys.stderr)
    counts = run_matrix(tasks, args.out, backend=args.backend, workers=args.workers,
                        ray_address=args.ray_address, progress=not args.no_progress, fresh=args.fresh)
    print(f"ran {counts['ran']}, already done {counts['skipped_done']}", file=sys.stderr)
    keys = {t.key for t in tasks}
    rows = [r for r in read_results(os.path.join(args.out, "results.jsonl"))[0] if r.get("key") in keys]
    videos = {} if args.no_videos else film_best(rows, tasks, args.out, refilm=args.fresh)
    from robomaze.bench.pages import write_pages
    from robomaze.bench.run import git_revision, versions

    pages_dir = None if args.pages == "none" else args.pages
    written = write_pages(rows, args.out, preset=args.preset, pages_dir=pages_dir, videos=videos, skipped=skipped,
                          meta={"git_rev": git_revision(), "versions": versions()})
    for w in written:
        print(f"wrote {w}", file=sys.stderr)
    return 0


def film_best(rows: list[dict], tasks, out_dir: str, *, refilm: bool = False) -> dict:
    """One video per env, of its best agent (seed 0); existing videos are kept unless ``refilm``."""
    from robomaze.bench.leaderboard import load_presets
    from robomaze.bench.pages import best_agents, summarise
    from robomaze.bench.video import record_agent_video

    from robomaze.agents.catalog import get_agent

    scores = load_presets().get("scores", {})
    summary = summarise(rows, scores)
    videos: dict = {}
    vdir = os.path.join(out_dir, "videos")
    if refilm and os.path.isdir(vdir):
        # A fresh board films again: old videos show old code (or agents no longer best).
        for name in os.listdir(vdir):
            if name.endswith(".mp4"):
                os.remove(os.path.join(vdir, name))
    for env_id, agent in sorted(best_agents(summary, scores, filmable=True).items()):
        if agent is None:
            print(f"no video for {env_id}: none of its agents has a policy hook", file=sys.stderr)
            continue
        if get_agent(agent, env_id).policy is None:
            continue
        task = next(t for t in tasks if t.env == env_id and t.agent == agent)
        rel = os.path.join("videos", f"{env_id.replace('/', '_')}__{agent}.mp4")
        path = os.path.join(out_dir, rel)
        if not os.path.exists(path):
            info = record_agent_video(env_id, agent, 0, path, budget=task.budget,
                                      hyperparameters=task.hyperparameters)
            print(f"filmed {json.dumps(info)}", file=sys.stderr)
        videos.setdefault(env_id, {})[agent] = rel
    return videos
