"""robomaze/Labyrinth-v0: the hole rule from both sides, hole placement, bad input, path-pd over random."""

import gymnasium as gym
import numpy as np
import pytest

import robomaze  # noqa: F401
from robomaze.agents.labyrinth import evaluate, path_pd, random_policy
from robomaze.envs.labyrinth import LabyrinthEnv
from robomaze.maze import generate
from robomaze.maze.labyrinth import (HOLE_RADIUS_FRAC, LabyrinthWorld, PathTracker, labyrinth_path, labyrinth_text,
                                     parse_labyrinth, place_holes, segment_meets_disc, waypoints)

# The hole (2, 2) sits in a pocket south of the corridor start -> goal.
POCKET = "#######\n#.S..G#\n##O####\n#######\n"


def _world_with_hole():
    maze, holes = parse_labyrinth(POCKET)
    w = LabyrinthWorld(maze)
    w.set_holes(holes)
    return w, holes[0]


@pytest.mark.parametrize("frac, falls", [(HOLE_RADIUS_FRAC - 0.01, True), (HOLE_RADIUS_FRAC + 0.01, False)])
def test_ball_falls_only_with_its_centre_inside_the_capture_disc(frac, falls):
    w, hole = _world_with_hole()
    centre = w.geo.cell_center(hole)
    # Just north of the hole's centre, on a level board at rest: inside vs outside the rim.
    w.reset(ball_xy=centre + np.array([0.0, frac * w.geo.cell]))
    captured, _, after = w.advance(8)
    assert not captured
    assert w.fell is falls
    assert (w.fell_into == hole) is falls
    if falls:
        np.testing.assert_allclose(w.ball_xy, centre, atol=1e-9)  # held in the hole
        with pytest.raises(RuntimeError, match="fell"):
            w.advance(1)


def test_a_fast_segment_across_the_disc_falls():
    r = 1.0
    assert segment_meets_disc(-2.0, 0.5, 2.0, 0.5, 0.0, 0.0, r)  # both ends outside, crosses the disc
    assert not segment_meets_disc(-2.0, 1.01, 2.0, 1.01, 0.0, 0.0, r)  # passes just outside it


def test_env_terminates_a_fall_as_a_failure():
    env = LabyrinthEnv(POCKET, max_steps=200)
    obs, info = env.reset(seed=0)
    assert info["holes"] == ((2, 2),) and not info["fell"]
    assert obs["waypoints"].shape == (5, 2) and env.observation_space.contains(obs)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(np.array([0.0, -1.0], dtype=np.float32))  # lower the south side
        if term or trunc:
            break
    assert term and not trunc and info["fell"] and info["fell_into"] == (2, 2)
    assert info["reward_fall"] == -1.0 and r < 0
    with pytest.raises(RuntimeError, match="fell"):
        env.step(np.zeros(2, dtype=np.float32))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_holes_lie_off_the_shortest_path(seed):
    maze = generate(16, seed=seed)
    holes = place_holes(maze, 8, np.random.default_rng(seed))
    path = maze.shortest_path()
    assert len(holes) == len(set(holes)) == 8
    assert not set(holes) & set(path)
    assert all(not maze.walls[h] for h in holes)
    assert labyrinth_path(maze, holes) is not None
    assert len(labyrinth_path(maze, holes)) == len(path)  # the path keeps its length
    again, text_holes = parse_labyrinth(labyrinth_text(maze, holes))
    assert again == maze and set(text_holes) == set(holes)


def test_progress_sums_to_the_path_length():
    maze, holes = parse_labyrinth(POCKET)
    w = LabyrinthWorld(maze)
    tr = PathTracker(waypoints(labyrinth_path(maze, holes), w.geo))
    assert tr.update(w.geo.cell_center(maze.start)) == pytest.approx(0.0)
    for c in range(2, 6):
        tr.update(w.geo.cell_center((1, c)))
    assert tr.s == pytest.approx(tr.length) and tr.length == pytest.approx(3 * w.geo.cell)


@pytest.mark.parametrize("kwargs, match", [
    (dict(layout="#####\n#S.G#\n#####\n", holes=[(0, 1)]), "on a wall"),
    (dict(layout="#####\n#S.G#\n#.###\n#####\n", holes=[(1, 1)]), "on the start cell"),
    (dict(layout="#####\n#S.G#\n#.###\n#####\n", holes=2), "only 1 free cells off the shortest path"),
    (dict(layout="#######\n#S.O.G#\n#######\n"), "no path from start"),
    (dict(lookahead=0), "lookahead must be an integer >= 1"),
    (dict(holes=[(1, 1)]), "needs a fixed layout"),
])
def test_bad_input_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LabyrinthEnv(**kwargs)


def test_too_many_holes_for_a_generated_maze():
    maze = generate(8, seed=0)
    room = int((~maze.walls).sum()) - len(maze.shortest_path())
    with pytest.raises(ValueError, match=f"only {room} free cells off"):
        place_holes(maze, room + 1, np.random.default_rng(0))


def test_path_pd_beats_random_on_fixed_seeds():
    kw = {"max_steps": 300}  # 15 simulated s: path-pd needs under 8 s on these mazes
    pd = evaluate(path_pd, seed=0, episodes=2, env_kwargs=kw)
    rnd = evaluate(lambda env: random_policy(env, seed=0), seed=0, episodes=2, env_kwargs=kw)
    assert pd["eval_seeds"] == rnd["eval_seeds"]  # the same mazes
    assert pd["completion_rate"] == 1.0 and rnd["completion_rate"] == 0.0
    assert pd["fell_rate"] < rnd["fell_rate"] or rnd["fell_rate"] == 0.0
    assert pd["completion_time_s"] is not None and rnd["completion_time_s"] is None


