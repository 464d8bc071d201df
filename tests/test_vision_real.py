"""Vision under real conditions: the drawn conditions, white balance, named refusals, the tracker."""

import json

import numpy as np
import pytest

from robomaze.maze import generate
from robomaze.vision import (BoardOutOfViewError, GridInconsistentError, MarkersNotFoundError, VisionError,
                             VisionPipeline)
from robomaze.vision.colour import apply_gains, classify, to_hsv, white_balance_gains
from robomaze.vision.conditions import CLEAN, REAL, Draw, colour_temperature_rgb, conditions, degrade, only
from robomaze.vision.synth import CameraPose, Lighting, render
from robomaze.vision.track import BallLostError, BallTracker

MAZE = generate(16, seed=5)
POSE = CameraPose(yaw_deg=3, pitch_deg=-2, roll_deg=1)


def test_real_conditions_are_drawn_within_their_documented_ranges():
    rng = np.random.default_rng(0)
    draws = [REAL.draw(rng) for _ in range(300)]
    for d in draws:
        assert max(abs(d.yaw_deg), abs(d.pitch_deg), abs(d.roll_deg)) <= 8.0
        assert max(abs(v) for v in d.offset_m) <= 0.02
        assert 0.5 <= d.light_gain <= 1.5 and 3000 <= d.colour_temp_k <= 8000 and d.shadows
        assert 2.0 <= d.noise_sigma <= 8.0 and 50 <= d.jpeg_quality <= 95
        assert max(abs(v) for v in d.tilt_deg) <= 10.0 and np.hypot(*d.tilt_rate_deg_s) <= 40.0 + 1e-9
        assert d.hand is not None and -1 <= d.hand <= 1
        sun = np.array(d.sun_dir)
        assert np.degrees(np.arccos(-sun[2] / np.linalg.norm(sun))) <= 35.0 + 1e-9
    # the ranges are used, not just bounded
    assert np.ptp([d.noise_sigma for d in draws]) > 5 and np.ptp([d.light_gain for d in draws]) > 0.8
    assert not CLEAN.shadows and CLEAN.jpeg_quality is None and CLEAN.board_tilt_deg == 0
    with pytest.raises(ValueError, match="unknown conditions 'foggy'"):
        conditions("foggy")
    with pytest.raises(ValueError, match="unknown condition"):
        only({"fog": 1.0})
    assert only({"noise_sigma": 5.0}).draw(rng).noise_sigma == 5.0


def test_colour_temperature_and_sensor():
    warm, white, cold = (colour_temperature_rgb(k) for k in (3000, 6500, 8000))
    assert warm[0] == 1.0 and warm[2] < 0.5  # tungsten: red-heavy
    assert np.allclose(white, 1.0, atol=0.05)
    assert cold[2] == 1.0 and cold[0] < 1.0
    frame = render(MAZE, POSE, Lighting(), rng=np.random.default_rng(0))
    out = degrade(frame, Draw(noise_sigma=5.0, jpeg_quality=50), np.random.default_rng(1))
    assert out.shape == frame.shape and out.dtype == np.uint8
    diff = np.abs(out.astype(int) - frame).mean()
    assert 2.0 < diff < 15.0  # noise and compression changed it, the picture survived


def test_white_balance_undoes_a_tinted_light():
    tint = np.array(colour_temperature_rgb(3200))
    frame = render(MAZE, POSE, Lighting(tint=tuple(tint)), rng=np.random.default_rng(0))
    pipe = VisionPipeline(32, keep_images=True)
    res = pipe.analyse_offline(frame)
    assert np.array_equal(res.grid, MAZE.rasterize(32))
    light = 1.0 / np.array(res.diagnostics["white_balance"])
    assert np.allclose(light / light[0], tint / tint[0], atol=0.08)  # the light's colour, measured on the board
    balanced = pipe.images["rectified"]  # the balanced maze view
    again = white_balance_gains(balanced, classify(to_hsv(balanced)))
    assert np.allclose(again, 1.0, atol=0.08)
    labels = classify(to_hsv(balanced))
    assert np.array_equal(white_balance_gains(balanced, np.zeros_like(labels)), np.ones(3))  # nothing to measure
    assert np.array_equal(apply_gains(balanced, np.ones(3)), balanced)


