"""Generated leaderboard pages: DIR/LEADERBOARD.md and envs/<family>/results.md with plots.

Everything here is computed from result rows; nothing is typed by hand.
"""

from __future__ import annotations

import datetime as _dt
import os
from collections import defaultdict

import numpy as np

from robomaze.bench import stats
from robomaze.bench.leaderboard import _load_toml, load_presets


def _fmt(x, digits=3) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not np.isfinite(x):
        return "—"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def score_spec(env_id: str, scores: dict) -> dict:
    spec = scores.get(env_id)
    if spec is None:
        raise ValueError(f"presets/presets.toml has no [scores.\"{env_id}\"] entry: the leaderboard cannot rank it")
    return spec


def summarise(rows: list[dict], scores: dict) -> dict:
    """{family: {env: {agent: summary}}} with mean, std, IQM and its 95 % CI over seeds."""
    from robomaze.registry import ENVS

    family_of = {e.id: e.family or "other" for e in ENVS}
    groups: dict = defaultdict(lambda: defaultdict(list))
    for r in rows:
        groups[r["env"]][r["agent"]].append(r)
    out: dict = defaultdict(dict)
    for env_id, by_agent in groups.items():
        spec = score_spec(env_id, scores)
        metric = spec["metric"]
        env_out = {}
        for agent, rs in by_agent.items():
            vals = [r["metrics"].get(metric) for r in rs]
            if any(v is None for v in vals):
                raise ValueError(f"{agent} on {env_id}: a row has no '{metric}' metric (the env's score)")
            v = np.asarray(vals, float)
            point, lo, hi = stats.stratified_bootstrap_ci([v])
            secondary = {}
            for key in spec.get("secondary", []):
                xs = [r["metrics"].get(key) for r in rs if r["metrics"].get(key) is not None]
                secondary[key] = float(np.mean(xs)) if xs else None
            env_out[agent] = {"n": len(v), "scores": v.tolist(), "mean": float(v.mean()), "std": float(v.std()),
                              "iqm": point, "ci": (lo, hi), "secondary": secondary,
                              "wall_time_s": float(np.mean([r["wall_time_s"] for r in rs])),
                              "seeds": sorted(r["seed"] for r in rs),
                              "budget": rs[0].get("budget"), "budget_unit": rs[0].get("budget_unit", ""),
                              "curves": [r["metrics"]["learning_curve"] for r in rs
                                         if r["metrics"].get("learning_curve")]}
        out[family_of.get(env_id, "other")][env_id] = env_out
    return out


def best_agents(summary: dict, scores: dict, *, filmable: bool = False) -> dict[str, str | None]:
    """The best agent of each env by IQM; with ``filmable``, the best one that has a
    policy hook for videos (None when no agent of the env has one)."""
    from robomaze.agents.catalog import get_agent

    best: dict[str, str | None] = {}
    for fam in summary.values():
        for env_id, by_agent in fam.items():
            hib = score_spec(env_id, scores).get("higher_is_better", True)
            names = [a for a in by_agent if not filmable or get_agent(a, env_id).policy is not None]
            best[env_id] = max(names, key=lambda a: (by_agent[a]["iqm"] if hib else -by_agent[a]["iqm"])) \
                if names else None
    return best


def family_aggregate(env_summaries: dict, scores: dict) -> dict:
    """Normalised IQM per agent across the family's envs (agents present on every env)."""
    envs = list(env_summaries)
    agents = sorted(set.intersection(*[set(env_summaries[e]) for e in envs])) if envs else []
    norm: dict = {a: [] for a in agents}
    for e in envs:
        spec = score_spec(e, scores)
        allv = np.concatenate([np.asarray(env_summaries[e][a]["scores"]) for a in env_summaries[e]])
        lo, hi = float(allv.min()), float(allv.max())
        for a in agents:
            norm[a].append(stats.normalise(np.asarray(env_summaries[e][a]["scores"]), lo, hi,
                                           spec.get("higher_is_better", True)))
    agg = {a: stats.stratified_bootstrap_ci(norm[a]) for a in agents}
    poi = {(a, b): stats.probability_of_improvement(norm[a], norm[b]) for a in agents for b in agents if a != b}
    return {"agents": agents, "iqm": agg, "poi": poi, "normalised": norm}