def test_registered():
    env = gym.make("robomaze/Labyrinth-v0", size=10, difficulty="easy", holes=2)
    obs, info = env.reset(seed=3)
    assert len(info["holes"]) == 2 and env.observation_space.contains(obs)


def test_holes_are_drawn_in_rendered_frames_only():
    from robomaze.maze.labyrinth import HOLE_RGBA

    maze, holes = parse_labyrinth(POCKET)
    plain, holed = LabyrinthWorld(maze), LabyrinthWorld(maze)
    holed.set_holes(holes)
    a, b = plain.render("top", 96, 96), holed.render("top", 96, 96)
    diff = np.any(a != b, axis=2)
    assert diff.any() and diff.mean() < 0.05  # one small disc, nothing else changed
    hole_px = b[diff].astype(float).mean(axis=0)
    assert np.abs(hole_px - 255 * np.array(HOLE_RGBA[:3])).max() < 60  # dark purple, not the floor's yellow
    assert plain.model.ngeom == holed.model.ngeom  # the physics model is the plain board's


def test_longest_route_spans_the_maze_diameter():
    from robomaze.maze.labyrinth import longest_route

    maze = generate(16, seed=4, difficulty="hard")
    lr = longest_route(maze.walls)
    free = [(r, c) for r in range(16) for c in range(16) if not maze.walls[r, c]]
    diameter = max(int(maze.bfs_distances(cell).max()) for cell in free)
    assert len(lr.shortest_path()) - 1 == diameter >= len(maze.shortest_path()) - 1
    env = LabyrinthEnv(route="generator")
    _, info_gen = env.reset(seed=5)
    env_long = LabyrinthEnv()
    _, info_long = env_long.reset(seed=5)
    assert info_long["path_length"] > info_gen["path_length"]
    with pytest.raises(ValueError, match="unknown route"):
        LabyrinthEnv(route="shortest")


def test_one_call_far_from_holes_changes_no_trajectory_and_no_fall(monkeypatch):
    def run():
        env = LabyrinthEnv(max_steps=400)
        rng = np.random.default_rng(0)
        out = []
        for seed in (0, 1):
            obs, info = env.reset(seed=seed)
            for _ in range(400):
                obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
                out.append((*obs["ball_xy"], info["fell"], term and not info["fell"]))
                if term or trunc:
                    break
        return np.array(out, dtype=float)

    fast = run()
    monkeypatch.setattr(LabyrinthWorld, "_holes_out_of_reach", lambda self, x, y, n: False)
    slow = run()  # every physics step tested on its own segment
    assert fast[:, 2].sum() >= 1  # random tilts dropped the ball at least once: the rule was exercised
    np.testing.assert_array_equal(fast[:, 2:], slow[:, 2:])  # the same falls and captures, step for step
    # The same track, except where the goal captured the ball: the goal's own segment test then runs on the
    # whole control step (BallMaze-v0's rule), so the ball is put into the pocket a few steps apart.
    live = fast[:, 3] == 0
    np.testing.assert_array_equal(fast[live, :2], slow[live, :2])


def test_variation_draws_a_board_per_episode_and_is_off_by_default():
    def track(env, seed):
        obs, info = env.reset(seed=seed)
        xs = []
        for _ in range(20):
            obs, r, term, trunc, info = env.step(np.array([0.5, 0.3], dtype=np.float32))
            xs.append(obs["ball_xy"])
            if term or trunc:
                break
        return np.array(xs), info

    plain, info0 = track(LabyrinthEnv(POCKET), 0)
    assert info0["variation"] is None
    env = LabyrinthEnv(POCKET, variation=True)
    a, info_a = track(env, 0)
    b, info_b = track(env, 1)
    again, info_again = track(LabyrinthEnv(POCKET, variation=True), 0)
    assert info_a["variation"] != info_b["variation"]  # a new board each episode
    np.testing.assert_array_equal(a, again)  # drawn from the env's seeded np_random
    assert not np.array_equal(a[: len(plain)], plain[: len(a)])  # the draw changes the physics
    with pytest.raises(ValueError, match="unknown variation key"):
        LabyrinthEnv(POCKET, variation={"wobble": 1.0})


def test_vision_mode_tracks_the_ball_from_frames_alone():
    from robomaze.agents.labyrinth import path_pd

    layout = labyrinth_text(*_small_board())
    env = LabyrinthEnv(layout, obs_mode="vision", max_steps=80)
    truth = LabyrinthEnv(layout, max_steps=80)
    obs, info = env.reset(seed=0)
    tobs, _ = truth.reset(seed=0)
    act = path_pd(env)
    errs, seen = [], 0
    for _ in range(80):
        a = act(obs)
        obs, r, term, trunc, info = env.step(a)
        tobs, *_ = truth.step(a)  # the same physics: vision changes only the observation
        errs.append(np.hypot(*(obs["ball_xy"] - info["ball_xy"])))
        seen += info["ball_seen"]
        if term or trunc:
            break
    assert info["vision_error"] is None and seen >= 0.9 * len(errs)
    assert np.median(errs) < 0.1 * env.world.geo.cell and max(errs) < 0.3 * env.world.geo.cell
    assert term and not info["fell"]  # path-pd on the camera's estimate still finishes
    with pytest.raises(ValueError, match="unknown obs_mode"):
        LabyrinthEnv(layout, obs_mode="pixels")


def _small_board():
    # 16x16 as the env's default: on coarser boards the ball is as large as a corner marker
    maze = generate(16, seed=3, difficulty="easy")
    return maze, place_holes(maze, 8, np.random.default_rng(0))
