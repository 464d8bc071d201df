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
    from robomaze.bench.leaderboard import StaleResultsError, task_code

    tasks, _ = build_matrix("quick", agents="value-iteration")
    out = str(tmp_path / "lb")
    run_matrix(tasks[:1], out, workers=1, progress=False)
    path = os.path.join(out, "results.jsonl")
    rows, _ = read_results(path)
    assert rows[0]["code"] == task_code(tasks[0])
    # The same row as if an older checkout had made it.
    with open(path, "w") as fh:
        fh.write(json.dumps(dict(rows[0], code="0ld0ld0ld0ld")) + "\n")
    with pytest.raises(StaleResultsError, match="other code.*--fresh"):
        run_matrix(tasks, out, workers=1, progress=False)
    c = run_matrix(tasks, out, workers=1, progress=False, fresh=True)
    assert c == {"total": 2, "skipped_done": 0, "ran": 2, "failed": 0}
    stale = [f for f in os.listdir(out) if f.endswith(".stale.jsonl")]
    assert len(stale) == 1 and "0ld0ld0ld0ld" in open(os.path.join(out, stale[0])).read()
    assert {r["code"] for r in read_results(path)[0]} == {task_code(tasks[0])}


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
    # Kill the driver alone: its workers must not go on computing runs nobody will write.
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 20
    while time.time() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("a worker outlived its killed driver by 20 s")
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


def test_budget_not_above_warmup_is_rejected_at_load(presets):
    pytest.importorskip("stable_baselines3")
    deep = presets / "deep.toml"
    # DQN on Swingy: learning_starts 5000 + train_freq 4 (robomaze.agents.deep.HYPERPARAMS).
    deep.write_text('["dqn"."robomaze/SwingyMonkey-v0"]\nquick = { budget = 5000 }\n')
    with pytest.raises(ValueError, match=r"deep.toml: dqn on robomaze/SwingyMonkey-v0.*budget 5000 does not exceed "
                                         r"the warm-up of 5004 steps"):
        build_matrix("quick")
    deep.write_text('["dqn"."robomaze/SwingyMonkey-v0"]\nquick = { budget = 3000, learning_starts = 1000 }\n')
    assert {t.budget for t in build_matrix("quick", agents="dqn")[0]} == {3000}
    # PPO: two rollouts of n_steps x n_envs (Swingy's n_envs is 8).
    deep.write_text('["ppo"."robomaze/SwingyMonkey-v0"]\nquick = { budget = 4096, n_steps = 256 }\n')
    with pytest.raises(ValueError, match="warm-up of 4096 steps"):
        build_matrix("quick")
    # A runner whose defaults robomaze.agents.deep does not know must state them.
    deep.write_text('["ppo"."robomaze/PedestrianRoom-v0"]\nquick = { budget = 100000 }\n')
    with pytest.raises(ValueError, match=r"state \['n_steps', 'n_envs'\]"):
        build_matrix("quick")


def test_packaged_presets_load_and_pass_the_warmup_rule(monkeypatch):
    monkeypatch.delenv("ROBOMAZE_PRESETS_DIR", raising=False)
    from robomaze.bench.leaderboard import load_presets, load_references, page_presets

    for preset in ("quick", "full"):
        tasks, _ = build_matrix(preset)
        assert len({t.key for t in tasks}) == len(tasks)
    assert page_presets("long") == page_presets("full") == ["full", "long"]
    scores = load_presets()["scores"]
    for env_id, ref in load_references().items():
        assert env_id in scores and set(ref) >= {"metric", "random", "random_note", "reference_note"}
        assert ("reference" in ref) != ("reference_agent" in ref)
    # The write-up's learners run at the write-up's 200 games beside the larger budget.
    full, _ = build_matrix("full", envs="robomaze/SwingyMonkey-v0", agents="[tl]*")
    assert {(t.agent, t.budget) for t in full} >= {("tabular", 200), ("tabular", 1000), ("linear", 200)}


def test_long_rows_and_labels_share_the_full_pages(presets, tmp_path):
    from robomaze.bench.pages import write_pages

    (presets / "presets.toml").write_text(TINY["presets.toml"] + '[presets.long]\nseeds = 1\nmerge_into = "full"\n'
                                                                  'note = "long (test)"\n')
    (presets / "tabular.toml").write_text(
        '["q-learning"."robomaze/TiltMaze-v0"]\n'
        'full = [{ budget = 500, label = "500 tilts", eval_mazes = 1, unsolvable = 0 },'
        ' { budget = 900, label = "900 tilts", eval_mazes = 1, unsolvable = 0 }]\n'
        'long = { budget = 5000, eval_mazes = 1, unsolvable = 0 }\n')
    full, _ = build_matrix("full")
    assert sorted({t.label for t in full}) == ["500 tilts", "900 tilts"] and len(full) == 6
    rows = [_row("robomaze/TiltMaze-v0", "q-learning", s, 0.5 + 0.1 * s, preset="full", label=t.label)
            for s, t in enumerate(full)]
    rows += [_row("robomaze/TiltMaze-v0", "q-learning", 0, 0.9, preset="long")]
    out = tmp_path / "lb"
    out.mkdir()
    write_pages(rows, str(out), preset="long", pages_dir=None)
    text = (out / "LEADERBOARD.md").read_text()
    assert "full (test)" in text and "1 from preset `long`" in text and "6 from preset `full`" in text
    assert "| q-learning (500 tilts) | full | 3 |" in text and "| q-learning (900 tilts) | full | 3 |" in text
    assert "| q-learning | long | 1 |" in text