def _family_table(env_summaries: dict, scores: dict, videos: dict, link_prefix: str = "") -> list[str]:
    lines = []
    for env_id, by_agent in env_summaries.items():
        spec = score_spec(env_id, scores)
        sec = spec.get("secondary", [])
        arrow = "↑" if spec.get("higher_is_better", True) else "↓"
        lines += [f"### {env_id}", "",
                  f"Ranked by `{spec['metric']}` {arrow} (IQM over seeds, 95 % stratified-bootstrap CI).", ""]
        head = ["agent", "seeds", f"{spec['metric']} mean ± std", "IQM [95 % CI]"] + [f"{k} (mean)" for k in sec]
        head += ["budget", "wall s / run"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        hib = spec.get("higher_is_better", True)
        for agent in sorted(by_agent, key=lambda a: -by_agent[a]["iqm"] if hib else by_agent[a]["iqm"]):
            s = by_agent[agent]
            name = agent
            if videos.get(env_id, {}).get(agent):
                name = f"[{agent}]({link_prefix}{videos[env_id][agent]})"
            cells = [name, str(s["n"]), f"{_fmt(s['mean'])} ± {_fmt(s['std'])}",
                     f"{_fmt(s['iqm'])} [{_fmt(s['ci'][0])}, {_fmt(s['ci'][1])}]"]
            cells += [_fmt(s["secondary"].get(k)) for k in sec]
            budget = "—" if not s["budget"] else f"{s['budget']} {s['budget_unit']}".strip()
            cells += [budget, _fmt(s["wall_time_s"])]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _aggregate_lines(agg: dict) -> list[str]:
    if len(agg["agents"]) < 2:
        return []
    lines = ["Across the family's envs (scores min-max normalised per env):", "",
             "| agent | normalised IQM [95 % CI] |", "|---|---|"]
    for a in sorted(agg["agents"], key=lambda a: -agg["iqm"][a][0]):
        p, lo, hi = agg["iqm"][a]
        lines.append(f"| {a} | {_fmt(p)} [{_fmt(lo)}, {_fmt(hi)}] |")
    lines += ["", "Probability of improvement P(row > column):", ""]
    ag = agg["agents"]
    lines += ["| | " + " | ".join(ag) + " |", "|---|" + "---|" * len(ag)]
    for a in ag:
        lines.append(f"| {a} | " + " | ".join("—" if a == b else _fmt(agg["poi"][(a, b)], 2) for b in ag) + " |")
    lines.append("")
    return lines


def _fidelity_lines(family: str, summary_env: dict) -> list[str]:
    try:
        fid = _load_toml("fidelity.toml").get(family, [])
    except FileNotFoundError:
        fid = []
    if not fid:
        return []
    lines = ["### Fidelity: the source's figure beside robomaze's", "",
             "| source | reported | robomaze (agent, metric: mean over seeds) |", "|---|---|---|"]
    for f in fid:
        s = summary_env.get(f["env"], {}).get(f["agent"])
        if s is None:
            ours = "not run in this leaderboard"
        else:
            metric = f["metric"]
            val = s["mean"] if metric == s["_metric"] else s["secondary"].get(metric)
            ours = f"{f['agent']} on {f['env']}, {metric}: {_fmt(val)}"
        lines.append(f"| {f['source']} | {f['reported']} | {ours} |")
    lines.append("")
    return lines


def _save(plt, fig, out_dir: str, name: str) -> str:
    fig.tight_layout()
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _plots(family: str, env_summaries: dict, agg: dict, out_dir: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    made = []
    n = len(env_summaries)
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 3.2), squeeze=False)
    for ax, (env_id, by_agent) in zip(axes[0], env_summaries.items()):
        agents = sorted(by_agent)
        for i, a in enumerate(agents):
            v = np.asarray(by_agent[a]["scores"])
            ax.scatter(np.full(v.size, i) + np.linspace(-0.1, 0.1, v.size), v, s=18)
            ax.hlines(by_agent[a]["iqm"], i - 0.25, i + 0.25, color="k")
        ax.set_xticks(range(len(agents)), agents, rotation=30, ha="right", fontsize=8)
        ax.set_title(env_id.split("/")[-1], fontsize=9)
    fig.suptitle(f"{family}: score per seed (bar = IQM)", fontsize=10)
    made.append(_save(plt, fig, out_dir, "scores.png"))
    curves = {(e, a): s["curves"] for e, by_agent in env_summaries.items() for a, s in by_agent.items()
              if s.get("curves")}
    if curves:
        envs = sorted({e for e, _ in curves})
        fig, axes = plt.subplots(1, len(envs), figsize=(4.5 * len(envs), 3.2), squeeze=False)
        for ax, env_id in zip(axes[0], envs):
            for (e, a), cs in sorted(curves.items()):
                if e != env_id:
                    continue
                n = min(len(c) for c in cs)
                arr = np.array([c[:n] for c in cs])
                x = np.linspace(0, 1, n)
                ax.plot(x, arr.mean(axis=0), label=f"{a} ({len(cs)} seeds)")
                if len(cs) > 1:
                    ax.fill_between(x, arr.min(axis=0), arr.max(axis=0), alpha=0.2)
            ax.set_xlabel("fraction of the training budget")
            ax.set_ylabel("training score (block mean)")
            ax.set_title(env_id.split("/")[-1], fontsize=9)
            ax.legend(fontsize=7)
        fig.suptitle(f"{family}: learning curves (mean, min-max band over seeds)", fontsize=10)
        made.append(_save(plt, fig, out_dir, "learning_curves.png"))
    if len(agg["agents"]) >= 2:
        taus = np.linspace(0, 1, 41)
        fig, ax = plt.subplots(figsize=(4.5, 3.2))
        for a in agg["agents"]:
            ax.plot(taus, stats.performance_profile(np.concatenate(agg["normalised"][a]), taus), label=a)
        ax.set_xlabel("normalised score τ")
        ax.set_ylabel("fraction of runs > τ")
        ax.legend(fontsize=7)
        ax.set_title(f"{family}: performance profile", fontsize=10)
        made.append(_save(plt, fig, out_dir, "profile.png"))
    return made


