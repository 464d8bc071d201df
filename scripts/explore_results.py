"""The envs/explore page: every explorer on every map kind, over test maps and seeds.

    python scripts/explore_results.py run   [--maps 20] [--seeds 5] [--max-minutes M]  # episodes -> runs.jsonl
    python scripts/explore_results.py sweep [--maps 10] [--seeds 1]                 # cost-utility lambda sweep
    python scripts/explore_results.py ppo   [--budget 20000] [--maps 5]             # PPO, step mode
    python scripts/explore_results.py page                                          # README.md + plots

Each episode is one row of envs/explore/runs.jsonl (resumable: rows already there
are skipped; the committed copy is runs.jsonl.gz, read when runs.jsonl is absent). Seeds are the outer loop, so a run cut short holds whole seeds.
Test maps are map seeds 1 000 000 + i (robomaze.agents.explore.TEST_MAP_SEED);
PPO trains on map seeds drawn below that. CIs are 95 % percentile bootstrap
intervals of the mean, resampling the episodes of each kind (robomaze.bench.stats).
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

OUT = os.environ.get("EXPLORE_OUT") or os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                     "envs", "explore")  # EXPLORE_OUT: a scratch page
RUNS = os.path.join(OUT, "runs.jsonl")
GRID = np.arange(0.0, 402.0, 2.0)  # path lengths (m) the coverage curves are stored at
EXPLORERS = ("nearest-frontier", "information-gain", "cost-utility", "random-frontier", "frontier-tour")
CLASSICAL = EXPLORERS[:4]  # the lecture's one-step explorers and the floor (frontier-tour: cave and office only)
LAMBDAS = (0.5, 1.0, 2.0, 4.0, 8.0)


# rows of an older world are ignored (and not resumed): 2 = p_occ 0.7 (z_hit), the saturation-only
# stop, runs past the stop; 3 = the line-of-sight frontier stop rule, where each rule would fire
ROW_VERSION = 3


def _key(r):
    lam = r.get("lam")
    return f"{r['agent']}|{'' if lam is None else lam}|{r['kind']}|{r['map']}|{r['seed']}"  # as the tasks spell it


def _episode(task):
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import EXPLORERS as CLASSES
    from robomaze.agents.explore import TEST_MAP_SEED, RandomFrontier, run_episode

    agent, lam, kind, i, seed = task
    if agent == "frontier-tour":  # robomaze.agents.explore_tour, its own module
        from robomaze.agents.explore_tour import FrontierTour as cls
    else:
        cls = CLASSES[agent]
    kw = {"seed": seed} if cls is RandomFrontier else {}
    if lam is not None:
        kw["lam"] = lam
    # run_past_stop: the row is the stopped episode's (identical up to the stop, tested), and the
    # run goes on to 99 % coverage / no frontier / the budget so that T90 is the explorer's even
    # where the stop rule ends the episode below 90 %
    env = gym.make("robomaze/Explore-v0", map_kind=kind, run_past_stop=True)
    row = run_episode(cls(**kw), env, seed=seed * 7919 + i, map_seed=TEST_MAP_SEED + i, keep_curve=True)
    env.close()
    return _row(row, agent, lam, kind, i, seed)


def _row(row, agent, lam, kind, i, seed):
    from robomaze.explore.metrics import path_to

    curve = row.pop("curve")
    p, c = np.asarray(curve["path_m"]), np.asarray(curve["coverage"])
    idx = np.clip(np.searchsorted(p, GRID, side="right") - 1, 0, len(c) - 1)
    at = row.pop("at_stop", "absent")
    if at != "absent":  # a run past the stop: the row holds the stopped episode, plus the run's whole curve
        run = {f"run_{k}": row[k] for k in ("coverage", "path_m", "stop_reason")}
        for level in (90, 95, 99):
            run[f"run_t{level}_m"] = path_to(p, c, level / 100)
        row = dict(at if at is not None else row, truncated=row["truncated"], decide_s=row["decide_s"],
                   map_seed=row["map_seed"], seed=row["seed"])
        row.pop("curve_len", None)
        row.update(run, rule_fired=at is not None)
    row.update(version=ROW_VERSION, agent=agent, lam=lam, kind=kind, map=i, seed=seed, curve=[round(float(v), 4) for v in c[idx]])
    for k, v in list(row.items()):
        if isinstance(v, float) and math.isnan(v):
            row[k] = None
    return row


def _existing():
    """Rows of runs.jsonl, or of the committed runs.jsonl.gz when the plain file is absent."""
    import gzip

    rows = []
    if os.path.exists(RUNS):
        with open(RUNS) as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
    elif os.path.exists(RUNS + ".gz"):
        with gzip.open(RUNS + ".gz", "rt") as fh:
            rows = [json.loads(line) for line in fh if line.strip()]
    return [r for r in rows if r.get("version") == ROW_VERSION]


def _run_tasks(tasks, workers, max_minutes=None):
    import time

    done = {_key(r) for r in _existing()}
    todo = [t for t in tasks if _key(dict(agent=t[0], lam=t[1], kind=t[2], map=t[3], seed=t[4])) not in done]
    print(f"{len(todo)} episodes to run ({len(tasks) - len(todo)} already in {RUNS})", flush=True)
    os.makedirs(OUT, exist_ok=True)
    t0, cpu0 = time.time(), time.process_time()
    with open(RUNS, "a") as fh:
        if workers == 1:  # in process, so that --max-minutes can stop between episodes (resume later)
            rows = map(_episode, todo)
        else:
            pool = ProcessPoolExecutor(max_workers=workers)
            rows = pool.map(_episode, todo, chunksize=4)
        for n, row in enumerate(rows, 1):
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            if n % 50 == 0:
                print(f"  {n}/{len(todo)} ({time.time() - t0:.0f} s wall, {time.process_time() - cpu0:.0f} s CPU)",
                      flush=True)
            if max_minutes is not None and time.time() - t0 > 60 * max_minutes:
                print(f"stopped after {n} episodes at --max-minutes {max_minutes}; run again to resume", flush=True)
                break
        if workers != 1:
            pool.shutdown(cancel_futures=True)


def cmd_run(args):
    KINDS = tuple(args.kinds)

    # the three explorers the targets compare first, seed by seed; the random floor (the longest
    # episodes: it drives to the move budget) after them, so that a run cut short keeps whole seeds
    # of the explorers that matter most
    main = [a for a in EXPLORERS if a != "random-frontier" and a in args.agents]
    order = [("main", 0), ("main", 1), ("random", 0)]
    order += [x for s in range(2, args.seeds) for x in (("main", s), ("random", s - 1))] + [("random", args.seeds - 1)]
    tasks = []
    for group, s in dict.fromkeys(order):  # (seeds = 1 lists random 0 twice)
        if s >= args.seeds:
            continue
        agents = main if group == "main" else [a for a in ["random-frontier"] if a in args.agents]
        tasks += [(a, None, k, i, s) for k in KINDS for i in range(args.maps) for a in agents]
    _run_tasks(tasks, args.workers, args.max_minutes)


def cmd_sweep(args):
    tasks = [("cost-utility", lam, k, i, s) for s in range(args.seeds) for k in ("cave", "office")
             for i in range(args.maps) for lam in LAMBDAS]
    _run_tasks(tasks, args.workers, args.max_minutes)


def cmd_ppo(args):
    import robomaze  # noqa: F401
    from robomaze.agents.explore import evaluate
    from robomaze.agents.explore_ppo import PPOPolicy, train

    import time

    t0 = time.time()
    model = train(seed=0, budget=args.budget)
    train_s = time.time() - t0
    t1 = time.time()
    rows = evaluate(lambda: PPOPolicy(model), seed=0, n_maps=args.maps, env_kwargs={"mode": "step"}, keep_curve=True)
    eval_s = time.time() - t1
    with open(RUNS, "a") as fh:
        for r in rows:
            kind, i = r.pop("kind"), r["map_seed"] - 1_000_000
            out = _row(r, "ppo", None, kind, i, 0)
            out.update(budget=args.budget, train_s=round(train_s, 1), eval_s=round(eval_s, 1),
                       load=round(os.getloadavg()[0], 1))
            fh.write(json.dumps(out) + "\n")
    print(f"ppo: {len(rows)} episodes after {args.budget} steps ({train_s:.0f} s of training, {eval_s:.0f} s of "
          f"evaluation, load {os.getloadavg()[0]:.1f})")


def cmd_randomstep(args):
    """The step-mode floor beside PPO: a uniformly random heading every step."""
    from robomaze.agents.explore import evaluate

    class RandomStep:
        def __init__(self):
            self.rng = np.random.default_rng(0)

        def __call__(self, obs, info):
            return int(self.rng.integers(8))

    rows = evaluate(RandomStep, seed=0, n_maps=args.maps, env_kwargs={"mode": "step"}, keep_curve=True)
    with open(RUNS, "a") as fh:
        for r in rows:
            kind, i = r.pop("kind"), r["map_seed"] - 1_000_000
            fh.write(json.dumps(_row(r, "random-step", None, kind, i, 0)) + "\n")
    print(f"random-step: {len(rows)} episodes")


def cmd_band(args):
    """What each stop rule still counts at the end of nearest-frontier episodes -> band.json: the
    saturation rule's band (its unknown cells, and how many are true wall: rock no beam can reach),
    and the frontier rule's view (the unknown cells a reachable frontier sees in line of sight, the
    most any one cluster sees, and how many of them are true wall)."""
    import cv2
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import TEST_MAP_SEED, NearestFrontier
    from robomaze.explore import L_FREE, L_OCC
    from robomaze.explore import kernels as K
    from robomaze.explore.world import VIEW_RAYS

    out = []
    for kind in ("cave", "rooms", "office", "open"):
        for i in range(args.maps):
            env = gym.make("robomaze/Explore-v0", map_kind=kind)
            obs, info = env.reset(seed=i, options={"map_seed": TEST_MAP_SEED + i})
            pol = NearestFrontier()
            while True:
                obs, _, term, trunc, info = env.step(pol(obs, info))
                if term or trunc:
                    break
            w = env.unwrapped.world
            band = w.observable()
            unk = w.unknown & band
            # the frontier rule's view, every cluster counted in full (the rule itself stops early)
            fm = K.frontier_mask(w.logodds, L_FREE, L_OCC)
            fm[~np.isfinite(w.plan()[0])] = 0
            n, labels = cv2.connectedComponents(fm, connectivity=8)
            rr, cc = np.nonzero(fm)
            lab = labels[rr, cc].astype(np.int64)
            o = np.argsort(lab, kind="stable")
            stamp = np.zeros(w.logodds.shape, np.int64)
            counts = K.visible_unknown(w.logodds, np.stack([rr[o], cc[o]], 1).astype(np.int64), lab[o], max(n, 1),
                                       L_FREE, L_OCC, w.sensor.z_max, w.cell, VIEW_RAYS, stamp, 0)
            seen = (stamp > 0) & w.unknown
            out.append({"kind": kind, "map": i, "seed": i, "stop_reason": info["stop_reason"],
                        "coverage": w.coverage(), "mean_entropy": float(w.hgrid[band].mean()),
                        "band": int(band.sum()), "unknown": int(unk.sum()), "unknown_wall": int((unk & w.walls).sum()),
                        "clusters": int(n - 1), "view_max": int(counts.max()) if n > 1 else 0,
                        "view": int(seen.sum()), "view_wall": int((seen & w.walls).sum())})
            print(out[-1], flush=True)
    with open(os.path.join(OUT, "band.json"), "w") as fh:
        json.dump(out, fh, indent=0)


def cmd_ownstop(args):
    """Where the robot's own stop rule ends the mission when the truth's 99 % end is off
    (cover_stop=1.0): nearest-frontier on the first test maps of each kind -> own_stop.json."""
    import time

    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import TEST_MAP_SEED, NearestFrontier, run_episode

    out = []
    t0 = time.process_time()
    for kind in ("cave", "rooms", "office", "open"):
        for i in range(args.maps):
            env = gym.make("robomaze/Explore-v0", map_kind=kind, cover_stop=1.0)
            r = run_episode(NearestFrontier(), env, seed=i * 7919, map_seed=TEST_MAP_SEED + i, keep_curve=True)
            from robomaze.explore.metrics import path_to

            p, c = np.asarray(r["curve"]["path_m"]), np.asarray(r["curve"]["coverage"])
            out.append({"kind": kind, "map": i, "stop_reason": r["stop_reason"], "coverage": r["coverage"],
                        "path_m": r["path_m"], "t99_m": path_to(p, c, 0.99),
                        "unknown_free_m2": r["unknown_free_m2"]})
            print(out[-1], flush=True)
    with open(os.path.join(OUT, "own_stop.json"), "w") as fh:
        json.dump({"rows": out, "cpu_s": round(time.process_time() - t0, 1),
                   "load": round(os.getloadavg()[0], 1)}, fh, indent=0)


def _saved(name: str):
    """A study's saved JSON under the page folder, or None where that study was not run."""
    path = os.path.join(OUT, name)
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        return json.load(fh)


