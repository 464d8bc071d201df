"""Issue 14: the view-angle refusal, re-reading after a tilt towards the camera, and their accounting."""

import numpy as np
import pytest

from robomaze.maze import generate
from robomaze.vision import VisionError, VisionPipeline, ViewTooObliqueError


def test_max_view_deg_is_checked():
    with pytest.raises(ValueError, match="max_view_deg"):
        VisionPipeline(32, max_view_deg=0.0)
    with pytest.raises(ValueError, match="max_view_deg"):
        VisionPipeline(32, max_view_deg=120.0)


def test_an_oblique_view_is_refused_and_a_tilt_towards_the_camera_lowers_it():
    pytest.importorskip("mujoco")
    from robomaze.maze.camera_scenes import REREAD_TILT_DEG, MujocoScenes

    sc = MujocoScenes(camera="eye", conditions="real").render(generate(16, seed=2), np.random.default_rng(7),
                                                              hide_marker=False)
    pipe = VisionPipeline(32, layout=sc.layout, camera=sc.camera, max_view_deg=15.0)
    with pytest.raises(ViewTooObliqueError) as info:
        pipe.analyse_offline(sc.offline)
    assert info.value.reason == "view_oblique" and info.value.details["view_deg"] > 15.0
    first = info.value.details["view_deg"]
    again = sc.reread()
    assert again.conditions["reread"] and np.hypot(*again.conditions["tilt_deg"]) == pytest.approx(REREAD_TILT_DEG)
    pipe = VisionPipeline(32, layout=again.layout, camera=again.camera, max_view_deg=None)
    try:
        pipe.analyse_offline(again.offline)
    except VisionError:
        pass  # the angle is measured before any later refusal
    assert pipe.view_deg < first - 4.0  # tilted towards the camera: closer to the board's normal


def test_single_view_rows_count_a_reread_scene_as_its_first_refusal():
    from robomaze.bench.vision_score import single_view, summarize

    base = {"hidden_marker": None, "markers_in_view": True, "connectivity_preserved": True, "ball_cell_ok": True,
            "ball_error_cells": 0.1, "ball_confirmed": True, "start_goal_ok": True, "offline_ms": 5.0,
            "online_ms": 1.0, "online_cpu_ms": 1.0, "cell_accuracy": 1.0, "exact_grid": True, "failure": None}
    rows = [dict(base, reread=False, view_deg=30.0),
            dict(base, reread=True, first_failure="view_oblique", view_deg=28.0, view_deg_first=44.0)]
    s = summarize(rows)
    assert s["read_rate"] == 1.0 and s["exact_grid_rate"] == 1.0 and s["n_reread"] == 1
    first = single_view(rows)
    assert first[1]["failure"] == "view_oblique" and first[1]["view_deg"] == 44.0
    f = summarize(first)
    assert f["read_rate"] == 0.5 and f["exact_grid_rate"] == 0.5 and f["readable_failures"] == {"view_oblique": 1}


@pytest.mark.parametrize("argv, match", [
    (["--reread", "twice"], "--reread"),
    (["--max-view-deg", "-1"], "--max-view-deg"),
    (["--start", "-1"], "--start"),
    (["--start", "2", "--renderer", "synthetic"], "--start"),
])
def test_reread_options_bad_input_is_one_line_exit_2(argv, match, capsys):
    from robomaze.cli import main

    assert main(["vision-eval", *argv, "--scenes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("conditions", ["real", "clean"])
def test_a_run_resumed_at_scene_k_renders_scene_k_as_one_run_from_0(conditions):
    pytest.importorskip("mujoco")
    from robomaze.maze.camera_scenes import MujocoScenes

    src = MujocoScenes(size=(160, 120), camera="eye", conditions=conditions)
    mazes = [generate(16, seed=0), generate(16, seed=1)]
    rng = np.random.default_rng(5)
    src.render(mazes[0], rng, hide_marker=True)
    whole = src.render(mazes[1], rng, hide_marker=False)
    rng = np.random.default_rng(5)
    src.skip(mazes[0], rng, hide_marker=True)
    resumed = src.render(mazes[1], rng, hide_marker=False)
    assert resumed.ball_grid == whole.ball_grid and resumed.conditions == whole.conditions
    assert np.array_equal(resumed.offline, whole.offline) and np.array_equal(resumed.online, whole.online)


def test_rows_summary_reads_chunks_as_one_run_and_refuses_overlaps(tmp_path, capsys):
    import importlib.util
    import json
    import os

    path = os.path.join(os.path.dirname(__file__), "..", "scripts", "vision_rows_summary.py")
    spec = importlib.util.spec_from_file_location("vision_rows_summary", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    lo, hi = mod.wilson(99, 100)
    assert 0.94 < lo < 0.96 and 0.99 < hi <= 1.0
    base = {"hidden_marker": None, "markers_in_view": True, "connectivity_preserved": True, "ball_cell_ok": True,
            "ball_error_cells": 0.1, "ball_confirmed": True, "start_goal_ok": True, "offline_ms": 5.0,
            "online_ms": 1.0, "online_cpu_ms": 1.0, "cell_accuracy": 1.0, "exact_grid": True, "failure": None}
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    a.write_text(json.dumps(dict(base, index=0)) + "\n")
    b.write_text(json.dumps(dict(base, index=1, failure="pad_hidden")) + "\n")
    assert mod.main([str(a), str(b), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["all"]
    assert out["n"] == 2 and out["read_rate"] == 0.5 and out["read_rate_ci95"][0] < 0.5 < out["read_rate_ci95"][1]
    assert mod.main([str(a), str(a)]) == 2
    assert "twice" in capsys.readouterr().err


def test_paired_script_renders_each_reread_view_once_and_refuses_bad_arguments(capsys):
    import importlib.util
    import os
    from types import SimpleNamespace

    path = os.path.join(os.path.dirname(__file__), "..", "scripts", "vision_paired.py")
    spec = importlib.util.spec_from_file_location("vision_paired", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    calls = []

    def render(tilt_deg, turn_deg=0.0):
        calls.append((tilt_deg, turn_deg))
        return object()

    scene, cache = mod.shared_rereads(SimpleNamespace(reread=render))
    a, b = scene.reread(tilt_deg=10.0), scene.reread(tilt_deg=10.0, turn_deg=0.0)
    c = scene.reread(tilt_deg=10.0, turn_deg=45.0)
    assert a is b and c is not a and calls == [(10.0, 0.0), (10.0, 45.0)] and len(cache) == 2
    assert mod.main(["--scenes", "1", "--out", "/nonexistent/x", "--settings", "new,bogus"]) == 2
    assert "bogus" in capsys.readouterr().err
