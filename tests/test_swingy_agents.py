"""The Swingy Monkey learners (robomaze.agents.swingy): update rules, features, evaluation, CLI row."""

import math

import numpy as np
import pytest

import robomaze  # noqa: F401  (registers the envs)
from robomaze.agents.swingy import (BIN_EDGES, LinearQ, TabularQ, evaluate, linear_features, run_linear,
                                    run_tabular, score_metrics, train)
from robomaze.bench.run import run_one
from robomaze.swingy import simple_rule


def _obs(vm=-3.0, bm=150.0, dt=100.0, bt=80.0, g=4.0):
    return np.array([vm, bm, dt, bt, g], np.float32)


def test_tabular_table_is_5_bins_per_variable_plus_gravity():
    q = TabularQ()
    assert q.q.shape == (2, 5, 5, 5, 5, 2)
    assert all(len(e) == 4 for e in BIN_EDGES.values())
    i = q.index(_obs(vm=-100, bm=0, dt=-400, bt=10, g=1))
    assert tuple(int(v) for v in i) == (0, 0, 0, 0, 0)
    i = q.index(_obs(vm=100, bm=400, dt=400, bt=140, g=4))
    assert tuple(int(v) for v in i) == (1, 4, 4, 4, 4)
    batch = np.stack([_obs(), _obs(g=1)])
    assert q.greedy(batch).shape == (2,)
    with pytest.raises(ValueError, match="bins"):
        TabularQ(bins={"vm": (0,)})
    with pytest.raises(ValueError, match="lr_clock"):
        TabularQ(lr_clock="games")


def test_tabular_update_is_the_write_ups_rule():
    q = TabularQ(b=1000, gamma=0.6)
    s, s2 = _obs(), _obs(bm=50)
    q.q[q.index(s2)] = [2.0, 5.0]
    q.t = 1000  # a_t = b / (b + t) = 0.5
    q.update(s, 1, 1.0, s2, False)
    assert q.q[q.index(s) + (1,)] == pytest.approx(0.5 * (1.0 + 0.6 * 5.0))
    q.update(s, 0, -10.0, s2, True)  # terminal: no bootstrap
    assert q.q[q.index(s) + (0,)] == pytest.approx(1001 / 1001 * 0 + 1000 / 2001 * -10.0)


def test_tabular_exploration_schedule_and_first_tick():
    q = TabularQ(b=10, seed=0)
    assert q.act(_obs(), first_tick=True) == 0  # the write-up's no-jump tick that reveals gravity
    q.q[:] = 0
    q.t = 0  # p_t = 1: softmax of equal values, scaled by 1/4 -> jump 1/8 of the time
    jumps = np.mean([q.act(_obs(), False) for _ in range(4000)])
    assert 0.09 < jumps < 0.16
    q.t = 10_000  # p_t = exp(-1000): greedy
    q.q[q.index(_obs())] = [0.0, 1.0]
    assert all(q.act(_obs(), False) == 1 for _ in range(50))
    assert math.exp(-q.t / q.b) < 1e-9


def test_tabular_learns_to_beat_random_play():
    q = TabularQ(seed=0)
    log = train(q, games=200, seed=0)
    assert len(log["scores"]) == 200 and set(log["gravity"]) == {1, 4}
    ev = evaluate(q.greedy, n_games=100, max_ticks=3000)
    assert ev[4].mean() > 1.0  # random play (10 % jumps) scores ~0.2


def test_linear_features_are_the_write_ups():
    f = linear_features(np.stack([_obs(vm=-3, bm=150, dt=100, bt=80, g=4)]))[0]
    assert np.allclose(f, [-3, 150, 100, 80, 70.0 ** 2, -3 * 70.0])


def test_linear_q_standardises_replays_and_uses_sgd_partial_fit():
    lq = LinearQ(seed=0, warmup=10, replay=64, batch=8)
    s, s2 = _obs(), _obs(bm=60)
    s1, s12 = _obs(g=1), _obs(bm=60, g=1)
    assert (lq.q_values(s) == 0).all()  # nothing learnt before the scaler is fitted
    for _ in range(200):
        lq.update(s, 1, 1.0, s2, False)
        lq.update(s2, 0, -10.0, s, True)
        lq.update(s1, 1, 0.0, s12, True)
    assert lq.scaled and lq.t == 600
    assert lq.scaler.n_samples_seen_ == 10  # fitted once, on the warm-up's observations
    # one regressor per gravity and action, trained through partial_fit on its own transitions
    # (no gravity-1 transition took action 0)
    assert [[hasattr(m, "t_") for m in row] for row in lq.models] == [[False, True], [True, True]]
    assert lq.models[1][0].t_ > 1 and lq.models[1][1].t_ > 1
    m0, m1 = lq.models[1]
    z = lq.scaler.transform(linear_features(np.stack([s, s2])))
    assert np.allclose(lq.q_values(np.stack([s, s2])), np.column_stack([m0.predict(z), m1.predict(z)]))
    assert lq.q_values(s2)[0, 0] < 0 < lq.q_values(s)[0, 1]
    # the gravity-1 regressors learnt their own transitions, not the gravity-4 ones
    assert abs(lq.q_values(s1)[0, 1]) < 0.5 < lq.q_values(s)[0, 1]
    with pytest.raises(ValueError, match="warmup"):
        LinearQ(warmup=1)
    with pytest.raises(ValueError, match="gamma"):
        LinearQ(gamma=1.0)


def test_evaluate_scores_the_scripted_rule_per_gravity():
    ev = evaluate(lambda obs: simple_rule(obs).astype(np.int64), n_games=100, max_ticks=2400)
    m = score_metrics(ev, per_game=True)
    assert m["eval_games_g1"] == m["eval_games_g4"] == 100 and len(m["per_game"]["g4"]) == 100
    assert m["mean_score_g4"] >= 50 and m["mean_score_g1"] <= 5
    # the rule outlives the 2 400-tick cap in some g = 4 games, never at g = 1
    assert m["eval_truncated_g4"] > 0 and m["eval_truncated_g1"] == 0
    assert m["eval_truncated"] == m["eval_truncated_g4"]
    again = evaluate(lambda obs: simple_rule(obs).astype(np.int64), n_games=100, max_ticks=2400)
    assert (again[4] == ev[4]).all()  # a fixed evaluation: the same games every time


def test_runners_reject_small_evaluations():
    with pytest.raises(ValueError, match="eval_games"):
        run_tabular("robomaze/SwingyMonkey-v0", seed=0, budget=5, eval_games=10)
    with pytest.raises(ValueError, match="budget"):
        run_linear("robomaze/SwingyMonkey-v0", seed=0, budget=0)


@pytest.mark.parametrize("agent", ["tabular", "linear"])
def test_run_row_holds_mean_score_per_gravity(agent):
    row = run_one("robomaze/SwingyMonkey-v0", agent, seed=0, budget=8)
    m = row["metrics"]
    assert row["budget"] == 8 and row["budget_unit"] == "games"
    assert m["eval_games_g1"] >= 100 and m["eval_games_g4"] >= 100
    assert 0 <= m["mean_score_g1"] and 0 <= m["mean_score_g4"]
    assert m["train_ticks"] > 8 * 10
