"""The Swingy Monkey game (robomaze.swingy): constants, tick rules, fidelity to the original."""

import numpy as np
import pytest

from robomaze.swingy import (DEFAULT, EVENT_EDGE, EVENT_TREE, SwingyBatch, SwingyGame, random_jumps,
                             simple_rule)


def _play(game, policy, rng, cap=20_000):
    game.reset()
    while not game.over and game.tick < cap:
        game.step(bool(policy(np.asarray(game.features()), rng)))
    return game.score, game.tick


def _play_batch(batch, policy, rng, cap=20_000):
    batch.reset()
    while not batch.over.all() and batch.tick.max() < cap:
        batch.step(policy(batch.features(), rng))
    return batch.score.copy(), batch.tick.copy()


def _never(f, rng):
    return np.zeros(np.shape(f)[:-1], bool)


def _random(f, rng):
    return random_jumps(rng, np.shape(f)[:-1], p=0.1)


def _rule(f, rng):
    return simple_rule(f)


def test_constants_are_the_originals():
    c = DEFAULT
    assert (c.screen_width, c.screen_height, c.horz_speed, c.impulse) == (600, 400, 25, 15)
    assert c.gravities == (1, 4) and c.tree_gap == 200 and c.tree_width == 115
    assert (c.monkey_width, c.monkey_height) == (62, 57)
    assert (c.tree_reward, c.tree_penalty, c.edge_penalty) == (1.0, -5.0, -10.0)
    assert c.monkey_left == 269 and c.monkey_right == 331 and c.monkey_start == 171.5


def test_start_state_matches_the_original():
    g = SwingyGame(np.random.default_rng(0), gravity=4)
    s = g.state()
    assert s["score"] == 0 and s["monkey"] == {"vel": 0.0, "top": 257.0, "bot": 200.0}
    assert s["tree"]["top"] - s["tree"]["bot"] == 200 and 10 <= s["tree"]["bot"] <= 140
    assert s["tree"]["dist"] == 601 - 331
    legacy = SwingyGame(np.random.default_rng(0), gravity=4, original_offsets=True)
    assert legacy.state()["tree"]["dist"] == 601 + 215 - 331


@pytest.mark.parametrize("form", ["single", "batch"])
def test_never_jumping_at_gravity_4_dies_at_tick_11_with_0(form):
    rng = np.random.default_rng(1)
    if form == "single":
        g = SwingyGame(np.random.default_rng(0), gravity=4)
        score, tick = _play(g, _never, rng)
        assert (score, tick, g.event) == (0, 11, EVENT_EDGE)
    else:
        b = SwingyBatch(50, np.random.default_rng(0), gravity=4)
        score, tick = _play_batch(b, _never, rng)
        assert (score == 0).all() and (tick == 11).all() and (b.event == EVENT_EDGE).all()


def test_jump_sets_velocity_to_a_poisson_15_draw_and_gravity_pulls():
    g = SwingyGame(np.random.default_rng(3), gravity=1)
    g.step(False)
    assert g.vel == -1  # no jump: gravity only
    impulses = []
    while len(impulses) < 400:
        if g.over or g.tick > 300:
            g.reset()
        jump = g.vel < -4 and g.features()[1] < 250
        g.step(jump)
        if jump:
            impulses.append(g.vel + g.gravity)  # the velocity the jump set, before gravity
    impulses = np.asarray(impulses)
    assert abs(impulses.mean() - 15) < 0.8 and abs(impulses.var() - 15) < 4 and (impulses >= 0).all()


def test_trees_arrive_about_every_24_ticks_and_score_one_each():
    g = SwingyGame(np.random.default_rng(5), gravity=4)
    spawn_ticks, last = [], len(g.trees)
    rewards = []
    while g.tick < 400 and not g.over:
        # keep the monkey in the gap of the next tree with the scripted rule
        rewards.append(g.step(bool(simple_rule(np.asarray(g.features())))))
        if len(g.trees) > last or (g.trees and g.trees[-1][0] == 601):
            spawn_ticks.append(g.tick)
        last = len(g.trees)
    gaps = np.diff(spawn_ticks)
    assert len(gaps) > 5 and gaps.min() >= 24 and 23 <= gaps.mean() <= 26
    assert sum(r == 1.0 for r in rewards) == g.score


def test_hitting_a_trunk_costs_5_and_ends_the_game():
    g = SwingyGame(np.random.default_rng(0), gravity=1)
    g.trees[0][1] = 10  # gap from row 10 to 210: the monkey, hovering near its start (rows 143-200),
    # stays inside it; lower the gap instead so that it hovers into the trunk above the gap
    g.trees[0][1] = 190
    reward = 0.0
    while not g.over:
        reward = g.step(g.vel < -2)  # hover around the start height, which misses the gap
    assert g.event == EVENT_TREE and reward == -5.0 and g.score == 0


