"""robomaze/SwingyMonkey-v0 and its batched VectorEnv (the registry test covers check_env,
determinism, pickling and rendering for every registered id)."""

import gymnasium as gym
import numpy as np
import pytest

import robomaze  # noqa: F401  (registers the envs)
from robomaze.envs.swingy_monkey import SwingyMonkeyEnv, SwingyMonkeyVectorEnv
from robomaze.swingy import simple_rule

ENV_ID = "robomaze/SwingyMonkey-v0"


def _make_vec(n, **kw):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def test_registration_and_documented_defaults():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 100_000
    inner = env.unwrapped
    assert inner.gravity is None and inner.gravity_obs == "hidden" and inner.original_offsets is False
    assert env.observation_space.shape == (4,) and env.action_space.n == 2
    assert "100 000 ticks" in SwingyMonkeyEnv.__doc__
    assert isinstance(_make_vec(3), SwingyMonkeyVectorEnv)


def test_observation_is_the_write_ups_four_quantities():
    env = gym.make(ENV_ID, gravity=4)
    obs, info = env.reset(seed=0)
    s = env.unwrapped.game.state()
    assert np.allclose(obs, [s["monkey"]["vel"], s["monkey"]["bot"], s["tree"]["dist"], s["tree"]["bot"]])
    assert info["score"] == 0
    obs, r, term, trunc, info = env.step(0)
    assert obs[0] == -4 and obs[1] == 200 and obs[2] == 270 - 25  # the original moves, then pulls
    obs, r, term, trunc, info = env.step(0)
    assert obs[0] == -8 and obs[1] == 196
    assert r == 0.0 and not term and not trunc and info["reward_tree"] == 0.0


def test_gravity_hidden_inferred_revealed():
    for g in (1, 4):
        inferred = gym.make(ENV_ID, gravity=g, gravity_obs="inferred")
        obs, _ = inferred.reset(seed=1)
        assert obs.shape == (5,) and obs[4] == 0  # unknown until a tick without a jump
        obs, *_ = inferred.step(1)
        assert obs[4] == 0  # a jump's tick says nothing about gravity
        obs, *_ = inferred.step(0)
        assert obs[4] == g
        revealed = gym.make(ENV_ID, gravity=g, gravity_obs="revealed")
        obs, _ = revealed.reset(seed=1)
        assert obs[4] == g
    drawn = gym.make(ENV_ID, gravity_obs="revealed")
    seen = {float(drawn.reset(seed=s)[0][4]) for s in range(30)}
    assert seen == {1.0, 4.0}


def test_reset_option_fixes_gravity_for_one_game():
    env = gym.make(ENV_ID, gravity_obs="revealed")
    obs, _ = env.reset(seed=0, options={"gravity": 1})
    assert obs[4] == 1
    seen = {float(env.reset()[0][4]) for _ in range(30)}
    assert seen == {1.0, 4.0}


def test_bad_arguments_and_options_raise():
    with pytest.raises(ValueError, match="gravity_obs"):
        gym.make(ENV_ID, gravity_obs="shown")
    with pytest.raises(ValueError, match="gravity"):
        gym.make(ENV_ID, gravity=0)
    with pytest.raises(ValueError, match="gravity"):
        gym.make(ENV_ID, gravity=2.0)
    with pytest.raises(ValueError, match="render_mode"):
        SwingyMonkeyEnv(render_mode="human")
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"speed": 3})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(2)
    with pytest.raises(ValueError, match="num_envs"):
        SwingyMonkeyVectorEnv(num_envs=0)


def test_rewards_and_info_follow_the_game():
    env = gym.make(ENV_ID, gravity=4)
    obs, _ = env.reset(seed=3)
    total, passed = 0.0, 0
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(int(simple_rule(obs)))
        total += r
        passed += r == 1.0
        done = term or trunc or info["tick"] >= 1500
    assert info["score"] == passed >= 20
    if term:
        assert info["crash"] in ("edge", "tree") and info["reward_crash"] in (-5.0, -10.0)


def test_render_draws_monkey_trees_and_score():
    env = gym.make(ENV_ID, render_mode="rgb_array", gravity=4)
    obs, _ = env.reset(seed=0)
    for _ in range(12):
        obs, *_ = env.step(int(simple_rule(obs)))
    assert not env.unwrapped.game.over
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    sky = np.array([120, 200, 150])
    # the monkey's column differs from the sky; the tree (now at x = 301) draws trunk colour
    assert (np.abs(frame[:, 280:320].astype(int) - sky).sum(axis=2) > 60).any()
    assert (frame[:, 0:200] == sky).all(axis=2).mean() > 0.5
    small = gym.make(ENV_ID, render_mode="rgb_array", render_scale=0.5)
    small.reset(seed=0)
    assert small.render().shape == (200, 300, 3)


def test_vector_env_autoresets_next_step_and_matches_the_rules():
    venv = _make_vec(64, gravity=4)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (64, 4) and obs.dtype == np.float32
    for t in range(11):
        obs, r, term, trunc, info = venv.step(np.zeros(64, np.int64))
    assert term.all() and (r == -10).all() and (info["score"] == 0).all()  # never jumping: dead at tick 11
    obs, r, term, trunc, info = venv.step(np.ones(64, np.int64))  # ignored: this step restarts the games
    assert (r == 0).all() and not term.any() and (info["tick"] == 0).all() and (obs[:, 0] == 0).all()
    obs, r, *_ = venv.step(np.zeros(64, np.int64))
    assert (obs[:, 0] == -4).all()


def test_vector_env_truncates_and_infers_gravity():
    venv = SwingyMonkeyVectorEnv(num_envs=8, gravity=1, gravity_obs="inferred", max_episode_steps=5)
    obs, _ = venv.reset(seed=0)
    assert (obs[:, 4] == 0).all()
    for t in range(5):
        obs, r, term, trunc, info = venv.step(np.zeros(8, np.int64))
        assert (obs[:, 4] == 1).all()
    assert trunc.all() and not term.any()


def test_vector_env_scores_like_single_games():
    venv = _make_vec(200, gravity=4)
    obs, _ = venv.reset(seed=5)
    scores = np.full(200, -1)
    while (scores < 0).any():
        obs, r, term, trunc, info = venv.step(simple_rule(obs).astype(np.int64))
        end = (term | (info["tick"] >= 1200)) & (scores < 0)
        scores[end] = info["score"][end]
    env = gym.make(ENV_ID, gravity=4)
    single = []
    for i in range(60):
        obs, _ = env.reset(seed=100 + i)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(int(simple_rule(obs)))
            done = term or info["tick"] >= 1200
        single.append(info["score"])
    assert abs(scores.mean() - np.mean(single)) < 0.25 * scores.mean()
