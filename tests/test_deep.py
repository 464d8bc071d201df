"""robomaze.agents.deep: the generic stable-baselines3 runner (tiny smoke runs, CPU torch)."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import robomaze  # noqa: F401,E402  (registers the envs)
from robomaze.agents.deep import HYPERPARAMS, default_hyperparams, run_sb3  # noqa: E402
from robomaze.bench.run import run_one  # noqa: E402


def test_hyperparameters_are_data_and_overridable():
    hp = default_hyperparams("ppo", "robomaze/SwingyMonkey-v0")
    table = HYPERPARAMS["ppo"]["robomaze/SwingyMonkey-v0"]
    assert hp == table and hp is not table  # a copy: a run's overrides never edit the table
    assert default_hyperparams("dqn", "CartPole-v1")["n_envs"] == 1
    with pytest.raises(ValueError, match="unknown algorithm"):
        default_hyperparams("a2c", "CartPole-v1")


def test_run_sb3_trains_any_env_id_and_calls_evaluate_fn():
    seen = {}

    def evaluate_fn(model):
        seen["model"] = model
        obs = np.zeros((3, 4), np.float32)
        return {"actions": model.predict(obs, deterministic=True)[0].tolist()}

    out = run_sb3("CartPole-v1", "ppo", seed=0, budget=128,
                  hyperparams={"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1},
                  evaluate_fn=evaluate_fn)
    assert out["budget"] == 128 and out["budget_unit"] == "steps"
    assert out["model"].num_timesteps >= 128 and seen["model"] is out["model"]
    assert len(out["metrics"]["actions"]) == 3 and out["metrics"]["train_s"] > 0
    with pytest.raises(ValueError, match="budget"):
        run_sb3("CartPole-v1", "dqn", seed=0, budget=0)


@pytest.mark.parametrize("agent", ["dqn", "ppo"])
def test_swingy_deep_row_holds_mean_score_per_gravity(agent):
    hp = ({"learning_starts": 50, "buffer_size": 1000} if agent == "dqn"
          else {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1})
    row = run_one("robomaze/SwingyMonkey-v0", agent, seed=0, budget=256, **hp)
    m = row["metrics"]
    assert row["budget_unit"] == "steps" and row["budget"] == 256
    assert m["eval_games_g1"] == m["eval_games_g4"] == 100
    assert m["mean_score_g1"] >= 0 and m["mean_score_g4"] >= 0
