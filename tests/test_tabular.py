import numpy as np
import pytest

from robomaze.agents.tabular import q_learning, rollout, sarsa, smooth_policy, value_iteration
from robomaze.maze import KINDS, generate, optimal_moves, step_limit, tilt_model


def test_value_iteration_is_optimal_on_many_mazes():
    # With all 8 tilts and the deterministic corner tie the optimum is deterministic
    # (action 0 mixes actions 5..8), so one rollout must take exactly the optimal number of tilts.
    tie = "deterministic"
    for seed in range(30):
        m = generate(16 if seed % 2 else 24, kind=KINDS[seed % len(KINDS)], seed=seed, action_set="all",
                     corner_tie=tie)
        policy = value_iteration(tilt_model(m, action_set="all", corner_tie=tie))
        path, reached = rollout(policy, m)
        assert reached and len(path) - 1 == optimal_moves(m, action_set="all", corner_tie=tie), seed


def test_value_iteration_matches_the_expected_optimum_with_the_random_tilt():
    # Diagonal set: the optimum may bet on action 0; the mean rollout length of the
    # value-iteration policy approaches the exact expected optimum.
    for seed in range(40):
        m = generate(16, seed=seed, difficulty="hard")
        opt = optimal_moves(m)
        if abs(opt - round(opt)) > 1e-6:
            break
    policy = value_iteration(tilt_model(m), gamma=0.999)
    rng = np.random.default_rng(0)
    lengths = [len(rollout(policy, m, max_moves=2000, rng=rng)[0]) - 1 for _ in range(1500)]
    assert np.mean(lengths) == pytest.approx(opt, rel=0.1)


def test_value_iteration_values_match_moves_to_goal():
    # Deterministic tilts, step cost c, goal reward R, gamma: V(s) is a known
    # function of the number of moves k: -c(1-g^(k-1))/(1-g) + g^(k-1) R.
    from robomaze.maze import moves_to_goal

    m = generate(16, seed=4, corner_tie="deterministic")
    model = tilt_model(m, corner_tie="deterministic")
    pol = value_iteration(model, gamma=0.9)
    k = moves_to_goal(m, corner_tie="deterministic")
    v = pol.value
    for r, c in np.argwhere(k > 0):
        kk = k[r, c]
        assert v[r, c] == pytest.approx(-0.01 * (1 - 0.9 ** (kk - 1)) / 0.1 + 0.9 ** (kk - 1), abs=1e-9)


def test_smoothing_keeps_optimality_and_reduces_changes():
    m = generate(32, seed=2, corner_tie="deterministic")  # a deterministic optimum: one rollout is optimal
    pol = value_iteration(tilt_model(m, corner_tie="deterministic"))
    sm = smooth_policy(pol)
    path, reached = rollout(sm, m)
    assert reached and len(path) - 1 == optimal_moves(m, corner_tie="deterministic")
    # smoothing makes neighbouring cells agree at least as often as before
    def agreement(a):
        free = a >= 0
        same = (a[1:, :] == a[:-1, :]) & free[1:, :] & free[:-1, :]
        return same.sum()
    assert agreement(sm.actions) >= agreement(pol.actions)
    assert (sm.actions[m.walls] == -1).all()


def test_sarsa_and_q_learning_reach_the_goal_on_small_mazes():
    for seed in range(5):
        m = generate(12, seed=seed, action_set="all")
        model = tilt_model(m, action_set="all")
        for learn in (sarsa, q_learning):
            pol = learn(model, model.state(m.start), episodes=400, seed=seed)
            assert rollout(pol, m)[1], (learn.__name__, seed)


def test_q_learning_converges_to_optimal_moves():
    m = generate(12, seed=7, action_set="all", corner_tie="deterministic")  # a deterministic optimum
    model = tilt_model(m, action_set="all", corner_tie="deterministic")
    pol = q_learning(model, model.state(m.start), episodes=1500, seed=0)
    path, ok = rollout(pol, m)
    assert ok and len(path) - 1 == optimal_moves(m, action_set="all", corner_tie="deterministic")


def test_td_learning_respects_step_budget():
    m = generate(12, seed=1)
    model = tilt_model(m)
    pol = sarsa(model, model.state(m.start), episodes=10**6, step_budget=3000, seed=0)
    assert 3000 <= pol.info["steps"] < 3000 + 200
    assert pol.info["episodes"] == len(pol.info["returns"])


def test_learners_validate_arguments():
    m = generate(12, seed=1)
    model = tilt_model(m)
    with pytest.raises(ValueError, match="gamma"):
        value_iteration(model, gamma=0.0)
    with pytest.raises(ValueError, match="alpha"):
        sarsa(model, 0, alpha=2.0)
    with pytest.raises(ValueError, match="radius"):
        smooth_policy(value_iteration(model), radius=0)


def test_policy_rejects_wall_cells():
    m = generate(12, seed=1)
    pol = value_iteration(tilt_model(m))
    with pytest.raises(ValueError, match="wall"):
        pol((0, 0))


def test_cells_without_a_route_get_the_random_tilt():
    # In a sealed maze no tilt helps anywhere: a fixed tilt would repeat forever on a
    # real board, so the policy (raw and smoothed) falls back to the random tilt 0.
    m = generate(16, seed=3, unsolvable=True)
    pol = value_iteration(tilt_model(m))
    free = ~m.walls
    free[m.goal] = False
    assert (pol.actions[free] == 0).all()
    assert (smooth_policy(pol).actions[free] == 0).all()
    # ... while on a solvable maze the start cell has a real tilt.
    ok = generate(16, seed=3, corner_tie="deterministic")
    assert value_iteration(tilt_model(ok, corner_tie="deterministic"))(ok.start) != 0


