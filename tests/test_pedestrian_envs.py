"""The pedestrian envs: PettingZoo ParallelEnv and the shared-policy Gymnasium ids."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pettingzoo")

import robomaze  # noqa: F401,E402
from robomaze.envs.pedestrians_v0 import parallel_env  # noqa: E402


def test_parallel_api_on_both_scenarios():
    from pettingzoo.test import parallel_api_test

    for sc, n in (("room", 18), ("corridor", 8)):
        with pytest.warns(UserWarning, match="unknown reset option"):
            parallel_api_test(parallel_env(sc, n), num_cycles=40)


def test_agents_leave_the_list_when_they_arrive():
    env = parallel_env("room", 2)
    obs, _ = env.reset(seed=0, options={"positions": np.array([[15.05, 7.5], [5.0, 5.0]]),
                                        "headings": np.array([0.0, 0.0])})
    env.world.speed[0] = 1.5
    obs, rew, term, trunc, info = env.step({"ped_0": 4, "ped_1": 4})
    assert term["ped_0"] and not term["ped_1"]
    assert env.agents == ["ped_1"]
    assert rew["ped_0"] == pytest.approx(info["ped_0"]["reward_goal"] + info["ped_0"]["reward_step"]
                                         + info["ped_0"]["reward_progress"])
    obs, rew, term, trunc, info = env.step({"ped_1": 0})
    assert set(obs) == {"ped_1"}


def test_truncation_after_max_cycles_and_bad_actions():
    env = parallel_env("corridor", 4, max_cycles=3)
    env.reset(seed=1)
    for _ in range(3):
        out = env.step({a: 4 for a in env.agents})
    assert all(out[3].values()) and env.agents == []
    env.reset(seed=1)
    with pytest.raises(ValueError, match="missing"):
        env.step({"ped_0": 1})
    with pytest.raises(ValueError, match="invalid action"):
        env.step({a: 9 for a in env.agents})
    with pytest.raises(ValueError, match="unknown scenario"):
        parallel_env("mall")


@pytest.mark.parametrize("env_id", ["robomaze/PedestrianRoom-v0", "robomaze/PedestrianCorridor-v0"])
def test_shared_policy_env_visits_every_agent_then_moves_the_crowd(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    n = env.unwrapped.crowd.world.n
    seen = [info["agent"]]
    for _ in range(n - 1):
        obs, r, term, trunc, info = env.step(0)
        seen.append(info["agent"])
        assert info["cycle"] == 0
    assert sorted(seen) == list(range(n))
    obs, r, term, trunc, info = env.step(0)
    assert info["cycle"] == 1 and info["agent"] == 0
    assert env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"door": 2})
    env.close()


def test_shared_policy_env_pays_arrival_and_terminates():
    env = gym.make("robomaze/PedestrianRoom-v0", n_agents=1)
    env.reset(seed=0, options={"positions": np.array([[15.05, 7.5]]), "headings": np.array([0.0])})
    env.unwrapped.crowd.world.speed[0] = 1.5
    obs, r, term, trunc, info = env.step(4)
    assert term and r > 0.9 and info["arrived"] == 1


def test_render_shows_walls_agents_and_trails():
    env = parallel_env("room", 10, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(5):
        env.step({a: 0 for a in env.agents})
    later = env.render()
    assert first.shape == later.shape and first.dtype == np.uint8 and first.shape[2] == 3
    assert not np.array_equal(first, later)
