"""The pedestrian world: geometry queries, the no-overlap property, observations,
social force against RiMEA test 1, metrics."""

import numpy as np
import pytest

from robomaze.crowd import CrowdWorld, Rewards, corridor, greedy_from_obs, make_scenario, obs_names, rimea_test1, room
from robomaze.crowd.geometry import pair_min_distance, point_segment, swept_segment_distance
from robomaze.crowd.metrics import (TraceRecorder, density_map, exit_flow, fundamental_diagram, run_metrics,
                                    social_force_trace, speed_vs_nearest, weidmann_speed)
from robomaze.crowd.social_force import HFVParams, SocialForce


def test_point_segment_and_swept_distances():
    seg = np.array([[[0.0, 0.0], [2.0, 0.0]]])
    d, c = point_segment(np.array([[1.0, 1.0], [3.0, 0.0], [-1.0, -1.0]]), seg)
    assert np.allclose(d[:, 0], [1.0, 1.0, np.sqrt(2)])
    assert np.allclose(c[0, 0], [1.0, 0.0])
    # a path crossing the wall has zero clearance even though both ends are 1 m away
    s = swept_segment_distance(np.array([[1.0, 1.0]]), np.array([[1.0, -1.0]]), seg)
    assert s[0, 0] == 0.0
    s = swept_segment_distance(np.array([[3.0, 1.0]]), np.array([[3.0, -1.0]]), seg)
    assert np.isclose(s[0, 0], 1.0)
    # two agents passing through each other come within 0 m mid-way
    pos = np.array([[0.0, 0.0], [2.0, 0.0]])
    disp = np.array([[2.0, 0.0], [-2.0, 0.0]])
    assert np.isclose(pair_min_distance(pos, disp)[0, 1], 0.0)


def test_scenarios_match_the_source():
    r = room()
    assert r.radius == 0.3 and r.decisions == 700
    gap = r.walls[4, 0, 1] - r.walls[3, 1, 1]
    assert np.isclose(gap, 0.8)
    c = corridor()
    assert c.decisions == 80 and len(c.groups) == 2
    assert np.isclose(c.walls[:, :, 1].max(), 2.0) and np.isclose(c.walls[:, :, 0].max(), 15.0)
    with pytest.raises(ValueError, match="door_width"):
        room(door_width=0.5)
    with pytest.raises(ValueError, match="unknown scenario"):
        make_scenario("stadium")


@pytest.mark.parametrize("scenario,n,policy", [("room", 90, "random"), ("room", 90, "greedy"),
                                               ("corridor", 12, "random"), ("corridor", 12, "greedy")])
def test_agents_never_overlap_each_other_or_walls(scenario, n, policy):
    sc = make_scenario(scenario)
    w = CrowdWorld(sc, n)
    rng = np.random.default_rng(3)
    for episode in range(2):
        w.reset(rng)
        obs = w.observe()
        for _ in range(60):
            a = rng.integers(0, 5, n) if policy == "random" else greedy_from_obs(obs)
            w.step(a)
            obs = w.observe()
            pair, wall = w.min_clearances()
            assert pair >= 2 * sc.radius and wall >= sc.radius
        assert (w.speed <= w.v_max + 1e-12).all()
    assert w.crashes_agent.sum() + w.crashes_wall.sum() > 0  # contacts did happen and were resolved


def test_head_on_agents_stop_instead_of_passing_through():
    sc = corridor()
    w = CrowdWorld(sc, 2, dv=1.8)
    w.reset(np.random.default_rng(0), positions=np.array([[7.0, 1.0], [7.8, 1.0]]), headings=np.array([0.0, np.pi]))
    res = w.step(np.array([0, 0]))  # both jump to 1.8 m/s towards each other
    assert res.crash_agent.any()
    assert np.hypot(*(w.pos[0] - w.pos[1])) >= 0.6


def test_actions_change_speed_and_heading_by_the_documented_increments():
    sc = room()
    w = CrowdWorld(sc, 1)
    w.reset(np.random.default_rng(0), positions=np.array([[7.5, 7.5]]), headings=np.array([0.0]))
    w.step(np.array([0]))
    assert np.isclose(w.speed[0], 0.3) and np.allclose(w.pos[0], [7.5 + 0.3 * 0.2, 7.5])
    w.step(np.array([3]))
    assert np.isclose(w.heading[0], np.pi / 8)
    w.step(np.array([2]))
    w.step(np.array([1]))
    assert np.isclose(w.speed[0], 0.0) and np.isclose(w.heading[0], 0.0)
    for _ in range(10):
        w.step(np.array([0]))
    assert np.isclose(w.speed[0], 1.8)  # clipped at v_max
    with pytest.raises(ValueError, match="0..4"):
        w.step(np.array([7]))


