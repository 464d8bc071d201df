"""Generated leaderboard pages: DIR/LEADERBOARD.md and envs/<family>/results.md with plots.

Everything here is computed from result rows; nothing is typed by hand.

Rules the tables follow:

* A row is one (env, agent, configuration): an agent run at two budgets is two
  rows, told apart by the preset entry's ``label``.
* Oracles (agents handed the true model or an exact copy of the world, the
  catalog's ``oracle``) sit in a table of their own under each env's ranking:
  never ranked, never in a family aggregate, a normalisation's spread, a
  probability of improvement, a performance profile or a "best agent" video.
  An oracle may be an env's *reference level* (references.toml
  ``reference_agent``): that is the one place its score is used.
* Normalised scores use fixed per-env anchors (references.toml): the stated
  random level is 0 and the stated reference level 1; nothing is min-max
  scaled over the runs present, and nothing is clipped (above 1 beats the
  reference). An env without anchors for its ranked metric is not normalised
  (n/a), and the page says why.
* A value not measured is "n/a", never 0.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections import defaultdict

import numpy as np

from robomaze.bench import stats
from robomaze.bench.leaderboard import _load_toml, load_presets, load_references

NA = "n/a"


def _fmt(x, digits=3) -> str:
    if x is None:
        return NA
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not np.isfinite(x):
        return NA
    if abs(x) < 1e-12:  # floating-point residue of an exact 0 (e.g. the random anchor's own score)
        return "0"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def _compact(d) -> str:
    if d is None:
        return NA
    if isinstance(d, str):
        return d
    if not d:
        return "—"
    return ", ".join(f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in sorted(d.items()))


def score_spec(env_id: str, scores: dict) -> dict:
    spec = scores.get(env_id)
    if spec is None:
        raise ValueError(f"presets/presets.toml has no [scores.\"{env_id}\"] entry: the leaderboard cannot rank it")
    return spec


def row_name(row: dict) -> str:
    """The table's name of a row: the agent, and its configuration's label if any."""
    return f"{row['agent']} ({row['label']})" if row.get("label") else row["agent"]


def _common(values: list, differs: str = "varies across seeds"):
    """The one value every row shares, else ``differs``."""
    blobs = {json.dumps(v, sort_keys=True) for v in values}
    return values[0] if len(blobs) == 1 else differs


def _mean_or_na(xs):
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def summarise(rows: list[dict], scores: dict) -> dict:
    """{family: {env: {name: summary}}} with mean, std, IQM and its 95 % CI over seeds."""
    from robomaze.registry import ENVS

    family_of = {e.id: e.family or "other" for e in ENVS}
    groups: dict = defaultdict(lambda: defaultdict(list))
    for r in rows:
        groups[r["env"]][row_name(r)].append(r)
    out: dict = defaultdict(dict)
    for env_id, by_name in groups.items():
        spec = score_spec(env_id, scores)
        metric = spec["metric"]
        env_out = {}
        for name, rs in by_name.items():
            vals = [r["metrics"].get(metric) for r in rs]
            if any(v is None for v in vals):
                raise ValueError(f"{name} on {env_id}: a row has no '{metric}' metric (the env's score)")
            v = np.asarray(vals, float)
            point, lo, hi = stats.stratified_bootstrap_ci([v])
            secondary = {k: _mean_or_na([r["metrics"].get(k) for r in rs]) for k in spec.get("secondary", [])}
            truncs = [r.get("truncated") for r in rs]
            env_out[name] = {
                "agent": rs[0]["agent"], "label": rs[0].get("label", ""), "metric": metric,
                "oracle": any(bool(r.get("oracle")) for r in rs),
                "presets": sorted({str(r.get("preset", "")) for r in rs}),
                "n": len(v), "scores": v.tolist(), "mean": float(v.mean()), "std": float(v.std()),
                "iqm": point, "ci": (lo, hi), "secondary": secondary,
                "wall_time_s": float(np.mean([r["wall_time_s"] for r in rs])),
                "train_wall_s": _mean_or_na([r.get("train_wall_s") for r in rs]),
                "truncated": None if any(t is None for t in truncs) else int(sum(truncs)),
                "eval_setup": _common([r.get("eval_setup") for r in rs]),
                "env_options": _common([r.get("env_options") for r in rs]),
                "non_default_options": _common([r.get("non_default_options") for r in rs]),
                "code": sorted({f"{r.get('code')} ({r.get('git_describe') or r.get('git_rev') or NA})"
                                for r in rs}),
                "seeds": sorted(r["seed"] for r in rs),
                "budget": rs[0].get("budget"), "budget_unit": rs[0].get("budget_unit", ""),
                "curves": [r["metrics"]["learning_curve"] for r in rs if r["metrics"].get("learning_curve")]}
        out[family_of.get(env_id, "other")][env_id] = env_out
    return out


def ranked(by_name: dict, spec: dict) -> list[str]:
    """The non-oracle rows of an env, best first by IQM."""
    hib = spec.get("higher_is_better", True)
    names = [n for n, s in by_name.items() if not s["oracle"]]
    return sorted(names, key=lambda n: -by_name[n]["iqm"] if hib else by_name[n]["iqm"])


def best_agents(summary: dict, scores: dict, *, filmable: bool = False) -> dict[str, str | None]:
    """The best non-oracle row of each env by IQM; with ``filmable``, the best one
    whose agent has a policy hook for videos (None when none has)."""
    from robomaze.agents.catalog import get_agent

    best: dict[str, str | None] = {}
    for fam in summary.values():
        for env_id, by_name in fam.items():
            names = [n for n in ranked(by_name, score_spec(env_id, scores))
                     if not filmable or get_agent(by_name[n]["agent"], env_id).policy is not None]
            best[env_id] = names[0] if names else None
    return best


def anchors(env_id: str, by_name: dict, spec: dict, refs: dict) -> tuple[float | None, float | None, str]:
    """(random level, reference level, how they were set) of an env; (None, None, why) when
    it cannot be normalised."""
    ref = refs.get(env_id)
    if ref is None:
        return None, None, "no references.toml entry: not normalised"
    if ref.get("metric") != spec["metric"]:
        return None, None, (f"references.toml anchors {ref.get('metric')!r}, the env is ranked by "
                            f"{spec['metric']!r}: not normalised until they are measured again")
    lo = float(ref["random"])
    if "reference_agent" in ref:
        rows = [s for s in by_name.values() if s["agent"] == ref["reference_agent"] and s["oracle"]]
        if not rows:
            return None, None, f"its reference row ({ref['reference_agent']}, oracle) was not run: not normalised"
        hi = float(rows[0]["iqm"])
        how = f"reference = the IQM of {ref['reference_agent']} (oracle) in these rows, {_fmt(hi)}"
    else:
        hi = float(ref["reference"])
        how = f"reference = {_fmt(hi)}"
    if hi == lo:
        raise ValueError(f"references.toml: {env_id}'s random and reference levels are both {lo}")
    note = f"random = {_fmt(lo)} ({ref.get('random_note', 'no note')}); {how} ({ref.get('reference_note', 'no note')})"
    return lo, hi, note


def family_aggregate(env_summaries: dict, scores: dict, refs: dict | None = None) -> dict:
    """Normalised IQM per non-oracle row across the family's normalisable envs.

    Each row is aggregated over the envs it ran on (``envs``); the probability of
    improvement of two rows uses the envs both ran on (None when they share none)."""
    refs = load_references() if refs is None else refs
    norm: dict = defaultdict(dict)
    notes = {}
    for e, by_name in env_summaries.items():
        spec = score_spec(e, scores)
        lo, hi, note = anchors(e, by_name, spec, refs)
        notes[e] = note
        if lo is None:
            continue
        for n in ranked(by_name, spec):
            norm[n][e] = stats.normalise(np.asarray(by_name[n]["scores"]), lo, hi)
    names = sorted(norm)
    agg = {n: stats.stratified_bootstrap_ci(list(norm[n].values())) for n in names}
    poi = {}
    for a in names:
        for b in names:
            common = sorted(set(norm[a]) & set(norm[b]))
            if a != b:
                poi[(a, b)] = stats.probability_of_improvement([norm[a][e] for e in common],
                                                               [norm[b][e] for e in common]) if common else None
    return {"agents": names, "iqm": agg, "poi": poi, "normalised": {n: dict(norm[n]) for n in names},
            "notes": notes}


def _setup_cell(s: dict) -> str:
    return _compact(s["eval_setup"])


def _env_table(env_id: str, by_name: dict, spec: dict, agg: dict, videos: dict, link_prefix: str,
               preset_home: str) -> list[str]:
    sec = spec.get("secondary", [])
    arrow = "↑" if spec.get("higher_is_better", True) else "↓"
    lines = [f"### {env_id}", "",
             f"Ranked by `{spec['metric']}` {arrow} (IQM over seeds, 95 % stratified-bootstrap CI). "
             f"Normalisation: {agg['notes'].get(env_id, NA)}.", ""]
    head = ["agent", "preset", "seeds", f"{spec['metric']} mean ± std", "IQM [95 % CI]", "normalised IQM"]
    head += [f"{k} (mean)" for k in sec]
    head += ["truncated", "eval setup", "non-default env options", "budget", "train s / run", "wall s / run"]
    sep = "|" + "---|" * len(head)

    def cells(name):
        s = by_name[name]
        label = name
        if videos.get(env_id, {}).get(name):
            label = f"[{name}]({link_prefix}{videos[env_id][name]})"
        n_iqm = agg["normalised"].get(name, {}).get(env_id)
        norm = NA if n_iqm is None else _fmt(stats.iqm(n_iqm))
        presets = ", ".join(p for p in s["presets"]) or NA
        c = [label, presets, str(s["n"]), f"{_fmt(s['mean'])} ± {_fmt(s['std'])}",
             f"{_fmt(s['iqm'])} [{_fmt(s['ci'][0])}, {_fmt(s['ci'][1])}]", norm]
        c += [_fmt(s["secondary"].get(k)) for k in sec]
        budget = NA if s["budget"] is None else f"{s['budget']} {s['budget_unit']}".strip()
        c += [_fmt(s["truncated"]), _setup_cell(s), _compact(s["non_default_options"]), budget,
              _fmt(s["train_wall_s"]), _fmt(s["wall_time_s"])]
        return "| " + " | ".join(c) + " |"

    order = ranked(by_name, spec)
    if order:
        lines += ["| " + " | ".join(head) + " |", sep] + [cells(n) for n in order] + [""]
    oracles = sorted(n for n, s in by_name.items() if s["oracle"])
    if oracles:
        lines += ["Oracles (given the true model or an exact copy of the world): shown apart, never ranked.", "",
                  "| " + " | ".join(head) + " |", sep] + [cells(n) for n in oracles] + [""]
    options = _common([s["env_options"] for s in by_name.values()], "they differ between rows")
    lines += [f"Env options in force (defaults included): {_compact(options) if isinstance(options, dict) else options}"
              " — a row's own changes are in its non-default column.", ""]
    codes = sorted({c for s in by_name.values() for c in s["code"]})
    lines += [f"Code (fingerprint (git describe)): {', '.join(codes)}.", ""]
    return lines


def _aggregate_lines(agg: dict) -> list[str]:
    if len(agg["agents"]) < 1:
        return []
    lines = ["Across the family's envs (each env normalised by its fixed anchors: random 0, reference 1; "
             "oracles left out):", "",
             "| agent | envs | normalised IQM [95 % CI] |", "|---|---|---|"]
    for a in sorted(agg["agents"], key=lambda a: -agg["iqm"][a][0]):
        p, lo, hi = agg["iqm"][a]
        lines.append(f"| {a} | {len(agg['normalised'][a])} | {_fmt(p)} [{_fmt(lo)}, {_fmt(hi)}] |")
    ag = agg["agents"]
    if len(ag) >= 2:
        lines += ["", "Probability of improvement P(row > column), over the envs both ran on:", ""]
        lines += ["| | " + " | ".join(ag) + " |", "|---|" + "---|" * len(ag)]
        for a in ag:
            lines.append(f"| {a} | " + " | ".join("—" if a == b else _fmt(agg["poi"][(a, b)], 2) for b in ag) + " |")
    lines.append("")
    return lines


def _fidelity(family: str) -> list[dict]:
    try:
        return _load_toml("fidelity.toml").get(family, [])
    except FileNotFoundError:
        return []


def _metric_value(s: dict, metric: str):
    return s["mean"] if metric == s["metric"] else s["secondary"].get(metric)


def _fidelity_lines(family: str, summary_env: dict) -> list[str]:
    fid = _fidelity(family)
    if not fid:
        return []
    lines = ["### Fidelity: the source's figure beside robomaze's", "",
             "| source | reported | robomaze (agent, metric: mean over seeds) |", "|---|---|---|"]
    for f in fid:
        found = [s for s in summary_env.get(f["env"], {}).values() if s["agent"] == f["agent"]]
        if not found:
            ours = "not run in this leaderboard"
        else:
            ours = "; ".join(f"{f['agent']}{' (' + s['label'] + ')' if s['label'] else ''} on {f['env']}, "
                             f"{f['metric']}: {_fmt(_metric_value(s, f['metric']))}" for s in found)
        lines.append(f"| {f['source']} | {f['reported']} | {ours} |")
    lines.append("")
    return lines


def summary_lines(summary: dict, scores: dict) -> list[str]:
    """The one-screen summary: per family and env, the best non-oracle row and the source's headline."""
    lines = ["## Summary", "",
             "The best non-oracle row per env (IQM over seeds [95 % CI]) beside its source's headline "
             "(robomaze/bench/presets/fidelity.toml).", "",
             "| family | env | best (non-oracle) | score IQM [95 % CI] | source's headline | this row on it |",
             "|---|---|---|---|---|---|"]
    best = best_agents(summary, scores)
    for family in sorted(summary):
        fid = _fidelity(family)
        for env_id, by_name in summary[family].items():
            name = best.get(env_id)
            if name is None:
                lines.append(f"| {family} | {env_id} | {NA} (only oracles ran) | {NA} | | |")
                continue
            s = by_name[name]
            heads = [f for f in fid if f["env"] == env_id]
            head = next((f for f in heads if f["agent"] == s["agent"]), heads[0] if heads else None)
            if head is None:
                src, ours = "none stated", NA
            else:
                val = _metric_value(s, head["metric"])
                ratio = ""
                if val is not None and head.get("reported_value"):
                    ratio = f" ({_fmt(val / head['reported_value'], 2)}× reported)"
                src = f"{head['reported']} ({head['agent']}, {head['metric']})"
                ours = f"{head['metric']} {_fmt(val)}{ratio}"
            lines.append(f"| {family} | {env_id} | {name} | {s['metric']} {_fmt(s['iqm'])} "
                         f"[{_fmt(s['ci'][0])}, {_fmt(s['ci'][1])}] | {src} | {ours} |")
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
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 3.4), squeeze=False)
    for ax, (env_id, by_name) in zip(axes[0], env_summaries.items()):
        names = sorted(by_name)
        for i, a in enumerate(names):
            v = np.asarray(by_name[a]["scores"])
            ax.scatter(np.full(v.size, i) + np.linspace(-0.1, 0.1, v.size), v, s=18,
                       marker="x" if by_name[a]["oracle"] else "o")
            ax.hlines(by_name[a]["iqm"], i - 0.25, i + 0.25, color="k")
        ax.set_xticks(range(len(names)), [a + (" [oracle]" if by_name[a]["oracle"] else "") for a in names],
                      rotation=30, ha="right", fontsize=7)
        ax.set_title(env_id.split("/")[-1], fontsize=9)
    fig.suptitle(f"{family}: score per seed (bar = IQM; x = oracle)", fontsize=10)
    made.append(_save(plt, fig, out_dir, "scores.png"))
    curves = {(e, a): s["curves"] for e, by_name in env_summaries.items() for a, s in by_name.items()
              if s.get("curves")}
    if curves:
        envs = sorted({e for e, _ in curves})
        fig, axes = plt.subplots(1, len(envs), figsize=(4.5 * len(envs), 3.4), squeeze=False)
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
            ax.legend(fontsize=6)
        fig.suptitle(f"{family}: learning curves (mean; band = min-max over seeds)", fontsize=10)
        made.append(_save(plt, fig, out_dir, "learning_curves.png"))
    if agg["agents"]:
        allv = np.concatenate([v for a in agg["agents"] for v in agg["normalised"][a].values()])
        taus = np.linspace(min(0.0, float(allv.min())), max(1.0, float(allv.max())), 81)
        fig, ax = plt.subplots(figsize=(5.0, 3.4))
        for a in agg["agents"]:
            runs = np.concatenate(list(agg["normalised"][a].values()))
            ax.plot(taus, stats.performance_profile(runs, taus), label=a)
        ax.set_xlabel("normalised score τ (random 0, reference 1)")
        ax.set_ylabel("fraction of runs > τ")
        ax.legend(fontsize=6)
        ax.set_title(f"{family}: performance profile (oracles left out)", fontsize=9)
        made.append(_save(plt, fig, out_dir, "profile.png"))
    return made


