"""The envs/explore page: every explorer on every map kind, over test maps and seeds.

    python scripts/explore_results.py run   [--maps 20] [--seeds 5] [--workers 2]   # episodes -> runs.jsonl
    python scripts/explore_results.py sweep [--maps 10] [--seeds 1]                 # cost-utility lambda sweep
    python scripts/explore_results.py ppo   [--budget 20000] [--maps 5]             # PPO, step mode
    python scripts/explore_results.py page                                          # README.md + plots

Each episode is one row of envs/explore/runs.jsonl (resumable: rows already there
are skipped). Seeds are the outer loop, so a run cut short holds whole seeds.
Test maps are map seeds 1 000 000 + i (robomaze.agents.explore.TEST_MAP_SEED);
PPO trains on map seeds drawn below that. CIs are 95 % percentile bootstrap
intervals, resampling maps within each kind (robomaze.bench.stats).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

OUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "envs", "explore")
RUNS = os.path.join(OUT, "runs.jsonl")
GRID = np.arange(0.0, 402.0, 2.0)  # path lengths (m) the coverage curves are stored at
EXPLORERS = ("nearest-frontier", "information-gain", "cost-utility", "random-frontier")
LAMBDAS = (0.5, 1.0, 2.0, 4.0, 8.0)


def _key(r):
    return f"{r['agent']}|{r.get('lam', '')}|{r['kind']}|{r['map']}|{r['seed']}"


def _episode(task):
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import EXPLORERS as CLASSES
    from robomaze.agents.explore import TEST_MAP_SEED, RandomFrontier, run_episode

    agent, lam, kind, i, seed = task
    cls = CLASSES[agent]
    kw = {"seed": seed} if cls is RandomFrontier else {}
    if lam is not None:
        kw["lam"] = lam
    env = gym.make("robomaze/Explore-v0", map_kind=kind)
    row = run_episode(cls(**kw), env, seed=seed * 7919 + i, map_seed=TEST_MAP_SEED + i, keep_curve=True)
    env.close()
    return _row(row, agent, lam, kind, i, seed)


def _row(row, agent, lam, kind, i, seed):
    curve = row.pop("curve")
    p, c = np.asarray(curve["path_m"]), np.asarray(curve["coverage"])
    idx = np.clip(np.searchsorted(p, GRID, side="right") - 1, 0, len(c) - 1)
    row.update(agent=agent, lam=lam, kind=kind, map=i, seed=seed, curve=[round(float(v), 4) for v in c[idx]])
    for k, v in list(row.items()):
        if isinstance(v, float) and math.isnan(v):
            row[k] = None
    return row


def _existing():
    if not os.path.exists(RUNS):
        return []
    with open(RUNS) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _run_tasks(tasks, workers):
    done = {_key(r) for r in _existing()}
    todo = [t for t in tasks if f"{t[0]}|{'' if t[1] is None else t[1]}|{t[2]}|{t[3]}|{t[4]}" not in done]
    print(f"{len(todo)} episodes to run ({len(tasks) - len(todo)} already in {RUNS})", flush=True)
    os.makedirs(OUT, exist_ok=True)
    with ProcessPoolExecutor(max_workers=workers) as pool, open(RUNS, "a") as fh:
        for n, row in enumerate(pool.map(_episode, todo, chunksize=4), 1):
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            if n % 50 == 0:
                print(f"  {n}/{len(todo)}", flush=True)


def cmd_run(args):
    from robomaze.explore import KINDS

    tasks = [(a, None, k, i, s) for s in range(args.seeds) for k in KINDS for i in range(args.maps) for a in EXPLORERS]
    _run_tasks(tasks, args.workers)


def cmd_sweep(args):
    tasks = [("cost-utility", lam, k, i, s) for s in range(args.seeds) for k in ("cave", "office")
             for i in range(args.maps) for lam in LAMBDAS]
    _run_tasks(tasks, args.workers)


def cmd_ppo(args):
    import robomaze  # noqa: F401
    from robomaze.agents.explore import evaluate
    from robomaze.agents.explore_ppo import PPOPolicy, train

    import time

    t0 = time.time()
    model = train(seed=0, budget=args.budget)
    train_s = time.time() - t0
    rows = evaluate(lambda: PPOPolicy(model), seed=0, n_maps=args.maps, env_kwargs={"mode": "step"}, keep_curve=True)
    with open(RUNS, "a") as fh:
        for r in rows:
            kind, i = r.pop("kind"), r["map_seed"] - 1_000_000
            out = _row(r, "ppo", None, kind, i, 0)
            out.update(budget=args.budget, train_s=round(train_s, 1))
            fh.write(json.dumps(out) + "\n")
    print(f"ppo: {len(rows)} episodes after {args.budget} steps ({train_s:.0f} s of training)")


# ------------------------------------------------------------------ the page
def _ci_mean(values_by_map):
    from robomaze.bench.stats import stratified_bootstrap_ci

    strata = [np.asarray(v, float) for v in values_by_map if len(v)]
    if not strata:
        return None
    return stratified_bootstrap_ci(strata, statistic=np.mean, reps=1000)


def _fmt(ci, pct=False, digits=1):
    if ci is None:
        return "n/a"
    p, lo, hi = ci
    if pct:
        return f"{100 * p:.{digits}f} [{100 * lo:.{digits}f}, {100 * hi:.{digits}f}]"
    return f"{p:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _by_map(rows, key):
    maps = sorted({r["map"] for r in rows})
    return [[r[key] for r in rows if r["map"] == m and r[key] is not None] for m in maps]


def _ratio_ci(rows_x, rows_nf, reps=1000, seed=0):
    """T90(x) / T90(nearest-frontier): ratio of means over the (map, seed) pairs where both reach 90 %."""
    nf = {(r["map"], r["seed"]): r["t90_m"] for r in rows_nf}
    pairs = [(r["t90_m"], nf[(r["map"], r["seed"])]) for r in rows_x
             if r["t90_m"] is not None and nf.get((r["map"], r["seed"])) is not None]
    if len(pairs) < 2:
        return None, len(pairs)
    a = np.array(pairs)
    rng = np.random.default_rng(seed)
    idx = rng.integers(len(a), size=(reps, len(a)))
    boot = a[idx, 0].mean(1) / a[idx, 1].mean(1)
    return (float(a[:, 0].mean() / a[:, 1].mean()), *map(float, np.quantile(boot, [0.025, 0.975]))), len(pairs)


def _plot(rows, kind, agents, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    rng = np.random.default_rng(0)
    for a in agents:
        rs = [r for r in rows if r["agent"] == a and r["kind"] == kind]
        if not rs:
            continue
        c = np.array([r["curve"] for r in rs]) * 100
        boot = c[rng.integers(len(c), size=(500, len(c)))].mean(1)
        lo, hi = np.quantile(boot, [0.025, 0.975], axis=0)
        ax.plot(GRID, c.mean(0), label=f"{a} (n={len(rs)})")
        ax.fill_between(GRID, lo, hi, alpha=0.25)
    ax.axhline(90, color="grey", lw=0.5, ls="--")
    ax.set(xlabel="path length (m)", ylabel="coverage (%)", title=f"{kind}: coverage vs path (mean, 95 % CI)",
           ylim=(0, 100), xlim=(0, GRID[-1]))
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def cmd_page(args):
    from robomaze.explore import KINDS

    rows = [r for r in _existing() if r.get("lam") is None]
    sweep = [r for r in _existing() if r.get("lam") is not None]
    agents = [a for a in (*EXPLORERS, "ppo") if any(r["agent"] == a for r in rows)]
    lines = []
    for kind in KINDS:
        _plot(rows, kind, agents, os.path.join(OUT, f"coverage_{kind}.png"))
        lines += [f"### {kind}", "", f"![coverage vs path, {kind}](coverage_{kind}.png)", "",
                  "| explorer | episodes | coverage at stop (%) | ended >= 95 % (%) | premature stops (%) | "
                  "T90 (m) | reached 90 % | T90 / nearest-frontier's | AUC (%) | map accuracy (%) | path (m) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        nf = [r for r in rows if r["agent"] == "nearest-frontier" and r["kind"] == kind]
        for a in agents:
            rs = [r for r in rows if r["agent"] == a and r["kind"] == kind]
            if not rs:
                continue
            for r in rs:
                r["ended95"] = float(r["coverage"] >= 0.95)
                r["premature"] = float(r["premature_stop"])
            ratio, n_pairs = _ratio_ci(rs, nf) if a != "nearest-frontier" else (None, 0)
            reached = sum(r["t90_m"] is not None for r in rs)
            lines.append(" | ".join([
                f"| {a}", str(len(rs)), _fmt(_ci_mean(_by_map(rs, "coverage")), True),
                _fmt(_ci_mean(_by_map(rs, "ended95")), True, 0), _fmt(_ci_mean(_by_map(rs, "premature")), True, 0),
                _fmt(_ci_mean(_by_map(rs, "t90_m")), False, 0), f"{reached}/{len(rs)}",
                "—" if a == "nearest-frontier" else (f"{_fmt(ratio, False, 2)} ({n_pairs} pairs)" if ratio else "n/a"),
                _fmt(_ci_mean(_by_map(rs, "auc")), True), _fmt(_ci_mean(_by_map(rs, "map_accuracy")), True),
                _fmt(_ci_mean(_by_map(rs, "path_m")), False, 0)]) + " |")
        lines.append("")
        reasons = {}
        for r in rows:
            if r["kind"] == kind:
                reasons.setdefault(r["agent"], {}).setdefault(r["stop_reason"], 0)
                reasons[r["agent"]][r["stop_reason"]] += 1
        lines.append("Stop reasons: " + "; ".join(f"{a}: " + ", ".join(f"{k} {v}" for k, v in sorted(d.items()))
                                                 for a, d in reasons.items()) + ".")
        lines.append("")
    if sweep:
        lines += ["### cost-utility: the lambda sweep", "",
                  "u = gain (bits) - lambda x path (m); cave and office test maps.", "",
                  "| lambda (bits/m) | kind | episodes | coverage (%) | T90 (m) | reached 90 % | AUC (%) |",
                  "|---|---|---|---|---|---|---|"]
        for lam in LAMBDAS:
            for kind in ("cave", "office"):
                rs = [r for r in sweep if r["lam"] == lam and r["kind"] == kind]
                if rs:
                    lines.append(f"| {lam} | {kind} | {len(rs)} | {_fmt(_ci_mean(_by_map(rs, 'coverage')), True)} | "
                                 f"{_fmt(_ci_mean(_by_map(rs, 't90_m')), False, 0)} | "
                                 f"{sum(r['t90_m'] is not None for r in rs)}/{len(rs)} | "
                                 f"{_fmt(_ci_mean(_by_map(rs, 'auc')), True)} |")
        lines.append("")
    n_maps = len({r["map"] for r in rows}) if rows else 0
    n_seeds = len({r["seed"] for r in rows if r["agent"] != "ppo"}) if rows else 0
    ppo = [r for r in rows if r["agent"] == "ppo"]
    header = (f"Generated by `python scripts/explore_results.py page` from {len(rows)} episodes in runs.jsonl: "
              f"{n_maps} test maps per kind x {n_seeds} seeds for the classical explorers"
              + (f"; PPO {len(ppo)} episodes after {ppo[0]['budget']} training steps ({ppo[0]['train_s']} s)"
                 if ppo else "; PPO not run") + ".")
    with open(os.path.join(OUT, "results.md"), "w") as fh:
        fh.write("<!-- generated by scripts/explore_results.py page; do not edit -->\n\n" + header + "\n\n"
                 + "\n".join(lines))
    print(f"wrote {os.path.join(OUT, 'results.md')} ({len(rows)} episodes)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("run", "sweep"):
        q = sub.add_parser(name)
        q.add_argument("--maps", type=int, default=20 if name == "run" else 10)
        q.add_argument("--seeds", type=int, default=5 if name == "run" else 1)
        q.add_argument("--workers", type=int, default=2)
    q = sub.add_parser("ppo")
    q.add_argument("--budget", type=int, default=20_000)
    q.add_argument("--maps", type=int, default=5)
    sub.add_parser("page")
    args = p.parse_args(argv)
    {"run": cmd_run, "sweep": cmd_sweep, "ppo": cmd_ppo, "page": cmd_page}[args.cmd](args)


if __name__ == "__main__":
    main()
