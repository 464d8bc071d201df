"""Issue 13: the maze split, the grid observation and learners across mazes (small smoke versions)."""

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robomaze  # noqa: F401
from robomaze.agents import generalise as G
from robomaze.maze import Maze, generate
from robomaze.maze.grid_obs import GRID_CHANNELS, grid_array, grid_from_reading, reduce_blocks
from robomaze.maze.split import BLOCK, TEST_SEED_BASE, Split, maze_set, walls_hash

SIZE = 9  # small mazes: seconds, not minutes
GEN = {"difficulty": "easy", "min_moves": 3}  # what a 9x9 maze allows (hard needs 8 expected tilts)


@pytest.fixture(autouse=True)
def _no_disk_cache(monkeypatch):
    monkeypatch.setenv("ROBOMAZE_MAZE_CACHE", "none")


# ----------------------------------------------------------------- split
def test_split_is_disjoint_and_recorded():
    s = Split(seed=1, n_train=25, n_test=25, size=SIZE, gen_kwargs=GEN)
    train, test = s.train(), s.test()
    assert len(train) == 25 and len(test) == 25
    assert not {walls_hash(m) for m in train} & {walls_hash(m) for m in test}
    assert not {m.layout_hash for m in train} & {m.layout_hash for m in test}
    rec = s.record()
    assert rec["train_seeds"] == [BLOCK, BLOCK + 25]
    assert rec["test_seeds"][0] == TEST_SEED_BASE + BLOCK and rec["test_seeds"][1] >= TEST_SEED_BASE + BLOCK + 25
    assert rec["train_seeds"][1] <= TEST_SEED_BASE <= rec["test_seeds"][0]
    json.dumps(rec)
    # Same arguments, same mazes.
    again = Split(seed=1, n_train=25, n_test=25, size=SIZE, gen_kwargs=GEN)
    assert [m.layout_hash for m in again.test()] == [m.layout_hash for m in test]


