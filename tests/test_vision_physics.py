"""The vision pipeline on frames of the MuJoCo board (robomaze.maze.physics), off-screen."""

import numpy as np
import pytest

from robomaze.bench.vision_score import pad_correct, truth_cell
from robomaze.maze.camera_scenes import MujocoScenes
from robomaze.maze import generate
from robomaze.vision import BoardNotFoundError, MarkersNotFoundError, VisionPipeline


@pytest.fixture(scope="module")
def scenes():
    rng = np.random.default_rng(7)
    src = MujocoScenes(camera="top", conditions="clean")
    return [src.render(generate(16, kind=k, seed=s), rng, jitter_deg=5.0, hide_marker=False)
            for k, s in (("perfect", 1), ("rooms", 2))]


def test_reads_grid_pads_and_ball_from_the_top_camera(scenes):
    for sc in scenes:
        pipe = VisionPipeline(32, layout=sc.layout, camera=sc.camera)
        res = pipe.analyse_offline(sc.offline)
        assert np.array_equal(res.grid, sc.maze.rasterize(32))
        assert pad_correct(res.start, sc.maze.start, (16, 16), 32) and pad_correct(res.goal, sc.maze.goal, (16, 16), 32)
        now = pipe.analyse_online(sc.online)
        assert now.ball_cell == truth_cell(sc.ball_grid, (16, 16), 32) and now.ball_confirmed
        err = np.hypot(now.ball_position[0] - 2 * sc.ball_grid[0], now.ball_position[1] - 2 * sc.ball_grid[1])
        assert err < 0.2  # grid cells; the per-height rectification keeps the parallax out


def test_green_rim_needs_the_layout(scenes):
    # The rim is wall-green up to the markers: colour alone cannot crop it, and
    # the pipeline says so instead of returning a grid shifted by half a rim.
    with pytest.raises(BoardNotFoundError, match="BoardLayout"):
        VisionPipeline(32).analyse_offline(scenes[0].offline)


def test_hidden_marker_scene_is_a_reported_failure():
    sc = MujocoScenes(camera="top", conditions="clean").render(generate(16, seed=3), np.random.default_rng(1), jitter_deg=5.0, hide_marker=True)
    assert sc.hidden_marker is not None
    with pytest.raises(MarkersNotFoundError, match="found 3"):
        VisionPipeline(32, layout=sc.layout, camera=sc.camera).analyse_offline(sc.offline)


def test_camera_agent_solves_and_refuses():
    gym = pytest.importorskip("gymnasium")
    import robomaze  # noqa: F401
    from robomaze.agents.camera import camera_episode

    env = gym.make("robomaze/BallMaze-v0", layout=generate(16, seed=0), obs_mode="pixels", camera="top",
                   width=640, height=480)
    row = camera_episode(env, seed=0)
    env.close()
    assert row["vision_failure"] is None and row["solved"] and row["moves"] <= 3 * row["optimal_moves"]
    env = gym.make("robomaze/BallMaze-v0", layout=generate(16, seed=0, unsolvable=True), obs_mode="pixels",
                   camera="top", width=640, height=480)
    row = camera_episode(env, seed=0)
    env.close()
    assert row["refused"] and row["vision_failure"] is None and row["moves"] == 0


def test_vision_image_on_a_mujoco_frame(tmp_path, capsys, scenes):
    import json

    import cv2

    from robomaze.cli import main

    sc = scenes[0]
    img = tmp_path / "top.png"
    cv2.imwrite(str(img), cv2.cvtColor(sc.offline, cv2.COLOR_RGB2BGR))
    assert main(["vision", "--image", str(img), "--out", str(tmp_path / "f"), "--fovy", "45", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mode"] == "camera+layout" and out["ball_cell"] is None and out["connected"] == sc.maze.connected
    assert main(["vision", "--image", str(img), "--out", str(tmp_path / "g"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mode"] == "layout"  # auto: colour refused, board geometry
