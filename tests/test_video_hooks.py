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
