"""Lookahead planning for Swingy Monkey (robomaze.agents.swingy_plan): the model it plans on
agrees with the game tick by tick, the planner beats the write-up's g = 1 level, the
model-based learner learns the impulse from its own jumps, and both run through the catalog."""

import numpy as np
import pytest

import robomaze  # noqa: F401  (registers the envs)
from robomaze.agents.swingy import evaluate
from robomaze.agents.swingy_plan import (BM_MAX, CYCLE, DT0, GAP_HOLD, OVERLAP, PASS_TICK, CyclePlan,
                                         LookaheadPolicy, ModelBasedPlanner, cycle_tick, poisson_pmf,
                                         run_model_based, run_planner, train_model_based, uniform_gaps)
from robomaze.bench.run import run_one
from robomaze.swingy import SwingyGame


def test_the_planning_model_predicts_every_tick_of_the_game():
    """Deaths, tree rewards, positions and the cycle tick the DP assumes, against the real game."""
    rng = np.random.default_rng(3)
    checked = deaths = passes = 0
    for game_seed in range(200):
        game = SwingyGame(np.random.default_rng(game_seed), gravity=(1, 4)[game_seed % 2])
        while not game.over and game.tick < 600:
            vm, bm, dt, bt = game.features()
            k = int(cycle_tick(dt))
            assert dt == DT0 - 25 * k  # trees appear every CYCLE ticks, in step with the observation
            jump = bool(rng.random() < 0.12)
            r = game.step(jump)
            vm2, bm2, _, _ = game.features()
            if not jump:
                assert (bm2, vm2) == (bm + vm, vm - game.gravity)
            else:
                assert vm2 == bm2 - bm - game.gravity  # Vm' = K - g with the impulse K = Bm' - Bm
            j = k + 1
            alive = 0 <= bm2 <= BM_MAX and (not OVERLAP[j] or bt <= bm2 <= bt + GAP_HOLD)
            assert alive == (not game.over), (game_seed, game.tick)
            assert (r > 0) == (alive and bool(PASS_TICK[j]))
            checked += 1
            deaths += game.over
            passes += r > 0
    assert checked > 2000 and deaths == 200 and passes > 20


def test_model_pieces():
    p = poisson_pmf()
    assert p.sum() == pytest.approx(1) and (np.arange(p.size) * p).sum() == pytest.approx(15, abs=1e-6)
    gaps = uniform_gaps()
    assert np.flatnonzero(gaps).min() == 11 and np.flatnonzero(gaps).max() == 140
    assert CYCLE == 24 and list(np.flatnonzero(OVERLAP)) == list(range(11, 18)) and np.flatnonzero(PASS_TICK)[0] == 18
    with pytest.raises(ValueError, match="gravity"):
        CyclePlan(0, p, gaps, 0.9)
    with pytest.raises(ValueError, match="5-entry"):
        LookaheadPolicy({})(np.zeros((2, 4)))


@pytest.fixture(scope="module")
def short_plans():
    # a short value iteration (the runners use 25 sweeps) keeps the test fast
    return {g: CyclePlan(g, poisson_pmf(), uniform_gaps(), 0.9, iterations=3, gap_stride=10) for g in (1, 4)}


def test_planner_beats_the_write_up_at_gravity_1(short_plans):
    ev = evaluate(LookaheadPolicy(short_plans), n_games=100, gravities=(1, 4), max_ticks=1500)
    assert ev[1].mean() > 7  # the write-up's learners managed "a handful" at g = 1
    assert ev[4].mean() > 50 and ev["truncated_g4"] > 50
    # gravity not yet inferred (the first tick): no jump
    assert LookaheadPolicy(short_plans)(np.array([[0.0, 200.0, 270.0, 80.0, 0.0]]))[0] == 0


def test_model_based_learner_learns_impulse_gravity_and_gaps():
    mb = ModelBasedPlanner(iterations=2, warm_iterations=1, seed=0)
    log = train_model_based(mb, "robomaze/SwingyMonkey-v0", games=4, seed=1, max_ticks_per_game=800)
    assert len(log["scores"]) == 4
    assert mb.gravities <= {1, 4} and set(mb.plans) == mb.gravities
    assert mb.impulse_counts.sum() >= 30
    mean_k = (np.arange(mb.impulse_counts.size) * mb.impulse_counts).sum() / mb.impulse_counts.sum()
    assert 12 < mean_k < 18  # Poisson(15), learned from its own jumps
    seen = np.flatnonzero(mb.gap_counts)
    assert seen.min() >= 11 and seen.max() <= 140
    with pytest.raises(ValueError, match="gamma"):
        ModelBasedPlanner(gamma=1.0)


def test_runners_through_the_catalog():
    row = run_one("robomaze/SwingyMonkey-v0", "model-based", seed=0, budget=2, iterations=2, warm_iterations=1,
                  eval_max_ticks=300)
    m = row["metrics"]
    assert row["budget"] == 2 and row["budget_unit"] == "games"
    assert m["eval_games_g1"] >= 100 and m["eval_games_g4"] >= 100 and m["mean_score_g4"] > 0
    assert m["learned_gravities"] and m["impulse_samples"] > 0
    with pytest.raises(ValueError, match="budget"):
        run_planner("robomaze/SwingyMonkey-v0", seed=0, budget=5)
    with pytest.raises(ValueError, match="unknown planner"):
        run_planner("robomaze/SwingyMonkey-v0", seed=0, horizon=3)
    with pytest.raises(ValueError, match="eval_games"):
        run_model_based("robomaze/SwingyMonkey-v0", seed=0, budget=1, eval_games=10)


def test_bit_packed_decisions_are_the_sweeps(short_plans):
    plan = short_plans[1]
    full = plan._sweep(np.array([77]), keep_policy=True)[1][:, 0]
    assert (plan.policy_for(77) == full).all() and 0 < full.mean() < 1
    rng = np.random.default_rng(0)
    for k, b, v in zip(rng.integers(CYCLE, size=500), rng.integers(BM_MAX + 1, size=500),
                       rng.integers(full.shape[2], size=500)):
        assert plan.jump(77, k, b, v) == int(full[k, b, v])
