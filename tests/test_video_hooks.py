"""Policy hooks that film agents act on what the env really shows them."""

import gymnasium as gym
import numpy as np

import robomaze  # noqa: F401
from robomaze.agents.swingy import InferredGravityPolicy


def test_swingy_hook_infers_gravity_like_the_env():
    hidden = gym.make("robomaze/SwingyMonkey-v0", gravity=4)
    inferred = gym.make("robomaze/SwingyMonkey-v0", gravity=4, gravity_obs="inferred")
    rng = np.random.default_rng(0)
    seen = []
    policy = InferredGravityPolicy(lambda x: np.array([int(rng.random() < 0.1)]))
    oh, ih = hidden.reset(seed=3)
    oi, _ = inferred.reset(seed=3)
    for _ in range(40):
        a = policy(oh, ih)
        seen.append((policy.gravity, float(oi[4])))
        oh, _, th, trh, ih = hidden.step(a)
        oi, _, ti, tri, _ = inferred.step(a)
        assert np.allclose(oh, oi[:4])
        if th or trh:
            break
    # the hook's gravity equals the env's inferred one before every action, and becomes 4
    assert all(g == e for g, e in seen) and seen[-1][0] == 4.0


def test_planner_hook_plays_a_hidden_gravity_game_like_its_run():
    # The hook acts on the 4-entry hidden-gravity observation the filmed env shows;
    # at g = 4 the planner clears trees where a never-jumping monkey dies at tick 11.
    from robomaze.agents.swingy_plan import make_policy

    env = gym.make("robomaze/SwingyMonkey-v0", gravity=4)
    policy = make_policy(env, "planner", seed=0, iterations=5)
    obs, info = env.reset(seed=0)
    for _ in range(600):
        obs, _, term, trunc, info = env.step(policy(obs, info))
        if term or trunc:
            break
    assert not term and info["score"] >= 10


def test_crowd_video_films_one_frame_per_round(tmp_path):
    # The shared-policy env takes one agent per step; the video shows the crowd
    # once per decision round, and greedy walkers all cross the corridor.
    from robomaze.bench.video import record_agent_video

    info = record_agent_video("robomaze/PedestrianCorridor-v0", "greedy", 0, str(tmp_path / "c.mp4"))
    assert info["terminated"] and not info["truncated"]
    # render_fps 5 under the recorder's 8 fps: every frame is held twice
    assert info["frames"] % 2 == 0
    rounds = info["frames"] // 2 - 1
    assert 10 <= rounds <= 80 and info["steps"] >= 8 * rounds // 2
    assert (tmp_path / "c.mp4").stat().st_size > 1000


def test_crowd_hook_acts_on_the_shared_view():
    from robomaze.agents.crowd import make_policy
    from robomaze.crowd import greedy_from_obs

    env = gym.make("robomaze/PedestrianRoom-v0", n_agents=6)
    obs, info = env.reset(seed=1)
    policy = make_policy(env, "greedy", seed=0)
    a = policy(obs, info)
    assert a == int(greedy_from_obs(obs[None, :])[0]) and env.action_space.contains(a)
    import pytest

    with pytest.raises(ValueError, match="no video policy"):
        make_policy(env, "social-force", seed=0)
