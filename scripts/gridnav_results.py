"""The dynamic-grid result tables (envs/gridnav/README.md), from episodes anyone can rerun.

    python scripts/gridnav_results.py single --pairs 10 --seeds 5          # planners, random
    python scripts/gridnav_results.py single --agents g2rl --checkpoint /tmp/gridnav-g2rl.pt --kinds random
    python scripts/gridnav_results.py multi --instances 5 --seeds 2
    python scripts/gridnav_results.py page                                  # writes envs/gridnav/README.md

Every episode goes to envs/gridnav/episodes.jsonl (single robot) or
envs/gridnav/multi.jsonl (one row per instance), keyed by agent, map kind,
distance / robots, seed and instance, so a rerun adds what is missing. Instances
are the agents module's fixed test instances (`robomaze.agents.gridnav`): the
same for every agent. The page reports means with 95 % bootstrap CIs
(robomaze.bench.stats.stratified_bootstrap_ci, strata = seeds, statistic = mean).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

OUT = os.path.join(os.path.dirname(__file__), "..", "envs", "gridnav")
SINGLE = os.path.join(OUT, "episodes.jsonl")
MULTI = os.path.join(OUT, "multi.jsonl")
KINDS = ("regular", "random", "free")
PLANNERS = ("astar", "global-replan", "local-replan", "dstar-lite", "random")
MULTI_AGENTS = ("prioritised", "cbs", "global-replan", "g2rl", "random")

# The paper's Table I (moving cost at distance 50 / 100 / 150), as given in REFERENCES.md: random maps only.
PAPER_MC = {("random", "g2rl"): (1.21, 1.15, 1.13), ("random", "global-replan"): (1.28, 1.26, 1.17),
            ("random", "local-replan"): (1.35, 1.43, 1.37)}


def _read(path):
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _append(path, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "a") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")


def _actor(agent, seed, net):
    from robomaze.agents.gridnav import planner_actor, random_actor

    if agent == "random":
        return random_actor(seed)
    if agent in ("g2rl", "g2rl-naive"):
        from robomaze.agents.gridnav_g2rl import greedy_actor

        return greedy_actor(net)
    return planner_actor(agent)


def run_single(args) -> None:
    from robomaze.agents.gridnav import evaluate_single

    net, meta = None, {}
    if any(a.startswith("g2rl") for a in args.agents):
        from robomaze.agents.gridnav_g2rl import load

        net, meta = load(args.checkpoint)
    # a learner's rows count as done only for the checkpoint that made them (its train_steps), so
    # each stage of a resumed run is measured on the same instances and kept: the page's curve
    done = {(r["agent"], r["map_kind"], r["distance"], r["seed"], r["instance"]) for r in _read(SINGLE)
            if not r["agent"].startswith("g2rl") or r.get("train_steps") == meta.get("steps_done")}
    for agent in args.agents:
        for kind in args.kinds:
            for seed in range(args.seeds):
                for d in args.distances:
                    if all((agent, kind, d, seed, k) in done for k in range(args.pairs)):
                        continue
                    rows: list = []
                    t0 = time.time()
                    first = min(k for k in range(args.pairs) if (agent, kind, d, seed, k) not in done)
                    evaluate_single(_actor(agent, seed, net), map_kind=kind, distances=(d,), pairs=args.pairs,
                                    seed=seed, episodes_out=rows, first=first)
                    rows = [dict(r, agent=agent) for r in rows if (agent, kind, d, seed, r["instance"]) not in done]
                    if agent.startswith("g2rl"):
                        for r in rows:
                            r["train_steps"] = meta.get("steps_done")
                    _append(SINGLE, rows)
                    print(f"{agent} {kind} d{d} seed {seed}: success "
                          f"{np.mean([r['success'] for r in rows]) if rows else 'cached'} ({time.time() - t0:.0f} s)",
                          flush=True)


def run_multi(args) -> None:
    from robomaze.agents.gridnav import decentralised_team, evaluate_multi, plan_team, planner_robot, random_team

    net, meta = None, {}
    if "g2rl" in args.agents:
        from robomaze.agents.gridnav_g2rl import load, team_actor

        net, meta = load(args.checkpoint)
    done = {(r["agent"], r["map_kind"], r["n_agents"], r["seed"], r["instance"]) for r in _read(MULTI)
            if r["agent"] != "g2rl" or r.get("train_steps", OLD_MULTI_STEPS) == meta.get("steps_done")}
    for agent in args.agents:
        for kind in args.kinds:
            for n in args.robots:
                for seed in range(args.seeds):
                    if all((agent, kind, n, seed, k) in done for k in range(args.instances)):
                        continue
                    team = {"prioritised": lambda: plan_team("prioritised"),
                            "cbs": lambda: plan_team("cbs", time_limit_s=args.cbs_seconds),
                            "random": lambda: random_team(seed),
                            "g2rl": lambda: team_actor(net)}.get(agent, lambda: decentralised_team(planner_robot(agent)))()
                    rows: list = []
                    t0 = time.time()
                    evaluate_multi(team, n_agents=n, map_kind=kind, instances=args.instances, seed=seed, rows_out=rows)
                    rows = [dict(r, agent=agent) for r in rows if (agent, kind, n, seed, r["instance"]) not in done]
                    if agent == "g2rl":
                        for r in rows:
                            r["train_steps"] = meta.get("steps_done")
                    _append(MULTI, rows)
                    print(f"{agent} {kind} {n} robots seed {seed}: isr {np.mean([r['isr'] for r in rows]):.3f} "
                          f"({time.time() - t0:.0f} s)", flush=True)


# -- page ---------------------------------------------------------------------------------------------
def _ci(rows, key, by="seed", reps=2000):
    """Mean and 95 % percentile CI by a stratified bootstrap (strata = seeds): the procedure of
    robomaze.bench.stats.stratified_bootstrap_ci with statistic = mean, vectorised over the
    resamples (the generic one loops in Python and takes minutes for these tables)."""
    vals = [r for r in rows if r.get(key) is not None]
    if not vals:
        return None
    strata = {}
    for r in vals:
        strata.setdefault(r[by], []).append(float(r[key]))
    rng = np.random.default_rng(0)
    total = np.zeros(reps)
    n = 0
    for v in strata.values():
        a = np.asarray(v)
        total += a[rng.integers(a.size, size=(reps, a.size))].sum(axis=1)
        n += a.size
    allv = np.concatenate([np.asarray(v) for v in strata.values()])
    lo, hi = np.quantile(total / n, [0.025, 0.975])
    return float(allv.mean()), float(lo), float(hi)


def _fmt(ci, digits=2, pct=False):
    if ci is None:
        return "n/a"
    p, lo, hi = ci
    f = (lambda x: f"{100 * x:.0f}") if pct else (lambda x: f"{x:.{digits}f}")
    return f"{f(p)} [{f(lo)}, {f(hi)}]"


# the g2rl multi-robot rows written before rows carried train_steps came from the 41 180-step checkpoint
OLD_MULTI_STEPS = 41180


def latest_learner(rows, key="train_steps", default=None) -> list:
    """The rows to tabulate: every planner's, and a learner's from its latest checkpoint only."""
    last = {}
    for r in rows:
        if r["agent"].startswith("g2rl"):
            last[r["agent"]] = max(last.get(r["agent"], -1), r.get(key, default) or 0)
    return [r for r in rows if not r["agent"].startswith("g2rl") or (r.get(key, default) or 0) == last[r["agent"]]]


def learner_curve_table(srows, mrows) -> list[str]:
    """g2rl's greedy success and moving cost on the test protocol at each checkpoint measured."""
    lines = ["| env steps trained | d | success % [95 % CI] | moving cost | episodes (seeds) |",
             "|---|---|---|---|---|"]
    steps = sorted({r["train_steps"] for r in srows if r["agent"] == "g2rl"})
    for t in steps:
        for d in (50, 100, 150):
            sel = [r for r in srows if r["agent"] == "g2rl" and r["train_steps"] == t and r["distance"] == d
                   and r["map_kind"] == "random"]
            if not sel:
                continue
            for r in sel:
                r["succ"] = float(r["success"])
                r["moving_cost"] = r["steps"] / r["manhattan"] if r["success"] else None
            lines.append(f"| {t} | {d} | {_fmt(_ci(sel, 'succ'), pct=True)} | {_fmt(_ci(sel, 'moving_cost'))} | "
                         f"{len(sel)} ({len({r['seed'] for r in sel})}) |")
    msteps = sorted({r.get("train_steps", OLD_MULTI_STEPS) for r in mrows if r["agent"] == "g2rl"})
    if msteps:
        lines += ["", "| env steps trained | robots | isr [95 % CI] | csr | instances (seeds) |",
                  "|---|---|---|---|---|"]
        for t in msteps:
            for n in (32, 64, 128):
                sel = [r for r in mrows if r["agent"] == "g2rl" and r.get("train_steps", OLD_MULTI_STEPS) == t
                       and r["n_agents"] == n and r["map_kind"] == "random"]
                if sel:
                    lines.append(f"| {t} | {n} | {_fmt(_ci(sel, 'isr'))} | {np.mean([r['csr'] for r in sel]):.2f} | "
                                 f"{len(sel)} ({len({r['seed'] for r in sel})}) |")
    return lines