def test_leaving_the_top_costs_10():
    g = SwingyGame(np.random.default_rng(0), gravity=1)
    rewards = [g.step(True) for _ in range(20) if not g.over]
    assert g.event == EVENT_EDGE and rewards[-1] == -10.0 and g.features()[1] + 57 > 400


def test_fixed_and_drawn_gravity():
    rng = np.random.default_rng(0)
    g = SwingyGame(rng)
    seen = set()
    for _ in range(60):
        g.reset()
        seen.add(g.gravity)
    assert seen == {1, 4}
    b = SwingyBatch(2000, np.random.default_rng(0))
    assert set(np.unique(b.gravity)) == {1, 4} and 0.45 < (b.gravity == 4).mean() < 0.55
    with pytest.raises(ValueError, match="gravity"):
        SwingyGame(rng, gravity=0)
    with pytest.raises(ValueError, match="gravity"):
        SwingyBatch(4, rng, gravity=2.5)
    with pytest.raises(ValueError, match="rng"):
        SwingyGame(42)
    with pytest.raises(ValueError, match="positive integer"):
        SwingyBatch(0, rng)


def test_step_after_game_over_is_an_error():
    g = SwingyGame(np.random.default_rng(0), gravity=4)
    _play(g, _never, None)
    with pytest.raises(RuntimeError, match="reset"):
        g.step(False)


def test_random_policy_scores_about_0_2_trees():
    b = SwingyBatch(4000, np.random.default_rng(11))
    scores, _ = _play_batch(b, _random, np.random.default_rng(12))
    assert 0.15 <= scores.mean() <= 0.27
    g = SwingyGame(np.random.default_rng(13))
    single = [_play(g, _random, np.random.default_rng(100 + i))[0] for i in range(600)]
    assert 0.1 <= np.mean(single) <= 0.33


def test_simple_rule_thrives_at_g4_and_fails_at_g1():
    b4 = SwingyBatch(200, np.random.default_rng(21), gravity=4)
    s4, _ = _play_batch(b4, _rule, None, cap=6_000)  # cap: 250 trees; a capped game counts as >= 100
    assert np.mean(np.minimum(s4, 100_000)) >= 100
    b1 = SwingyBatch(500, np.random.default_rng(22), gravity=1)
    s1, _ = _play_batch(b1, _rule, None)
    assert 0.5 <= s1.mean() <= 5


def test_batch_and_single_game_agree_in_distribution():
    b = SwingyBatch(300, np.random.default_rng(31), gravity=4)
    sb, tb = _play_batch(b, _rule, None, cap=2_400)
    g = SwingyGame(np.random.default_rng(32), gravity=4)
    ss = [_play(g, _rule, None, cap=2_400)[0] for _ in range(100)]
    # capped at 2 400 ticks (about 100 trees); both forms play the same game
    assert abs(np.mean(sb) - np.mean(ss)) < 0.2 * max(np.mean(sb), 1)


@pytest.mark.parametrize("original_offsets", [False, True])
@pytest.mark.parametrize("gravity", [None, 1, 4])
def test_a_batch_of_one_replays_the_single_game_exactly(gravity, original_offsets):
    """Both forms draw in the original's order, so the same seed gives the same game."""
    for seed in range(4):
        g = SwingyGame(np.random.default_rng(seed), gravity=gravity, original_offsets=original_offsets)
        b = SwingyBatch(1, np.random.default_rng(seed), gravity=gravity, original_offsets=original_offsets)
        assert g.gravity == b.gravity[0]
        while not g.over and g.tick < 600:
            assert np.allclose(g.features(), b.features()[0])
            jump = bool(simple_rule(np.asarray(g.features())))
            assert g.step(jump) == b.step(np.array([jump]))[0] and g.over == b.over[0]
        assert (g.score, g.tick, g.event) == (b.score[0], b.tick[0], b.event[0])


def test_original_offsets_tree_selection():
    g = SwingyGame(np.random.default_rng(2), gravity=4, original_offsets=True)
    b = SwingyBatch(1, np.random.default_rng(2), gravity=4, original_offsets=True)
    for _ in range(30):
        f = g.features()
        # the legacy selection keeps a tree "next" until x + 290 < 269
        t = next((t for t in g.trees if t[0] + 290 >= 269), g.trees[0])
        assert f[2] == t[0] + 215 - 331
        g.step(bool(simple_rule(np.asarray(f))))
        if g.over:
            break
    assert b.features()[0, 2] == 601 + 215 - 331
