"""Pedestrian learners and baselines: GLA quantizer, VQQL family, transfer metrics, runners."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from robomaze.agents.catalog import get_agent  # noqa: E402
from robomaze.agents.vq import (QConfig, VectorQuantizer, VQQL, feature_weights, invqql, itvqql,  # noqa: E402
                                learning_metrics, nearest_value_transfer, rollout_states, vqql)
from robomaze.bench.run import run_one  # noqa: E402
from robomaze.envs.pedestrians_v0 import parallel_env  # noqa: E402

ROOM, CORR = "robomaze/PedestrianRoom-v0", "robomaze/PedestrianCorridor-v0"
REQUIRED = ("arrived_fraction", "evacuation_time_s", "exit_flow_pps", "mean_path_length_m", "crashes",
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


def test_vqql_learns_on_a_tiny_corridor_and_updates_its_table():
    cfg = QConfig(episodes=6, max_cycles=40, reuse=0.5)
    sch = vqql(lambda: parallel_env("corridor", 2, max_cycles=40), n_prototypes=32, cfg=cfg, seed=0,
               walk_episodes=2)
    learner = sch.learner
    assert learner.vq.size == 32 and len(sch.iterations[0]) == 6
    assert np.abs(learner.q).sum() > 0 and learner.visits.sum() > 0
    obs = np.zeros((3, parallel_env("corridor", 2).world.dim), dtype=np.float32)
    a = learner.act(obs)
    assert a.shape == (3,) and ((0 <= a) & (a < 5)).all()


def test_step_size_falls_to_the_running_mean_and_config_is_checked():
    L = VQQL(VectorQuantizer(2, method="kmeans").fit(np.array([[0.0], [1.0]])))
    cfg = QConfig(alpha=1.0, alpha_min=0.01)
    for t in (1.0, 2.0, 3.0, 6.0):
        L.update(np.array([0]), np.array([2]), np.array([t]), cfg)
    assert L.q[0, 2] == pytest.approx(3.0) and L.sa_visits[0, 2] == 4 and L.visits[0] == 4
    # two agents in the same cell in one decision: their errors are averaged
    L.update(np.array([1, 1]), np.array([0, 0]), np.array([1.0, 3.0]), cfg)
    assert L.q[1, 0] == pytest.approx(2.0) and L.sa_visits[1, 0] == 2
    const = QConfig(alpha=0.5)
    L.update(np.array([1]), np.array([1]), np.array([4.0]), const)
    L.update(np.array([1]), np.array([1]), np.array([4.0]), const)
    assert L.q[1, 1] == pytest.approx(3.0)
    for bad in (dict(alpha=0.0), dict(alpha=0.2, alpha_min=0.5), dict(gamma=1.5), dict(episodes=0)):
        with pytest.raises(ValueError):
            QConfig(**bad)


def test_unvisited_prototypes_act_on_the_nearest_visited_values():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 10.0]])
    L = VQQL(VectorQuantizer(3, method="kmeans").fit(X))
    far = L.vq.encode(X[2:])[0]
    near = L.vq.encode(X[:1])[0]
    L.q[near] = [0, 0, 1, 0, 0]
    L.q[far] = [0, 0, 0, 5, 0]  # never visited: its values must not be used
    L.visits[near] = 3
    assert L.act(X[2:])[0] == 2 and L.alias()[far] == near
    L.update(np.array([far]), np.array([3]), np.array([5.0]), QConfig())
    assert L.act(X[2:])[0] == 3  # once visited it acts on its own values


def test_value_transfer_copies_the_nearest_old_prototype():
    X = np.array([[0.0, 0.0], [10.0, 10.0]])
    old = VQQL(VectorQuantizer(2, method="kmeans").fit(X))
    old.q[old.vq.encode(X[:1])[0]] = [1, 2, 3, 4, 5]
    new_vq = VectorQuantizer(2, method="kmeans").fit(X + 0.5)
    q = nearest_value_transfer(old, new_vq)
    near0 = new_vq.encode(np.array([[0.5, 0.5]]))[0]
    assert np.array_equal(q[near0], [1, 2, 3, 4, 5]) and not q[1 - near0].any()


def test_itvqql_and_invqql_iterate_with_transfer():
    cfg = QConfig(episodes=3, max_cycles=20)
    it = itvqql(lambda: parallel_env("corridor", 2, max_cycles=20), n_prototypes=16, cfg=cfg, seed=1,
                iterations=2, transfer=True, walk_episodes=1)
    assert len(it.iterations) == 2 and it.name == "itvqql+transfer"
    inc = invqql(lambda n: parallel_env("corridor", n, max_cycles=20), n_prototypes=16, cfg=cfg, seed=1,
                 agents=[2, 4], k_max=3, transfer=False, walk_episodes=1)
    assert inc.learner.dim == 10 + 4 * 2 and inc.learner.vq.prototypes.shape[1] == 18
    assert inc.name == "invqql"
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
    assert m["crossing_success"] in (0.0, 1.0)


def test_vq_runner_defaults_give_every_scheme_the_same_episodes():
    from robomaze.agents.crowd import VQ_DEFAULTS, _vq_setup

    for env_id, scen in ((ROOM, "room"), (CORR, "corridor")):
        total = VQ_DEFAULTS[scen]["episodes"]
        *_, cfg1, k, walks = _vq_setup(env_id, {}, None)
        *_, cfg3, _, _ = _vq_setup(env_id, {}, None, 3)
        assert cfg1.episodes == total and cfg3.episodes == total // 3 and cfg1.alpha_min == 0.02
        assert k == {"room": 4096, "corridor": 8192}[scen] and walks == VQ_DEFAULTS[scen]["walks"]
    hp = {"alpha_min": None, "walk_episodes": 0}
    with pytest.raises(ValueError, match="walk_episodes"):
        _vq_setup(ROOM, hp, 5)


def test_vqql_row_through_run_one():
    row = run_one(CORR, "vqql", seed=0, budget=3, episodes=1, n_agents=4, n_prototypes=32, train_agents=2,
                  walk_episodes=1, learn_cycles=20)
    m = row["metrics"]
    assert row["budget_unit"] == "episodes" and row["budget"] == 3
    assert m["prototypes"] == 32 and all(k in m for k in REQUIRED)
    with pytest.raises(ValueError, match="unknown hyperparameter"):
        run_one(CORR, "greedy", seed=0, episodes=1, colour="red")


def test_greedy_evacuates_a_small_room_and_social_force_flows():
    g = run_one(ROOM, "greedy", seed=0, episodes=1, n_agents=5)["metrics"]
    assert g["arrived_fraction"] == 1.0 and g["evacuation_time_s"] < 140.0
    s = run_one(ROOM, "social-force", seed=0, episodes=2, n_agents=1)["metrics"]
    assert s["arrived_fraction"] == 1.0 and s["crashes"] == 0 and s["radius"] == 0.25
    assert s["evacuation_time_s"] < 25.0  # at most ~17 m at 1.34 m/s


def test_ppo_shared_policy_smoke():
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("robomaze.agents.deep")
    row = run_one(CORR, "ppo", seed=0, budget=512, episodes=1, n_agents=2, train_agents=2, n_steps=256,
                  batch_size=64, n_envs=1)
    m = row["metrics"]
    assert row["budget_unit"] == "steps" and row["budget"] == 512
    assert all(k in m for k in REQUIRED) and m["train_steps_per_s"] > 0