def _agents_lines(summary_fam: dict) -> list[str]:
    from robomaze.agents.catalog import get_agent

    seen = {}
    for env_id, by_name in summary_fam.items():
        for s in by_name.values():
            e = get_agent(s["agent"], env_id)
            seen.setdefault((s["agent"], e.summary), set()).add(
                env_id.split("/")[-1] + (" (oracle)" if e.is_oracle(env_id) else ""))
    lines = ["Agents:", ""]
    lines += [f"- **{a}** — {summ} [{', '.join(sorted(envs))}]" for (a, summ), envs in sorted(seen.items())]
    return lines + [""]


def write_pages(rows: list[dict], out_dir: str, *, preset: str, pages_dir: str | None, videos: dict | None = None,
                skipped: list[str] | None = None, meta: dict | None = None) -> list[str]:
    """Write DIR/LEADERBOARD.md and, with ``pages_dir``, <pages_dir>/<family>/results.md and plots."""
    from robomaze.bench.leaderboard import page_presets

    presets = load_presets()
    scores = presets.get("scores", {})
    group = page_presets(preset)
    home = group[0]
    note = presets["presets"][home]["note"]
    refs = load_references()
    summary = summarise(rows, scores)
    videos = videos or {}
    meta = meta or {}
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    by_preset = defaultdict(int)
    for r in rows:
        by_preset[r.get("preset", NA)] += 1
    header = [f"> **{note}**", ""]
    header += [f"Generated by `robomaze leaderboard --preset {preset}` on {stamp}"
               + (f" at git {meta['git_describe']}" if meta.get("git_describe") else "")
               + f" from {len(rows)} result rows ("
               + ", ".join(f"{n} from preset `{p}`" for p, n in sorted(by_preset.items())) + ").", ""]
    if len(group) > 1:
        header += [f"Rows of the presets {', '.join('`' + p + '`' for p in group)} share these pages; the "
                   f"`preset` column says which preset made each row.", ""]
    # A row's code is the fingerprint of what its env and agent import (robomaze.bench.fingerprint),
    # so agents differ by design; only one (env, agent) made by several codes is worth a warning.
    per_pair: dict = {}
    for r in rows:
        per_pair.setdefault((r.get("env"), r.get("agent")), set()).add(str(r.get("code")))
    mixed = sorted(f"{agent} on {env}" for (env, agent), c in per_pair.items() if len(c) > 1)
    if mixed:
        header += [f"**Rows of {', '.join(mixed)} were made by different code**: compare them with care.", ""]
    header += ["A row's code fingerprint covers the sources its env and agent import, so rows of other "
               "agents or families may differ in it without a change to this row's code.", ""]
    if meta.get("versions"):
        header += ["Versions: " + ", ".join(f"{k} {v}" for k, v in sorted(meta["versions"].items())), ""]
    header += ["Columns: `truncated` counts evaluations that ended at a cap (games at the tick cap, mazes at the "
               "tilt cap, crowd episodes with someone still inside); `train s` is the runner's own training "
               "time; n/a = not measured.", ""]
    written = []
    lb = ["# robomaze leaderboard", ""] + header + summary_lines(summary, scores)
    for family in sorted(summary):
        agg = family_aggregate(summary[family], scores, refs)
        fam_lines = []
        for env_id, by_name in summary[family].items():
            fam_lines += _env_table(env_id, by_name, score_spec(env_id, scores), agg, videos, "", home)
        lb += [f"## {family}", ""] + fam_lines + _aggregate_lines(agg)
        if pages_dir:
            fam_dir = os.path.join(pages_dir, family)
            plots = _plots(family, summary[family], agg, fam_dir)
            rel_videos = {e: {a: os.path.relpath(os.path.join(out_dir, p), fam_dir) for a, p in d.items()}
                          for e, d in videos.items()}
            page = [f"# {family}: results", ""] + header + _agents_lines(summary[family])
            for env_id, by_name in summary[family].items():
                page += _env_table(env_id, by_name, score_spec(env_id, scores), agg, rel_videos, "", home)
            best = best_agents({family: summary[family]}, scores, filmable=True)
            vids = [f"- {e}: [{a}]({rel_videos[e][a]})" for e, a in sorted(best.items())
                    if a and rel_videos.get(e, {}).get(a)]
            if vids:
                page += ["Videos of the best non-oracle agent of each env (seed 0):", ""] + vids + [""]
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