def _t90_table(rows: dict) -> list[str]:
    """T90 per explorer and as a ratio to nearest-frontier's, as the office diagnosis saves it."""
    return (["| explorer | T90 (m) | / nearest-frontier's |", "|---|---|---|"]
            + [f"| {v} | {r['t90_m']:.0f} | {r['ratio']:.2f} |" for v, r in rows.items()] + [""])


def _office_text():
    """The office T90 diagnosis (scripts/explore_office_diag.py -> office_diag.json)."""
    d = _saved("office_diag.json")
    if d is None:
        return []
    lines = ["## Why the informed explorers do not win on office maps", ""]
    for kind in ("office", "cave"):
        if f"lam_{kind}" not in d:
            continue
        lam = d[f"lam_{kind}"]
        lines += [f"T90 on {lam['maps']} {kind} *training* maps (`python scripts/explore_office_diag.py lam --kind {kind} "
                  f"--maps {lam['maps']}`; map seeds 100+, apart from the test maps):", ""] + _t90_table(lam["rows"])
    if "walls" in d:
        wl = d["walls"]
        lines += [f"How much of the gain estimate lies behind true walls, along cost-utility episodes (`python "
                  f"scripts/explore_office_diag.py walls --maps {wl['maps']}`; the truth is read for this table "
                  "only):", "", "| kind | decisions | share of the estimated gain behind true walls | rank agreement "
                  "with the estimate on a map whose walls are known (Spearman) |", "|---|---|---|---|"]
        lines += [f"| {k} | {r['decisions']} | {r['behind']:.2f} | {r['spearman']:.2f} |" for k, r in wl["rows"].items()]
        lines.append("")
    if "junk" in d:
        jk = d["junk"]
        lines += [f"Targets chosen before 90 % coverage from which fewer than 10 unknown cells are in sight (`python "
                  f"scripts/explore_office_diag.py junk --maps {jk['maps']}`):", "",
                  "| kind, explorer | decisions | share of targets | share of path |", "|---|---|---|---|"]
        lines += [f"| {k} | {r['decisions']} | {100 * r['share']:.1f} % | {100 * r['path_share']:.1f} % |"
                  for k, r in jk["rows"].items()]
        lines.append("")
    if "variants" in d:
        va = d["variants"]
        lines += [f"Two gain variants tried and dropped, office training maps (`python scripts/explore_office_diag.py "
                  f"variants --maps {va['maps']}`):", ""] + _t90_table(va["rows"])
    return lines + [OFFICE_WHY, ""]