def test_ball_on_a_wall_is_an_inconsistent_grid_not_an_answer():
    wall = tuple(int(v) for v in np.argwhere(MAZE.walls)[5])
    pipe = VisionPipeline(32)
    pipe.analyse_offline(render(MAZE, POSE, rng=np.random.default_rng(0)))
    frame = render(MAZE, POSE, ball=(wall[0] + 0.5, wall[1] + 0.5), rng=np.random.default_rng(1))
    with pytest.raises(GridInconsistentError, match="wall cell") as err:
        pipe.analyse_online(frame)
    assert err.value.reason == "grid_inconsistent" and err.value.details["what"] == "ball"


def test_board_out_of_view_is_named():
    frame = render(MAZE, CameraPose(offset=(0.32, 0.0), distance=1.6), rng=np.random.default_rng(0))
    with pytest.raises(MarkersNotFoundError) as err:  # still a MarkersNotFoundError for old callers
        VisionPipeline(32).analyse_offline(frame)
    assert isinstance(err.value, BoardOutOfViewError) and err.value.reason == "board_out_of_view"


def _free_row_run():
    """A horizontal run of >= 4 free cells (row, c0, c1) of MAZE."""
    for r in range(MAZE.shape[0]):
        run = 0
        for c in range(MAZE.shape[1]):
            run = run + 1 if not MAZE.walls[r, c] else 0
            if run >= 4:
                return r, c - run + 1, c
    raise AssertionError("no corridor")


def test_tracker_follows_coasts_and_says_when_lost():
    pipe = VisionPipeline(32)
    pipe.analyse_offline(render(MAZE, POSE, rng=np.random.default_rng(0)))
    tracker = BallTracker(pipe, fps=30, max_coast=2)
    r, c0, c1 = _free_row_run()
    cols = np.linspace(c0 + 0.5, c1 + 0.5, 8)
    for k, col in enumerate(cols):
        frame = render(MAZE, POSE, ball=(r + 0.5, col), rng=np.random.default_rng(10 + k))
        out = tracker.update(frame)
        assert out.measured and abs(out.position[0] - 2 * (r + 0.5)) < 0.3 and abs(out.position[1] - 2 * col) < 0.3
        if k:
            assert out.window is not None  # searched where the filter predicted
    assert tracker.kf.statePost[3, 0] > 0  # it has learned the ball moves east
    empty = render(MAZE, POSE, rng=np.random.default_rng(99))
    coast = tracker.update(empty)
    assert not coast.measured and coast.error.startswith("ball_missing") and coast.position[1] > 2 * cols[-1]
    tracker.update(empty)
    with pytest.raises(BallLostError, match="not been seen for 3 frames"):
        tracker.update(empty)


def test_tracker_needs_a_calibrated_pipeline():
    with pytest.raises(VisionError, match="analyse_offline"):
        BallTracker(VisionPipeline(32))


def test_a_real_eye_scene_renders_with_its_truth():
    pytest.importorskip("mujoco")
    from robomaze.maze.camera_scenes import MujocoScenes

    sc = MujocoScenes(camera="eye", conditions="real").render(generate(16, seed=1), np.random.default_rng(3),
                                                              hide_marker=False)
    assert sc.online.shape == (480, 640, 3) and sc.offline.dtype == np.uint8
    assert {"light_gain", "tilt_deg", "jpeg_quality", "hand", "marker_px"} <= set(sc.conditions)
    assert np.abs(sc.online.astype(int) - sc.offline).max() > 50  # the ball is in one frame only
    pipe = VisionPipeline(32, layout=sc.layout, camera=sc.camera)
    try:
        res = pipe.analyse_offline(sc.offline)
    except VisionError as exc:  # a refusal must be named
        assert exc.reason in ("pad_hidden", "board_out_of_view", "markers_missing", "grid_inconsistent",
                              "grid_unverifiable")
    else:
        corners = np.array(sc.conditions["marker_px"])
        assert np.abs(res.corners - corners).max() < 2.0  # sub-pixel-ish marker centres under blur and JPEG
    with pytest.raises(ValueError, match="unknown camera"):
        MujocoScenes(camera="side")


