"""Learning across mazes: test solve rate against the number of training mazes (issue 13).

    python scripts/maze_generalise.py run --agents imitation,vin --n 20,100,1000 --seeds 0,1 --test-mazes 1000
    python scripts/maze_generalise.py run --agents vin --n 1000 --seeds 0 --also-32     # + 32x32 transfer
    python scripts/maze_generalise.py run --agents vin --n 1000 --seeds 0 --ballmaze 20  # + BallMaze physics
    python scripts/maze_generalise.py run --agents vin --n 1000 --seeds 0 --icub 20      # + the iCub's eye
    python scripts/maze_generalise.py run --agents reference,exact --seeds 0,1 --test-mazes 1000
    python scripts/maze_generalise.py run --agents vin --n 1000 --seeds 0 --max-wall 600   # resumable: rerun
    python scripts/maze_generalise.py page       # envs/maze/generalise.md and generalise.png from runs

Each (agent, N, seed) run: the seed's `robomaze.maze.split.Split` (train seeds
``seed*100000 ..``, test seeds ``2**30 + seed*100000 ..``), the learner fit on the N
train mazes (`robomaze.agents.generalise` and its vin / ppo modules), then
greedy on the unseen test mazes through TiltMaze-v0 (the same
`evaluate_mazes` for every learner). ``reference`` runs the per-maze planner
(value iteration on each test maze's exact model: an oracle, not a learner) and
uniformly random actions on the same test mazes; ``exact`` runs the VIN's planner with
the rolling rule's own gates (`robomaze.agents.generalise_vin.ExactGatePlanner`, an
oracle: what a perfectly learned VIN does at K = 3 and 40 sweeps per cell). A row (one JSON line in
envs/maze/generalise_runs.jsonl) keeps the metrics of `robomaze run ... --train-mazes N`,
the split, the budget, the per-maze solved bits (for the bootstrap) and the code
revision; a rerun of the same (agent, N, seed, size, budget) replaces its row.
Bands: 95 % percentile bootstrap of the mean over test mazes, stratified by seed
(`robomaze.bench.stats.stratified_bootstrap_ci`, 2000 resamples).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

OUT = os.path.join(ROOT, "envs", "maze")
RUNS = os.path.join(OUT, "generalise_runs.jsonl")
PAGE = os.path.join(OUT, "generalise.md")
FIG = os.path.join(OUT, "generalise.png")
ENV = "robomaze/TiltMaze-v0"
DEFAULT_BUDGETS = {"imitation": 200, "linear-q": 100_000, "vin": 1500, "ppo": 200_000}
CKPT = os.path.join(os.path.expanduser(os.environ.get("ROBOMAZE_VIN_CKPT", "~/.cache/robomaze/vin")))


def _fit_fn(agent: str):
    if agent == "imitation":
        from robomaze.agents.generalise import fit_imitation as f
    elif agent == "linear-q":
        from robomaze.agents.generalise import fit_linear_q as f
    elif agent == "vin":
        from robomaze.agents.generalise_vin import fit_vin as f
    elif agent == "ppo":
        from robomaze.agents.generalise_ppo import fit_ppo as f
    else:
        raise SystemExit(f"unknown agent {agent!r}")
    return f


def _bits(rows) -> str:
    return "".join("1" if r["solved"] else "0" for r in rows)


def _key(row):
    return (row["agent"], row["train_mazes"], row["seed"], row["test_size"], row["env"], row.get("budget"))


def _append(row):
    # Append-only (two runs may write at once); `_load` keeps the last row of each key.
    os.makedirs(OUT, exist_ok=True)
    with open(RUNS, "a") as fh:
        fh.write(json.dumps(row) + "\n")


def _load():
    if not os.path.exists(RUNS):
        return []
    with open(RUNS) as fh:
        rows = [json.loads(line) for line in fh if line.strip()]
    return list({_key(r): r for r in rows}.values())


def _row(agent, n, seed, size, env, budget, summary, rows, split, train_wall_s, extra=None):
    from robomaze.agents.generalise import _optimal_rate
    from robomaze.bench.run import git_revision

    return {"agent": agent, "train_mazes": n, "seed": seed, "test_size": size, "env": env, "budget": budget,
            "test_solve_rate": summary["solve_rate"], "test_moves_over_optimal": summary["moves_over_optimal"],
            "test_mean_return": summary["mean_return"], "test_mazes": summary["n"],
            "test_optimal_rate": _optimal_rate(rows),
            "solved_bits": _bits(rows), "train_wall_s": train_wall_s, "eval_wall_s": summary["wall_time_s"],
            "split": split, "git_rev": git_revision(), "at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            } | (extra or {})


def _current(row) -> bool:
    """A row of the current protocol (the split's default generator arguments)."""
    from robomaze.maze.split import DEFAULT_GEN_KWARGS

    return row.get("split", {}).get("gen_kwargs") == DEFAULT_GEN_KWARGS


def _fit(agent, split, budget, seed, args):
    """Fit one learner; vin trains in resumable chunks (``--max-wall``) with a validation curve."""
    if agent != "vin":
        return _fit_fn(agent)(split.train(), budget=budget, seed=seed)
    from robomaze.agents.generalise_vin import Unfinished
    from robomaze.maze.split import maze_set

    os.makedirs(CKPT, exist_ok=True)
    ck = os.path.join(CKPT, f"vin-n{split.n_train}-s{seed}-b{budget}-{split.record()['generator']}.pt")
    # Validation mazes: the train range's next seeds, never trained on and never in the test set.
    val = maze_set(range(split.train_start + split.n_train, split.train_start + split.n_train + args.validation),
                   split.size, **split.gen_kwargs) if args.validation else None
    kw = {} if args.k_eval is None else {"k_eval": args.k_eval}
    if args.lr_drop_at is not None:
        kw["lr_drop_at"] = args.lr_drop_at
        ck = ck.replace(".pt", f"-drop{args.lr_drop_at:g}.pt")
    try:
        return _fit_fn(agent)(split.train(), budget=budget, seed=seed, checkpoint=ck, validation=val,
                              max_wall_s=args.max_wall, **kw)
    except Unfinished as e:
        print(f"{e} (python {' '.join(sys.argv)})", flush=True)
        raise SystemExit(3)


def run(args):
    from robomaze.agents.generalise import OracleValueIteration, evaluate_mazes
    from robomaze.agents.generalise_vin import ExactGatePlanner
    from robomaze.maze.split import Split, walls_hash

    agents = args.agents.split(",")
    for seed in [int(s) for s in args.seeds.split(",")]:
        for n in [int(v) for v in args.n.split(",")]:
            split = Split(seed=seed, n_train=n, n_test=args.test_mazes, size=16)
            test = split.test()
            for agent in agents:
                if agent == "reference":
                    for name, learner in (("value-iteration (oracle)", OracleValueIteration()), ("random", "random")):
                        s, rows = evaluate_mazes(ENV, learner, test, seed=seed)
                        _append(_row(name, 0, seed, 16, ENV, 0, s, rows, split.record(), 0.0))
                        print(name, seed, s["solve_rate"], flush=True)
                    continue
                if agent == "exact":
                    for k in [float(v) for v in args.exact_k.split(",")]:
                        s, rows = evaluate_mazes(ENV, ExactGatePlanner(k), test, seed=seed)
                        _append(_row(f"vin, exact gates, K = {k:g}(H+W) (oracle)", 0, seed, 16, ENV, 0, s, rows,
                                     split.record(), 0.0))
                        print("exact gates", k, seed, s["solve_rate"], flush=True)
                    continue
                budget = args.budget or DEFAULT_BUDGETS[agent]
                t0 = time.perf_counter()
                learner = _fit(agent, split, budget, seed, args)
                name = agent
                if agent == "vin" and args.k_eval is not None and args.k_eval != 40.0:
                    name = f"vin, acting K = {args.k_eval:g}(H+W)"  # the same training, another acting K
                # A fit resumed from a checkpoint reports its time over every chunk (vin keeps it there).
                fit_s = getattr(learner, "train_s", None)
                train_wall_s = round(fit_s if fit_s is not None else time.perf_counter() - t0, 2)
                tr, _ = evaluate_mazes(ENV, learner, split.train()[:args.train_eval], seed=seed)
                both = evaluate_mazes(ENV, learner, test, seed=seed, modes=("sample", "greedy"))
                (s, rows), (gs, grows) = both["sample"], both["greedy"]
                extra = {"train_solve_rate": tr["solve_rate"], "generalisation_gap": tr["solve_rate"] - s["solve_rate"],
                         "test_greedy_solve_rate": gs["solve_rate"], "greedy_solved_bits": _bits(grows)}
                if getattr(learner, "curve", None):  # vin: (step, train loss, validation label accuracy)
                    extra["curve"] = learner.curve
                    extra["k_eval_per_cell"] = learner.k_per_cell
                    extra["validation_mazes"] = args.validation
                _append(_row(name, n, seed, 16, ENV, budget, s, rows, split.record(), train_wall_s, extra))
                print(agent, n, seed, "train", tr["solve_rate"], "test", s["solve_rate"], f"{train_wall_s} s",
                      flush=True)
                if args.also_32:
                    big = Split(seed=seed, n_train=n, n_test=args.test_mazes, size=32)
                    t32 = big.test(exclude={walls_hash(m) for m in split.train()})
                    s32, r32 = evaluate_mazes(ENV, learner, t32, seed=seed)  # sampled
                    _append(_row(name, n, seed, 32, ENV, budget, s32, r32, big.record(), train_wall_s,
                                 {"train_size": 16}))
                    print("  32x32", s32["solve_rate"], flush=True)
                if args.ballmaze:
                    sb, rb = evaluate_mazes("robomaze/BallMaze-v0", learner, test[: args.ballmaze], seed=seed)
                    _append(_row(name, n, seed, 16, "robomaze/BallMaze-v0", budget, sb, rb, split.record(),
                                 train_wall_s, {"mdp_agreement": sb.get("mdp_agreement")}))
                    print("  BallMaze", sb["solve_rate"], flush=True)
                if args.icub:
                    # The iCub acts on the grid its eye read (`_obs_grid`), never on the true layout.
                    si, ri = evaluate_mazes("robomaze/IcubMaze-v0", learner, test[: args.icub], seed=seed)
                    _append(_row(name, n, seed, 16, "robomaze/IcubMaze-v0", budget, si, ri, split.record(),
                                 train_wall_s, {"mdp_agreement": si.get("mdp_agreement")}))
                    print("  IcubMaze", si["solve_rate"], flush=True)


def _ci(rows):
    from robomaze.bench.stats import stratified_bootstrap_ci

    strata = [np.array([c == "1" for c in r["solved_bits"]], float) for r in rows]
    return stratified_bootstrap_ci(strata, statistic=np.mean, reps=2000, seed=0)


def _fmt(x, p=1):
    return "n/a" if x is None else f"{100 * x:.{p}f} %"


def page(args):
    from robomaze.maze.split import _generator_fingerprint

    every = _load()
    current = [r for r in every if _current(r)]
    gen = _generator_fingerprint()
    # Fingerprints whose cached mazes the current generator was shown to remake exactly
    # (scripts/maze_generator_equivalence.py): their rows ran on the same mazes.
    equiv_path = os.path.join(OUT, "generator_equivalence.json")
    checks = json.load(open(equiv_path)) if os.path.exists(equiv_path) else []
    same = {gen} | {c["old"] for c in checks if c["new"] == gen and c["identical"]}
    rows = [r for r in current if (r.get("split") or {}).get("generator") in same]
    earlier = [r for r in current if (r.get("split") or {}).get("generator") not in same]
    if not rows:
        raise SystemExit(f"no runs of the current protocol in {RUNS}: run `python scripts/maze_generalise.py run ...`")
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["env"], r["test_size"], r["agent"], r["train_mazes"], r.get("budget")), []).append(r)
    lines = [
        "<!-- generated by scripts/maze_generalise.py page: do not edit by hand -->",
        "# Learning across mazes: train on N mazes, solve unseen ones",
        "",
        "The thesis trained the iCub on 20 mazes labelled with their best paths and then",
        "tested it on mazes it had never seen: \"The robot correctly solved all test mazes",
        "that were given to it, giving it a final accuracy rate of 100%\" (seeds/001,",
        "abstract and ch. 5.2). Its test mazes were solved by planning on each maze's",
        "extracted grid; robomaze's per-maze planners (value iteration, SARSA,",
        "Q-learning) do the same, so they carry nothing from maze to maze and their",
        "results are *not* a result on unseen mazes in the learning sense. This page",
        "measures learners that do: fit on a train set of generated mazes, then act with",
        "no model and no further learning on a disjoint test set (`robomaze.maze.split`:",
        "train seeds below 2^30, test seeds above, wall grids of the train set removed",
        "from the test set; each row records its seed ranges).",
        "",
        "Protocol: 16x16 `perfect` mazes at the generator's `difficulty=\"hard\"`, the envs' default",
        "(`robomaze.maze.split.DEFAULT_GEN_KWARGS`), with the corner tie of the tilt MDP drawn",
        "from the law fitted to the MuJoCo board (`robomaze.maze.tie`). The main table holds only",
        f"rows of the current generator (fingerprint `{gen}`, recorded in every row's `split`, or one it",
        "was shown to remake maze for maze: `envs/maze/generator_equivalence.json`, by",
        "`scripts/maze_generator_equivalence.py`); rows",
        "of earlier generators (a deterministic corner tie; hard meaning a finish within the step",
        "limit with probability >= 0.95, where no hard start reached its goal by the diagonals",
        "alone) are listed apart below it, never mixed into a mean. Every learner scores all five actions, action 0 (the random",
        "axis tilt) included, and is fit to the optimal actions of the exact MDP with it",
        "(`robomaze.agents.generalise.vi_labels`). A learner scores the five actions at every",
        "cell of the maze it sees and acts without memory within TiltMaze-v0's per-maze step",
        "limit (3x the optimal expected tilts). Solve rate = test mazes whose goal captured the",
        "ball; the band is the 95 % bootstrap interval of the mean over test mazes, stratified",
        "by seed.",
        "",
        "Floors and references, on the same test mazes: uniformly random actions (the floor);",
        "value iteration on each test maze's exact model, an oracle (it is handed the model): the",
        "ceiling, which the step limit holds below 100 %; and the VIN's own planner run with the",
        "rolling rule's exact gates at K = 3, 40 and 80 sweeps per cell (an oracle too: what a",
        "perfectly learned VIN would do at that K). None of them is ranked with the learners.",
        "",
        "| world | size | agent | N train | seeds | test mazes | test solve rate [95 % CI] | greedy | train solve rate | "
        "gap | solved within optimal tilts | moves / optimal | train wall s | budget |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = {"vin": 0, "imitation": 1, "linear-q": 2, "ppo": 3, "value-iteration (oracle)": 4, "random": 5,
             "vin, exact gates, K = 80(H+W) (oracle)": 6, "vin, exact gates, K = 40(H+W) (oracle)": 7,
             "vin, exact gates, K = 3(H+W) (oracle)": 8}
    for key in sorted(groups, key=lambda k: (k[0], k[1], order.get(k[2], 9), k[3], k[4] or 0)):
        env, size, agent, n, _ = key
        g = groups[key]
        pt, lo, hi = _ci(g)
        tr = [r["train_solve_rate"] for r in g if r.get("train_solve_rate") is not None]
        gap = [r["generalisation_gap"] for r in g if r.get("generalisation_gap") is not None]
        mo = [r["test_moves_over_optimal"] for r in g if r["test_moves_over_optimal"] is not None]
        gr = [r["test_greedy_solve_rate"] for r in g if r.get("test_greedy_solve_rate") is not None]
        greedy = _fmt(np.mean(gr)) if gr else "n/a"
        lines.append(
            f"| {env.split('/')[-1]} | {size} | {agent} | {n if n else '-'} | {len(g)} | {sum(r['test_mazes'] for r in g)} | "
            f"{_fmt(pt)} [{_fmt(lo)}, {_fmt(hi)}] | {greedy} | {_fmt(np.mean(tr)) if tr else 'n/a'} | "
            f"{_fmt(np.mean(gap)) if gap else 'n/a'} | {_fmt(np.mean([r['test_optimal_rate'] for r in g]))} | "
            f"{np.mean(mo):.2f} | {np.mean([r['train_wall_s'] for r in g]):.0f} | {g[0]['budget']} |"
            if mo else
            f"| {env.split('/')[-1]} | {size} | {agent} | {n if n else '-'} | {len(g)} | {sum(r['test_mazes'] for r in g)} | "
            f"{_fmt(pt)} [{_fmt(lo)}, {_fmt(hi)}] | {greedy} | {_fmt(np.mean(tr)) if tr else 'n/a'} | "
            f"{_fmt(np.mean(gap)) if gap else 'n/a'} | n/a | n/a | {np.mean([r['train_wall_s'] for r in g]):.0f} | "
            f"{g[0]['budget']} |")
    if earlier:
        lines += ["", f"Rows of earlier generators ({len(earlier)} runs; fingerprints "
                  f"{', '.join(sorted({(r.get('split') or {}).get('generator') or '?' for r in earlier}))}), "
                  "kept for comparison:", "",
                  "| world | size | agent | N train | seed | test mazes | test solve rate | budget | code |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in sorted(earlier, key=lambda r: (r["env"], r["test_size"], order.get(r["agent"], 9), r["train_mazes"])):
            lines.append(f"| {r['env'].split('/')[-1]} | {r['test_size']} | {r['agent']} | {r['train_mazes'] or '-'} | "
                         f"{r['seed']} | {r['test_mazes']} | {_fmt(r['test_solve_rate'])} | {r.get('budget')} | "
                         f"{r.get('git_rev') or '?'} |")
    revs = sorted({r.get("git_rev") or "?" for r in rows})
    # A run started before its code was committed records the parent revision.
    lines += ["", f"Rows: `envs/maze/generalise_runs.jsonl` ({len(rows)} runs of the current generator, code "
              f"revisions {', '.join(revs)}; {len(every) - len(current)} older rows of an earlier protocol kept "
              "there, not shown).",
              "Budgets: imitation = boosting iterations, linear-q and ppo = env tilts, vin = gradient steps;",
              "'train wall s' is the fit's wall time on the (shared, 2-core) machine that made the row."]
    _figure(groups)  # the current generator's rows only
    lines += ["", "![test solve rate against training mazes](generalise.png)", ""]
    for r in sorted(rows, key=lambda r: -len(r.get("curve") or [])):  # the longest learning curve
        if r.get("curve"):
            lines += ["", f"Learning curve of `{r['agent']}`, N = {r['train_mazes']}, seed {r['seed']} "
                      f"({r['test_size']}x{r['test_size']} test row): training loss (cross entropy on the cells "
                      "it trains on) and validation label accuracy (optimal action ranked first, every labelled "
                      f"cell of {r.get('validation_mazes', 'the')} validation mazes: train-range seeds after the N "
                      f"train seeds; acting K = {r.get('k_eval_per_cell', '?')}(H+W)).", "",
                      "| gradient steps | train loss | validation label accuracy |", "|---|---|---|"]
            lines += [f"| {st} | {lo:.3f} | {_fmt(acc)} |" for st, lo, acc in r["curve"]]
            break
    if os.path.exists(PAGE_NOTES):
        with open(PAGE_NOTES) as fh:
            lines += ["", fh.read().rstrip(), ""]
    with open(PAGE, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print(f"wrote {PAGE} and {FIG}")


PAGE_NOTES = os.path.join(OUT, "generalise_notes.md")


def _figure(groups):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    agents = sorted({k[2] for k in groups if k[0] == ENV and k[1] == 16 and k[3] > 0})
    for agent in agents:
        # Per N, the largest budget run.
        best = {}
        for k in groups:
            if k[0] == ENV and k[1] == 16 and k[2] == agent and (k[3] not in best or (k[4] or 0) > (best[k[3]][4] or 0)):
                best[k[3]] = k
        ns = sorted(best)
        cis = [_ci(groups[best[n]]) for n in ns]
        pts = [c[0] for c in cis]
        ax.plot(ns, pts, marker="o", label=agent)
        ax.fill_between(ns, [c[1] for c in cis], [c[2] for c in cis], alpha=0.2)
    for name, style in (("value-iteration (oracle)", "k--"), ("random", "k:")):
        g = [r for k, v in groups.items() if k[0] == ENV and k[1] == 16 and k[2] == name for r in v]
        if g:
            ax.axhline(_ci(g)[0], color="k", linestyle=style[1:], linewidth=1, label=name)
    ax.axhline(1.0, color="tab:red", linewidth=0.8, alpha=0.5)
    ax.text(20, 1.01, "thesis: 100 % of unseen mazes", color="tab:red", fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("training mazes N")
    ax.set_ylabel("unseen test mazes solved")
    ax.set_ylim(0, 1.08)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("TiltMaze-v0, 16x16, unseen hard mazes, actions sampled from each policy\n"
                 "(95 % bootstrap bands)", fontsize=9)  # one line overflowed the figure
    fig.tight_layout()
    fig.savefig(FIG, dpi=110)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--agents", default="imitation,linear-q,vin,ppo")
    r.add_argument("--n", default="20,100,1000,10000")
    r.add_argument("--seeds", default="0,1,2,3,4")
    r.add_argument("--test-mazes", type=int, default=1000)
    r.add_argument("--budget", type=int, default=None, help="override the agent's default budget")
    r.add_argument("--also-32", action="store_true", help="also evaluate on 32x32 test mazes")
    r.add_argument("--ballmaze", type=int, default=0, metavar="K", help="also run K test mazes on BallMaze-v0")
    r.add_argument("--icub", type=int, default=0, metavar="K",
                   help="also run K test mazes on IcubMaze-v0, from the vision reading")
    r.add_argument("--lr-drop-at", type=float, default=None, metavar="F",
                   help="vin: learning rate / 10 from this fraction of the budget on")
    r.add_argument("--k-eval", type=float, default=None, help="vin: sweeps per cell when acting (default 40)")
    r.add_argument("--exact-k", default="3,40", help="exact: sweeps per cell of the exact-gate planner rows")
    r.add_argument("--train-eval", type=int, default=200, metavar="K", help="train mazes replayed for the train rate")
    r.add_argument("--max-wall", type=float, default=None, metavar="S",
                   help="vin: checkpoint and exit 3 after about S s of training; rerun to resume")
    r.add_argument("--validation", type=int, default=100, metavar="K",
                   help="vin: validation mazes (train range, after the N train seeds) for the learning curve")
    sub.add_parser("page")
    args = p.parse_args()
    if args.cmd == "run":
        run(args)
    else:
        page(args)


if __name__ == "__main__":
    main()
