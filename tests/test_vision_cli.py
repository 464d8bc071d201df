"""`robomaze vision` and `robomaze vision-eval` (synthetic renderer: no OpenGL needed)."""

import json
import os

import cv2
import numpy as np
import pytest

from robomaze.bench.vision_score import evaluate, pad_correct, summarize, truth_cell
from robomaze.cli import main
from robomaze.maze import generate
from robomaze.vision.synth import CameraPose, Lighting, render

EVAL_KEYS = {"cell_accuracy", "exact_grid_rate", "connectivity_preserved", "ball_cell_accuracy",
             "start_goal_accuracy", "offline_ms", "online_ms", "failures", "n", "hidden_reported_rate",
             "hidden_wrong_grid"}


def test_truth_cells_and_pad_footprints():
    assert truth_cell((7.42, 3.58), (16, 16), 32) == (14, 7)
    assert truth_cell((15.99, 0.0), (16, 16), 50) == (49, 0)
    # a 16-maze cell covers 2 x 2 cells of the 32 grid, any of which names the pad
    assert all(pad_correct((r, c), (3, 8), (16, 16), 32) for r in (6, 7) for c in (16, 17))
    assert not pad_correct((8, 16), (3, 8), (16, 16), 32)


def test_vision_image_writes_figures_11_to_19(tmp_path, capsys):
    maze = generate(16, seed=2)
    frame = render(maze, CameraPose(yaw_deg=3, pitch_deg=-4, roll_deg=2), Lighting(noise_sigma=3), ball=(5.42, 9.42),
                   rng=np.random.default_rng(0))
    img = tmp_path / "board.png"
    cv2.imwrite(str(img), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    out = tmp_path / "figs"
    assert main(["vision", "--image", str(img), "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["ball_cell"] == [10, 18] and res["mode"] == "colour-crop"
    names = sorted(os.listdir(out))
    assert [n[:2] for n in names] == [str(i) for i in range(11, 20)]
    for n in names:
        png = cv2.imread(str(out / n))
        assert png is not None and png.shape[0] >= 100 and png.std() > 5


def test_vision_image_refuses_clearly(tmp_path, capsys):
    img = tmp_path / "blank.png"
    cv2.imwrite(str(img), np.zeros((480, 640, 3), np.uint8))
    assert main(["vision", "--image", str(img), "--out", str(tmp_path / "o")]) == 2
    assert "no contrast" in capsys.readouterr().err
    assert main(["vision", "--image", str(tmp_path / "missing.png"), "--out", str(tmp_path / "o")]) == 2
    assert "no such image" in capsys.readouterr().err


def test_vision_eval_synthetic_json(capsys):
    # Seed 2 hides a marker in 2 of the 4 scenes: both branches are exercised, unguarded.
    assert main(["vision-eval", "--renderer", "synthetic", "--scenes", "4", "--seed", "2",
                 "--hide-marker-rate", "0.5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert EVAL_KEYS <= set(res)
    assert res["n"] == 4
    assert res["n_hidden_marker"] >= 1 and res["n_read"] >= 1
    assert res["hidden_reported_rate"] == 1.0 and res["hidden_wrong_grid"] == 0
    assert res["cell_accuracy"] == 1.0 and res["ball_cell_accuracy"] == 1.0


@pytest.mark.parametrize("argv, match", [
    (["--scenes", "0"], "--scenes"),
    (["--hide-marker-rate", "1.5"], "hide-marker-rate"),
    (["--camera-jitter", "-1"], "camera-jitter"),
    (["--kind", "spiral"], "kind"),
])
def test_vision_eval_bad_arguments(argv, match, capsys):
    assert main(["vision-eval", "--renderer", "synthetic", *argv]) == 2
    assert match in capsys.readouterr().err


def test_summary_counts_hidden_wrong_grids():
    rows = [{"failure": None, "hidden_marker": None, "cell_accuracy": 1.0, "exact_grid": True,
             "connectivity_preserved": True, "ball_cell_ok": True, "ball_error_cells": 0.1, "ball_confirmed": True,
             "start_goal_ok": True, "offline_ms": 10.0, "online_ms": 2.0, "online_cpu_ms": 2.0},
            {"failure": None, "hidden_marker": 1, "exact_grid": False},
            {"failure": "markers_missing", "hidden_marker": 2}]
    s = summarize(rows)
    assert s["hidden_reported_rate"] == 0.5 and s["hidden_wrong_grid"] == 1 and s["n_read"] == 1


def test_solve_camera_needs_physics(capsys):
    assert main(["solve", "--observe", "camera", "--world", "grid"]) == 2
    assert "--world physics" in capsys.readouterr().err


def test_evaluate_layouts_cycle():
    maze = generate(16, seed=9)
    summary, rows = evaluate(scenes=2, seed=0, layouts=[maze], renderer="synthetic")
    assert [r["maze"] for r in rows] == [maze.name, maze.name] and summary["exact_grid_rate"] == 1.0