@pytest.mark.parametrize("argv, match", [
    (["--camera", "side"], "unknown camera"),
    (["--conditions", "foggy"], "unknown conditions"),
    (["--hide-marker-rate", "-0.1"], "hide-marker-rate"),
    (["--size", "16,x"], "--size"),
])
def test_vision_eval_bad_input_is_one_line_exit_2(argv, match, capsys):
    from robomaze.cli import main

    assert main(["vision-eval", *argv, "--scenes", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


def test_vision_eval_reports_camera_conditions_and_read_rate(capsys):
    from robomaze.cli import main

    assert main(["vision-eval", "--renderer", "synthetic", "--conditions", "real", "--scenes", "3", "--seed", "2",
                 "--size", "16", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["camera"] == "synthetic" and res["conditions"] == "real" and res["n_readable"] == 3
    assert res["read_rate"] == 1.0 and res["cell_accuracy"] == 1.0 and res["exact_grid_rate"] == 1.0


def test_summary_counts_readable_refusals_as_wrong_and_silent_errors():
    from robomaze.bench.vision_score import summarize

    base = {"hidden_marker": None, "markers_in_view": True, "connectivity_preserved": True, "ball_cell_ok": True,
            "ball_error_cells": 0.1, "ball_confirmed": True, "start_goal_ok": True, "offline_ms": 5.0,
            "online_ms": 1.0, "online_cpu_ms": 1.0}
    rows = [dict(base, failure=None, cell_accuracy=1.0, exact_grid=True),
            dict(base, failure=None, cell_accuracy=0.99, exact_grid=False),
            {"hidden_marker": None, "markers_in_view": True, "failure": "pad_hidden"},
            {"hidden_marker": None, "markers_in_view": False, "failure": "board_out_of_view"}]
    s = summarize(rows)
    assert s["n_readable"] == 3 and s["read_rate"] == 2 / 3 and s["read_wrong_grid"] == 1
    assert s["exact_grid_rate"] == 1 / 3 and np.isclose(s["cell_accuracy"], 1.99 / 3)
    assert s["out_of_view_reported_rate"] == 1.0 and s["readable_failures"] == {"pad_hidden": 1}


def test_a_ball_behind_a_taller_wall_counts_as_hidden_from_its_corrected_centre():
    # A 16-maze wall (13.65 mm, 1.0 grid cell of height above the ball's plane at 32 cells)
    # in front of a ball resting against it (radius 0.7 cells) hides it, even where only the
    # ball's top shows and its centroid lies a cell behind; a wall three cells on does not.
    from robomaze.vision.ball import hides_ball

    walls = np.zeros((8, 8), dtype=bool)
    walls[5, :] = True  # the camera lies towards +row
    towards = np.array([1.0, 0.0])
    assert hides_ball(walls, 4.3, 3.5, towards, 0.7, 0.9, 1.0)
    assert not hides_ball(walls, 1.5, 3.5, towards, 0.7, 0.9, 1.0)
    # Without the wall's height the reach is the ball's own (r sec + r/2 = 1.29 cells here).
    assert not hides_ball(walls, 3.5, 3.5, towards, 0.7, 0.9, None)
    assert hides_ball(walls, 3.5, 3.5, towards, 0.7, 0.9, 1.0)


def test_find_ball_ignores_noise_of_a_reddish_path():
    # A few path pixels just over half the markers' redness (dim warm light, noise) are not
    # a ball: a region's core must stand out of the path's own redness.
    from robomaze.vision.ball import find_ball

    frame = np.zeros((120, 120, 3), np.uint8)
    frame[...] = (200, 170, 40)  # path: redness 30
    frame[60:62, 60:63] = (215, 170, 40)  # 6 px of redness 45, just over half of 85
    corners = np.array([[10, 10], [110, 10], [110, 110], [10, 110]], float)
    assert find_ball(frame, corners, marker_redness=85.0) is not None  # without the path's level: taken
    assert find_ball(frame, corners, marker_redness=85.0, floor_redness=34.0) is None
    frame[30:36, 30:36] = (230, 100, 40)  # a ball's core: redness 130
    found = find_ball(frame, corners, marker_redness=85.0, floor_redness=34.0)
    assert found is not None and abs(found.centroid[0] - 32.5) < 0.6 and abs(found.centroid[1] - 32.5) < 0.6


def test_find_ball_refuses_where_the_paint_is_no_redder_than_the_path():
    from robomaze.vision.ball import find_ball

    frame = np.full((120, 120, 3), (200, 170, 40), np.uint8)
    frame[30:36, 30:36] = (215, 190, 40)
    corners = np.array([[10, 10], [110, 10], [110, 110], [10, 110]], float)
    assert find_ball(frame, corners, marker_redness=14.0, floor_redness=22.0) is None


def test_refit_faces_leaves_a_wall_cell_between_face_and_top_brightness_ambiguous():
    # 4 x 4 cells of 8 px: lit tops (row 0, V 200), geometric faces (row 1, V 100), and in row 2
    # three wall-coloured cells at 0.1, 0.4 and 0.7 of the way from face to top brightness.
    from robomaze.vision.colour import FACE_BAND, PATH, SIDE, WALL, refit_faces

    n, k = 4, 8
    cls = np.array([[WALL] * 4, [SIDE] * 4, [WALL, WALL, WALL, PATH], [PATH] * 4])
    val = np.array([[200] * 4, [100] * 4, [110, 140, 170, 255], [255] * 4], dtype=np.uint8)
    labels = np.kron(cls, np.ones((k, k), np.uint8)).astype(np.uint8)
    value = np.kron(val, np.ones((k, k), np.uint8)).astype(np.uint8)
    out, info = refit_faces(labels, value, n)
    assert FACE_BAND[0] < 0.4 < FACE_BAND[1] < 0.7
    assert info["face_refit"] and out[2 * k, 0] == SIDE and out[2 * k, k] == WALL and out[2 * k, 2 * k] == WALL
    assert info["ambiguous"].tolist()[2] == [False, True, False, False] and info["ambiguous"].sum() == 1
    old, info_old = refit_faces(labels, value, n, band=None)  # the midpoint rule: 140 < 150 is a face
    assert old[2 * k, k] == SIDE and old[2 * k, 2 * k] == WALL and "ambiguous" not in info_old
    with pytest.raises(ValueError, match="band"):
        refit_faces(labels, value, n, band=(0.6, 0.4))


def test_a_red_speck_under_the_balls_size_floor_is_no_ball():
    # Session 3's scene 515: a 3-pixel region read as the ball 20 cells from it. The pipeline
    # passes min_area = MIN_BALL_SHARE of the ball's projected disc (eye camera: ~6 px).
    from robomaze.vision.ball import find_ball
    from robomaze.vision.pipeline import MIN_BALL_SHARE

    frame = np.zeros((120, 120, 3), np.uint8)
    frame[...] = (200, 170, 40)
    frame[80, 80:83] = (230, 60, 40)  # 3 px, as red as a ball's core
    corners = np.array([[10, 10], [110, 10], [110, 110], [10, 110]], float)
    assert find_ball(frame, corners, marker_redness=150.0, floor_redness=34.0, min_area=3) is not None
    assert find_ball(frame, corners, marker_redness=150.0, floor_redness=34.0, min_area=6) is None
    assert 0.1 <= MIN_BALL_SHARE < 0.165  # under the smallest right reading measured


def test_a_ball_region_must_stand_out_of_the_empty_boards_redness():
    # Session 4, scene 249: under a warm light a patch of orange path was as red as a hidden
    # ball's sliver and was read as the ball 13 cells away; the empty board's frame had it too.
    from robomaze.vision.ball import find_ball, redness

    empty = np.zeros((120, 120, 3), np.uint8)
    empty[...] = (200, 170, 40)
    empty[80:83, 80:83] = (230, 150, 40)  # orange patch, redness 80, on the empty board too
    corners = np.array([[10, 10], [110, 10], [110, 110], [10, 110]], float)
    kw = dict(marker_redness=120.0, floor_redness=34.0)
    assert find_ball(empty, corners, **kw) is not None  # by redness alone: taken for the ball
    bg = redness(empty)
    assert find_ball(empty, corners, background=bg, **kw) is None
    now = empty.copy()
    now[30:33, 40:43] = (220, 60, 50)  # the ball's sliver, not on the empty board
    found = find_ball(now, corners, background=bg, **kw)
    assert found is not None and abs(found.centroid[0] - 41) < 0.6 and abs(found.centroid[1] - 31) < 0.6
    with pytest.raises(ValueError, match="background"):
        find_ball(now, corners, background=bg[:60], **kw)