def _tour_text(rows):
    """frontier-tour: its choice on training maps (tour_tune.json) and its test-map rows beside the others."""
    path = os.path.join(OUT, "tour_tune.json")
    lines = ["## Planning the order of the frontier clusters (`frontier-tour`)", "",
             "`robomaze.agents.explore_tour.FrontierTour` orders the nearest (up to 12) reachable frontier "
             "clusters into one open tour from the robot and drives to its first cluster; every decision plans "
             "again. The tour minimises J = lambda x L + sum_i w_i t_i (L the tour's length, t_i the path driven "
             "before cluster i is reached, w_i its utility), the cost-utility trade-off over a whole tour: the "
             "second term is the area above the utility-vs-path curve the tour would draw (a weighted "
             "minimum-latency tour), and it adds up edge by edge, so Held and Karp's subset programme finds "
             "the best order exactly (tested against brute force). Path lengths between clusters are Dijkstra's "
             "on the robot's map; only the belief is read. This is the order planning of TARE's global level "
             "and of TSP goal selection (Kulich et al. 2011), with the lecture's utility in the tour's cost.", ""]
    if os.path.exists(path):
        with open(path) as fh:
            d = json.load(fh)
        for kind in ("office", "cave"):
            if kind not in d or not d[kind]["maps"]:
                continue
            lines += [f"Choosing the setting on {d[kind]['maps']} {kind} *training* maps (map seeds 100+, reset "
                      "seed = map; `python scripts/explore_tour_tune.py`), T90 on the run past the stop:", "",
                      "| variant | T90 (m) | / nearest-frontier's |", "|---|---|---|"]
            names = {"tour:none:1": "tour, length only (the shortest open tour)",
                     "tour:gain:0": "tour, gain-weighted latency, lambda 0", "tour:gain:10": "... lambda 10 bits",
                     "tour:gain:100": "... lambda 100 bits", "tour:size:0": "tour, size-weighted latency, lambda 0 "
                     "(**the default**)", "tour:size:200": "... lambda 200 cells"}
            lines += [f"| {names.get(v, v)} | {r['t90_m']:.0f} | {r['ratio']:.2f} |" for v, r in d[kind]["rows"].items()]
            lines.append("")
    lines += ["A wall-completion prior (an unknown run of up to 4 cells between two occupied cells of one row or "
              "column taken for the unhit rest of the wall, and clusters facing only such runs set aside) changed "
              "the choice on 1 of the 12 office training maps, with the nearest and with the length-only tour "
              "alike, and was dropped: it found almost no dashed faces to set aside. Looking at the belief instead "
              "(a light check, not a script): of the 404 targets nearest-frontier picked before 90 % coverage on 4 "
              "office training maps, 235 lay on free cells that a 3 x 3 opening of the free space removes, streaks "
              "one or two cells wide that missed returns (z_fail, read as max range) carve through doors and "
              "walls; path to them gained coverage at the same rate per metre as path to the others (0.0041 vs "
              "0.0044 per m).", ""]
    for kind in ("office", "cave"):
        nf = [r for r in rows if r["agent"] == "nearest-frontier" and r["kind"] == kind]
        rs = [r for r in rows if r["agent"] == "frontier-tour" and r["kind"] == kind]
        if not rs:
            continue
        ratio, n = _ratio_ci(rs, nf)
        lines.append(f"Test maps, {kind}: frontier-tour's T90 / nearest-frontier's {_fmt(ratio, False, 2)} over "
                     f"{n} (map, seed) pairs (target <= 0.85).")
    lines += ["", "Reading it: on the training maps no order of the *current* clusters, exact or weighted, came "
              "near the 15 % the issue asks on offices, and the spread between maps (0.73 to 1.20 for the "
              "default) is wider than its mean difference from nearest-first. A likely reason, not measured: "
              "the tour plans over the clusters the map shows now, and in an office much of what is left is "
              "rooms whose doors are not yet frontiers, so each decision plans over a new set and the planned "
              "order is replaced before it pays. Planning over the unseen rooms would need a prediction of "
              "them (a map-prediction prior), not a better solver.", ""]
    return lines


