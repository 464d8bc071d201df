"""Pedestrian learners and baselines: GLA quantizer, VQQL family, transfer metrics, runners."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from robomaze.agents.catalog import get_agent  # noqa: E402
from robomaze.agents.vq import (INVQQL_ITERATIONS, QConfig, VectorQuantizer, VQQL, feature_weights,  # noqa: E402
                                invqql, invqql_plan, itvqql, learning_metrics, lloyd_with_fixed,
                                nearest_value_transfer, rollout_states, vqql)
from robomaze.bench.run import run_one  # noqa: E402
from robomaze.envs.pedestrians_v0 import parallel_env  # noqa: E402

ROOM, CORR = "robomaze/PedestrianRoom-v0", "robomaze/PedestrianCorridor-v0"
REQUIRED = ("score", "arrived_fraction", "evacuation_time_s", "censored", "exit_flow_pps", "path_length_m",
            "path_length_arrived_m", "crashes_per_agent", "agent_contacts", "wall_contacts", "overlap_max_m",
            "crossing_success")


@pytest.mark.parametrize("method", ["kmeans", "minibatch"])
def test_quantizer_lookup_is_the_nearest_prototype(method):
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(c, 0.05, (200, 3)) for c in ([0, 0, 0], [1, 1, 1], [0, 2, 0], [2, 0, 1])])
    w = np.array([1.0, 2.0, 1.0])
    vq = VectorQuantizer(4, weights=w, method=method, seed=0).fit(X)
    assert vq.size == 4
    Q = rng.normal(1.0, 1.0, (50, 3))
    brute = np.argmin((((Q[:, None] - vq.prototypes[None]) * w) ** 2).sum(-1), axis=1)
    assert np.array_equal(vq.encode(Q), brute)
    # four well separated blobs: every prototype sits on one blob centre
    centres = np.array([[0, 0, 0], [1, 1, 1], [0, 2, 0], [2, 0, 1]])
    assert np.abs(np.sort(vq.prototypes @ [1, 10, 100]) - np.sort(centres @ [1, 10, 100])).max() < 2.0
    with pytest.raises(ValueError, match="method"):
        VectorQuantizer(4, method="som")
    with pytest.raises(RuntimeError, match="fit"):
        VectorQuantizer(4).encode(Q)


def test_random_walk_states_have_the_observation_layout():
    env = parallel_env("corridor", 4)
    X = rollout_states(env, 2, None, seed=0, max_cycles=10)
    assert X.shape == (2 * 10 * 4, env.world.dim)
    assert (X[:, 0] >= 0).all() and (X[:, 0] <= 1).all()


def _corridor_learner(shared):
    cfg = QConfig(episodes=60, max_cycles=60, reuse=0.5, alpha_min=0.02)
    return vqql(lambda: parallel_env("corridor", 2, max_cycles=60), n_prototypes=64, cfg=cfg, seed=0,
                walk_episodes=3, shared=shared).learner


@pytest.mark.parametrize("shared", [False, True])
def test_vqql_learns_to_beat_random_on_a_small_corridor(shared):
    """60 learning episodes of two agents (one per group): the learned greedy
    policy crosses more of the corridor than random actions on the same starts."""
    from robomaze.agents.crowd import evaluate

    learner = _corridor_learner(shared)
    assert learner.n_tables == (1 if shared else 2) and learner.visits.sum() > 0
    rng = np.random.default_rng(0)
    kw = dict(seed=0, episodes=4, n_agents=2, env_kwargs={"max_cycles": 60})
    learned = evaluate(CORR, learner, **kw)
    rand = evaluate(CORR, lambda o: rng.integers(0, 5, len(o)), **kw)
    # seed 0, mutual contact: the learned policy gets 4 (independent) / 3
    # (shared) of the 8 walkers across, random 1
    assert learned["arrived_fraction"] > rand["arrived_fraction"] and learned["score"] > rand["score"]


def test_independent_tables_one_per_agent_and_copies_for_a_larger_crowd():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 10.0]])
    L = VQQL(VectorQuantizer(3, method="kmeans").fit(X), n_tables=3, shared=False)
    s = L.vq.encode(X)
    L.update(np.array([0, 1, 2]), s, np.array([1, 2, 3]), np.array([1.0, 2.0, 3.0]), QConfig(alpha=1.0))
    assert L.q[0, s[0], 1] == 1.0 and L.q[1, s[1], 2] == 2.0 and L.q[2, s[2], 3] == 3.0
    assert L.q.sum() == 6.0  # each agent's transition went to its own table only
    env = parallel_env("room", 7)
    env.reset(seed=5)
    L.bind(env)
    first = L.table_of.copy()
    assert first[:3].tolist() == [0, 1, 2] and len(first) == 7 and set(first[3:]) <= {0, 1, 2}
    env.reset(seed=5)
    L.bind(env)
    assert np.array_equal(L.table_of, first)  # drawn from the env's RNG: same seed, same copies
    a = L.act(X[[0, 0]], np.array([0, 1]))
    assert a.tolist() == [1, 2]  # agent 1 never visited s[0]: it acts on its own nearest visited cell, s[1]
    with pytest.raises(ValueError, match="indices"):
        L.act(X[:1])
    with pytest.raises(ValueError, match="independent tables"):
        L.train(parallel_env("room", 5), QConfig(episodes=1), seed=0)


def test_step_size_falls_to_the_running_mean_and_config_is_checked():
    L = VQQL(VectorQuantizer(2, method="kmeans").fit(np.array([[0.0], [1.0]])))
    cfg = QConfig(alpha=1.0, alpha_min=0.01)
    z = np.array([0])
    for t in (1.0, 2.0, 3.0, 6.0):
        L.update(z, np.array([0]), np.array([2]), np.array([t]), cfg)
    assert L.q[0, 0, 2] == pytest.approx(3.0) and L.sa_visits[0, 0, 2] == 4 and L.visits[0, 0] == 4
    # two agents in the same cell of the shared table in one decision: their errors are averaged
    L.update(np.array([0, 0]), np.array([1, 1]), np.array([0, 0]), np.array([1.0, 3.0]), cfg)
    assert L.q[0, 1, 0] == pytest.approx(2.0) and L.sa_visits[0, 1, 0] == 2
    const = QConfig(alpha=0.5)
    L.update(z, np.array([1]), np.array([1]), np.array([4.0]), const)
    L.update(z, np.array([1]), np.array([1]), np.array([4.0]), const)
    assert L.q[0, 1, 1] == pytest.approx(3.0)
    for bad in (dict(alpha=0.0), dict(alpha=0.2, alpha_min=0.5), dict(gamma=1.5), dict(episodes=0)):
        with pytest.raises(ValueError):
            QConfig(**bad)


def test_unvisited_prototypes_act_on_the_nearest_visited_values():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 10.0]])
    L = VQQL(VectorQuantizer(3, method="kmeans").fit(X))
    far = L.vq.encode(X[2:])[0]
    near = L.vq.encode(X[:1])[0]
    L.q[0, near] = [0, 0, 1, 0, 0]
    L.q[0, far] = [0, 0, 0, 5, 0]  # never visited: its values must not be used
    L.sa_visits[0, near, 2] = 3
    assert L.act(X[2:])[0] == 2 and L.alias()[0, far] == near
    L.update(np.array([0]), np.array([far]), np.array([3]), np.array([5.0]), QConfig())
    assert L.act(X[2:])[0] == 3  # once visited it acts on its own values


def test_value_transfer_copies_the_nearest_old_prototype_and_only_at_one_dimension():
    X = np.array([[0.0, 0.0], [10.0, 10.0]])
    old = VQQL(VectorQuantizer(2, method="kmeans").fit(X), n_tables=2, shared=False)
    i0 = old.vq.encode(X[:1])[0]
    old.q[0, i0] = [1, 2, 3, 4, 5]
    old.q[1, i0] = [5, 4, 3, 2, 1]
    new_vq = VectorQuantizer(2, method="kmeans").fit(X + 0.5)
    q = nearest_value_transfer(old, new_vq)
    near0 = new_vq.encode(np.array([[0.5, 0.5]]))[0]
    assert q.shape == (2, 2, 5)
    assert np.array_equal(q[0, near0], [1, 2, 3, 4, 5]) and np.array_equal(q[1, near0], [5, 4, 3, 2, 1])
    assert not q[:, 1 - near0].any()
    wider = VectorQuantizer(2, method="kmeans").fit(np.hstack([X, X]))
    with pytest.raises(ValueError, match="same dimension"):
        nearest_value_transfer(old, wider)


def test_lloyd_with_fixed_prototypes_keeps_them_where_they_are():
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(c, 0.05, (300, 2)) for c in ([0, 0], [3, 3], [0, 3])])
    fixed = np.array([[0.4, 0.4]])  # off its blob's centre on purpose
    P = lloyd_with_fixed(X, fixed, 2, weights=np.ones(2), seed=0)
    assert P.shape == (3, 2) and np.array_equal(P[0], fixed[0])
    assert min(np.abs(P[1:] - c).sum(1).min() for c in ([3, 3], [0, 3])) < 0.2


def test_invqql_plan_keeps_prototypes_and_transfers_only_at_one_dimension():
    plan = invqql_plan(8, 3)
    assert len(plan) == INVQQL_ITERATIONS == 9
    assert plan[0] == (2, 0) and plan[-1] == (8, 3) and [k for _, k in plan] == [0, 1, 2, 3, 3, 3, 3, 3, 3]
    cfg = QConfig(episodes=2, max_cycles=15)
    inc = invqql(lambda n: parallel_env("corridor", n, max_cycles=15), n_prototypes=40, cfg=cfg, seed=1,
                 plan=[(2, 0), (2, 1), (4, 1)], transfer=True, walk_episodes=1)
    cb = inc.codebooks
    assert cb[0].shape == (20, 10) and cb[1].shape == (40, 14) and cb[2].shape == (40, 14)
    # iteration 0's prototypes are in iteration 1's codebook, unmoved, new neighbour absent
    assert np.array_equal(cb[1][:20, :10], cb[0]) and not cb[1][:20, 10:].any()
    assert np.array_equal(cb[2][:20], cb[1][:20]) and cb[2].shape == (40, 14)
    assert [i["transferred"] for i in inc.info] == [False, False, True]
    assert inc.learner.dim == 14 and inc.learner.n_tables == 4 and inc.name == "invqql+transfer"


def test_itvqql_iterates_with_transfer():
    cfg = QConfig(episodes=3, max_cycles=20)
    it = itvqql(lambda: parallel_env("corridor", 2, max_cycles=20), n_prototypes=16, cfg=cfg, seed=1,
                iterations=2, transfer=True, walk_episodes=1)
    assert len(it.iterations) == 2 and it.name == "itvqql+transfer"
    assert [i["transferred"] for i in it.info] == [False, True]
    assert len(feature_weights(18)) == 18


def test_learning_metrics_jumpstart_asymptote_threshold():
    base = np.linspace(0.0, 1.0, 20)
    trans = np.clip(base + 0.3, 0, 1)
    m = learning_metrics(trans, base, threshold=0.8, window=3)
    assert m["jumpstart"] == pytest.approx(0.3, abs=1e-9)
    assert m["asymptotic"] < 0.3  # both saturate near 1
    assert m["time_to_threshold"] < m["baseline_time_to_threshold"]
    assert learning_metrics(base * 0, base, threshold=0.5, window=3)["time_to_threshold"] is None


def test_catalog_picks_the_pedestrian_entry_for_shared_names():
    assert get_agent("random", ROOM).runner == "robomaze.agents.crowd:run_random"
    assert get_agent("ppo", CORR).runner == "robomaze.agents.crowd:run_ppo"
    for name in ("social-force", "random", "greedy", "vqql", "itvqql", "invqql", "ppo"):
        assert get_agent(name, ROOM).supports(ROOM) and get_agent(name, CORR).supports(CORR)


@pytest.mark.parametrize("agent,hp", [("greedy", {}), ("random", {}), ("social-force", {})])
def test_baseline_rows_carry_the_metrics(agent, hp):
    row = run_one(CORR, agent, seed=0, episodes=1, n_agents=4, **hp)
    m = row["metrics"]
    for k in REQUIRED:
        assert k in m
    assert 0.0 <= m["arrived_fraction"] <= 1.0 and m["n_agents"] == 4
    assert m["crossing_success"] in (0.0, 1.0) and m["eval_starts"] == [1_000_000_000, 1]


def test_vq_runner_defaults_give_every_scheme_the_same_episodes():
    from robomaze.agents.crowd import VQ_DEFAULTS, _vq_setup

    for env_id, scen in ((ROOM, "room"), (CORR, "corridor")):
        total = VQ_DEFAULTS[scen]["episodes"]
        *_, cfg1, k, walks, shared = _vq_setup(env_id, {}, None)
        *_, cfg3, _, _, _ = _vq_setup(env_id, {}, None, 3)
        assert cfg1.episodes == total and cfg3.episodes == total // 3 and cfg1.alpha_min == 0.02
        assert k == {"room": 4096, "corridor": 8192}[scen] and walks == VQ_DEFAULTS[scen]["walks"]
        assert shared is False  # one table per agent, as the source
    with pytest.raises(ValueError, match="walk_episodes"):
        _vq_setup(ROOM, {"alpha_min": None, "walk_episodes": 0}, 5)
    with pytest.raises(ValueError, match="shared"):
        _vq_setup(ROOM, {"shared": "yes"}, 5)


def test_vqql_row_through_run_one():
    row = run_one(CORR, "vqql", seed=0, budget=3, episodes=1, n_agents=4, n_prototypes=32, train_agents=2,
                  walk_episodes=1, learn_cycles=20)
    m = row["metrics"]
    assert row["budget_unit"] == "episodes" and row["budget"] == 3
    assert m["prototypes"] == 32 and m["q_tables"] == 2 and all(k in m for k in REQUIRED)
    with pytest.raises(ValueError, match="unknown hyperparameter"):
        run_one(CORR, "greedy", seed=0, episodes=1, colour="red")


def test_every_agent_is_evaluated_on_the_same_starts_and_social_force_is_measured():
    from robomaze.agents.crowd import EVAL_SEED_BASE, TRAIN_SEED_MAX, evaluate, social_force_evaluate

    _, g = evaluate(ROOM, lambda o: np.zeros(len(o), int), seed=3, episodes=2, n_agents=30, traces=True)
    sm, s = social_force_evaluate(ROOM, seed=3, episodes=2, n_agents=30, radius=0.3, traces=True)
    for a, b in zip(g, s):
        assert np.array_equal(a.pos[0], b.pos[0])
    assert not np.array_equal(g[0].pos[0], g[1].pos[0]) and TRAIN_SEED_MAX <= EVAL_SEED_BASE
    assert sm["radius_m"] == 0.3 and sm["agent_contacts"] >= 0 and "crashes" not in sm
    # social-force discs may overlap: measured from its own trajectory, never assumed away
    from robomaze.crowd import corridor
    from robomaze.crowd.metrics import run_metrics, social_force_trace
    from robomaze.crowd.social_force import SocialForce

    sf = SocialForce(corridor(), np.array([[5.0, 1.0], [5.5, 1.0]]), radius=0.3)
    m = run_metrics(social_force_trace(sf, 2.0, 0.2))
    assert np.isclose(m["overlap_max_m"], 0.1) and m["agent_contacts"] >= 1 and m["crashes_per_agent"] >= 1


def test_ppo_shared_policy_smoke():
    pytest.importorskip("stable_baselines3")
    row = run_one(CORR, "ppo", seed=0, budget=512, episodes=1, n_agents=4, train_agents=4, n_steps=64,
                  batch_size=64)
    m = row["metrics"]
    assert row["budget_unit"] == "agent decisions" and row["budget"] == 512
    assert all(k in m for k in REQUIRED) and m["train_steps_per_s"] > 0 and m["train_agents"] == 4


def test_team_credit_mixes_in_the_crowds_mean_reward_and_changes_what_is_learned():
    from robomaze.agents.vq import credited

    r = np.array([1.0, 0.0, -0.5])
    assert np.allclose(credited(r, 0.0), r)
    assert np.allclose(credited(r, 1.0), np.full(3, r.mean()))
    assert np.allclose(credited(r, 0.25), 0.75 * r + 0.25 * r.mean())
    with pytest.raises(ValueError, match="team"):
        QConfig(team=1.5)
    # the same seed, experience and quantizer: own and team credit learn different values
    tables = []
    for team in (0.0, 1.0):
        cfg = QConfig(episodes=3, max_cycles=40, team=team)
        sch = vqql(lambda: parallel_env("corridor", 4, max_cycles=40), n_prototypes=16, cfg=cfg, seed=0,
                   walk_episodes=2, shared=False)
        tables.append(sch.learner.q)
    assert tables[0].shape == tables[1].shape and not np.allclose(tables[0], tables[1])
