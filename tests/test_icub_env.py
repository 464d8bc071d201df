"""robomaze/IcubMaze-v0: the thesis loop through the eye camera, refusals, arguments."""

import numpy as np
import pytest

from robomaze.agents.maze import _make_policy_fn, plan, run_episode
from robomaze.envs.icub_maze import IcubMazeEnv
from robomaze.maze import Maze, generate, optimal_moves, roll, tilt_model
from robomaze.maze.tilt import AXIS_DIRECTIONS, DIAGONAL_DIRECTIONS, roll_outcomes
from robomaze.robot.planning import planning_model, reachable_model
from robomaze.robot.scene import IcubBoardWorld


@pytest.fixture(scope="module")
def env():
    e = IcubMazeEnv(layout=generate(16, seed=6), render_mode="rgb_array")
    yield e
    e.close()


def test_offline_vision_reads_the_board_and_the_loop_solves_it(env):
    obs, info = env.reset(seed=0)
    assert info["vision_maze_ok"] and obs["vision_ok"] == 1
    # Read at the thesis's 32 x 32, reduced by the block size the reading shows (2 for 16 cells).
    assert obs["walls"].shape == (32, 32) and obs["block"] == 2 == info["vision_block"]
    np.testing.assert_array_equal(env.vision_maze.walls, env.maze.walls)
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
    assert res["moves"] <= 3 * res["optimal_moves"]
    assert env.vision_failures == 0
    assert env.sim_time > res["moves"] * 1.0  # every tilt takes simulated time
    frames = env.render()
    assert isinstance(frames, list) and frames[0].shape == (240, 640, 3) and frames[0].dtype == np.uint8


def test_unsolvable_maze_is_refused_without_an_arm_motion():
    e = IcubMazeEnv(layout=generate(16, seed=2, unsolvable=True))
    obs, info = e.reset(seed=1)
    q0 = e.world.arm_q
    assert not info["solvable"] and not e.solvable and info["optimal_moves"] is None
    # The agent's own decision (the eval's policy hook), not the test's.
    policy_fn = _make_policy_fn(e, "value-iteration", budget=None, seed=1)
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
    # The planner's view of the true layout is not handed out with pixels.
    with pytest.raises(RuntimeError, match="obs_mode='vision'"):
        e.tabular_model()
    with pytest.raises(RuntimeError, match="obs_mode='vision'"):
        e.solvable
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
    with pytest.raises(ValueError, match="below the maze's resolution"):
        IcubMazeEnv(size=16, grid=12)
    with pytest.raises(ValueError, match="unknown variation"):
        IcubMazeEnv(size=16, variation={"wobble": 1.0})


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
    maze = env.maze
    model = planning_model(maze, kind="mdp").model
    for cell in ((1, 1), tuple(maze.start)):
        if maze.walls[cell] or cell == maze.goal:
            continue
        s = model.state(cell)
        expect = {}
        for d in AXIS_DIRECTIONS:
            s2 = model.state(roll(maze, cell, d)[0])
            expect[s2] = expect.get(s2, 0.0) + 0.25
        got = {}
        for s2, p in zip(model.succ[s, 0], model.prob[s, 0]):
            if p > 0:
                got[int(s2)] = got.get(int(s2), 0.0) + float(p)
        assert got == pytest.approx(expect)
        for a, d in enumerate(DIAGONAL_DIRECTIONS, start=1):
            for c2, p in roll_outcomes(maze, cell, d).items():  # a corner tie may split the roll
                assert model.prob[s, a][model.succ[s, a] == model.state(c2)].sum() == pytest.approx(p)


def test_reachable_model_samples_the_random_tilt_where_no_diagonal_route_is_sampled():
    # A maze the diagonal tilts cannot solve (the axis tilts can): phase 2 of the
    # sampling runs the random tilt's four outcomes from every explored state.
    maze = generate(8, kind="braided", seed=20, action_set="all")
    twin = IcubBoardWorld(maze, diagonal_ratio=0.8)  # the nominal board
    pm = reachable_model(twin, tilt_model(maze, action_set="all"), reach_states=1)
    model = pm.model
    assert pm.random_sampled and pm.samples > 4
    s = model.state(maze.start)
    got = {}
    for s2, p in zip(model.succ[s, 0], model.prob[s, 0]):
        if p > 0:
            got[int(s2)] = got.get(int(s2), 0.0) + float(p)
    expect = {}
    for d in AXIS_DIRECTIONS:  # the same tilts on the same board, from the start
        twin.reset()
        s2 = model.state(twin.macro_tilt(d).rest_cell)
        expect[s2] = expect.get(s2, 0.0) + 0.25
    assert got == pytest.approx(expect)
    twin.close()


def _sealed(maze: Maze) -> Maze:
    """The same maze with its goal walled in on four sides (no path from the start)."""
    walls = maze.walls.copy()
    r, c = maze.goal
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        if 0 <= r + dr < walls.shape[0] and 0 <= c + dc < walls.shape[1] and (r + dr, c + dc) != maze.start:
            walls[r + dr, c + dc] = True
    return Maze(walls, maze.start, maze.goal)


