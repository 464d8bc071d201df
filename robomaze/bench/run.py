"""One (env, agent, seed) run -> one result row: the schema every leaderboard row uses."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import time
from importlib.metadata import PackageNotFoundError, version

import gymnasium as gym

import robomaze
from robomaze.agents.catalog import get_agent

_VERSIONED = ("robomaze", "numpy", "gymnasium", "mujoco", "opencv-python-headless", "torch",
              "stable-baselines3", "pettingzoo")


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def git_revision() -> str | None:
    here = os.path.dirname(os.path.abspath(robomaze.__file__))
    try:
        rev = subprocess.run(["git", "-C", here, "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return rev.stdout.strip() or None if rev.returncode == 0 else None


def run_one(env_id: str, agent: str, seed: int, budget: int | None = None, **hyperparameters) -> dict:
    """Train (or plan) then evaluate ``agent`` on ``env_id``; return the result row."""
    if env_id not in gym.registry:
        known = sorted(k for k in gym.registry if k.startswith("robomaze/"))
        raise KeyError(f"unknown env id {env_id!r}: registered robomaze ids are {known}")
    entry = get_agent(agent, env_id)
    if not entry.supports(env_id):
        raise ValueError(f"agent {agent!r} does not run on {env_id}: it supports {list(entry.envs)}")
    runner = entry.load()
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    out = runner(env_id, seed=int(seed), budget=budget, **hyperparameters)
    return {
        "env": env_id,
        "agent": agent,
        "seed": int(seed),
        "budget": out.get("budget", budget),
        "budget_unit": out.get("budget_unit", ""),
        "hyperparameters": hyperparameters,
        "metrics": out["metrics"],
        "wall_time_s": round(time.perf_counter() - t0, 3),
        "started_at": started,
        "versions": versions(),
        "git_rev": git_revision(),
    }
