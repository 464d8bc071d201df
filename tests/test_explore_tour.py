"""frontier-tour: the exact tour, the wall prior, and the explorer on a small map."""

import itertools

import gymnasium as gym
import numpy as np
import pytest

import robomaze  # noqa: F401
from robomaze.agents.explore import run_episode
from robomaze.agents.explore_tour import FrontierTour, best_tour, tour_cost

ROOM = "\n".join(["#" * 40] + ["#" + "." * 38 + "#"] * 8 + ["#" * 20 + "." * 4 + "#" * 16]
                 + ["#" + "." * 38 + "#"] * 8 + ["#" * 40])


@pytest.mark.parametrize("lam", [0.0, 0.7, 50.0])
def test_held_karp_equals_brute_force(lam):
    rng = np.random.default_rng(int(lam * 10))
    for n in range(1, 7):
        p = rng.random((n + 1, 2)) * 10
        d = np.linalg.norm(p[:, None] - p[None], axis=2)
        w = rng.random(n) * 20
        order, cost = best_tour(d[0, 1:], d[1:, 1:], w, lam)
        brute = min(tour_cost(q, d[0, 1:], d[1:, 1:], w, lam) for q in itertools.permutations(range(n)))
        assert sorted(order) == list(range(n))
        assert cost == pytest.approx(brute) and tour_cost(order, d[0, 1:], d[1:, 1:], w, lam) == pytest.approx(cost)


def test_length_sends_near_first_and_gain_brings_the_rich_cluster_forward():
    x = np.array([-1.0, 3.0])  # robot at 0: a poor cluster 1 m behind, a rich one 3 m ahead
    d0, d = np.abs(x), np.abs(x[:, None] - x[None])
    w = np.array([0.01, 100.0])
    assert list(best_tour(d0, d, np.zeros(2), 1.0)[0]) == [0, 1]  # shortest open tour: 1 + 4 < 3 + 4
    assert list(best_tour(d0, d, w, 1e6)[0]) == [0, 1]  # length dominates
    assert list(best_tour(d0, d, w, 0.0)[0]) == [1, 0]  # gain latency: 3 x 100 < 1 x 100 + 4 x 100


@pytest.mark.parametrize("kw", [{}, {"weight": "none", "lam": 1.0}, {"weight": "gain", "lam": 10.0}])
def test_frontier_tour_maps_a_small_map(kw):
    env = gym.make("robomaze/Explore-v0", map=ROOM, start=(4, 4))
    row = run_episode(FrontierTour(**kw), env, seed=0, map_seed=0)
    assert row["stop_reason"] in ("explored", "covered", "no_frontier")
    assert row["coverage"] > 0.8 and row["path_m"] > 2.0  # it crossed the door


@pytest.mark.parametrize("kw, match", [({"lam": -1.0}, "lam"), ({"max_nodes": 0}, "max_nodes"),
                                       ({"weight": "none"}, "lam > 0"), ({"weight": "x"}, "weight")])
def test_bad_arguments_raise(kw, match):
    with pytest.raises(ValueError, match=match):
        FrontierTour(**kw)
    with pytest.raises(ValueError, match="at most 20"):
        best_tour(np.ones(21), np.ones((21, 21)), np.ones(21), 1.0)


def test_run_one_row_through_the_catalog():
    from robomaze.bench.run import run_one

    row = run_one("robomaze/Explore-v0", "frontier-tour", 0, None, n_maps=1, kinds=("open",))
    m = row["metrics"]
    assert m["episodes"] == 1 and 0.5 < m["coverage"] <= 1 and "auc_open" in m and row["budget"] == 0
