"""Every registered robomaze id: check_env, same-seed determinism, pickle round trip.

Parametrised over the registry, so a new id is covered without editing this file.
"""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robomaze  # noqa: F401  (registers the envs)
from robomaze.registry import ENVS, PARALLEL_ENVS

IDS = [e.id for e in ENVS]


def _flat(obs):
    if isinstance(obs, dict):
        return {k: _flat(v) for k, v in obs.items()}
    return np.asarray(obs)


def _equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return np.array_equal(np.asarray(a), np.asarray(b))


def _rollout(env, seed, n=25):
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = [(_flat(obs), 0.0, False, False)]
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        out.append((_flat(obs), float(r), term, trunc))
        if term or trunc:
            obs, _ = env.reset()
            out.append((_flat(obs), 0.0, False, False))
    return out


def test_registry_is_not_empty():
    assert "robomaze/TiltMaze-v0" in IDS
    assert all(i.startswith("robomaze/") and i.rsplit("-v", 1)[1].isdigit() for i in IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    ra, rb = _rollout(a, 123), _rollout(b, 123)
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb):
        assert _equal(x[0], y[0]) and x[1:] == y[1:]
    a.close(), b.close()


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip(env_id):
    env = gym.make(env_id)
    env.reset(seed=7)
    env.step(env.action_space.sample())
    clone = pickle.loads(pickle.dumps(env))
    env.action_space.seed(3)
    for _ in range(5):
        act = env.action_space.sample()
        o1, r1, t1, tr1, _ = env.step(act)
        o2, r2, t2, tr2, _ = clone.step(act)
        assert _equal(_flat(o1), _flat(o2)) and r1 == r2 and t1 == t2 and tr1 == tr2
        if t1 or tr1:
            break
    env.close(), clone.close()


@pytest.mark.parametrize("env_id", IDS)
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.dtype == np.uint8 and frame.std() > 0
    env.close()


@pytest.mark.parametrize("module", sorted(PARALLEL_ENVS))
def test_parallel_api(module):
    import importlib

    from pettingzoo.test import parallel_api_test

    env = importlib.import_module(module).parallel_env()
    parallel_api_test(env, num_cycles=50)