def single_table(rows) -> list[str]:
    rows = latest_learner(rows)
    for r in rows:
        r["moving_cost"] = r["steps"] / r["manhattan"] if r["success"] else None
        r["detour_pct"] = 100.0 * (r["steps"] - r["astar_length"]) / r["astar_length"] if r["success"] else None
        r["succ"] = float(r["success"])
    agents = [a for a in ("g2rl", "g2rl-naive", "global-replan", "local-replan", "dstar-lite", "astar", "random")
              if any(r["agent"] == a for r in rows)]
    lines = ["| map | method | d | moving cost (ours) [95 % CI] | paper | detour % | success % | "
             "ms / step | episodes (seeds) |", "|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for a in agents:
            for j, d in enumerate((50, 100, 150)):
                sel = [r for r in rows if r["agent"] == a and r["map_kind"] == kind and r["distance"] == d]
                if not sel:
                    continue
                paper = PAPER_MC.get((kind, a))
                name = f"{a} ({sel[0]['train_steps']} steps)" if a.startswith("g2rl") else a
                lines.append(f"| {kind} | {name} | {d} | {_fmt(_ci(sel, 'moving_cost'))} | "
                             f"{paper[j] if paper else '—'} | {_fmt(_ci(sel, 'detour_pct'), 1)} | "
                             f"{_fmt(_ci(sel, 'succ'), pct=True)} | {np.mean([r['step_ms'] for r in sel]):.2f} | "
                             f"{len(sel)} ({len({r['seed'] for r in sel})}) |")
    return lines


def multi_table(rows) -> list[str]:
    rows = latest_learner(rows, default=OLD_MULTI_STEPS)
    agents = [a for a in MULTI_AGENTS if any(r["agent"] == a for r in rows)]
    lines = ["| map | method | robots | csr [95 % CI] | isr [95 % CI] | flowtime | makespan | "
             "conflicts / robot | instances (seeds) |", "|---|---|---|---|---|---|---|---|---|"]
    for kind in KINDS:
        for a in agents:
            for n in (32, 64, 128):
                sel = [r for r in rows if r["agent"] == a and r["map_kind"] == kind and r["n_agents"] == n]
                if not sel:
                    continue
                name = a + (" (centralised)" if a in ("prioritised", "cbs") else "")
                if a == "g2rl":
                    name += f" ({sel[0].get('train_steps', OLD_MULTI_STEPS)} steps)"
                lines.append(f"| {kind} | {name} | {n} | {_fmt(_ci(sel, 'csr'))} | {_fmt(_ci(sel, 'isr'))} | "
                             f"{_fmt(_ci(sel, 'flowtime'), 0)} | {np.mean([r['makespan'] for r in sel]):.0f} | "
                             f"{np.mean([r['collisions'] for r in sel]):.2f} | {len(sel)} "
                             f"({len({r['seed'] for r in sel})}) |")
    return lines


def curve_lines(path) -> list[str]:
    if not path or not os.path.exists(path):
        return ["No g2rl training curve recorded (scripts/train_gridnav_g2rl.py writes one)."]
    with open(path) as fh:
        meta = json.load(fh)
    arch = meta.get("arch", {})
    lines = [f"g2rl training run: {meta.get('steps_done')} env steps in {meta.get('train_seconds')} s of training "
             f"(budget asked {meta.get('budget_steps')}; last chunk {meta.get('chunk_minutes')} min), "
             f"{meta.get('episodes')} episodes on {', '.join(meta.get('train_kinds', []))} maps; net width "
             f"{arch.get('width')} / hidden {arch.get('hidden')} (the paper's: 32 / 512), lr {meta.get('lr')}, "
             f"gamma {meta.get('gamma')}, "
             f"epsilon 1 -> {meta.get('eps_end')} over {meta.get('eps_steps')} steps, learning from step "
             f"{meta.get('learn_start')}, a gradient step every {meta.get('train_every')} env steps, target net "
             f"every {meta.get('target_every')}, seed {meta.get('seed')}; training seeds {meta.get('train_seeds')}.",
             ""]
    if meta.get("changes"):
        lines += ["Settings changed during the run (the settings above are the latest): " + "; ".join(
            f"{c['setting']} {c['old']} -> {c['new']} at step {c['step']}" for c in meta["changes"]) + ".", ""]
    lines += ["| env steps | episodes | epsilon | return (last 50 episodes) | success (last 50, exploring) | TD loss | "
              "max Q | greedy success (validation) | greedy moving cost | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|"]

    def f(v, d=2):
        return "n/a" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))

    for p in meta.get("curve", []):
        if not isinstance(p, dict):  # a curve from before the resumable trainer: (step, return, success, ep, wall)
            p = dict(zip(("step", "return50", "success50", "episodes", "wall_s"), p))
        lines.append(f"| {p['step']} | {p.get('episodes')} | {f(p.get('eps'))} | {f(p.get('return50'))} | "
                     f"{f(p.get('success50'))} | {f(p.get('loss'), 5)} | {f(p.get('q_max'))} | "
                     f"{f(p.get('val_success'))} | {f(p.get('val_moving_cost'))} | {p.get('wall_s')} |")
    return lines