def _cli(*args, env=None):
    cmd = [sys.executable, "-m", "robomaze.cli", "leaderboard", *args]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)  # a loaded CI machine
    return p, time.perf_counter() - t0


def test_cli_bad_input_is_one_line_and_exit_2(presets, tmp_path):
    out = str(tmp_path / "lb")
    for args, needle in [(["--preset", "medium"], "unknown preset"),
                         (["--envs", "robomaze/Nope*"], "matches no registered env"),
                         (["--agents", "nobody"], "matches no agent")]:
        p, _ = _cli(*args, "--out", out, "--no-progress")
        assert p.returncode == 2 and needle in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    pytest.importorskip("ray")
    # Nothing listens on port 1: refused at once, never a wait for ray.init.
    p, took = _cli("--backend", "ray", "--ray-address", "127.0.0.1:1", "--out", out, "--no-progress")
    assert p.returncode == 2 and "no Ray cluster answers at 127.0.0.1:1" in p.stderr and took < 30


def test_rows_carry_how_they_were_measured(presets, tmp_path):
    tasks, _ = build_matrix("quick", agents="value-iteration", seeds=1)
    out = str(tmp_path / "lb")
    run_matrix(tasks, out, workers=1, progress=False)
    (row,), _ = read_results(os.path.join(out, "results.jsonl"))
    assert row["oracle"] is True  # value iteration on TiltMaze's exact model
    # TiltMaze truncates each maze at its own limit (3x its optimal tilts), so no fixed cap is in
    # force and none is reported; the options say so (max_steps None, the hard default).
    assert row["eval_setup"] == {"mazes": 2, "unsolvable_mazes": 1}
    assert row["truncated"] == 0
    assert row["env_options"]["max_steps"] is None and row["env_options"].get("max_episode_steps") is None
    assert row["env_options"]["size"] == 16 and row["env_options"]["difficulty"] == "hard"
    assert row["non_default_options"] == {}  # the maze count is not the env's `unsolvable` option
    assert row["git_describe"] and row["train_wall_s"] is None
    from robomaze.bench.run import env_options

    force, changed = env_options("robomaze/PedestrianCorridor-v0", {"n_agents": 4, "scenario": "corridor"})
    assert force["dt"] == 0.2 and changed == {"n_agents": 4}  # the registry's scenario is the id's default


def test_quick_preset_smoke_on_a_tiny_matrix(monkeypatch, tmp_path):
    """The packaged quick preset end to end (run, pages, a video) on one cheap pair."""
    monkeypatch.delenv("ROBOMAZE_PRESETS_DIR", raising=False)
    out, pages = tmp_path / "lb", tmp_path / "envs"
    env = {k: v for k, v in os.environ.items() if k != "ROBOMAZE_PRESETS_DIR"}
    p, _ = _cli("--envs", "robomaze/TiltMaze-v0", "--agents", "[rq]*", "--seeds", "1", "--workers", "1",
                "--out", str(out), "--pages", str(pages), "--no-progress", env=env)
    assert p.returncode == 0, p.stderr
    text = (out / "LEADERBOARD.md").read_text()
    assert "SMOKE TEST" in text and "## Summary" in text
    assert "| maze | robomaze/TiltMaze-v0 | q-learning |" in text  # random ranks below it
    assert list((out / "videos").glob("*q-learning.mp4"))
    p, _ = _cli("--envs", "robomaze/TiltMaze-v0", "--agents", "[rq]*", "--seeds", "1", "--dry-run",
                "--out", str(out), env=env)
    assert p.returncode == 0 and "2 runs" in p.stdout and "measured" in p.stdout


def test_pages_warn_of_mixed_code_only_within_one_env_and_agent(tmp_path):
    # Per-task fingerprints differ between agents by design; one agent's rows of two codes do not.
    from robomaze.bench.pages import write_pages

    env = "robomaze/TiltMaze-v0"
    rows = [dict(_row(env, "random", s, 0.1), code="aaaa") for s in range(3)]
    rows += [dict(_row(env, "q-learning", s, 0.6), code="bbbb") for s in range(3)]
    out = tmp_path / "lb"
    out.mkdir()
    write_pages(rows, str(out), preset="quick", pages_dir=None)
    assert "made by different code" not in (out / "LEADERBOARD.md").read_text()
    rows[0]["code"] = "cccc"
    write_pages(rows, str(out), preset="quick", pages_dir=None)
    assert f"**Rows of random on {env} were made by different code**" in (out / "LEADERBOARD.md").read_text()
