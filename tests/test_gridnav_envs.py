"""GridNav-v0 and gridnav_v0: rewards, episode ends, fixed instances, bad input, the agents' smoke runs."""

import gymnasium as gym
import numpy as np
import pytest

import robomaze  # noqa: F401
from robomaze.agents.gridnav import (evaluate_multi, evaluate_single, instance_seed, plan_team, planner_actor,
                                     random_actor)
from robomaze.envs.gridnav import GridNavEnv
from robomaze.envs.gridnav_v0 import GridNavParallelEnv, parallel_env


def test_guidance_reward_and_goal_on_a_free_map():
    env = GridNavEnv(map_kind="free", size=20, dynamic_density=0.0)
    obs, info = env.reset(seed=0, options={"start": (2, 2), "goal": (2, 6)})
    assert obs.shape == (4, 4, 15, 15) and info["manhattan"] == 4 and info["time_limit"] == 8
    total, term = 0.0, False
    for _ in range(4):
        obs, r, term, trunc, info = env.step(4)
        assert r == pytest.approx(-0.01 + 0.1) and info["reward_guidance"] == pytest.approx(0.1)
        total += r
    assert term and info["pos"] == (2, 6)


def test_skipping_guidance_cells_pays_them_and_conflicts_cost():
    # the guidance runs right then down; cutting down first skips nothing, a wall hit costs r2
    env = GridNavEnv(map_kind="free", size=20, dynamic_density=0.0)
    env.reset(seed=0, options={"start": (0, 0), "goal": (0, 5)})
    _, r, _, _, info = env.step(1)  # up: off the map
    assert info["conflict"] == 1 and r == pytest.approx(-0.11) and info["pos"] == (0, 0)
    env.step(2)  # down, off the path
    env.step(4)
    _, r, _, _, info = env.step(4)
    assert info["reward_guidance"] == 0.0
    _, r, _, _, info = env.step(1)  # back up onto (0, 2): guidance cells 1 and 2 reached, N = 2
    assert info["pos"] == (0, 2) and info["reward_guidance"] == pytest.approx(0.2)


def test_time_limit_truncates():
    env = GridNavEnv(map_kind="free", size=20, dynamic_density=0.0, distance=5)
    env.reset(seed=1)
    for t in range(10):
        _, _, term, trunc, info = env.step(0)
    assert trunc and not term and info["time_limit"] == 10


def test_fixed_pair_keeps_map_and_obstacles():
    env = GridNavEnv(size=40, distance=20)
    o1, i1 = env.reset(seed=5)
    w1 = env.world
    o2, i2 = env.reset(seed=5, options={"start": i1["pos"], "goal": i1["goal"]})
    assert (env.world.static == w1.static).all() and (env.world.opos == w1.opos).all() and (o1 == o2).all()
    assert abs(i1["pos"][0] - i1["goal"][0]) + abs(i1["pos"][1] - i1["goal"][1]) == 20