def test_observation_layout_goal_walls_and_neighbours():
    sc = room()
    w = CrowdWorld(sc, 3)
    pos = np.array([[14.0, 7.5], [13.0, 7.5], [2.0, 2.0]])
    w.reset(np.random.default_rng(0), positions=pos, headings=np.array([0.0, 0.0, np.pi / 2]))
    o = w.observe()
    names = obs_names(sc.k_neighbours)
    assert o.shape == (3, len(names)) and o.dtype == np.float32
    # agent 0 faces the door: goal straight ahead
    assert o[0, names.index("goal_x")] > 0.99 and abs(o[0, names.index("goal_y")]) < 1e-6
    # agent 1's nearest neighbour (agent 0) is 1 m straight ahead: proximity 1 - 0.4/3
    assert np.isclose(o[1, names.index("nb0_x")], 1 - 0.4 / 3, atol=1e-6)
    assert abs(o[1, names.index("nb0_y")]) < 1e-6
    # agent 2 (facing north) sees its nearest wall (x = 0 or y = 0, both 2 m away) behind or to its side
    assert np.hypot(o[2, 6], o[2, 7]) > 0 and o[2, 6] <= 1e-6
    # out of range neighbours read zero
    assert np.allclose(o[2, names.index("nb0_x"):], 0.0)


def test_rewards_follow_the_documented_terms():
    sc = room()
    R = Rewards()
    w = CrowdWorld(sc, 1, rewards=R)
    w.reset(np.random.default_rng(0), positions=np.array([[15.05, 7.5]]), headings=np.array([0.0]))
    w.speed[:] = 1.5
    res = w.step(np.array([4]))
    assert res.arrived[0] and not w.active[0]
    assert np.isclose(res.terms["goal"][0], R.goal) and res.terms["step"][0] == 0.0
    assert np.isclose(res.rewards[0], sum(v[0] for v in res.terms.values()))


def test_greedy_single_walker_leaves_the_room():
    sc = room()
    w = CrowdWorld(sc, 1)
    w.reset(np.random.default_rng(5))
    obs = w.observe()
    for _ in range(200):
        w.step(greedy_from_obs(obs))
        obs = w.observe()
        if not w.active.any():
            break
    assert w.arrival_step[0] > 0


def test_social_force_rimea_test1_arrival_window():
    sf = SocialForce(rimea_test1(), np.array([[0.3, 1.0]]), params=HFVParams(v0=1.33))
    sf.run(60.0)
    assert 26.0 <= sf.arrival_time[0] <= 34.0


def test_social_force_keeps_people_apart_and_out_of_walls():
    sc = room()
    w = CrowdWorld(sc, 30)
    w.reset(np.random.default_rng(2))
    sf = SocialForce(sc, w.pos)
    sf.run(8.0)
    idx = np.flatnonzero(sf.active)
    p = sf.pos[idx]
    d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() > 0.4  # compressible bodies, but not through each other
    assert point_segment(p, sc.walls)[0].min() > 0.15
    assert (p[:, 0] < 15.0).all() or np.isfinite(sf.arrival_time).any()


def test_metrics_on_a_greedy_run_and_weidmann():
    assert np.isclose(weidmann_speed(1.75) * 1.75, 1.22, atol=0.02)  # Weidmann's peak specific flow
    assert weidmann_speed(5.4) == 0.0
    sc = room()
    w = CrowdWorld(sc, 6)
    w.reset(np.random.default_rng(1))
    rec = TraceRecorder(w)
    obs = w.observe()
    rec.sample()
    for _ in range(300):
        w.step(greedy_from_obs(obs))
        obs = w.observe()
        rec.sample()
        if not w.active.any():
            break
    tr = rec.trace()
    m = run_metrics(tr)
    assert m["arrived_fraction"] == np.isfinite(tr.arrival_time).mean()
    assert m["mean_path_length_m"] > 0 and m["exit_flow_pps"] >= 0
    fd = fundamental_diagram(tr, (0, 0, 15, 15), bins=np.arange(0, 0.2, 0.01))
    assert len(fd["density"]) == len(fd["speed"]) == len(fd["weidmann"])
    dm = density_map(tr, sc.bounds, cell=0.5)
    assert dm.shape == (30, 33) and dm.sum() > 0
    sv = speed_vs_nearest(tr, bins=np.arange(0.6, 20, 2.0))
    assert len(sv["distance"]) == len(sv["speed"]) > 0
    assert exit_flow(np.array([0.0, 1.0, 2.0, 3.0, 4.0])) == pytest.approx(1.0)


def test_social_force_trace_feeds_the_same_metrics():
    sc = rimea_test1()
    sf = SocialForce(sc, np.array([[0.3, 1.0]]), params=HFVParams(v0=1.33))
    tr = social_force_trace(sf, 40.0, 0.2)
    m = run_metrics(tr)
    assert m["arrived_fraction"] == 1.0 and 26 <= m["evacuation_time_s"] <= 34
    assert 39.5 <= m["mean_path_length_m"] <= 41.0