def page(args) -> None:
    srows, mrows = _read(SINGLE), _read(MULTI)
    tmpl_path = os.path.join(OUT, "page_template.md")
    with open(tmpl_path) as fh:
        tmpl = fh.read()
    bench = ""
    if os.path.exists(os.path.join(OUT, "bench.txt")):
        with open(os.path.join(OUT, "bench.txt")) as fh:
            bench = fh.read().strip()
    text = (tmpl.replace("{{SINGLE_TABLE}}", "\n".join(single_table(srows)) if srows else "not run yet")
            .replace("{{MULTI_TABLE}}", "\n".join(multi_table(mrows)) if mrows else "not run yet")
            .replace("{{CURVE}}", "\n".join(curve_lines(os.path.join(OUT, "g2rl_curve.json"))))
            .replace("{{LEARNER_CURVE}}", "\n".join(learner_curve_table(srows, mrows)))
            .replace("{{BENCH}}", bench or "not run yet"))
    with open(os.path.join(OUT, "README.md"), "w") as fh:
        fh.write(text)
    print("wrote", os.path.join(OUT, "README.md"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("single")
    s.add_argument("--agents", nargs="+", default=list(PLANNERS))
    s.add_argument("--kinds", nargs="+", default=list(KINDS))
    s.add_argument("--distances", nargs="+", type=int, default=[50, 100, 150])
    s.add_argument("--pairs", type=int, default=10)
    s.add_argument("--seeds", type=int, default=5)
    s.add_argument("--checkpoint", default="/tmp/gridnav-g2rl.pt")
    m = sub.add_parser("multi")
    m.add_argument("--agents", nargs="+", default=[a for a in MULTI_AGENTS if a != "g2rl"])
    m.add_argument("--kinds", nargs="+", default=["random"])
    m.add_argument("--robots", nargs="+", type=int, default=[32, 64, 128])
    m.add_argument("--instances", type=int, default=5)
    m.add_argument("--seeds", type=int, default=2)
    m.add_argument("--cbs-seconds", type=float, default=10.0)
    m.add_argument("--checkpoint", default="/tmp/gridnav-g2rl.pt")
    sub.add_parser("page")
    args = ap.parse_args(argv)
    for k in ("kinds",):
        bad = [x for x in getattr(args, k, []) if x not in KINDS]
        if bad:
            print(f"gridnav_results: error: unknown map kind {bad[0]!r}: expected one of {KINDS}", file=sys.stderr)
            return 2
    {"single": run_single, "multi": run_multi, "page": page}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
