"""robomaze/IcubMaze-v0: the thesis loop through the eye camera, refusals, arguments."""

import numpy as np
import pytest

from robomaze.agents.maze import plan, run_episode
from robomaze.envs.icub_maze import IcubMazeEnv
from robomaze.maze import generate, roll
from robomaze.maze.tilt import AXIS_DIRECTIONS, DIAGONAL_DIRECTIONS


@pytest.fixture(scope="module")
def env():
    e = IcubMazeEnv(layout=generate(16, seed=6), render_mode="rgb_array")
    yield e
    e.close()


def test_offline_vision_reads_the_board_and_the_loop_solves_it(env):
    obs, info = env.reset(seed=0)
    assert info["vision_maze_ok"] and obs["vision_ok"] == 1
    np.testing.assert_array_equal(obs["walls"].astype(bool), env.maze.walls)
    assert tuple(obs["ball"]) == info["ball_cell"] == env.maze.start
    assert env.solvable and info["solvable"]
    model = env.tabular_model()  # "reachable": sampled on a simulated twin of the board it read
    assert env.model_samples >= 4
    assert not env.model_random_sampled  # a sampled diagonal route: the random tilt is not sampled
    policy = plan(model, env.maze, "value-iteration", budget=None, seed=0)
    env.show_policy(policy.actions)
    res = run_episode(env, lambda o, i: policy.act(o), seed=0)
    assert res["solved"] and not res["refused"]
    for cell, a, nxt in zip(res["rest_cells"], res["actions"], res["rest_cells"][1:]):
        s = model.state(tuple(cell))
        assert model.prob[s, a][model.succ[s, a] == model.state(tuple(nxt))].sum() > 0  # the model knew it
    assert res["moves"] <= 2 * res["optimal_moves"]
    assert env.vision_failures == 0
    assert env.sim_time > res["moves"] * 1.0  # every tilt takes simulated time
    frames = env.render()
    assert isinstance(frames, list) and frames[0].shape == (240, 640, 3) and frames[0].dtype == np.uint8


def test_unsolvable_maze_is_refused_without_an_arm_motion():
    e = IcubMazeEnv(layout=generate(16, seed=2, unsolvable=True))
    obs, info = e.reset(seed=1)
    q0 = e.world.arm_q
    assert not info["solvable"] and not e.solvable and info["optimal_moves"] is None
    # The agent's own hook decides, on what the eye read (no grid path there): it refuses.
    from robomaze.agents.maze import make_policy

    policy_fn = make_policy(e, "value-iteration", seed=1)
    assert policy_fn is None
    res = run_episode(e, policy_fn, seed=1)
    assert res["refused"] and res["moves"] == 0
    assert e.arm_motions == 0
    np.testing.assert_array_equal(e.world.arm_q, q0)
    e.close()


def test_pixels_mode_observes_the_eye_camera():
    e = IcubMazeEnv(layout=generate(16, seed=6), obs_mode="pixels", width=160, height=120)
    obs, _ = e.reset(seed=0)
    assert e.observation_space.contains(obs) and obs.std() > 10
    obs2, r, term, trunc, info = e.step(1)
    assert obs2.shape == (120, 160, 3) and info["executed"] == "NE" and e.arm_motions == 1
    assert r == pytest.approx(-0.01) or term
    e.close()


def test_arguments_and_options_are_checked(env):
    with pytest.raises(ValueError, match="obs_mode"):
        IcubMazeEnv(obs_mode="state")
    with pytest.raises(ValueError, match="square"):
        IcubMazeEnv(layout="##########\n#S......G#\n##########")
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"bogus": 1})
    with pytest.raises(ValueError, match="shape"):
        env.show_policy(np.zeros((3, 3)))


def test_the_random_tilt_is_an_axis_tilt(env):
    env.reset(seed=0)
    executed = set()
    for _ in range(3):
        cell = env.world.ball_cell
        _, _, term, _, info = env.step(0)
        assert info["executed"] in ("N", "E", "S", "W")
        d = AXIS_DIRECTIONS[("N", "E", "S", "W").index(info["executed"])]
        assert info["mdp_rest_cell"] == roll(env.maze, cell, d)[0]
        executed.add(info["executed"])
        if term:
            break
    # The MDP the planner may use: action 0 is the four axis rolls, a quarter each.
    e = IcubMazeEnv(layout=env.maze, model="mdp", obs_mode="pixels", width=64, height=48)
    e.reset(seed=0)
    model = e.tabular_model()
    for cell in ((1, 1), tuple(e.maze.start)):
        if e.maze.walls[cell] or cell == e.maze.goal:
            continue
        s = model.state(cell)
        expect = {}
        for d in AXIS_DIRECTIONS:
            s2 = model.state(roll(e.maze, cell, d)[0])
            expect[s2] = expect.get(s2, 0.0) + 0.25
        got = {}
        for s2, p in zip(model.succ[s, 0], model.prob[s, 0]):
            if p > 0:
                got[int(s2)] = got.get(int(s2), 0.0) + float(p)
        assert got == pytest.approx(expect)
        for a, d in enumerate(DIAGONAL_DIRECTIONS, start=1):
            assert model.prob[s, a][model.succ[s, a] == model.state(roll(e.maze, cell, d)[0])].sum() == 1.0
    e.close()


def test_reachable_model_samples_the_random_tilt_where_no_diagonal_route_is_sampled():
    # A maze the diagonal tilts cannot solve (the axis tilts can): phase 2 of the
    # sampling runs the random tilt's four outcomes from every explored state.
    maze = generate(8, kind="braided", seed=20, action_set="all")
    e = IcubMazeEnv(layout=maze, obs_mode="pixels", width=64, height=48)
    e.reset(seed=0)
    model = e.tabular_model()
    assert e.model_random_sampled
    s = model.state(maze.start)
    got = {}
    for s2, p in zip(model.succ[s, 0], model.prob[s, 0]):
        if p > 0:
            got[int(s2)] = got.get(int(s2), 0.0) + float(p)
    expect = {}
    for d in AXIS_DIRECTIONS:  # the same tilts on the env's own world, from the start
        e.world.reset()
        s2 = model.state(e.world.macro_tilt(d).rest_cell)
        expect[s2] = expect.get(s2, 0.0) + 0.25
    assert got == pytest.approx(expect)
    e.close()