@pytest.mark.parametrize("kwargs, match", [
    ({"static_density": 1.0}, r"\[0, 1\)"),
    ({"dynamic_density": -0.1}, r"\[0, 1\)"),
    ({"map_kind": "maze"}, "unknown map kind"),
    ({"fov": 14}, "odd"),
    ({"size": 11}, "larger than"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GridNavEnv(**kwargs)


def test_no_free_path_between_start_and_goal():
    env = GridNavEnv(map="###############\n" + ".......#.......\n" * 14, fov=3, dynamic_density=0.0)
    with pytest.raises(ValueError, match="no free path"):
        env.reset(seed=0, options={"start": (1, 0), "goal": (1, 14)})


def test_more_robots_than_free_cells():
    with pytest.raises(ValueError, match="robots"):
        GridNavParallelEnv(n_agents=200, size=15)
    env = GridNavParallelEnv(n_agents=60, size=15, static_density=0.6, map_kind="random")
    with pytest.raises(ValueError, match="do not fit"):
        env.reset(seed=0)


def test_parallel_api_small():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(parallel_env(n_agents=8, size=20, dynamic_density=0.05), num_cycles=30)


def test_robots_leave_at_goal_and_metrics():
    m = evaluate_multi(plan_team("prioritised"), n_agents=8, size=20, instances=2)
    assert m["csr"] == 1.0 and m["isr"] == 1.0 and m["collisions"] == 0.0
    assert m["makespan"] < 100 and m["flowtime"] <= 8 * m["makespan"]


def test_planned_waits_are_executed_on_time():
    # dense enough that HCA* plans waits: walking its plans must cause no conflict at all
    m = evaluate_multi(plan_team("prioritised"), n_agents=30, map_kind="free", size=15, instances=2)
    assert m["failed_plan"] == 0.0 and m["collisions"] == 0.0 and m["csr"] == 1.0


def test_planners_on_an_empty_map_are_optimal():
    kw = {"dynamic_density": 0.0}
    for name in ("astar", "global-replan", "local-replan", "dstar-lite"):
        m = evaluate_single(planner_actor(name), map_kind="free", distances=(10,), pairs=2, size=20, env_kwargs=kw)
        assert m["success_rate"] == 1.0 and m["moving_cost"] == pytest.approx(1.0), name
    r = evaluate_single(random_actor(0), map_kind="free", distances=(10,), pairs=3, size=20, env_kwargs=kw)
    assert r["success_rate"] < 0.5


def test_instances_are_the_same_for_every_agent():
    rows_a, rows_b = [], []
    evaluate_single(planner_actor("astar"), distances=(20,), pairs=2, size=30, episodes_out=rows_a)
    evaluate_single(random_actor(1), distances=(20,), pairs=2, size=30, episodes_out=rows_b)
    assert [r["astar_length"] for r in rows_a] == [r["astar_length"] for r in rows_b]
    assert instance_seed(0, 50, 1) != instance_seed(1, 50, 1)


def test_registered_and_renders():
    env = gym.make("robomaze/GridNav-v0", render_mode="rgb_array", size=30)
    env.reset(seed=0)
    f = env.render()
    assert f.ndim == 3 and f.dtype == np.uint8


def test_g2rl_smoke():
    pytest.importorskip("torch")
    from robomaze.agents.gridnav_g2rl import PrioritisedReplay, SumTree, greedy_actor, train_g2rl

    t = SumTree(4)
    t.update(np.arange(4), np.array([1.0, 0.0, 3.0, 0.0]))
    picks = t.sample(np.random.default_rng(0).random(400) * t.total())
    assert set(picks.tolist()) == {0, 2} and (picks == 2).mean() > 0.6
    rb = PrioritisedReplay(8, (1,), np.random.default_rng(0))
    for k in range(10):
        rb.add(np.array([k]), 0, 0.0, np.array([k]), 0.0)
    assert rb.n == 8
    res = train_g2rl(steps=40, seed=0, size=20, learn_start=8, batch=4, train_every=2, target_every=10,
                     log_every=20, buffer=64, hidden=16, train_kinds=("free",))
    assert res["steps_done"] == 40 and len(res["curve"]) == 2
    m = evaluate_single(greedy_actor(res["net"]), map_kind="free", distances=(8,), pairs=1, size=20)
    assert m["episodes_d8"] == 1 and m["step_ms"] > 0


def test_g2rl_resume_is_exact(tmp_path):
    torch = pytest.importorskip("torch")
    from robomaze.agents.gridnav_g2rl import G2RLTrainer

    kw = dict(seed=0, size=20, train_kinds=("free",), learn_start=8, batch=4, train_every=2, target_every=10,
              log_every=10, buffer=64, hidden=8, width=4, eps_steps=40)
    a = G2RLTrainer(**kw).run(30)
    a.save_state(str(tmp_path / "s.pt"))
    b = G2RLTrainer.load_state(str(tmp_path / "s.pt"))
    a.run(60)
    b.run(60)
    assert a.t == b.t == 60 and a.episode == b.episode
    for x, y in zip(a.net.parameters(), b.net.parameters()):
        assert torch.equal(x, y)
    assert [dict(p, wall_s=0) for p in a.curve] == [dict(p, wall_s=0) for p in b.curve]
    b.change(gamma=0.9, lr="1e-4")
    assert b.hp["gamma"] == 0.9 and b.opt.param_groups[0]["lr"] == 1e-4
    assert [(c["step"], c["setting"], c["new"]) for c in b.changes] == [(60, "gamma", 0.9), (60, "lr", 1e-4)]
    with pytest.raises(ValueError, match="cannot change"):
        b.change(hidden=4)


def test_g2rl_lost_robot_stop_is_terminal(tmp_path):
    """The paper's stop 2 (no guidance left in view) is stored as terminal; a state saved before
    that rule gets its lost-robot stops relabelled on load."""
    torch = pytest.importorskip("torch")
    from robomaze.agents.gridnav_g2rl import G2RLTrainer

    kw = dict(seed=0, size=20, train_kinds=("free",), env_kwargs={"fov": 7, "dynamic_density": 0.0},
              learn_start=10**6, log_every=0, buffer=512, hidden=8, width=4, eps_steps=10**6)
    tr = G2RLTrainer(**kw).run(400)  # a random walk: it loses the path in many episodes
    rb = tr.rb
    lost = rb.nxt[:rb.n, -1, 3].reshape(rb.n, -1).sum(1) == 0
    assert lost.sum() >= 3 and (rb.done[:rb.n][lost] == 1).all()
    assert rb.done[:rb.n].sum() == lost.sum() + sum(tr.ep_success)  # goals are terminal too, nothing else
    tr.save_state(str(tmp_path / "s.pt"))
    st = torch.load(str(tmp_path / "s.pt"), weights_only=False)
    del st["hp"]["lost_terminal"]
    st["rb"]["done"][lost] = 0.0
    torch.save(st, str(tmp_path / "old.pt"))
    back = G2RLTrainer.load_state(str(tmp_path / "old.pt"))
    assert back.relabelled_lost == int(lost.sum())
    assert np.array_equal(back.rb.done[:rb.n], rb.done[:rb.n])


def test_naive_reward_is_the_papers():
    from robomaze.agents.gridnav_g2rl import naive_reward

    env = GridNavEnv(map_kind="free", size=20, dynamic_density=0.0)
    env.reset(seed=0, options={"start": (5, 5), "goal": (5, 9)})
    _, _, _, _, info = env.step(4)  # along the path
    assert naive_reward(env, info) == pytest.approx(0.01)
    _, _, _, _, info = env.step(1)  # one cell off it
    assert naive_reward(env, info) == pytest.approx(-0.01 - 0.03)


def test_video_hook_films_a_planner(tmp_path):
    from robomaze.bench.video import record_agent_video

    info = record_agent_video("robomaze/GridNav-v0", "global-replan", 0, str(tmp_path / "g.mp4"), max_steps=30)
    assert info["frames"] >= 30 and (tmp_path / "g.mp4").stat().st_size > 0


def test_results_page_keeps_learner_rows_per_checkpoint():
    """scripts/gridnav_results.py: the tables take a learner's latest checkpoint only, the
    curve table every checkpoint; planners' rows are untouched."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "gridnav_results.py"
    spec = importlib.util.spec_from_file_location("gridnav_results", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    def row(agent, steps, ok, k):
        r = {"agent": agent, "map_kind": "random", "distance": 50, "seed": 0, "instance": k, "success": ok,
             "steps": 60, "manhattan": 50, "astar_length": 52, "step_ms": 1.0, "collisions": 0}
        return r if steps is None else dict(r, train_steps=steps)

    rows = [row("g2rl", 100, False, 0), row("g2rl", 100, False, 1), row("g2rl", 300, True, 0),
            row("g2rl", 300, False, 1), row("global-replan", None, True, 0)]
    latest = mod.latest_learner(rows)
    assert sorted((r["agent"], r.get("train_steps")) for r in latest) == [
        ("g2rl", 300), ("g2rl", 300), ("global-replan", None)]
    table = "\n".join(mod.single_table(rows))
    assert "g2rl (300 steps)" in table and "g2rl (100 steps)" not in table
    curve = mod.learner_curve_table(rows, [])
    assert any(line.startswith("| 100 | 50 | 0 ") for line in curve)
    assert any(line.startswith("| 300 | 50 | 50 ") for line in curve)
