"""The leaderboard: matrix from data files, resumable results, statistics and pages."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from robomaze.bench import stats
from robomaze.bench.leaderboard import Task, append_row, build_matrix, read_results, run_matrix

TINY = {
    "presets.toml": """
[presets.quick]
seeds = 2
note = "QUICK PRESET (test)"
[presets.full]
seeds = 3
note = "full (test)"
[scores."robomaze/TiltMaze-v0"]
metric = "mean_return"
higher_is_better = true
secondary = ["solve_rate"]
""",
    "tabular.toml": """
["value-iteration"."robomaze/TiltMaze-v0"]
quick = { eval_mazes = 2, unsolvable = 1 }
["random"."robomaze/TiltMaze-v0"]
quick = { eval_mazes = 2, unsolvable = 1 }
["q-learning"."robomaze/TiltMaze-v0"]
full = { budget = 500, eval_mazes = 1, unsolvable = 0 }
""",
    "references.toml": """
["robomaze/TiltMaze-v0"]
metric = "mean_return"
random = 0.2
random_note = "test"
reference_agent = "value-iteration"
reference_note = "the oracle's optimum"
""",
    "fidelity.toml": """
[[maze]]
source = "thesis"
reported = "100 %"
env = "robomaze/TiltMaze-v0"
agent = "value-iteration"
metric = "solve_rate"
reported_value = 1.0
""",
}


@pytest.fixture
def presets(tmp_path, monkeypatch):
    d = tmp_path / "presets"
    d.mkdir()
    for name, text in TINY.items():
        (d / name).write_text(text)
    monkeypatch.setenv("ROBOMAZE_PRESETS_DIR", str(d))
    return d


def _row(env, agent, seed, score, **extra):
    return {"env": env, "agent": agent, "seed": seed, "key": f"{env}|{agent}|{seed}", "budget": None,
            "metrics": {"mean_return": score, "solve_rate": extra.get("solve_rate", 1.0)}, "wall_time_s": 1.0,
            "oracle": extra.get("oracle", False), "preset": extra.get("preset", "quick"),
            "label": extra.get("label", ""), "truncated": extra.get("truncated"),
            "eval_setup": {"mazes": 2}, "env_options": {"size": 16}, "non_default_options": {},
            "code": "c0de", "git_describe": "abc1234-dirty", "train_wall_s": None}


def test_stats_known_values():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(np.mean([3, 4, 5, 6]))
    p, lo, hi = stats.stratified_bootstrap_ci([[1.0, 1.0, 1.0]])
    assert p == lo == hi == 1.0
    p, lo, hi = stats.stratified_bootstrap_ci([np.arange(20.0)], reps=500)
    assert lo < p < hi and p == pytest.approx(9.5)
    assert stats.probability_of_improvement([[2, 3]], [[0, 1]]) == 1.0
    assert stats.probability_of_improvement([[1]], [[1]]) == 0.5
    assert stats.probability_of_improvement([[2], [0]], [[1], [1]]) == 0.5  # averaged over envs
    prof = stats.performance_profile([0.0, 0.5, 1.0], [0.25, 0.75])
    assert prof.tolist() == [2 / 3, 1 / 3]
    with pytest.raises(ValueError):
        stats.iqm([])


def test_matrix_from_data_files(presets):
    tasks, skipped = build_matrix("quick")
    pairs = {(t.agent, t.seed) for t in tasks}
    assert pairs == {("value-iteration", 0), ("value-iteration", 1), ("random", 0), ("random", 1)}
    assert any("q-learning" in s and "no 'quick' entry" in s for s in skipped)
    full, _ = build_matrix("full")
    assert [(t.agent, t.budget) for t in full] == [("q-learning", 500)] * 3
    assert len(build_matrix("quick", agents="rand*")[0]) == 2
    with pytest.raises(ValueError, match="unknown preset"):
        build_matrix("medium")
    with pytest.raises(ValueError, match="matches no registered env"):
        build_matrix("quick", envs="robomaze/Nope-*")
    with pytest.raises(ValueError, match="matches no agent"):
        build_matrix("quick", agents="nobody*")
    with pytest.raises(ValueError, match="no runs match"):  # both exist, but no quick entry pairs them
        build_matrix("quick", envs="robomaze/Swingy*")


def test_bad_preset_files_are_named(presets):
    (presets / "bad.toml").write_text('["value-iteration"."robomaze/NotAnEnv-v0"]\nquick = {}\n')
    with pytest.raises(ValueError, match="bad.toml.*not registered"):
        build_matrix("quick")
    (presets / "bad.toml").write_text("this is = = not toml")
    with pytest.raises(ValueError, match="bad.toml"):
        build_matrix("quick")


def test_task_key_changes_with_config():
    a = Task("e", "a", 0, "quick", 100, {"x": 1})
    assert a.key == Task("e", "a", 0, "quick", 100, {"x": 1}).key
    assert a.key != Task("e", "a", 0, "quick", 200, {"x": 1}).key
    assert a.key != Task("e", "a", 0, "quick", 100, {"x": 2}).key


def test_results_file_survives_a_torn_line(tmp_path):
    path = str(tmp_path / "results.jsonl")
    append_row(path, {"key": "a"})
    with open(path, "a") as fh:
        fh.write('{"key": "b", "metr')  # a writer killed mid-line
    rows, problems = read_results(path)
    assert rows == [{"key": "a"}] and len(problems) == 1 and ":2:" in problems[0]


def test_pages_numbers_from_fixture(presets, tmp_path):
    from robomaze.bench.pages import write_pages

    rows = [_row("robomaze/TiltMaze-v0", "q-learning", s, v, truncated=1) for s, v in enumerate([0.9, 0.95, 1.0])]
    rows += [_row("robomaze/TiltMaze-v0", "random", s, v, solve_rate=0.5, truncated=0)
             for s, v in enumerate([0.1, 0.2, 0.3])]
    rows[0]["metrics"]["learning_curve"] = [0.0, 0.5, 1.0]
    out = tmp_path / "lb"
    out.mkdir()
    (presets / "references.toml").write_text('["robomaze/TiltMaze-v0"]\nmetric = "mean_return"\nrandom = 0.2\n'
                                             'reference = 1.2\n')
    written = write_pages(rows, str(out), preset="quick", pages_dir=str(tmp_path / "envs"),
                          videos={"robomaze/TiltMaze-v0": {"q-learning": "videos/v.mp4"}})
    text = (out / "LEADERBOARD.md").read_text()
    assert "QUICK PRESET (test)" in text
    # q-learning: mean 0.95, std of (0.9, 0.95, 1.0) = 0.0408, normalised (0.95 - 0.2) / 1.0 = 0.75;
    # truncated summed over seeds; a train time not reported is n/a.
    assert "| [q-learning](videos/v.mp4) | quick | 3 | 0.95 ± 0.0408 | 0.95 [0.9, 1] | 0.75 | 1 | 3 |" in text
    assert "| random | quick | 3 | 0.2 ± 0.0816 | 0.2 [0.1, 0.3] | 0 | 0.5 | 0 |" in text
    assert "| mazes=2 | — | n/a | n/a | 1 |" in text
    assert text.index("q-learning") < text.index("| random |")  # ranked
    assert "| q-learning | — | 1 |" in text and "| random | 0 | — |" in text  # P(q > random) = 1
    assert "c0de (abc1234-dirty)" in text and "size=16" in text
    assert "| robomaze/TiltMaze-v0 | q-learning | mean_return 0.95 [0.9, 1] |" in text  # the summary
    page = (tmp_path / "envs" / "maze" / "results.md").read_text()
    assert "| thesis | 100 % | not run in this leaderboard |" in page  # fidelity names value-iteration
    assert (tmp_path / "envs" / "maze" / "scores.png").exists()
    assert (tmp_path / "envs" / "maze" / "learning_curves.png").exists()
    assert (tmp_path / "envs" / "maze" / "profile.png").exists()
    assert "learning_curves.png" in page and "Videos of the best non-oracle agent" in page
    assert len(written) >= 4


def test_oracle_never_ranked_normalised_or_filmed(presets, tmp_path):
    from robomaze.bench.pages import best_agents, family_aggregate, ranked, summarise, write_pages
    from robomaze.bench.leaderboard import load_presets

    env = "robomaze/TiltMaze-v0"
    rows = [_row(env, "value-iteration", s, 1.0 + 0.01 * s, oracle=True) for s in range(3)]
    rows += [_row(env, "q-learning", s, v) for s, v in enumerate([0.5, 0.6, 0.7])]
    rows += [_row(env, "random", s, v) for s, v in enumerate([0.1, 0.2, 0.3])]
    scores = load_presets()["scores"]
    summary = summarise(rows, scores)
    by_name = summary["maze"][env]
    assert ranked(by_name, scores[env]) == ["q-learning", "random"]
    assert best_agents(summary, scores) == {env: "q-learning"}
    agg = family_aggregate(summary["maze"], scores)
    assert agg["agents"] == ["q-learning", "random"]
    assert all("value-iteration" not in pair for pair in agg["poi"])
    # The oracle is only the reference level: random 0.2 -> 0, its IQM 1.01 -> 1.
    assert stats.iqm(agg["normalised"]["q-learning"][env]) == pytest.approx((0.6 - 0.2) / (1.01 - 0.2))
    out = tmp_path / "lb"
    out.mkdir()
    write_pages(rows, str(out), preset="quick", pages_dir=None)
    text = (out / "LEADERBOARD.md").read_text()
    ranking, oracles = text.split("Oracles (given the true model")[:2]
    assert "| value-iteration |" not in ranking.split("### robomaze/TiltMaze-v0")[1]
    assert "| value-iteration | quick | 3 |" in oracles
    assert "| maze | robomaze/TiltMaze-v0 | q-learning |" in text


def test_normalisation_needs_matching_anchors(presets):
    from robomaze.bench.leaderboard import load_presets
    from robomaze.bench.pages import family_aggregate, summarise

    env = "robomaze/TiltMaze-v0"
    rows = [_row(env, "q-learning", s, v) for s, v in enumerate([0.5, 0.6, 0.7])]
    scores = load_presets()["scores"]
    summary = summarise(rows, scores)
    agg = family_aggregate(summary["maze"], scores)  # the reference oracle did not run
    assert agg["agents"] == [] and "not run" in agg["notes"][env]
    agg = family_aggregate(summary["maze"], scores, {env: {"metric": "solve_rate", "random": 0, "reference": 1}})
    assert agg["agents"] == [] and "ranked by 'mean_return'" in agg["notes"][env]
    agg = family_aggregate(summary["maze"], scores, {env: {"metric": "mean_return", "random": 0.5, "reference": 1}})
    assert agg["normalised"]["q-learning"][env].tolist() == pytest.approx([0.0, 0.2, 0.4])  # not clipped
    with pytest.raises(ValueError, match="no scale"):
        stats.normalise([1.0], 0.5, 0.5)


def test_stats_agree_with_rliable():
    """IQM, stratified-bootstrap CI, probability of improvement and performance profile
    against rliable 1.2.0 on fixed scores of 3 agents x 4 envs (tests/data/make_rliable_reference.py)."""
    ref = json.load(open(os.path.join(os.path.dirname(__file__), "data", "rliable_reference.json")))
    for agent, runs in ref["scores"].items():
        a = np.asarray(runs)  # (seeds, envs)
        strata = [a[:, j] for j in range(a.shape[1])]
        point, lo, hi = stats.stratified_bootstrap_ci(strata, reps=ref["reps"])
        assert point == pytest.approx(ref["iqm"][agent], abs=1e-12)
        # Different random streams: the percentile bounds agree to the bootstrap's own noise.
        assert lo == pytest.approx(ref["ci"][agent][0], abs=0.005)
        assert hi == pytest.approx(ref["ci"][agent][1], abs=0.005)
        assert stats.performance_profile(a, ref["taus"]) == pytest.approx(ref["profile"][agent], abs=1e-12)
    for pair, p in ref["poi"].items():
        x, y = (np.asarray(ref["scores"][k]) for k in pair.split(">"))
        assert stats.probability_of_improvement(list(x.T), list(y.T)) == pytest.approx(p, abs=1e-12)


def test_run_matrix_resumes_without_repeating(presets, tmp_path):
    tasks, _ = build_matrix("quick", agents="value-iteration")
    out = str(tmp_path / "lb")
    c1 = run_matrix(tasks[:1], out, workers=1, progress=False)
    assert c1["ran"] == 1
    c2 = run_matrix(tasks, out, workers=1, progress=False)
    assert c2 == {"total": 2, "skipped_done": 1, "ran": 1, "failed": 0}
    rows, _ = read_results(os.path.join(out, "results.jsonl"))
    assert sorted(r["seed"] for r in rows) == [0, 1]
    assert all(r["metrics"]["refusal_rate"] == 1.0 and "git_rev" in r and "versions" in r for r in rows)


def test_rows_of_other_code_are_not_reused(presets, tmp_path):
    from robomaze.bench.leaderboard import StaleResultsError, code_fingerprint

    tasks, _ = build_matrix("quick", agents="value-iteration")
    out = str(tmp_path / "lb")
    run_matrix(tasks[:1], out, workers=1, progress=False)
    path = os.path.join(out, "results.jsonl")
    rows, _ = read_results(path)
    assert rows[0]["code"] == code_fingerprint()
    # The same row as if an older checkout had made it.
    with open(path, "w") as fh:
        fh.write(json.dumps(dict(rows[0], code="0ld0ld0ld0ld")) + "\n")
    with pytest.raises(StaleResultsError, match="other code.*--fresh"):
        run_matrix(tasks, out, workers=1, progress=False)
    c = run_matrix(tasks, out, workers=1, progress=False, fresh=True)
    assert c == {"total": 2, "skipped_done": 0, "ran": 2, "failed": 0}
    stale = [f for f in os.listdir(out) if f.endswith(".stale.jsonl")]
    assert len(stale) == 1 and "0ld0ld0ld0ld" in open(os.path.join(out, stale[0])).read()
    assert {r["code"] for r in read_results(path)[0]} == {code_fingerprint()}


@pytest.mark.slow
def test_killed_leaderboard_finishes_on_rerun(presets, tmp_path):
    out = tmp_path / "lb"
    cmd = [sys.executable, "-m", "robomaze.cli", "leaderboard", "--preset", "quick", "--out", str(out),
           "--pages", "none", "--no-videos", "--no-progress", "--workers", "1"]
    env = dict(os.environ)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    results = out / "results.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and (not results.exists() or not results.read_text().strip()):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first = read_results(str(results))[0]
    assert 1 <= len(first) < 4
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    rows, problems = read_results(str(results))
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)) == 4 and not problems
    assert [r["key"] for r in rows[:len(first)]] == [r["key"] for r in first]
    assert (out / "LEADERBOARD.md").exists()


@pytest.mark.slow
def test_ray_backend_matches_local(presets, tmp_path):
    pytest.importorskip("ray")
    tasks, _ = build_matrix("quick")
    run_matrix(tasks, str(tmp_path / "local"), backend="local", workers=2, progress=False)
    run_matrix(tasks, str(tmp_path / "ray"), backend="ray", workers=2, progress=False)

    def strip(rows):
        out = {}
        for r in rows:
            m = {k: v for k, v in r["metrics"].items() if "wall" not in k and not k.endswith("_ms")}
            out[r["key"]] = m
        return out

    local = strip(read_results(str(tmp_path / "local" / "results.jsonl"))[0])
    ray_rows = strip(read_results(str(tmp_path / "ray" / "results.jsonl"))[0])
    assert local == ray_rows and len(local) == len(tasks)


def test_video_command(tmp_path, capsys):
    from robomaze.cli import main

    out = tmp_path / "v.mp4"
    assert main(["video", "--env", "robomaze/TiltMaze-v0", "--agent", "value-iteration", "--seed", "1",
                 "--out", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["terminated"] and info["frames"] > 4 and out.stat().st_size > 1000
    import imageio.v2 as imageio

    frames = imageio.mimread(str(out))
    assert len(frames) == info["frames"] and frames[0].shape[2] == 3
