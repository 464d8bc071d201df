"""BallMaze-v0 obs_mode="vision": the ball's position from camera frames alone (issue 14, item 3)."""

import gymnasium as gym
import numpy as np
import pytest

import robomaze  # noqa: F401  (registers the envs)


def test_vision_observation_tracks_the_simulated_ball():
    env = gym.make("robomaze/BallMaze-v0", action_mode="continuous", obs_mode="vision", size=16)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    # The goal comes from the pad the camera read (a 32-grid cell's centre): inside the true pocket's cell.
    cell = env.unwrapped.world.geo.cell
    assert np.all(np.abs(obs["goal_xy"] - env.unwrapped._goal_xy) < cell / 2)
    rng = np.random.default_rng(0)
    errors, measured = [], []
    for k in range(40):
        if k % 10 == 0:
            action = rng.uniform(-1, 1, 2).astype(np.float32)
        obs, _, term, trunc, info = env.step(action)
        assert env.observation_space.contains(obs)
        errors.append(np.hypot(*(obs["ball_xy"] - info["ball_xy"])))
        measured.append(info["vision_measured"])
        if term or trunc:
            break
    assert info["vision_failure"] is None
    assert np.sqrt(np.mean(np.square(errors))) < 0.002  # the 2 mm RMS
    assert max(errors) > 0  # read, not copied from the simulator
    assert np.mean(measured) > 0.9
    env.close()


def test_vision_observation_needs_continuous_control():
    with pytest.raises(ValueError, match="continuous"):
        gym.make("robomaze/BallMaze-v0", obs_mode="vision")
