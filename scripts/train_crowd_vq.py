"""Train the VQ learners of seeds/000 on the pedestrian scenarios, several seeds;
evaluate every learner and baseline on the same starts at every crowd size
(trained at one size, run at all: the source's scalability test), and write the
tables (with 95 % bootstrap CIs over seeds), learning curves, density maps side
by side and the fundamental diagram against Weidmann to envs/pedestrians/.

    python scripts/train_crowd_vq.py --scenario room --seeds 0,1,2 --jobs 2 --cache /tmp/crowd-cache
    python scripts/train_crowd_vq.py --scenario corridor --seeds 0,1,2,3,4 --jobs 2 --cache /tmp/crowd-cache

Physics: the env's default, agent-neutral (mutual rigid contact; no pushing, no keep-right). Defaults
are the runners' (`robomaze.agents.crowd.VQ_DEFAULTS`): 4096 (room) / 8192
(corridor) prototypes as in the source; ``--episodes`` learning episodes per
scheme in all (the iterative schemes split them over their iterations).
Learners: ``vqql`` (one Q-table per agent, the source), ``vqql-shared``
(parameter sharing), ``itvqql+transfer``, ``invqql+transfer`` (9 iterations,
`robomaze.agents.vq.invqql_plan`); each trained with ``--train-agents`` (a
comma list: the scalability table trains at each). Everything is seeded;
``--cache`` keeps each finished run (checkpoints: a rerun resumes).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

warnings.filterwarnings("ignore", message="ignoring unknown reset option")

from robomaze.agents.crowd import VQ_DEFAULTS, evaluate, make_crowd, social_force_evaluate  # noqa: E402
from robomaze.agents.vq import INVQQL_ITERATIONS, QConfig, invqql, invqql_plan, itvqql, vqql  # noqa: E402
from robomaze.bench.stats import stratified_bootstrap_ci  # noqa: E402
from robomaze.crowd import greedy_from_obs  # noqa: E402
from robomaze.crowd.metrics import density_map, fundamental_diagram, weidmann_speed  # noqa: E402

OUT = os.path.join(os.path.dirname(__file__), "..", "envs", "pedestrians")
IDS = {"room": "robomaze/PedestrianRoom-v0", "corridor": "robomaze/PedestrianCorridor-v0"}
SCHEMES = ("vqql", "vqql-shared", "itvqql+transfer", "invqql+transfer", "vqql-team")
BASELINES = ("random", "greedy", "social-force")
SIZES = {"room": [18, 36, 54, 72, 90], "corridor": [4, 8, 12]}
KEYS = ("score", "arrived_fraction", "crossing_success", "crashes_per_agent", "contact_share", "exit_flow_pps",
        "evacuation_time_s", "censored", "path_length_m", "path_length_arrived_m", "agent_contacts",
        "wall_contacts", "overlap_max_m")
SF_RADIUS = 0.25  # m: HFV's body diameter 0.5 m (at 0.3 m one walker stalls in the 0.8 m door)


def _task(scen: str, seed: int, name: str, n_train: int, a: dict) -> dict:
    """Train one scheme (or run one baseline) for one seed; evaluate at every size."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    warnings.filterwarnings("ignore", message="ignoring unknown reset option")
    env_id, d = IDS[scen], VQ_DEFAULTS[scen]
    room = scen == "room"
    out = {"scenario": scen, "seed": seed, "name": name, "train_agents": n_train, "eval": {}, "traces": {}}
    last = SIZES[scen][-1] if room else 8
    if name == "social-force":
        for n in ([90] if room else SIZES[scen]):
            m, trs = social_force_evaluate(env_id, seed=seed, episodes=a["eval_episodes"], n_agents=n,
                                           radius=SF_RADIUS, traces=True)
            out["eval"][str(n)] = m
            if n == last:
                out["traces"][str(n)] = trs[0]
        return out
    if name in BASELINES:
        rng = np.random.default_rng(seed + 5)
        pol = greedy_from_obs if name == "greedy" else (lambda o: rng.integers(0, 5, len(o)))
    else:
        cycles = 150 if room else 80
        iters = {"vqql": 1, "vqql-shared": 1, "vqql-team": 1, "itvqql+transfer": 3,
                 "invqql+transfer": INVQQL_ITERATIONS}[name]
        # vqql-team: one table per agent as vqql, each learning from the crowd's mean reward (QConfig.team = 1)
        cfg = QConfig(episodes=max(1, a["episodes"] // iters), max_cycles=cycles, reuse=d["reuse"], alpha_min=0.02,
                      team=1.0 if name == "vqql-team" else 0.0)
        k = a["prototypes"] or (4096 if room else 8192)
        mk = lambda: make_crowd(env_id, n_train, max_cycles=cycles)  # noqa: E731
        shared = name == "vqql-shared"
        t0 = time.perf_counter()
        if name.startswith("vqql"):
            sch = vqql(mk, n_prototypes=k, cfg=cfg, seed=seed, walk_episodes=d["walks"], shared=shared)
        elif name.startswith("itvqql"):
            sch = itvqql(mk, n_prototypes=k, cfg=cfg, seed=seed, iterations=3, transfer=True,
                         walk_episodes=d["walks"])
        else:
            kmax = make_crowd(env_id, 2).scenario.k_neighbours
            sch = invqql(lambda n: make_crowd(env_id, n, max_cycles=cycles), n_prototypes=k, cfg=cfg, seed=seed,
                         plan=invqql_plan(n_train, kmax), transfer=True, walk_episodes=max(1, d["walks"] // 3))
        out["train_s"] = time.perf_counter() - t0
        out["curves"] = [[h["arrived"] for h in it] for it in sch.iterations]
        out["prototypes"], out["episodes_per_iteration"] = sch.learner.vq.size, cfg.episodes
        pol = sch.learner
    for n in SIZES[scen]:
        m, trs = evaluate(env_id, pol, seed=seed, episodes=a["eval_episodes"], n_agents=n, traces=True)
        out["eval"][str(n)] = m
        if n == last:
            out["traces"][str(n)] = trs[0]
    return out


def _cache_path(cache, t):
    if not cache:
        return None
    scen, seed, name, n_train, a = t
    os.makedirs(cache, exist_ok=True)
    key = f"{scen}_{name}_s{seed}_n{n_train}_e{a['episodes']}_k{a['prototypes']}_v{a['eval_episodes']}"
    return os.path.join(cache, key.replace("+", "p") + ".pkl")


def _ci(vals):
    """[mean, low, high]: a 95 % bootstrap CI over the seeds' means (robomaze.bench.stats),
    for every column (before issue 15's fourth pass only five columns had one and
    the rest printed [mean, mean, mean], which read as an interval of zero width:
    social force's "98.1 [98.1, 98.1]" s was a mean over seeds, not the same
    figure on every seed)."""
    vals = [v for v in vals if v is not None]
    if not vals:
        return None
    if len(vals) < 2:
        m = float(np.mean(vals))
        return [m, m, m]
    point, lo, hi = stratified_bootstrap_ci([np.asarray(vals, float)], statistic=np.mean, reps=1000)
    return [point, lo, hi]


def _aggregate(scen, done, a):
    res = {"scenario": scen, "env_id": IDS[scen], "seeds": a["seeds"], "eval_episodes": a["eval_episodes"],
           "episodes_per_scheme": a["episodes"], "physics": make_crowd(IDS[scen], 2).env_options["physics"],
           "social_force_radius_m": SF_RADIUS, "policies": {}, "train_s": {}}
    groups = {}
    for r in done:
        label = r["name"] if r["name"] in BASELINES else f"{r['name']} (trained at {r['train_agents']})"
        groups.setdefault(label, []).append(r)
    for label, rs in sorted(groups.items()):
        row = {}
        for n in SIZES[scen]:
            ms = [r["eval"][str(n)] for r in rs if str(n) in r["eval"]]
            if not ms:
                continue
            row[str(n)] = {k: _ci([m[k] for m in ms]) for k in KEYS}
            row[str(n)]["seeds"] = len(ms)
        res["policies"][label] = row
        if "train_s" in rs[0]:
            res["train_s"][label] = float(np.mean([r["train_s"] for r in rs]))
    return res


def _f(c, digits=2):
    if c is None:
        return "n/a"
    return f"{c[0]:.{digits}f} [{c[1]:.{digits}f}, {c[2]:.{digits}f}]"


def _p(c):
    return "n/a" if c is None else f"{c[0]:.1f}"


def _table(res):
    lines = [f"### {res['env_id']}: seeds from {res['seeds']} (per row: how many), {res['eval_episodes']} evaluation episodes per seed and "
             f"size, the same starts for every policy", "",
             f"Physics {res['physics']} (agent-neutral). Learners: {res['episodes_per_scheme']} learning episodes "
             f"per scheme in all; social force at r = {res['social_force_radius_m']} m (the kinematic agents: "
             "0.3 m). Mean over seeds [95 % bootstrap CI over seed means; with 3 seeds a coarse interval]. "
             "score = arrived fraction x (1 - share of agent-seconds in contact). Generated by "
             "scripts/train_crowd_vq.py.", "",
             "| policy | agents | seeds | score | arrived | crossing success | crashes/agent | contact share | "
             "exit flow p/s (queue) | evacuation s (censored share) | path m (all / arrived) | overlap max m |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, row in res["policies"].items():
        for n, m in row.items():
            ev = _f(m["evacuation_time_s"], 1)
            lines.append(f"| {name} | {n} | {m['seeds']} | {_f(m['score'], 3)} | {_f(m['arrived_fraction'])} | "
                         f"{_f(m['crossing_success'])} | {_f(m['crashes_per_agent'], 1)} | "
                         f"{_f(m['contact_share'])} | {_f(m['exit_flow_pps'])} | {ev} ({m['censored'][0]:.2f}) | "
                         f"{_p(m['path_length_m'])} / {_p(m['path_length_arrived_m'])} | "
                         f"{m['overlap_max_m'][0]:.3f} |")
    if res["train_s"]:
        lines += ["", "Training time per run (s, mean over seeds): " +
                  ", ".join(f"{k} {v:.0f}" for k, v in res["train_s"].items())]
    return "\n".join(lines) + "\n"


def _figures(scen, done, seed0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    room = scen == "room"
    sc = make_crowd(IDS[scen], 2).scenario
    n = "90" if room else "8"
    by = {(r["name"], r["train_agents"]): r for r in done if r["seed"] == seed0}
    learners = [r for r in by.values() if r["name"] in SCHEMES and n in r["traces"]]
    if learners:
        best = max(learners, key=lambda r: r["eval"][n]["score"])
        greedy = by.get(("greedy", None)) or next((r for r in by.values() if r["name"] == "greedy"), None)
        if greedy is not None:
            maps = [density_map(best["traces"][n], sc.bounds, 0.25), density_map(greedy["traces"][n], sc.bounds, 0.25)]
            top = max(float(m.max()) for m in maps)
            f, ax = plt.subplots(1, 2, figsize=(12, 5.5) if room else (14, 3))
            x0, y0, x1, y1 = sc.bounds
            for a_, m, lab in zip(ax, maps, [f"{best['name']} (trained at {best['train_agents']})", "greedy"]):
                im = a_.imshow(m, origin="lower", extent=(x0, x0 + m.shape[1] * 0.25, y0, y0 + m.shape[0] * 0.25),
                               cmap="inferno", vmin=0, vmax=top)
                for (p, q) in sc.walls:
                    a_.plot([p[0], q[0]], [p[1], q[1]], "c-", lw=2)
                a_.set_title(f"{scen}, {n} agents, seed {seed0}: {lab}\nscore {r_score(best if lab != 'greedy' else greedy, n)}",
                             fontsize=9)
            f.colorbar(im, ax=ax, label="persons / m^2 (mean over the run)")
            f.savefig(os.path.join(OUT, f"density_{scen}_learner_vs_greedy.png"), dpi=80)
            plt.close(f)
    f, ax = plt.subplots(1, 2, figsize=(12, 4))
    for r in sorted(by.values(), key=lambda r: r["name"]):
        if "curves" in r:
            c = np.concatenate(r["curves"])
            w = max(1, len(c) // 30)
            ax[0].plot(np.convolve(c, np.ones(w) / w, mode="valid"), label=f"{r['name']} ({r['train_agents']})")
        if n in r["traces"]:
            fd = fundamental_diagram(r["traces"][n], sc.measure_area)
            if fd["density"]:
                ax[1].plot(fd["density"], fd["speed"], "o", ms=4, label=r["name"])
    rho = np.linspace(0.1, 5.3, 100)
    ax[1].plot(rho, weidmann_speed(rho), "k--", label="Weidmann 1993")
    ax[0].set(xlabel="learning episode (all iterations)", ylabel="arrived within the learning episode",
              title=f"{scen}: learning (seed {seed0})")
    ax[1].set(xlabel="density in the measurement box (1/m^2)", ylabel="mean speed (m/s)",
              title=f"{scen}: speed-density points, {n} agents (seed {seed0})")
    for x in ax:
        x.legend(fontsize=7)
    f.tight_layout()
    f.savefig(os.path.join(OUT, f"learning_{scen}.png"), dpi=80)
    plt.close(f)


def r_score(r, n):
    return f"{r['eval'][n]['score']:.3f}, arrived {r['eval'][n]['arrived_fraction']:.2f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", choices=sorted(IDS), default="room")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--episodes", type=int, default=None,
                    help="learning episodes per scheme in all (default: 600 room, 1500 corridor)")
    ap.add_argument("--prototypes", type=int, default=None, help="default: 4096 room, 8192 corridor")
    ap.add_argument("--train-agents", default=None, help="comma list (default: 36 room, 8 corridor)")
    ap.add_argument("--scale-schemes", default="vqql,vqql-shared",
                    help="schemes also trained at the further --train-agents sizes")
    ap.add_argument("--eval-episodes", type=int, default=3, help="evaluation episodes per seed and crowd size")
    ap.add_argument("--schemes", default=",".join(SCHEMES))
    ap.add_argument("--baselines", default=",".join(BASELINES))
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default=None, help="output folder (default envs/pedestrians)")
    ap.add_argument("--cache", default=None, help="folder keeping each finished run; a rerun reuses them")
    ap.add_argument("--minutes", type=float, default=None,
                    help="start no new run after this many minutes (runs finished so far are cached; "
                         "rerun to resume); with --jobs 1 runs go one by one in this process")
    ap.add_argument("--only-cached", action="store_true",
                    help="train nothing: tabulate the runs of these settings already in --cache")
    args = ap.parse_args()
    global OUT
    OUT = args.out or OUT
    scen = args.scenario
    seeds = [int(s) for s in args.seeds.split(",")]
    schemes = [s for s in args.schemes.split(",") if s]
    for s in schemes:
        if s not in SCHEMES:
            raise SystemExit(f"unknown scheme {s!r}: expected some of {SCHEMES}")
    sizes = [int(x) for x in args.train_agents.split(",")] if args.train_agents else \
        [VQ_DEFAULTS[scen]["train_agents"]]
    a = {"episodes": args.episodes or VQ_DEFAULTS[scen]["episodes"], "prototypes": args.prototypes,
         "eval_episodes": args.eval_episodes, "seeds": seeds}
    scale = set(args.scale_schemes.split(","))
    # the cheap baselines for every seed first, then the learners seed by seed,
    # the slow social force last: a run cut by --minutes keeps whole seeds
    base = [b for b in args.baselines.split(",") if b]
    tasks = [(scen, seed, b, None, a) for b in BASELINES if b in base and b != "social-force" for seed in seeds]
    for seed in seeds:
        tasks += [(scen, seed, s, sizes[0], a) for s in schemes]
        tasks += [(scen, seed, s, n, a) for n in sizes[1:] for s in schemes if s in scale]
    tasks += [(scen, seed, "social-force", None, a) for seed in seeds if "social-force" in base]
    t0 = time.perf_counter()
    done, todo = [], []
    for t in tasks:
        path = _cache_path(args.cache, t)
        if path and os.path.exists(path):
            with open(path, "rb") as f:
                done.append(pickle.load(f))
        elif not args.only_cached:
            todo.append(t)
    def results():
        if args.jobs <= 1:  # one by one, so a deadline can stop between runs
            for t in todo:
                if args.minutes is not None and time.perf_counter() - t0 > 60 * args.minutes:
                    print(f"--minutes {args.minutes} reached: {len(todo) - len(done_now)} runs left for a rerun",
                          flush=True)
                    return
                yield t, _task(*t[:4], t[4])
            return
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            futs = [(t, ex.submit(_task, *t[:4], t[4])) for t in todo]
            for t, f in futs:
                yield t, f.result()

    done_now = []
    for t, r in results():
        done_now.append(t)
        done.append(r)
        path = _cache_path(args.cache, t)
        if path:
            with open(path, "wb") as fh:
                pickle.dump(r, fh)
        sc = {n: round(m["score"], 3) for n, m in r["eval"].items()}
        arr = {n: round(m["arrived_fraction"], 3) for n, m in r["eval"].items()}
        print(f"{r['name']} ({r['train_agents']}) seed {r['seed']}: score {sc} arrived {arr} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    os.makedirs(OUT, exist_ok=True)
    res = _aggregate(scen, done, a)
    _figures(scen, done, seeds[0])
    with open(os.path.join(OUT, f"results_{scen}.json"), "w") as f:
        json.dump(res, f, indent=1, default=float)
    with open(os.path.join(OUT, f"results_{scen}.md"), "w") as f:
        f.write(_table(res))
    print(_table(res))


if __name__ == "__main__":
    main()