def _budget_text(rows):
    """random-frontier against the move budget: is 4000 moves the faithful setting?"""
    rf = [r for r in rows if r["agent"] == "random-frontier"]
    cl = [r for r in rows if r["agent"] in ("nearest-frontier", "information-gain", "cost-utility")]
    if not rf or not cl:
        return []
    out = ["", "### random-frontier and the move budget", "",
           "| kind | random-frontier: ended >= 95 % | ... ran out of moves | ... path at the end (m, mean) | "
           "... path to 95 % where reached (m, mean) | the three one-step explorers: path at the end (m, mean / "
           "max) |", "|---|---|---|---|---|---|"]
    for kind in ("cave", "rooms", "office", "open"):
        a = [r for r in rf if r["kind"] == kind]
        b = [r for r in cl if r["kind"] == kind]
        if not a:
            continue
        t95 = [r["run_t95_m"] for r in a if r.get("run_t95_m") is not None]
        out.append(f"| {kind} | {100 * np.mean([r['coverage'] >= 0.95 for r in a]):.0f} % of {len(a)} | "
                   f"{100 * np.mean([r['stop_reason'] == 'budget' for r in a]):.0f} % | "
                   f"{np.mean([r['path_m'] for r in a]):.0f} | {np.mean(t95):.0f} ({len(t95)}) | "
                   f"{np.mean([r['path_m'] for r in b]):.0f} / {max(r['path_m'] for r in b):.0f} |")
    budget_m = np.mean([r["path_m"] for r in rf if r["stop_reason"] == "budget"])
    means = [np.mean([r["path_m"] for r in cl if r["kind"] == k]) for k in sorted({r["kind"] for r in cl})]
    cut = [r for r in cl if r["stop_reason"] == "budget"]
    cut_txt = ", ".join(f"{n} {a} {k}" for (a, k), n in sorted(
        {(r["agent"], r["kind"]): sum((q["agent"], q["kind"]) == (r["agent"], r["kind"]) for q in cut)
         for r in cut}.items()))
    out += ["", f"The budget stays at 4000 cell moves ({budget_m:.0f} m of path on average where it cut "
            f"random-frontier). It is {budget_m / max(means):.1f}-{budget_m / min(means):.1f}x the mean path at "
            f"which the three one-step explorers end, kind by kind, and it cut {len(cut)} of their {len(cl)} "
            f"episodes ({cut_txt or 'none'}); a floor that picks a frontier at random "
            "criss-crosses the map and needs more. Raising the budget until random-frontier passes would "
            "only measure patience: the >= 95 % target is met by every explorer that chooses its frontier, "
            "and the random floor's 69 % (none of it a premature stop) is its honest score, as a trivial "
            "policy's should be.", ""]
    return out


def _ppo_text():
    d = _saved("ppo_check.json")
    if d is None:
        return []
    out = ["", "### Why PPO scores 0 %: a small check", "",
           f"`python scripts/explore_ppo_check.py --budget {d['budget']} --steps {d['steps']}` (the quick preset's "
           f"PPO, {d['train_s']:.0f} s of training at load {d['load']}; the first cave and office test maps, "
           f"{d['steps']} steps each):", "",
           "| policy, map | moves made | refused moves | longest run of one repeated refused move | coverage |",
           "|---|---|---|---|---|"]
    out += [f"| {k} | {r['moved']} | {r['refused']} | {r['longest_repeat_refused']} | {100 * r['coverage']:.1f} % |"
            for k, r in d["rows"].items()]
    rows = d["rows"]
    det = [v for k, v in rows.items() if k.startswith("ppo deterministic")]
    smp = [v for k, v in rows.items() if k.startswith("ppo sampled")]
    rnd = [v for k, v in rows.items() if k.startswith("random heading")]
    out += ["", PPO_WHY, "",
            f"Measured: acted deterministically, the policy made {min(v['moved'] for v in det)}-"
            f"{max(v['moved'] for v in det)} moves and then repeated one refused move for the remaining "
            f"{min(v['longest_repeat_refused'] for v in det)}-{max(v['longest_repeat_refused'] for v in det)} "
            f"steps; with its actions sampled it kept moving and covered {100 * min(v['coverage'] for v in smp):.0f}-"
            f"{100 * max(v['coverage'] for v in smp):.0f} % in {d['steps']} steps, where a random heading covers "
            f"{100 * min(v['coverage'] for v in rnd):.0f}-{100 * max(v['coverage'] for v in rnd):.0f} %. So the 0 % is "
            "first this trap, then a budget far too small to learn exploring: sampled, it is about a "
            "random walk. (The check's PPO is the quick preset's; the page's 30 000-step PPO drove 0-2 m, the same "
            "signature, but was not re-run here.) This is reported, not mended: the evaluation stays deterministic like every other "
            "agent's, and the env stays as documented (a mend would scan on a refused move, or give the policy "
            "memory; either changes what PPO is measured on).", ""]
    return out


PPO_WHY = """In step mode a move the map does not allow leaves the robot in place and takes no scan, so
the next observation is the same; a policy acted deterministically (as the evaluation does,
`predict(deterministic=True)`) then picks the same refused move again, for ever: the page's PPO
episodes drove 0-2 m in 4000 steps."""


def _own_text():
    path = os.path.join(OUT, "own_stop.json")
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        rows = json.load(fh)["rows"]
    lines = ["", "Where the robot's own rule ends the mission with the truth's 99 %% end off (`python "
             "scripts/explore_results.py ownstop --maps %d`: nearest-frontier, `cover_stop=1.0`, test maps 0-%d):"
             % (len({r["map"] for r in rows}), max(r["map"] for r in rows)), "",
             "| kind | episodes | ended by the frontier rule | ... by the budget | coverage at the end (%) | "
             "path at the end (m) | path to 99 % (m) |", "|---|---|---|---|---|---|---|"]
    for kind in ("cave", "rooms", "office", "open"):
        rs = [r for r in rows if r["kind"] == kind]
        if not rs:
            continue
        t99 = [r["t99_m"] for r in rs if r["t99_m"] is not None]
        lines.append(f"| {kind} | {len(rs)} | {sum(r['stop_reason'] == 'explored' for r in rs)} | "
                     f"{sum(r['stop_reason'] == 'budget' for r in rs)} | "
                     f"{100 * min(r['coverage'] for r in rs):.1f}-{100 * max(r['coverage'] for r in rs):.1f} | "
                     f"{np.mean([r['path_m'] for r in rs]):.0f} | "
                     + (f"{np.mean(t99):.0f} ({len(t99)} reach it)" if t99 else "n/a") + " |")
    return lines + [""]