def test_planning_and_refusal_follow_what_the_camera_saw_not_the_truth():
    maze = generate(16, seed=6)
    e = IcubMazeEnv(layout=maze, model="mdp", variation=False)
    e.reset(seed=0)
    seen = e.vision_maze
    before = e.tabular_model()
    # Change the truth after the read: the goal is sealed in the true layout now.
    e.maze = _sealed(maze)
    assert optimal_moves(e.maze) is None
    e._model_cache = None
    after = e.tabular_model()
    assert e.solvable and e.vision_maze is seen  # the robot still sees its path and will try
    np.testing.assert_array_equal(after.succ, before.succ)
    np.testing.assert_array_equal(after.prob, before.prob)
    assert _make_policy_fn(e, "q-learning", budget=2000, seed=0) is not None
    e.close()
    # And the other way: the camera saw a sealed goal, the truth opens it: the robot refuses.
    sealed = _sealed(maze)
    assert optimal_moves(sealed) is None
    e = IcubMazeEnv(layout=sealed, model="mdp", variation=False)
    e.reset(seed=0)
    e.maze = maze
    assert not e.solvable
    assert _make_policy_fn(e, "value-iteration", budget=None, seed=0) is None
    e.close()


def test_td_learners_start_where_the_camera_saw_the_start(monkeypatch):
    import robomaze.agents.maze as am

    e = IcubMazeEnv(layout=generate(16, seed=6), model="mdp", variation=False)
    e.reset(seed=0)
    vm = e.vision_maze
    free = [tuple(int(v) for v in c) for c in np.argwhere(~vm.walls) if tuple(c) not in (vm.goal, vm.start)]
    e.vision_maze = vm.with_cells(start=free[0])  # a start only the camera "saw"
    seen = {}

    def spy(model, maze, agent, **kw):
        seen["start"] = tuple(maze.start)
        return plan(model, maze, agent, **kw)

    monkeypatch.setattr(am, "plan", spy)
    am._make_policy_fn(e, "sarsa", budget=200, seed=0)
    assert seen["start"] == free[0] != tuple(e.maze.start)
    e.close()


def test_a_32_cell_maze_is_read_at_32_and_the_planner_uses_the_nominal_board(monkeypatch):
    import robomaze.envs.icub_maze as im

    e = IcubMazeEnv(layout=generate(32, seed=1), model="reachable")
    obs, info = e.reset(seed=3)
    assert obs["block"] == 1 and e.vision_maze.shape == (32, 32)
    assert info["variation"]["latency_s"] >= 0 and e.episode_variation.rolling != e.world.nominal.rolling
    got = {}

    def spy(maze, **kw):
        got.update(kw)
        return planning_model(maze, **dict(kw, kind="mdp"))

    monkeypatch.setattr(im, "planning_model", spy)
    e.tabular_model()
    # The twin is built from the nominal arguments only: no drawn deviation reaches the planner.
    assert got["world_kwargs"]["rolling"] == e.world.nominal.rolling
    assert got["world_kwargs"]["restitution"] == e.world.nominal.restitution
    assert not any(k in got["world_kwargs"] for k in ("servo_bias", "latency", "camera"))
    e.close()


def test_cli_refuses_a_grid_below_the_maze_resolution(capsys):
    from robomaze.cli import main

    assert main(["eval", "--world", "icub", "--size", "16", "--grid", "12", "--mazes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "grid 12 is below the maze's resolution (16 cells a side)" in err[0]


def test_eval_reports_agreement_along_episodes_and_from_rest():
    from robomaze.agents.maze import summarize

    rows = [{"solvable": True, "solved": True, "refused": False, "moves": 4, "optimal_moves": 4, "return": 0.97,
             "mdp_agree_n": 3, "mdp_rest_n": 1, "mdp_rest_agree_n": 0},
            {"solvable": True, "solved": True, "refused": False, "moves": 6, "optimal_moves": 4, "return": 0.95,
             "mdp_agree_n": 6, "mdp_rest_n": 1, "mdp_rest_agree_n": 1}]
    s = summarize(rows, wall_time_s=1.0)
    assert s["mdp_agreement"] == pytest.approx(9 / 10)  # every tilt of every episode
    assert s["mdp_agreement_rest"] == pytest.approx(1 / 2)  # first tilts: the ball at rest on the start's centre


@pytest.mark.parametrize("tie_prior, reaches", [(0.0, False), (0.2, True)])
def test_a_twin_look_at_a_corner_tie_leaves_the_other_branch_possible(tie_prior, reaches):
    # The README's seed-0 maze: its goal lies behind corner ties whose likely branch
    # the nominal twin always takes. Counting the twin's look as the truth
    # (tie_prior 0) made the goal unreachable -- every action worth the same, the
    # plan the random tilt everywhere -- though the board solves it (11 tilts).
    from robomaze.agents.tabular import value_iteration

    maze = generate(16, seed=0, difficulty="hard")
    twin = IcubBoardWorld(maze, diagonal_ratio=0.8)  # the env's nominal board
    pm = reachable_model(twin, tilt_model(maze, action_set="all"), tie_prior=tie_prior)
    twin.close()
    q = value_iteration(pm.model).q[pm.model.state(maze.start)]
    never = -0.01 / (1 - 0.99)  # the return of a ball that never reaches the goal
    assert bool(q.max() > never + 1e-3) is reaches
    if reaches:
        assert int(q.argmax()) != 0  # a planned diagonal, not the random tilt