def write_pages(rows: list[dict], out_dir: str, *, preset: str, pages_dir: str | None, videos: dict | None = None,
                skipped: list[str] | None = None, meta: dict | None = None) -> list[str]:
    """Write DIR/LEADERBOARD.md and, with ``pages_dir``, <pages_dir>/<family>/results.md and plots."""
    presets = load_presets()
    scores = presets.get("scores", {})
    note = presets["presets"][preset]["note"]
    summary = summarise(rows, scores)
    for fam in summary.values():
        for env_id, by_agent in fam.items():
            for s in by_agent.values():
                s["_metric"] = score_spec(env_id, scores)["metric"]
    videos = videos or {}
    meta = meta or {}
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    header = [f"> **{note}**", "",
              f"Generated by `robomaze leaderboard --preset {preset}` on {stamp}"
              + (f" at git {meta['git_rev']}" if meta.get("git_rev") else "") + f" from {len(rows)} result rows.",
              ""]
    if meta.get("versions"):
        header += ["Versions: " + ", ".join(f"{k} {v}" for k, v in sorted(meta["versions"].items())), ""]
    written = []
    lb = ["# robomaze leaderboard", ""] + header
    for family in sorted(summary):
        agg = family_aggregate(summary[family], scores)
        lb += [f"## {family}", ""] + _family_table(summary[family], scores, videos) + _aggregate_lines(agg)
        if pages_dir:
            fam_dir = os.path.join(pages_dir, family)
            plots = _plots(family, summary[family], agg, fam_dir)
            rel_videos = {e: {a: os.path.relpath(os.path.join(out_dir, p), fam_dir) for a, p in d.items()}
                          for e, d in videos.items()}
            page = [f"# {family}: results", ""] + header + _family_table(summary[family], scores, rel_videos)
            page += _aggregate_lines(agg) + _fidelity_lines(family, summary[family])
            page += [f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in plots] + [""]
            path = os.path.join(fam_dir, "results.md")
            with open(path, "w") as fh:
                fh.write("\n".join(page))
            written += [path] + plots
            lb += [f"Family page: [{family}/results.md]({os.path.relpath(path, out_dir)})", ""]
    if skipped:
        lb += ["## Not run", ""] + [f"- {s}" for s in skipped] + [""]
    path = os.path.join(out_dir, "LEADERBOARD.md")
    with open(path, "w") as fh:
        fh.write("\n".join(lb))
    return [path] + written