def _band_text():
    band = _saved("band.json")
    if band is None:
        return []
    if "view" not in band[0]:
        return []  # a band.json of the saturation rule alone (an older page)
    lines = ["", "What each rule still counts at the end of nearest-frontier episodes (`python "
             "scripts/explore_results.py band --maps %d`, test maps 0-%d, seed = map; the counted cells that are "
             "true wall are read on the truth, for this table only):" % (len({b["map"] for b in band}),
             max(b["map"] for b in band)), "",
             "| kind | map | end | coverage (%) | saturation band: mean entropy (nats) | ... unknown cells | "
             "... of them true wall | frontier rule: reachable clusters | ... most unknown cells one sees | "
             "... unknown cells in sight | ... of them true wall |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for b in band:
        lines.append(f"| {b['kind']} | {b['map']} | {b['stop_reason']} | {100 * b['coverage']:.1f} | "
                     f"{b['mean_entropy']:.3f} | {b['unknown']} | {b['unknown_wall']} "
                     f"({100 * b['unknown_wall'] / max(b['unknown'], 1):.0f} %) | {b['clusters']} | {b['view_max']} | "
                     f"{b['view']} | {b['view_wall']} ({100 * b['view_wall'] / max(b['view'], 1):.0f} %) |")
    return lines + [""]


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
    """One stratum of every episode of the kind (maps and seeds resampled together)."""
    return [[r[key] for r in rows if r[key] is not None]]


def _ratio_ci(rows_x, rows_nf, reps=1000, seed=0, key="run_t90_m"):
    """T90(x) / T90(nearest-frontier): ratio of means over the (map, seed) pairs where both reach 90 %
    (``key`` run_t90_m: on the run past the stop, the explorer's own T90; t90_m: within the stopped
    episode)."""
    nf = {(r["map"], r["seed"]): r.get(key) for r in rows_nf}
    pairs = [(r[key], nf[(r["map"], r["seed"])]) for r in rows_x
             if r.get(key) is not None and nf.get((r["map"], r["seed"])) is not None]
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
        line, = ax.plot(GRID, c.mean(0), label=f"{a} (n={len(rs)})")
        ax.fill_between(GRID, lo, hi, alpha=0.25)
        ax.plot([np.mean([r["path_m"] for r in rs])], [100 * np.mean([r["coverage"] for r in rs])], "o",
                color=line.get_color(), ms=5)
    ax.axhline(90, color="grey", lw=0.5, ls="--")
    ax.set(xlabel="path length (m)", ylabel="coverage (%)",
           title=f"{kind}: coverage vs path (mean, 95 % CI; dot: mean stop)",
           ylim=(0, 100), xlim=(0, GRID[-1]))
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


INTRO = """# Exploration (`robomaze/Explore-v0`)

![truth (left) and the robot's belief (right): frontiers green, candidate targets orange, the chosen one magenta, the path blue](frame.png)

Autonomous exploration of an unknown map after the robotic-exploration lecture
of seeds/002 (NAVARCH/EECS 568, Ghaffari): occupancy-grid mapping with a range
sensor, nearest-frontier exploration (Yamauchi 1997), information-gain
exploration, the cost-utility trade-off, and stopping when the map's entropy
saturates. Reference settings (REFERENCES.md, "Exploration"; Ghaffari Jadidi et
al., IJRR 2019): 20 x 20 m, 0.2 m cells, 10 beams, z_max 5 m, z_hit 0.7,
sigma_hit 0.05 m; prior 0.5, free < 0.35, occupied > 0.65; p_sat 0.05
(h_sat = 0.199 nats); relative information contribution over a window of 30
below 5e-3. No maintained occupancy-grid exploration env for Gymnasium exists
on PyPI.

## The world (`robomaze.explore`, NumPy + OpenCV + numba, no Gymnasium)

* **Maps** (`maps.py`), 100 x 100 cells, seeded: `cave` (the 4-5 cellular
  automaton at 0.4 m, upsampled), `rooms` (labmaze's `RandomMaze`, 21 x 21,
  scaled to cells, walls thinned to ~0.6 m), `office` (a horizontal and a
  vertical 1.6 m corridor, rows of 3-6 m rooms with 0.2 m walls and 1 m doors,
  some doors between rooms), `open` (a hall with 6-12 boxes and pillars). Free
  pockets cut off from the largest region are filled, so the true free area is
  what the robot can reach. `map=` takes a PNG (dark = wall) or a text map
  (`#` wall, `.` free, `S` start: the maze layout characters), `map_scale`
  cells per character or pixel.
* **Sensor**: `beams` beams over `fov` (full circle by default: the reference
  gives no field of view; a full-circle sensor spins, each scan starting at a
  random phase of the beam spacing) up to `z_max`, the beam model of
  Probabilistic Robotics 6.3: z_hit 0.7 (true range + N(0, 0.05 m)),
  z_short 0.2 (an exponential, 1/m, truncated at the true range), z_rand 0.05
  (uniform), z_fail 0.05 (a max-range reading). Only z_hit and sigma_hit are the
  reference's; the other weights are this world's choice.
* **Mapping**: log-odds occupancy with an inverse sensor model: logit(0.3) on
  the cells a beam crosses, logit(0.7) on its end cell (p_occ = z_hit: an end
  point is an obstacle when the reading is a hit; none for a max-range
  reading, which clears up to z_max: a mapper cannot tell a missed return from
  open space); one clamp per scan to p in [0.01, 0.99]. The numba update equals
  the plain NumPy one (`robomaze.explore.reference`, tested). Until this page
  the end cell took logit(0.9): about 42 % of wall hits end in the free cell
  before the face (sigma_hit 0.05 m against 0.2 m cells), and +2.2 per such
  hit outweighed -0.85 per crossing beam, so wall-adjacent free cells drifted
  occupied and no explorer could pass 94.5-94.9 % coverage of a cave, however
  long it drove (3 test maps, 400-900 m, no stop rule; 99 % with 0.7).
* **Entropy and the stop rules** (the same for every explorer, so when to stop is
  part of the score; both read the robot's belief only): binary entropy per
  cell, kept with the map. The default, `stop_rule="frontier"`, ends the
  mission when no reachable frontier is still observable ("explored"): for
  every 8-connected frontier cluster the robot can reach through known-free
  space, the unknown cells that a beam from one of its cells could end on
  within z_max, along a line of sight through known-free cells (the first cell
  that is not free ends the line: an unknown one is counted, a known wall
  blocks, so nothing behind a known wall or behind the first unknown cell
  counts), and the mission goes on while one cluster sees at least
  `min_frontier` (10) of them (numba, `kernels.visible_unknown`; tested on
  hand-made beliefs: it stops when all that is observable is seen, ignores
  sealed rock and unknown rooms behind known walls, and goes on while a
  room behind a door is unseen). `stop_rule="saturation"` is the lecture's
  map-exploration termination as a mean (slides 31-38): the mean entropy over
  the cells within z_max of known free space, less interior rock (unknown
  regions that touch no known free cell), falls to H(p_sat) ("saturated").
  The lecture's bound is the sup of the mean for a *completely* explored map,
  a necessary condition; as a stop it fires with up to 22 % of the counted
  cells unknown (below), which is why it is no longer the default. Every
  episode records where each rule (and the RIC rule) would fire. The mission
  also ends at 99 % coverage ("covered", the issue's), when no frontier is
  reachable ("no_frontier") or at the budget of 4000 moves.
* **Motion**: one 8-connected cell per move, a scan after every move, only into
  cells the robot's own map holds free, no corner cutting; a move into a true
  wall the map wrongly holds free is stopped by a bumper that marks the wall
  (tested: the robot never enters a wall).

**Simplifications**, where the world is easier than a robot: the pose is known
exactly (no SLAM, unlike the lecture's IIG with pose uncertainty); the robot is
a point on the grid; the sensor spins. **Departure from the issue's wording**:
the relative information contribution (RIC, with REFERENCES.md's window of 30
and 5e-3) is not a mission stop here. In the lecture it is the convergence
test of the IIG *planner* (slides 28-30, "when to stop planning", its Q2),
while the mission's end ("when to terminate", Q1) is the saturation corollary.
As a mission stop it ended 93 % of the cave and 96 % of the rooms episodes
of the last page, at 90.8 % and 91.7 % mean coverage. It stays an option (`ric_threshold` > 0), and every
episode records where it would have fired (`ric_would_stop_cov`; below).
**Second departure**: the mission's stop is not the issue's saturation mean
but the line-of-sight frontier rule (`stop_rule="frontier"`): the mean fired
with 15-54 m² of floor unseen on office and open maps (the last page: 90.6 %
and 92.8 % mean coverage where it fired), for the reason given below. The
saturation mean stays as `stop_rule="saturation"`, and every episode records
where it would have fired (`saturation_would_stop_cov`).

## The env

`gym.make("robomaze/Explore-v0", map_kind="cave")`. `mode="goal"` (default):
`Discrete(32)`, the index of a frontier target (8-connected frontier clusters,
each's cell nearest its centroid; clusters of >= 10 cells, 2 m, first, each
group nearest first); a Dijkstra planner on the known map drives there.
`mode="step"`: `Discrete(8)` headings. Observation: `crop` (2 x 64 x 64 uint8,
occupancy probability and known, robot-centred), `pose`, `candidates` (offset,
path length, cluster size) and `mask`; `info["belief"]` is the robot's log-odds
map. Reward: the entropy reduction in bits minus 1 bit per metre. The class
docstring is the full reference.

## The explorers (`robomaze.agents.explore`)

| name | rule |
|---|---|
| `nearest-frontier` | Yamauchi 1997: the frontier with the shortest path on the known map (Dijkstra) |
| `information-gain` | the frontier whose scan (36 rays) has the largest expected entropy reduction, by ray casting on the belief: a ray reaches a cell with the probability that the cells before it are free; an unknown cell blocks with the share of known cells that are occupied (the prior 0.5 would make unknown space opaque) |
| `cost-utility` | u = gain (bits) - lambda * path (m), lambda = 1 bit/m (swept below) |
| `random-frontier` | a uniformly random reachable frontier (the floor) |
| `frontier-tour` | (`robomaze.agents.explore_tour`) the first cluster of the exact open tour over the 12 nearest clusters that minimises lambda x length + sum of cluster size x path before reaching it; lambda 0 (section "Planning the order of the frontier clusters") |
| `ppo` | stable-baselines3 PPO in step mode, NatureCNN on the crop + MLP on the pose, trained on maps apart from the test maps |

Frontier clusters under 10 cells are passed over while larger ones exist
(Yamauchi's "larger than the robot"); most are sensor noise in mapped space.

## Metrics

`coverage` (known free area / true free area, at the stop), `t90_m` / `t99_m`
(path length to 90 % / 99 % coverage; n/a when never reached), `auc` (mean
coverage over path lengths 0-400 m, the stop's coverage held after it),
`map_accuracy` (free cells held free and wall faces held occupied, over the free
cells and the walls next to them), `path_m`, `premature_stop` (a stop-rule end
below 95 % coverage). Coverage against time is coverage against path here: the
robot drives at constant speed and every move takes one scan.

## Results
"""


def _targets(rows):
    out = ["## The issue's targets", "", "| check | target | measured | met |", "|---|---|---|---|"]
    for kind in ("cave", "office"):
        nf = [r for r in rows if r["agent"] == "nearest-frontier" and r["kind"] == kind]
        for a in ("information-gain", "cost-utility", "frontier-tour"):
            rs = [r for r in rows if r["agent"] == a and r["kind"] == kind]
            if not rs:
                continue
            ratio, n = _ratio_ci(rs, nf)
            inside, n_in = _ratio_ci(rs, nf, key="t90_m")
            also = (f"; within the stopped episodes {_fmt(inside, False, 2)} ({n_in} pairs)" if inside
                    else f"; within the stopped episodes n/a ({n_in} pairs)")
            if ratio is None:
                out.append(f"| {a} T90 on {kind} | <= 0.85x nearest-frontier's | n/a ({n} pairs reach 90 %) | no |")
            else:
                out.append(f"| {a} T90 on {kind} | <= 0.85x nearest-frontier's | {_fmt(ratio, False, 2)} "
                           f"({n} pairs){also} | {'yes' if ratio[0] <= 0.85 else 'no'} |")
    for a in (*EXPLORERS, "ppo", "random-step"):
        rs = [r for r in rows if r["agent"] == a]
        if rs:
            frac = np.mean([r["coverage"] >= 0.95 for r in rs])
            prem = np.mean([r["premature_stop"] for r in rs])
            out.append(f"| {a}: ends with >= 95 % coverage | on >= 95 % of episodes | {100 * frac:.0f} % of "
                       f"{len(rs)} (premature stops {100 * prem:.0f} %) | {'yes' if frac >= 0.95 else 'no'} |")
    out += ["", "An explorer that misses the >= 95 % target with no premature stop was ended by the move budget "
            "(4000 moves) first: its own inefficiency, not the stop rule (`What ends the episodes`).", "",
            "T90 is read on each explorer's run past the stop (`run_past_stop=True`, identical to the stopped "
            "episode up to the stop, tested), so that an episode the stop rule ends below 90 % still "
            "has one; the ratio is of means over the (map, seed) pairs where both explorers reach 90 %, CI by "
            "resampling the pairs. The figure within the stopped episodes is beside it."]
    return out


def _fires(rs, name):
    """Coverage where rule ``name`` (ric / saturation / frontier) would fire, over the episodes where
    it does: (CI text, share of those below 95 %)."""
    cov = [r[f"{name}_would_stop_cov"] for r in rs if r.get(f"{name}_would_stop_cov") is not None]
    if not cov:
        return f"never (0 of {len(rs)})", "n/a"
    return (_fmt(_ci_mean([cov]), True) + f" ({len(cov)} of {len(rs)} fire)",
            f"{100 * np.mean([c < 0.95 for c in cov]):.0f} %")


def _findings(rows):
    """Which end closes the classical explorers' episodes on each kind, and where each stop rule
    (the default line-of-sight frontier rule, the saturation mean, the RIC rule) would fire."""
    from robomaze.explore.world import entropy

    h_sat, h_clamp = float(entropy(0.05)), float(entropy(0.01))
    slack = (h_sat - h_clamp) / (np.log(2.0) - h_clamp)
    ends = ("explored", "covered", "no_frontier", "budget")
    out = ["## What ends the episodes", "",
           "| kind | episodes | " + " | ".join(e.replace("_", " ") for e in ends) + " | coverage at the end (%) "
           "| frontier rule fires at coverage (%) | ... below 95 % | saturation rule would fire at coverage (%) "
           "| ... below 95 % | RIC rule would fire at coverage (%) | ... below 95 % |",
           "|---|---|" + "---|" * (len(ends) + 7)]
    for kind in sorted({r["kind"] for r in rows}):
        rs = [r for r in rows if r["kind"] == kind and r["agent"] in CLASSICAL]
        if not rs:
            continue
        n = len(rs)
        cells = [f"| {kind}", str(n), *(f"{100 * sum(r['stop_reason'] == e for r in rs) / n:.0f} %" for e in ends),
                 _fmt(_ci_mean([[r["coverage"] for r in rs]]), True)]
        for name in ("frontier", "saturation", "ric"):
            cells += list(_fires(rs, name))
        out.append(" | ".join(cells) + " |")
    out += ["", "Counts over the four classical explorers. The frontier rule is the mission's stop; the other "
            "two are only recorded (each episode's `*_would_stop_cov`).", "",
            "**Why the saturation mean is not the stop.** It compares a *mean* with H(p_sat). A known cell sits "
            f"near the clamp, H(0.01) = {h_clamp:.3f} nats, an unknown one at ln 2 = 0.693, so the mean reaches "
            f"H(p_sat) = {h_sat:.3f} while up to {100 * slack:.0f} % of the counted cells are still wholly "
            "unknown: the lecture's bound is the sup for a *completely* explored map (every cell at p_sat or "
            "better), a necessary condition that the mean turns into a stop. In office and open maps it fires "
            "with unexplored rooms and hall corners left (the column above); in caves and rooms the rock behind "
            "unhit wall faces stays in its band and keeps it from firing. The frontier rule asks instead "
            "whether anything the robot can reach is still in sight of the sensor. It never stops early (no "
            "premature stop above), but in these episodes the truth's 99 % end nearly always comes first: at "
            "99 % coverage a reachable frontier still sees tens to hundreds of unknown cells, most of them true "
            "wall faces that the 10 beams have not yet resolved (first table below; the robot cannot know they "
            "are walls until a beam ends on them). With the 99 % end off (second table) the rule does end the "
            "mission near full coverage, but only after a long tail of path spent resolving those faces "
            "(or not before the move budget). A stop that weighs what is left against the path it "
            "costs (a per-frontier gain threshold) would end sooner; it is not built.", ""]
    out += _band_text() + _own_text()
    return out + _office_text() + _tour_text(rows)


def cmd_page(args):
    from robomaze.explore import KINDS

    rows = [r for r in _existing() if r.get("lam") is None]
    sweep = [r for r in _existing() if r.get("lam") is not None]
    # only whole seeds of each classical explorer (a run cut short leaves its last seed partial)
    per_seed = {}
    for r in rows:
        if r["agent"] in EXPLORERS:
            per_seed[(r["agent"], r["seed"])] = per_seed.get((r["agent"], r["seed"]), 0) + 1
    full = {a: max((n for (b, _), n in per_seed.items() if b == a), default=0) for a in EXPLORERS}
    partial = sorted(k for k, n in per_seed.items() if n < full[k[0]])
    rows = [r for r in rows if r["agent"] not in EXPLORERS or (r["agent"], r["seed"]) not in partial]
    seeds_of = {a: sorted({r["seed"] for r in rows if r["agent"] == a}) for a in EXPLORERS}
    agents = [a for a in (*EXPLORERS, "ppo", "random-step") if any(r["agent"] == a for r in rows)]
    lines = []
    for kind in KINDS:
        _plot(rows, kind, agents, os.path.join(OUT, f"coverage_{kind}.png"))
        lines += [f"### {kind}", "", f"![coverage vs path, {kind}](coverage_{kind}.png)", "",
                  "Curves: the classical explorers' runs past the stop (the step-mode agents' episodes); a dot "
                  "marks the mean path and coverage at the stop.", "",
                  "| explorer | episodes | coverage at stop (%) | ended >= 95 % (%) | premature stops (%) | "
                  "T90 (m) | reached 90 % | T90 / nearest-frontier's | AUC (%) | map accuracy (%) | path (m) | "
                  "free area unknown at the stop (m²) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        nf = [r for r in rows if r["agent"] == "nearest-frontier" and r["kind"] == kind]
        for a in agents:
            rs = [r for r in rows if r["agent"] == a and r["kind"] == kind]
            if not rs:
                continue
            for r in rs:
                r["ended95"] = float(r["coverage"] >= 0.95)
                r["premature"] = float(r["premature_stop"])
            ratio, n_pairs = _ratio_ci(rs, nf) if a != "nearest-frontier" else (None, 0)
            t90 = "run_t90_m" if all("run_t90_m" in r for r in rs) else "t90_m"  # step-mode rows: no run past
            for r in rs:
                r["t90_shown"] = r[t90]
            reached = sum(r["t90_shown"] is not None for r in rs)
            lines.append(" | ".join([
                f"| {a}", str(len(rs)), _fmt(_ci_mean(_by_map(rs, "coverage")), True),
                _fmt(_ci_mean(_by_map(rs, "ended95")), True, 0), _fmt(_ci_mean(_by_map(rs, "premature")), True, 0),
                _fmt(_ci_mean(_by_map(rs, "t90_shown")), False, 0), f"{reached}/{len(rs)}",
                "—" if a == "nearest-frontier" else (f"{_fmt(ratio, False, 2)} ({n_pairs} pairs)" if ratio else "n/a"),
                _fmt(_ci_mean(_by_map(rs, "auc")), True), _fmt(_ci_mean(_by_map(rs, "map_accuracy")), True),
                _fmt(_ci_mean(_by_map(rs, "path_m")), False, 0),
                _fmt(_ci_mean(_by_map(rs, "unknown_free_m2")), False, 1) if "unknown_free_m2" in rs[0] else "n/a"])
                + " |")
        lines += ["", "T90 and its ratio on the run past the stop (step-mode rows: within the episode); the other "
                  "columns at the stop."]
        missing = [a for a in EXPLORERS if not any(r["agent"] == a and r["kind"] == kind for r in rows)]
        if missing:
            lines.append(f"Not run on {kind} maps: {', '.join(missing)} (n/a).")
        lines.append("")
        reasons = {}
        for r in rows:
            if r["kind"] == kind:
                reasons.setdefault(r["agent"], {}).setdefault(r["stop_reason"], 0)
                reasons[r["agent"]][r["stop_reason"]] += 1
        lines.append("Stop reasons: " + "; ".join(f"{a}: " + ", ".join(f"{k} {v}" for k, v in sorted(d.items()))
                                                 for a, d in reasons.items()) + ".")
        lines.append("")
    if not sweep:
        lines += ["### cost-utility: the lambda sweep", "",
                  "Not run on the test maps this time (`python scripts/explore_results.py sweep` makes it); the "
                  "sweep on office training maps is in \"Why the informed explorers do not win on office maps\" "
                  "above.", ""]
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
    ppo = [r for r in rows if r["agent"] == "ppo"]
    seeds_txt = "; ".join(f"{a} {len(v)} ({', '.join(map(str, v))})" for a, v in seeds_of.items())
    header = (f"Generated by `python scripts/explore_results.py page` from {len(rows)} episodes in runs.jsonl: "
              f"{n_maps} test maps per kind, seeds per classical explorer: {seeds_txt}"
              + (f" (partial seeds left out: {partial})" if partial else "")
              + (f"; PPO {len(ppo)} episodes after {ppo[0]['budget']} training steps ({ppo[0]['train_s']} s of "
                 f"training on one core at load {ppo[0].get('load', 'n/a')}, {ppo[0].get('eval_s', 'n/a')} s of "
                 "evaluation)"
                 if ppo else "; PPO not run") + "."
              + (" The PPO and random-step rows are carried from the previous page (row version 2): step-mode "
                 "episodes end on the move budget far from any stop (2-71 % coverage), so the change of stop rule "
                 "cannot alter them." if any(r.get("carried_from_version") for r in rows) else ""))
    speed = _speed()
    body = header + "\n\n" + "\n".join(_targets(rows) + _budget_text(rows) + _ppo_text() + [speed, ""]
                                      + _findings(rows) + lines)
    with open(os.path.join(OUT, "study.md"), "w") as fh:  # results.md is the leaderboard's
        fh.write("<!-- generated by scripts/explore_results.py page; do not edit -->\n\n" + body)
    with open(os.path.join(OUT, "README.md"), "w") as fh:
        fh.write("<!-- generated by scripts/explore_results.py page; edit the script, not this file -->\n\n"
                 + INTRO + "\n" + body + REPRODUCE)
    _frame(os.path.join(OUT, "frame.png"))
    print(f"wrote {os.path.join(OUT, 'README.md')} ({len(rows)} episodes)")


OFFICE_WHY = """Reading the tables: the **cost weighting** is not the cause if cost-utility stays near
nearest-frontier over the swept lambdas (a larger lambda tends to nearest-frontier itself,
lambda 0 is information-gain). **Cells behind walls** are not the cause if a smaller share of
the estimate lies behind true walls on office maps than on caves, where the informed explorers
do win. The **candidate list** is not the cause if almost no target is a cluster with little in
sight. The two dropped variants: known-free cells transparent to the gain's rays, and the gain
of the scans along the planned path (the lecture's trajectory information, slides 19-24, which
draws the robot to far targets). What remains is the office's structure: rooms of 3-6 m off
1.6 m corridors, each entered through a 1 m door. Nearest-first finishes the room it is in
before it leaves, a good tour of the rooms; a one-scan gain cannot see that leaving a room half
seen costs a return trip, so cost-utility at best matches nearest-frontier there. Beating it
would take planning over the order of the rooms (a tour), not a better one-step utility: the
next section builds that tour and measures it."""


REPRODUCE = """
## Reproduce

    python scripts/explore_results.py run --maps 20 --seeds 5 --max-minutes 13   # classical explorers -> runs.jsonl
                                                                # (one core; resumes where it stopped)
    python scripts/explore_results.py run --maps 20 --seeds 5 --agents frontier-tour --kinds office cave \
        --max-minutes 13                                        # frontier-tour's rows (run again to resume)
    python scripts/explore_tour_tune.py --cave 0                # frontier-tour's setting, office training maps
    python scripts/explore_ppo_check.py                         # why PPO scores 0 %
    python scripts/explore_results.py sweep                     # the lambda sweep
    python scripts/explore_results.py ppo --budget 30000 --maps 2   # PPO
    python scripts/explore_results.py randomstep --maps 2       # the step-mode floor
    python scripts/explore_results.py band --maps 2             # what each stop rule counts at the end
    python scripts/explore_results.py ownstop --maps 5          # the robot's own rule, the 99 % end off
    python scripts/explore_office_diag.py lam --maps 12         # office T90 by lambda, training maps
    python scripts/explore_office_diag.py lam --kind cave --maps 6   # the same on caves
    python scripts/explore_office_diag.py walls --maps 2        # gain behind walls
    python scripts/explore_results.py page                      # this page
    python scripts/bench_explore.py                             # speed, beside NumPy
    robomaze video --env robomaze/Explore-v0 --agent information-gain --out explore.mp4
    robomaze explore --agent cost-utility --kind office         # one episode
"""


def _speed():
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run([sys.executable, os.path.join(here, "bench_explore.py"), "--json"], capture_output=True,
                         text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    load = os.getloadavg()[0]
    return (f"\nSpeed (`python scripts/bench_explore.py`, process CPU time, best of 5, load {load:.1f} when the "
            "page was made; numba | plain NumPy): "
            f"a 100 x 100 step (scan + map update) {r['step_numba_ms']:.3f} ms | {r['step_numpy_ms']:.3f} ms "
            f"(target <= 0.2: {'met' if r['step_numba_ms'] <= 0.2 else 'not met'}); frontier extraction "
            f"{r['frontiers_numba_ms']:.3f} ms | {r['frontiers_numpy_ms']:.3f} ms (target <= 1: "
            f"{'met' if r['frontiers_numba_ms'] <= 1 else 'not met'}); Dijkstra on the known map "
            f"{r['dijkstra_numba_ms']:.3f} ms; the stop rule's line-of-sight test as a decision runs it "
            f"{r['stop_test_ms']:.3f} ms ({r['stop_test_full_ms']:.3f} ms counting every cluster in full; no target, "
            "no peer).")


def _frame(path):
    import cv2
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.explore import InformationGain, TEST_MAP_SEED

    env = gym.make("robomaze/Explore-v0", map_kind="office", render_mode="rgb_array")
    obs, info = env.reset(seed=0, options={"map_seed": TEST_MAP_SEED})
    pol = InformationGain()
    for _ in range(25):
        obs, _, term, trunc, info = env.step(pol(obs, info))
        if term or trunc:
            break
    cv2.imwrite(path, env.render()[..., ::-1])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("run", "sweep"):
        q = sub.add_parser(name)
        q.add_argument("--maps", type=int, default=20 if name == "run" else 10)
        q.add_argument("--seeds", type=int, default=5 if name == "run" else 1)
        q.add_argument("--workers", type=int, default=1)  # one core: the machine's heavy-slot rule
        q.add_argument("--max-minutes", type=float, default=None)
        if name == "run":
            q.add_argument("--agents", nargs="+", default=list(EXPLORERS), choices=EXPLORERS)
            q.add_argument("--kinds", nargs="+", default=["cave", "rooms", "office", "open"],
                           choices=["cave", "rooms", "office", "open"])
    q = sub.add_parser("ppo")
    q.add_argument("--budget", type=int, default=20_000)
    q.add_argument("--maps", type=int, default=5)
    q = sub.add_parser("randomstep")
    q.add_argument("--maps", type=int, default=5)
    q = sub.add_parser("band")
    q.add_argument("--maps", type=int, default=2)
    q = sub.add_parser("ownstop")
    q.add_argument("--maps", type=int, default=3)
    sub.add_parser("page")
    args = p.parse_args(argv)
    {"run": cmd_run, "sweep": cmd_sweep, "ppo": cmd_ppo, "randomstep": cmd_randomstep, "band": cmd_band,
     "ownstop": cmd_ownstop, "page": cmd_page}[args.cmd](args)


if __name__ == "__main__":
    main()
