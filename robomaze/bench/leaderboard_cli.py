"""`robomaze leaderboard`: run the matrix, film the best agents, write the pages."""

from __future__ import annotations

import json
import os
import sys

from robomaze.bench.leaderboard import build_matrix, estimate, page_presets, read_results, run_matrix


def _task_name(t) -> str:
    return f"{t.agent} ({t.label})" if t.label else t.agent


def leaderboard(args) -> int:
    tasks, skipped = build_matrix(args.preset, envs=args.envs, agents=args.agents, seeds=args.seeds)
    if getattr(args, "dry_run", False):
        return dry_run(args, tasks, skipped)
    print(f"{len(tasks)} runs in preset '{args.preset}' -> {args.out}/results.jsonl", file=sys.stderr)
    counts = run_matrix(tasks, args.out, backend=args.backend, workers=args.workers,
                        ray_address=args.ray_address, progress=not args.no_progress, fresh=args.fresh)
    print(f"ran {counts['ran']}, already done {counts['skipped_done']}", file=sys.stderr)
    # The pages show this preset's rows and those of the presets sharing its pages
    # (`long` rows merge into `full`'s), each as its current configuration keys them.
    keys = {t.key for t in tasks}
    page_tasks = list(tasks)
    for other in page_presets(args.preset):
        if other == args.preset:
            continue
        try:
            more, _ = build_matrix(other, envs=args.envs, agents=args.agents)
        except ValueError:  # nothing of that preset matches these patterns
            continue
        keys |= {t.key for t in more}
        page_tasks += more
    rows = [r for r in read_results(os.path.join(args.out, "results.jsonl"))[0] if r.get("key") in keys]
    videos = {} if args.no_videos else film_best(rows, page_tasks, args.out, refilm=args.fresh)
    from robomaze.bench.pages import write_pages
    from robomaze.bench.run import git_describe, versions

    pages_dir = None if args.pages == "none" else args.pages
    written = write_pages(rows, args.out, preset=args.preset, pages_dir=pages_dir, videos=videos, skipped=skipped,
                          meta={"git_describe": git_describe(), "versions": versions()})
    for w in written:
        print(f"wrote {w}", file=sys.stderr)
    return 0


def dry_run(args, tasks, skipped) -> int:
    """Print the matrix and its predicted time from earlier rows (``--timings``); run nothing."""
    timing_rows = []
    for path in (args.timings or []) + [os.path.join(args.out, "results.jsonl")]:
        if os.path.exists(path):
            timing_rows += read_results(path)[0]
        elif path in (args.timings or []):
            raise FileNotFoundError(f"--timings {path}: no such file")
    est = estimate(tasks, timing_rows, workers=args.workers or os.cpu_count() or 1)
    print(f"preset '{args.preset}': {len(tasks)} runs")
    print(f"{'env':<32} {'agent (config)':<44} {'runs':>4} {'s/run':>8} {'longest':>8}  how")
    for (env, agent, cfg), (n, tot, how, longest) in sorted(est["per_pair"].items(), key=lambda kv: -kv[1][1]):
        # The full preset holds runs of <= 20 min; longer ones belong in `long`.
        flag = "  OVER 20 MIN: move to the long preset" if longest > 1200 and args.preset == "full" else ""
        print(f"{env:<32} {(agent + ' ' + cfg).strip():<44} {n:>4} {tot / n:>8.0f} {longest:>8.0f}  {how}{flag}")
    if est["unknown"]:
        names = sorted({f"{t.env} {_task_name(t)}" for t in est["unknown"]})
        print(f"no timing for {len(est['unknown'])} runs: " + "; ".join(names))
    print(f"estimated total {est['total_s'] / 3600:.2f} h of runs; {est['wall_s'] / 3600:.2f} h of wall time "
          f"on {args.workers or os.cpu_count()} workers (an ideal pool), not counting the runs without timing")
    for s in skipped:
        print(f"not run: {s}")
    return 0


def film_best(rows: list[dict], tasks, out_dir: str, *, refilm: bool = False) -> dict:
    """One video per env, of its best non-oracle row (seed 0); existing videos are kept unless ``refilm``."""
    from robomaze.agents.catalog import get_agent
    from robomaze.bench.leaderboard import load_presets
    from robomaze.bench.pages import best_agents, summarise
    from robomaze.bench.video import record_agent_video

    scores = load_presets().get("scores", {})
    summary = summarise(rows, scores)
    videos: dict = {}
    vdir = os.path.join(out_dir, "videos")
    if refilm and os.path.isdir(vdir):
        # A fresh board films again: old videos show old code (or agents no longer best).
        for name in os.listdir(vdir):
            if name.endswith(".mp4"):
                os.remove(os.path.join(vdir, name))
    for env_id, name in sorted(best_agents(summary, scores, filmable=True).items()):
        if name is None:
            print(f"no video for {env_id}: none of its non-oracle agents has a policy hook", file=sys.stderr)
            continue
        task = next(t for t in tasks if t.env == env_id and _task_name(t) == name)
        if get_agent(task.agent, env_id).policy is None:
            continue
        slug = name.replace(" ", "_").replace("(", "").replace(")", "").replace(",", "").replace("'", "")
        rel = os.path.join("videos", f"{env_id.replace('/', '_')}__{slug}.mp4")
        path = os.path.join(out_dir, rel)
        if not os.path.exists(path):
            info = record_agent_video(env_id, task.agent, 0, path, budget=task.budget,
                                      hyperparameters=task.hyperparameters)
            print(f"filmed {json.dumps(info)}", file=sys.stderr)
        videos.setdefault(env_id, {})[name] = rel
    return videos