def test_replanning_folds_a_random_tilt_as_one_draw():
    # A diagonal seen once outweighs the model (prior 0.2); the random tilt seen
    # once is one draw of four directions (random_prior 4), not its outcome.
    from robomaze.agents.maze import ReplanningPolicy

    m = generate(16, seed=4)
    model = tilt_model(m)
    pol = ReplanningPolicy(model)
    s = model.state(m.start)
    far = next(tuple(int(v) for v in c) for c in model.cells if tuple(c) not in (m.start, m.goal))
    s_far = model.state(far)

    def p(mdl, a, s2):
        return float(mdl.prob[s, a][mdl.succ[s, a] == s2].sum())

    base0 = p(model, 0, s_far)
    for a in (0, 1):
        pol._prev = (s, a)
        pol({"ball": np.array(far)}, {})
    folded = pol.model()
    assert p(folded, 1, s_far) == pytest.approx(p(model, 1, s_far) * 0.2 / 1.2 + 1 / 1.2)
    assert p(folded, 0, s_far) == pytest.approx(base0 * 4 / 5 + 1 / 5)
    with pytest.raises(ValueError, match="random_prior"):
        ReplanningPolicy(model, random_prior=0.0)


def test_replanning_weighs_a_corner_tie_look_by_the_world():
    # A tie split seen once: the grid world draws every tie afresh (the random
    # prior, 4), a physical board takes the same branch again (the one-look 0.2).
    from robomaze.agents.maze import ReplanningPolicy, tie_prior_for
    from robomaze.envs.ball_maze import BallMazeEnv
    from robomaze.envs.icub_maze import IcubMazeEnv
    from robomaze.envs.tilt_maze import TiltMazeEnv

    m = generate(16, seed=0, difficulty="hard")
    model = tilt_model(m)
    live = model.prob > 0
    s, a = next((int(s), int(a)) for s, a in zip(*np.nonzero(live.sum(axis=2) > 1)) if a > 0)
    k = int(np.argmin(np.where(live[s, a], model.prob[s, a], 2.0)))  # the tie's unlikely branch
    s2, p0 = int(model.succ[s, a, k]), float(model.prob[s, a, k])
    cell = tuple(int(v) for v in model.cells[s2])

    def folded(**kw):
        pol = ReplanningPolicy(model, **kw)
        pol._prev = (s, a)
        pol({"ball": np.array(cell)}, {})
        mdl = pol.model()
        return float(mdl.prob[s, a][mdl.succ[s, a] == s2].sum())

    assert folded() == pytest.approx(p0 * 4 / 5 + 1 / 5)
    assert folded(tie_prior=0.2) == pytest.approx(p0 * 0.2 / 1.2 + 1 / 1.2)
    assert tie_prior_for(TiltMazeEnv) is None
    assert tie_prior_for(BallMazeEnv) == tie_prior_for(IcubMazeEnv) == 0.2
    with pytest.raises(ValueError, match="tie_prior"):
        ReplanningPolicy(model, tie_prior=0.0)


def _exact_solve_rate(model, actions_by_state, start, steps):
    from robomaze.maze.tilt import finish_probability

    return float(finish_probability(model, actions_by_state, steps)[steps, start])


def test_td_learners_beat_random_on_a_hard_maze_where_the_optimum_bets_on_the_random_tilt():
    # A fixed hard maze whose optimum uses action 0 (a stochastic MDP). The learned
    # policies' exact probability of solving within the env's step limit must be
    # near the optimum's; the random agent's (uniform over actions 1..4) is low. On the
    # deterministic corner tie, where this test was set (the fitted tie's learners are
    # measured by `robomaze eval`, envs/maze/README.md).
    from robomaze.maze.tilt import expected_moves_model, greedy_policy

    m = generate(16, seed=1, difficulty="hard", corner_tie="deterministic")
    model = tilt_model(m, corner_tie="deterministic")
    s0 = model.state(m.start)
    limit = step_limit(optimal_moves(m, corner_tie="deterministic"))
    assert (greedy_policy(model, expected_moves_model(model)) == 0).any()
    f = model.terminal.astype(float)
    for _ in range(limit):
        f = np.where(model.terminal, 1.0, (model.prob[:, 1:] * f[model.succ[:, 1:]]).sum(axis=2).mean(axis=1))
    random_rate = float(f[s0])
    assert random_rate < 0.2
    for learn in (sarsa, q_learning):
        pol = learn(model, s0, episodes=10**6, step_budget=10_000, seed=1)
        acts = pol.actions[model.cells[:, 0], model.cells[:, 1]]
        assert _exact_solve_rate(model, acts, s0, limit) >= 0.95, learn.__name__
    # The constant step size (the thesis's 0.99 read literally) follows the last draw
    # of the random tilt and does not learn this maze (robomaze.agents.tabular).
    pol = sarsa(model, s0, episodes=10**6, step_budget=10_000, seed=1, alpha_decay=0.0)
    acts = pol.actions[model.cells[:, 0], model.cells[:, 1]]
    assert _exact_solve_rate(model, acts, s0, limit) < 0.9


def test_td_step_size_schedule_is_validated():
    m = generate(12, seed=1)
    model = tilt_model(m)
    with pytest.raises(ValueError, match="alpha_decay"):
        q_learning(model, 0, alpha_decay=1.5)
