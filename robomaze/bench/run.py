"""One (env, agent, seed) run -> one result row: the schema every leaderboard row uses.

Besides the metrics, a row says how it was measured, so that a table can show
everything that makes two rows comparable or not:

* ``eval_setup``: what the evaluation was (games, mazes, episodes, agents, caps).
  A runner may return it; otherwise it is read off the metrics the family's
  evaluation reports (`derive_eval_setup`); None (n/a) when neither says.
* ``truncated``: evaluations that ended at a cap rather than by themselves
  (Swingy games at the tick cap, mazes unsolved at the tilt cap, crowd episodes
  with someone still inside at the decision cap); None when not known.
* ``env_options``: the env's constructor options in force (the class signature's
  defaults, the registry's kwargs, then what the runner or its hyperparameters
  set); ``non_default_options``: those differing from ``gym.make(env_id)``'s.
* ``git_describe`` (``git describe --always --dirty``) beside the ``code``
  fingerprint the leaderboard adds, ``train_wall_s`` (the runner's own training
  time, None when it does not train or does not say), ``oracle``.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import inspect
import json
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


def _git(*args: str) -> str | None:
    here = os.path.dirname(os.path.abspath(robomaze.__file__))
    try:
        rev = subprocess.run(["git", "-C", here, *args], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (rev.stdout.strip() or None) if rev.returncode == 0 else None


def git_revision() -> str | None:
    return _git("rev-parse", "--short", "HEAD")


def git_describe() -> str | None:
    """``git describe --always --dirty``: the commit, and "-dirty" when the tree has uncommitted edits."""
    return _git("describe", "--always", "--dirty")


# ------------------------------------------------------------------ env options
# Env classes whose ``**kwargs`` go to another class: its keyword defaults are the env's too.
_FORWARDED = {"robomaze.envs.pedestrian_gym:PedestrianGymEnv": "robomaze.envs.pedestrians_v0:PedestrianParallelEnv"}
_NOT_OPTIONS = ("self", "render_mode")


def _resolve(ref: str):
    module, name = ref.split(":")
    return getattr(importlib.import_module(module), name)


def _jsonable(v):
    try:
        json.dumps(v)
        return v
    except TypeError:
        return repr(v)


def _signature_defaults(ref: str) -> dict:
    params = inspect.signature(_resolve(ref).__init__).parameters.values()
    out = {}
    for p in params:
        if p.name in _NOT_OPTIONS or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        out[p.name] = _jsonable(None if p.default is p.empty else p.default)
    if any(p.kind is p.VAR_KEYWORD for p in params) and ref in _FORWARDED:
        out = {**_signature_defaults(_FORWARDED[ref]), **out}
    return out


def env_defaults(env_id: str) -> dict:
    """The options ``gym.make(env_id)`` builds the env with: the class signature's
    defaults overlaid with the registry's kwargs (e.g. the corridor's scenario)."""
    spec = gym.spec(env_id)
    ref = spec.entry_point if isinstance(spec.entry_point, str) else \
        f"{spec.entry_point.__module__}:{spec.entry_point.__qualname__}"
    out = _signature_defaults(ref)
    out.update({k: _jsonable(v) for k, v in (spec.kwargs or {}).items()})
    if spec.max_episode_steps is not None:
        out["max_episode_steps"] = spec.max_episode_steps
    return out


def env_options(env_id: str, set_options: dict | None = None) -> tuple[dict, dict]:
    """(options in force, the ones differing from the env id's defaults)."""
    base = env_defaults(env_id)
    set_options = {k: _jsonable(v) for k, v in (set_options or {}).items()}
    force = {**base, **set_options}
    return force, {k: v for k, v in set_options.items() if k not in base or base[k] != v}


# Runner hyperparameters that go straight to the env's constructor at evaluation
# (the crowd runners' evaluation crowd size). Only these: a name shared by chance
# (the maze runners' ``unsolvable`` is a count of mazes) is not an option.
_HP_AS_OPTION = ("n_agents",)
_CAPS = ("max_episode_steps", "max_steps", "max_cycles")


def _options_set(env_id: str, hyperparameters: dict, out: dict) -> dict:
    """Env options a run sets: the runner's ``env_options``, else its ``env_kwargs`` and
    the hyperparameters of `_HP_AS_OPTION` the env's constructor takes."""
    if isinstance(out.get("env_options"), dict):
        return dict(out["env_options"])
    base = env_defaults(env_id)
    set_ = {k: hyperparameters[k] for k in _HP_AS_OPTION if k in hyperparameters and k in base}
    set_.update(hyperparameters.get("env_kwargs") or {})
    return set_


# ------------------------------------------------------------------ evaluation set-up
def derive_eval_setup(metrics: dict) -> tuple[dict | None, int | None]:
    """(eval_setup, truncated) from the metric keys each family's evaluation reports;
    (None, None) where they say nothing. Swingy: ``eval_games_g*``,
    ``eval_truncated``; maze: ``solvable_n``, ``solved_n``, ``unsolvable_n``,
    ``false_refusals``; crowd: ``episodes``, ``n_agents``, ``censored`` or ``crossing_success``."""
    if any(k.startswith("eval_games_g") for k in metrics):
        games = {k[len("eval_games_"):]: metrics[k] for k in sorted(metrics) if k.startswith("eval_games_g")}
        return {"games": games}, metrics.get("eval_truncated")
    if "solvable_n" in metrics and "unsolvable_n" in metrics:
        setup = {"mazes": metrics["solvable_n"], "unsolvable_mazes": metrics["unsolvable_n"]}
        # A solvable maze neither solved nor refused ran to the episode's tilt cap.
        trunc = metrics["solvable_n"] - metrics.get("solved_n", 0) - metrics.get("false_refusals", 0)
        return setup, int(trunc)
    if "episodes" in metrics and "n_agents" in metrics:
        setup = {"episodes": metrics["episodes"], "agents": metrics["n_agents"]}
        # An episode in which not everyone arrived ran to the decision cap (censored times):
        # ``censored`` is that fraction where the runner reports it, else 1 - crossing_success.
        frac = metrics.get("censored")
        if frac is None and metrics.get("crossing_success") is not None:
            frac = 1.0 - metrics["crossing_success"]
        trunc = None if frac is None else int(round(metrics["episodes"] * frac))
        return setup, trunc
    return None, None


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
    wall = round(time.perf_counter() - t0, 3)
    metrics = out["metrics"]
    derived_setup, derived_trunc = derive_eval_setup(metrics)
    setup = out.get("eval_setup", derived_setup)
    truncated = out.get("truncated", derived_trunc)
    force, non_default = env_options(env_id, _options_set(env_id, hyperparameters, out))
    if isinstance(setup, dict) and not any("cap" in k for k in setup):
        # The episode caps in force, where the env states one (None = the env's own default).
        caps = {k: force[k] for k in _CAPS if force.get(k) is not None}
        if caps:
            setup = {**setup, "caps": caps}
    train = metrics.get("train_s")
    return {
        "env": env_id,
        "agent": agent,
        "seed": int(seed),
        "oracle": entry.is_oracle(env_id),
        "budget": out.get("budget", budget),
        "budget_unit": out.get("budget_unit", ""),
        "hyperparameters": hyperparameters,
        "metrics": metrics,
        # The train/test split of learners across mazes (robomaze.maze.split), None elsewhere.
        "split": out.get("split"),
        "eval_setup": setup,
        "truncated": None if truncated is None else int(truncated),
        "env_options": force,
        "non_default_options": non_default,
        "train_wall_s": None if train is None else float(train),
        "wall_time_s": wall,
        "started_at": started,
        "versions": versions(),
        "git_rev": git_revision(),
        "git_describe": git_describe(),
    }