def test_a_test_maze_whose_walls_were_seen_is_replaced():
    s = Split(seed=0, n_train=3, n_test=4, size=SIZE, gen_kwargs=GEN)
    first = Split(seed=0, n_train=3, n_test=4, size=SIZE, gen_kwargs=GEN).test()
    test = s.test(exclude={walls_hash(first[0])})
    assert s.dropped == 1 and len(test) == 4
    assert walls_hash(first[0]) not in {walls_hash(m) for m in test}
    assert s.record()["test_dropped_as_seen"] == 1


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_train=0), "at least 1 maze"),
    (dict(n_test=0), "at least 1 maze"),
    (dict(train_start=TEST_SEED_BASE - 5, n_train=10), "leave the train range"),
    (dict(test_start=0), "leave the test range"),
    (dict(seed=-1), "run seed"),
])
def test_split_refuses_overlap_and_empty_sets(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Split(size=SIZE, gen_kwargs=GEN, **kwargs)


def test_maze_set_matches_generate_and_the_cache(tmp_path, monkeypatch):
    direct = maze_set([3, 4], SIZE, **GEN)
    assert direct[0] == generate(SIZE, seed=3, **GEN)
    monkeypatch.setenv("ROBOMAZE_MAZE_CACHE", str(tmp_path))
    monkeypatch.setattr("robomaze.maze.split._CHUNK", 4)
    cached = maze_set([3, 4], SIZE, **GEN)
    reread = maze_set([3, 4], SIZE, **GEN)  # from the npz this time
    assert list(tmp_path.rglob("*.npz"))
    assert [m.layout_hash for m in cached] == [m.layout_hash for m in direct] == [m.layout_hash for m in reread]


# ----------------------------------------------------------------- grid observation
def test_tilt_maze_grid_obs_passes_check_env_and_matches_the_dict():
    env = gym.make("robomaze/TiltMaze-v0", size=SIZE, obs_mode="grid", min_moves=3, difficulty="easy")
    check_env(env.unwrapped, skip_render_check=True)
    ref = gym.make("robomaze/TiltMaze-v0", size=SIZE, min_moves=3, difficulty="easy")
    g, _ = env.reset(seed=4)
    d, _ = ref.reset(seed=4)
    assert g.shape == (len(GRID_CHANNELS), SIZE, SIZE) and g.dtype == np.uint8
    assert (g[0] == d["walls"]).all() and g[1, d["ball"][0], d["ball"][1]] == 1 and g[1].sum() == 1
    assert g[2, d["goal"][0], d["goal"][1]] == 1 and (g[3] == g[1]).all()
    g2, *_ = env.step(3)
    d2, *_ = ref.step(3)
    assert g2[1, d2["ball"][0], d2["ball"][1]] == 1 and (g2[3] == g[3]).all()


def test_unknown_obs_mode_is_refused():
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make("robomaze/TiltMaze-v0", obs_mode="pixels")


def test_grid_from_a_vision_reading_reduces_blocks():
    walls = np.zeros((8, 8), bool)
    walls[0:2, :] = True
    walls[4:6, 4:6] = True
    walls[6, 0] = True  # one read cell of four: not a wall
    red = reduce_blocks(walls, 2)
    assert red.shape == (4, 4) and red[0].all() and red[2, 2] and not red[3, 0]
    g = grid_from_reading(walls, (5, 1), (7, 7), (3, 3), block=2)
    assert g[1, 2, 0] == 1 and g[2, 3, 3] == 1 and g[3, 1, 1] == 1
    with pytest.raises(ValueError, match="does not split"):
        reduce_blocks(np.zeros((9, 9), bool), 2)
    with pytest.raises(ValueError, match="outside"):
        grid_array(np.zeros((4, 4), bool), (0, 0), (9, 9), (1, 1))


def test_a_world_without_a_grid_is_refused():
    with pytest.raises(ValueError, match="cannot provide a maze grid"):
        G.grid_of(None, np.zeros((84, 84)))  # not a (C, H, W) grid
    with pytest.raises(ValueError, match="cannot provide a maze grid"):
        G.grid_of(None, np.full((84, 84, 3), 200, np.uint8))  # a camera frame ("pixels" mode)
    with pytest.raises(ValueError, match="cannot provide a maze grid"):
        G.grid_of(None, {"pixels": np.zeros((4, 4, 3))})


def test_the_icub_reading_is_reduced_to_the_maze_cells_the_ball_is_given_on():
    # The eye reads a 16-cell maze at 32 x 32 (block 2); ball and goal come on the
    # 16 x 16 planning grid, so the learner's grid is the reading reduced by the block.
    maze = generate(16, seed=6)
    env = gym.make("robomaze/IcubMaze-v0", layout=maze)
    obs, info = env.reset(seed=0)
    assert obs["walls"].shape == (32, 32) and obs["block"] == 2 and info["vision_maze_ok"]
    g = G.grid_of(env, obs)
    env.close()
    np.testing.assert_array_equal(g, grid_array(maze.walls, maze.start, maze.goal, maze.start))


# ----------------------------------------------------------------- labels
def test_cells_where_only_the_random_tilt_is_optimal_are_labelled_with_it():
    # Why the learners score action 0 too: on a hard maze some cells are left best by the
    # random axis tilt alone, and a diagonal-only label set could not say so.
    m = generate(16, seed=TEST_SEED_BASE, difficulty="hard")
    labels, mask = G.vi_labels(m)
    only_random = mask & labels[0] & ~labels[1:].any(axis=0)
    assert only_random.sum() >= 1
    assert mask[m.start] and labels[:, m.start[0], m.start[1]].any()


def test_vi_labels_are_the_actions_of_fewest_expected_tilts():
    # Checked cell by cell against the scalar roll and the expected tilts of every cell:
    # a diagonal costs 1 + E(rest cell), action 0 1 + the mean over the four axis rolls.
    from robomaze.maze.tilt import AXIS_DIRECTIONS, DIAGONAL_DIRECTIONS, expected_moves, roll_outcomes

    m = generate(SIZE, seed=2, **GEN)
    labels, mask = G.vi_labels(m)
    assert labels.shape == (5, *m.shape) and mask.any()
    e = expected_moves(m)
    for r, c in zip(*np.nonzero(mask)):
        def after(d):  # expected over the roll's rest cells (a corner tie may split it)
            return sum(p * e[r2, c2] for (r2, c2), p in roll_outcomes(m, (int(r), int(c)), d).items())
        q = [1 + np.mean([after(d) for d in AXIS_DIRECTIONS])] + [1 + after(d) for d in DIAGONAL_DIRECTIONS]
        want = {k for k, v in enumerate(q) if v <= min(q) + 1e-6 * max(1.0, min(q))}
        assert np.isclose(min(q), e[r, c]) and want == set(np.flatnonzero(labels[:, r, c])), (r, c)


# ----------------------------------------------------------------- learners
def _run(runner, **kw):
    base = dict(seed=0, train_mazes=4, test_mazes=4, size=SIZE, train_eval_mazes=2,
                gen_kwargs=GEN)
    return runner("robomaze/TiltMaze-v0", **(base | kw))


METRICS = {"train_mazes", "test_mazes", "train_solve_rate", "test_solve_rate", "generalisation_gap",
           "test_moves_over_optimal", "train_wall_s"}


def test_learner_sees_one_seed_range_and_is_tested_on_another(monkeypatch):
    seen = []
    real = G.evaluate_mazes

    def spy(env_id, learner, mazes, **kw):
        seen.append([m.layout_hash for m in mazes])
        return real(env_id, learner, mazes, **kw)

    fitted = []
    monkeypatch.setattr(G, "evaluate_mazes", spy)
    run = G.protocol_runner("spy", lambda train, **kw: fitted.append(train) or G.OracleValueIteration(),
                            budget_unit="none", default_budget=1)
    out = _run(run)
    train_hashes = {m.layout_hash for m in fitted[0]}
    assert set(seen[0]) <= train_hashes  # train replay
    assert not set(seen[1]) & train_hashes and len(seen[1]) == 4  # the test set
    rec = out["split"]
    assert rec["train_seeds"][1] <= TEST_SEED_BASE <= rec["test_seeds"][0]
    assert METRICS <= set(out["metrics"])
    assert out["metrics"]["test_solve_rate"] == 1.0  # the oracle, acted on like a learner


def test_imitation_at_a_tiny_budget_beats_random_on_unseen_mazes():
    """Solved in the fewest tilts: within TiltMaze's 100 tilts uniformly random tilts solve
    ~90 % of 9x9 mazes by search alone (at ~8x the optimal tilts), so the count of mazes
    solved at all does not separate a learner from the floor at this size; the
    protocol's page reports both."""
    out = _run(G.run_imitation, budget=30, train_mazes=30, test_mazes=30, learning_rate=0.3)
    m = out["metrics"]
    assert METRICS <= set(m) and m["train_mazes"] == 30 and m["test_mazes"] == 30
    split = Split(seed=0, n_train=30, n_test=30, size=SIZE, gen_kwargs=GEN)
    _, rows = G.evaluate_mazes("robomaze/TiltMaze-v0", "random", split.test(), seed=0)
    random_optimal = G._optimal_rate(rows)
    assert m["test_greedy_optimal_rate"] > random_optimal + 0.1, (m, random_optimal)
    assert m["test_moves_over_optimal"] is not None


def test_linear_q_smoke():
    m = _run(G.run_linear_q, budget=300)["metrics"]
    assert METRICS <= set(m) and 0.0 <= m["test_solve_rate"] <= 1.0


def test_vin_smoke():
    pytest.importorskip("torch")
    from robomaze.agents.generalise_vin import run_vin

    m = _run(run_vin, budget=3, batch=2, hidden=8, k_per_cell=1.0, k_eval=1.0)["metrics"]
    assert METRICS <= set(m) and m["train_wall_s"] > 0


def test_vin_exact_gates_carry_every_roll_of_the_rule():
    # The roll-VIN's recursion can represent the rolling rule exactly (the wall-corner
    # tie-break included, through its memory of the last orthogonal move): with the
    # rule's own gates and V held fixed, each Q is V at the cell the tilt rests in.
    torch = pytest.importorskip("torch")
    from robomaze.agents.generalise_vin import _shift_kernels, exact_gates, plan
    from robomaze.maze.tilt import rest_table

    m = generate(16, seed=TEST_SEED_BASE, difficulty="hard")
    gd, ga = exact_gates(m.walls, m.goal)
    v = torch.rand(1, *m.shape)
    q = plan(torch.tensor(gd[None], dtype=torch.float32), torch.tensor(ga[None], dtype=torch.float32), v,
             torch.ones(1, *m.shape), 1e-12, 60, *_shift_kernels())[0].numpy()
    rest, vn, free = rest_table(m), v[0].numpy(), ~m.walls
    at = [vn[rest[k, ..., 0], rest[k, ..., 1]] for k in range(8)]  # the 4 diagonals, then the 4 axis tilts
    assert np.allclose(q[1:][:, free], np.stack(at[:4])[:, free], atol=1e-6)
    assert np.allclose(q[0][free], np.mean(at[4:], axis=0)[free], atol=1e-6)


def test_vin_training_resumes_from_its_checkpoint(tmp_path):
    pytest.importorskip("torch")
    from robomaze.agents.generalise_vin import Unfinished, fit_vin

    train = maze_set(range(6), SIZE, **GEN)
    kw = dict(budget=4, seed=0, batch=2, hidden=4, k_per_cell=0.5, k_eval=1.0, curve_every=2, validation=train[:2])
    whole = fit_vin(train, **kw)
    ck = str(tmp_path / "vin.pt")
    with pytest.raises(Unfinished, match="step 2 of 4"):
        fit_vin(train, checkpoint=ck, max_wall_s=0.0, **kw)
    resumed = fit_vin(train, checkpoint=ck, **kw)
    for a, b in zip(whole.net.state_dict().values(), resumed.net.state_dict().values()):
        assert np.array_equal(a.numpy(), b.numpy())
    assert [c[0] for c in resumed.curve] == [2, 4] and resumed.curve == whole.curve
    with pytest.raises(ValueError, match="another run"):
        fit_vin(train, checkpoint=ck, **(kw | {"seed": 1}))


def test_ppo_smoke():
    pytest.importorskip("stable_baselines3")
    from robomaze.agents.generalise_ppo import run_ppo

    m = _run(run_ppo, budget=64, n_envs=2, n_steps=32, batch_size=32, n_epochs=1)["metrics"]
    assert METRICS <= set(m)


def test_runner_refuses_zero_train_mazes():
    with pytest.raises(ValueError, match="train_mazes must be >= 1"):
        _run(G.run_imitation, train_mazes=0)


# ----------------------------------------------------------------- CLI
def test_cli_bad_train_mazes_is_one_line_exit_2(capsys):
    from robomaze.cli import main

    assert main(["run", "--env", "robomaze/TiltMaze-v0", "--agent", "imitation", "--train-mazes", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--train-mazes must be >= 1" in err[0]
    assert main(["run", "--env", "robomaze/TiltMaze-v0", "--agent", "value-iteration", "--train-mazes", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not to 'value-iteration'" in err[0]


def test_catalog_resolves_the_maze_learners_by_env():
    from robomaze.agents.catalog import get_agent

    assert get_agent("ppo", "robomaze/TiltMaze-v0").runner == "robomaze.agents.generalise_ppo:run_ppo"
    assert get_agent("ppo", "robomaze/SwingyMonkey-v0").runner == "robomaze.agents.swingy:run_ppo"
    for name in G.LEARNERS:
        assert get_agent(name, "robomaze/TiltMaze-v0").supports("robomaze/TiltMaze-v0")
