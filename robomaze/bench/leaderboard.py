"""The leaderboard: every agent on every env over seeds, resumable, local or on Ray.

Each (env, agent, seed) run is one `robomaze.bench.run.run_one` row, appended to
``DIR/results.jsonl`` as one line written with a single ``write`` on an
``O_APPEND`` descriptor and fsynced, by the parent process only: a killed run
loses at most the runs in flight. A rerun skips every run whose key (env,
agent, seed, preset and a hash of its budget and hyperparameters) is already
in the file. Every row also carries a fingerprint of the code that made it
(`robomaze.bench.fingerprint.task_fingerprint`: the sources that its env and
agent can import, so that one family's changes leave the other families' rows
valid): rows of other code are never silently reused; a rerun over them stops
and says so, and ``fresh=True`` (``--fresh``) moves the old file aside and
starts again.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass, field
from importlib.resources import files

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_PACKAGED_PRESETS = files("robomaze.bench").joinpath("presets")


def presets_dir():
    """The presets folder: ROBOMAZE_PRESETS_DIR if set (tests, custom sweeps), else the packaged one."""
    override = os.environ.get("ROBOMAZE_PRESETS_DIR")
    if override:
        from pathlib import Path

        if not os.path.isdir(override):
            raise ValueError(f"ROBOMAZE_PRESETS_DIR={override!r} is not a directory")
        return Path(override)
    return _PACKAGED_PRESETS


@dataclass(frozen=True)
class Task:
    env: str
    agent: str
    seed: int
    preset: str
    budget: int | None
    hyperparameters: dict = field(default_factory=dict)
    label: str = ""  # tells apart two configurations of one agent on one env (e.g. two budgets)

    @property
    def config_hash(self) -> str:
        cfg = {"budget": self.budget, "hp": self.hyperparameters}
        if self.label:  # unlabelled keys stay what they were before labels existed
            cfg["label"] = self.label
        blob = json.dumps(cfg, sort_keys=True)
        return hashlib.sha1(blob.encode()).hexdigest()[:10]

    @property
    def key(self) -> str:
        return f"{self.env}|{self.agent}|{self.seed}|{self.preset}|{self.config_hash}"


def _load_toml(name: str) -> dict:
    with presets_dir().joinpath(name).open("rb") as fh:
        try:
            return tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"presets/{name}: {exc}") from exc


def load_presets() -> dict:
    return _load_toml("presets.toml")


_NOT_AGENT_FILES = ("presets.toml", "fidelity.toml", "references.toml")


def load_references() -> dict:
    """Per-env normalisation anchors (references.toml); {} when the file is absent."""
    if not presets_dir().joinpath("references.toml").is_file():
        return {}
    return _load_toml("references.toml")


def load_agent_configs() -> dict[tuple[str, str], dict]:
    """{(agent, env): {preset: {budget?, **hyperparameters}}} from every agent-family file."""
    out: dict[tuple[str, str], dict] = {}
    for entry in sorted(presets_dir().iterdir(), key=lambda p: p.name):
        if not entry.name.endswith(".toml") or entry.name in _NOT_AGENT_FILES:
            continue
        data = _load_toml(entry.name)
        for agent, envs in data.items():
            if not isinstance(envs, dict):
                raise ValueError(f"presets/{entry.name}: [{agent}] must be a table keyed by env id")
            for env_id, presets in envs.items():
                if (agent, env_id) in out:
                    raise ValueError(f"presets/{entry.name}: {agent} on {env_id} is configured twice")
                out[(agent, env_id)] = dict(presets, _file=entry.name)
    return out


def page_presets(preset: str) -> list[str]:
    """The presets whose rows share ``preset``'s pages: itself, the presets that
    declare ``merge_into = preset`` and the one it merges into (``long`` -> ``full``)."""
    presets = load_presets()["presets"]
    if preset not in presets:
        raise ValueError(f"unknown preset {preset!r}: expected one of {sorted(presets)}")
    home = presets[preset].get("merge_into", preset)
    if home not in presets:
        raise ValueError(f"presets.toml: [presets.{preset}] merges into {home!r}, which is not a preset")
    return [home] + sorted(p for p, spec in presets.items() if spec.get("merge_into") == home and p != home)


def _configs(file: str, agent: str, env_id: str, preset: str, value) -> list[dict]:
    """A preset entry is one table, or an array of tables (one row each, told apart by ``label``)."""
    items = value if isinstance(value, list) else [value]
    if not items or not all(isinstance(i, dict) for i in items):
        raise ValueError(f"presets/{file}: {agent} on {env_id}, '{preset}' must be a table or an array of tables")
    labels = [str(i.get("label", "")) for i in items]
    if len(set(labels)) != len(labels):
        raise ValueError(f"presets/{file}: {agent} on {env_id}, '{preset}': several configurations need "
                         f"distinct 'label's, got {labels}")
    return [dict(i) for i in items]


def build_matrix(preset: str, *, envs: str = "*", agents: str = "*", seeds: int | None = None
                 ) -> tuple[list[Task], list[str]]:
    """Tasks of the preset, plus notes on (env, agent) pairs that are skipped and why.

    Raises ValueError for an unknown preset, a pattern matching no env or agent,
    and a budget that does not exceed its algorithm's own warm-up (`check_warmup`)."""
    import robomaze  # noqa: F401  (registers the envs)
    from robomaze.agents.catalog import AGENTS
    from robomaze.registry import ENVS

    presets = load_presets()["presets"]
    if preset not in presets:
        raise ValueError(f"unknown preset {preset!r}: expected one of {sorted(presets)}")
    n_seeds = presets[preset]["seeds"] if seeds is None else int(seeds)
    if n_seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {n_seeds}")
    if not any(fnmatch.fnmatchcase(e.id, envs) for e in ENVS):
        raise ValueError(f"--envs {envs!r} matches no registered env: known are {[e.id for e in ENVS]}")
    if not any(fnmatch.fnmatchcase(a.name, agents) for a in AGENTS):
        raise ValueError(f"--agents {agents!r} matches no agent: known are {sorted({a.name for a in AGENTS})}")
    configs = load_agent_configs()
    known_envs = {e.id for e in ENVS}
    for (agent, env_id), cfg in configs.items():
        if env_id not in known_envs:
            raise ValueError(f"presets/{cfg['_file']}: {agent} is configured for {env_id}, which is not registered")
        if not any(a.name == agent for a in AGENTS):
            raise ValueError(f"presets/{cfg['_file']}: unknown agent {agent!r}")
    tasks, skipped = [], []
    for e in ENVS:
        if not fnmatch.fnmatchcase(e.id, envs):
            continue
        for a in AGENTS:
            if not a.supports(e.id) or not fnmatch.fnmatchcase(a.name, agents):
                continue
            cfg = configs.get((a.name, e.id))
            if cfg is None or preset not in cfg:
                skipped.append(f"{a.name} on {e.id}: no '{preset}' entry in the presets files")
                continue
            items = _configs(cfg["_file"], a.name, e.id, preset, cfg[preset])
            missing = _missing_extra(a.extra)
            if missing:
                skipped.append(f"{a.name} on {e.id}: needs the '{a.extra}' extra ({missing} is not installed: "
                               f"pip install 'robomaze[{a.extra}]')")
                continue
            for item in items:
                hp = dict(item)
                budget = hp.pop("budget", None)
                label = str(hp.pop("label", ""))
                check_warmup(a.name, e.id, budget, hp, where=f"presets/{cfg['_file']}: {a.name} on {e.id} "
                                                               f"('{preset}'{', ' + label if label else ''})")
                for seed in range(n_seeds):
                    tasks.append(Task(e.id, a.name, seed, preset, budget, hp, label))
    if not tasks:
        if not any(preset in cfg for cfg in configs.values()):
            raise ValueError(f"preset {preset!r} has no entries yet in the presets files")
        raise ValueError(f"no runs match --envs {envs!r} and --agents {agents!r} in preset {preset!r}")
    return tasks, skipped


# ------------------------------------------------------------------ warm-up rule
def _sb3_defaults(algo: str) -> dict:
    import inspect

    import stable_baselines3 as sb3

    params = inspect.signature(getattr(sb3, algo.upper()).__init__).parameters
    return {k: p.default for k, p in params.items() if p.default is not p.empty}


def _in_force(algo: str, env_id: str, hp: dict, keys: tuple[str, ...], where: str) -> dict:
    """The warm-up hyperparameters in force: the preset's, else robomaze.agents.deep's per-env
    defaults, else SB3's. A runner with its own defaults (no deep.HYPERPARAMS row for the env)
    must state them in the preset, so that the check is made on what actually runs."""
    from robomaze.agents.deep import DEFAULT_BUDGET, HYPERPARAMS, default_hyperparams

    own = HYPERPARAMS.get(algo, {}).get(env_id)
    missing = [k for k in keys if k not in hp]
    if own is None and missing:
        raise ValueError(f"{where}: state {missing} in the preset (the runner's defaults are not in "
                         f"robomaze.agents.deep.HYPERPARAMS, so the warm-up cannot be checked)")
    vals = {**_sb3_defaults(algo), **default_hyperparams(algo, env_id), **hp}
    vals["_default_budget"] = DEFAULT_BUDGET[algo]
    return vals


def warmup_steps(agent: str, env_id: str, hp: dict, where: str = "") -> tuple[int, str] | None:
    """(steps, why) an algorithm spends before it has learned anything, or None when it has no
    warm-up: DQN's ``learning_starts`` + one ``train_freq`` (its first gradient step), PPO's two
    rollouts ``2 n_steps n_envs`` (one update is one rollout's worth of learning, no trend)."""
    if agent == "dqn":
        v = _in_force("dqn", env_id, hp, ("learning_starts", "train_freq", "n_envs"), where)
        tf = v["train_freq"][0] if isinstance(v["train_freq"], (list, tuple)) else v["train_freq"]
        steps = int(v["learning_starts"]) + int(tf) * int(v["n_envs"])
        return steps, f"learning_starts {v['learning_starts']} + train_freq {tf} x n_envs {v['n_envs']}"
    if agent == "ppo":
        v = _in_force("ppo", env_id, hp, ("n_steps", "n_envs"), where)
        steps = 2 * int(v["n_steps"]) * int(v["n_envs"])
        return steps, f"two rollouts: 2 x n_steps {v['n_steps']} x n_envs {v['n_envs']}"
    return None


def check_warmup(agent: str, env_id: str, budget, hp: dict, *, where: str) -> None:
    """A budget that does not exceed the algorithm's warm-up is an error, not a row."""
    w = warmup_steps(agent, env_id, hp, where)
    if w is None:
        return
    steps, why = w
    if budget is None:
        from robomaze.agents.deep import DEFAULT_BUDGET

        budget = DEFAULT_BUDGET[agent]
    if int(budget) <= steps:
        raise ValueError(f"{where}: budget {budget} does not exceed the warm-up of {steps} steps ({why}): "
                         f"the run would not learn; raise the budget or shorten the warm-up")


_EXTRA_MODULES = {"deep": ("torch", "stable_baselines3"), "multiagent": ("pettingzoo",), "ray": ("ray",)}


def _missing_extra(extra: str | None) -> str | None:
    """The first module of a pip extra that cannot be imported here, or None."""
    import importlib.util

    for mod in _EXTRA_MODULES.get(extra or "", ()):
        if importlib.util.find_spec(mod) is None:
            return mod
    return None


# ------------------------------------------------------------------ results
def read_results(path: str) -> tuple[list[dict], list[str]]:
    """Rows of a results file, and a note for every line that could not be read."""
    rows, problems = [], []
    if not os.path.exists(path):
        return rows, problems
    with open(path, encoding="utf-8") as fh:
        for i, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as exc:
                problems.append(f"{path}:{i}: unreadable row ({exc.msg}); it will be rerun")
    return rows, problems


def append_row(path: str, row: dict) -> None:
    data = (json.dumps(row, sort_keys=True) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def execute(task: Task) -> dict:
    """Run one task (in a worker process or a Ray task) and return its row."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from robomaze.bench.run import run_one

    row = run_one(task.env, task.agent, task.seed, task.budget, **task.hyperparameters)
    # The worker's own fingerprint: a Ray node with other code is caught, not mislabelled.
    row.update(preset=task.preset, key=task.key, label=task.label, code=task_code(task))
    return row


def task_code(task: Task) -> str:
    """The fingerprint of the code that ``task``'s run can execute."""
    from robomaze.bench.fingerprint import task_fingerprint

    return task_fingerprint(task.env, task.agent)


# ------------------------------------------------------------------ time estimate
def estimate(tasks: list[Task], timing_rows: list[dict], workers: int = 1) -> dict:
    """Predicted wall time of ``tasks`` from rows measured before (any results file).

    A task takes the mean ``wall_time_s`` of rows of the same env, agent and
    configuration; failing that, of the same budget with other options; failing
    that, of the same env, agent and other options scaled linearly by budget (a
    rough guide: evaluation does not scale with the budget); tasks with none are
    listed as unknown (rows of other evaluation set-ups say nothing about them). ``workers`` divides the total (an ideal pool)."""
    import numpy as np

    def cfg(r):
        return json.dumps({"b": r.get("budget"), "hp": r.get("hyperparameters", {})}, sort_keys=True)

    exact: dict = {}
    same_budget: dict = {}
    loose: dict = {}
    for r in timing_rows:
        if "wall_time_s" not in r:
            continue
        exact.setdefault((r["env"], r["agent"], cfg(r)), []).append(r["wall_time_s"])
        same_budget.setdefault((r["env"], r["agent"], r.get("budget")), []).append(r["wall_time_s"])
        hp = json.dumps(r.get("hyperparameters", {}), sort_keys=True)
        loose.setdefault((r["env"], r["agent"], hp), []).append((r.get("budget") or 0, r["wall_time_s"]))
    per: dict = {}
    unknown = []
    for t in tasks:
        c = json.dumps({"b": t.budget, "hp": t.hyperparameters}, sort_keys=True)
        if (t.env, t.agent, c) in exact:
            sec, how = float(np.mean(exact[(t.env, t.agent, c)])), "measured"
        elif (t.env, t.agent, t.budget) in same_budget:
            sec, how = float(np.mean(same_budget[(t.env, t.agent, t.budget)])), "same budget, other options"
        elif (t.env, t.agent, json.dumps(t.hyperparameters, sort_keys=True)) in loose:
            pts = loose[(t.env, t.agent, json.dumps(t.hyperparameters, sort_keys=True))]
            b0 = np.mean([b for b, _ in pts])
            sec = float(np.mean([w for _, w in pts]))
            if t.budget and b0:
                sec *= t.budget / b0
            how = "scaled by budget"
        else:
            unknown.append(t)
            continue
        k = (t.env, t.agent, t.label or (f"{t.budget}" if t.budget is not None else ""))
        n, tot, _, longest = per.get(k, (0, 0.0, how, 0.0))
        per[k] = (n + 1, tot + sec, how, max(longest, sec))
    total = sum(v[1] for v in per.values())
    return {"per_pair": per, "total_s": total, "wall_s": total / max(1, workers), "unknown": unknown}


# ------------------------------------------------------------------ running
class StaleResultsError(ValueError):
    """The results file holds rows of these tasks made by other code."""


def run_matrix(tasks: list[Task], out_dir: str, *, backend: str = "local", workers: int | None = None,
               ray_address: str | None = None, progress: bool = True, fresh: bool = False) -> dict:
    """Run every task not yet in ``out_dir/results.jsonl``; returns counts.

    Raises `StaleResultsError` when rows of these tasks were made by other code
    (see the module docstring) unless ``fresh``, which first renames the file to
    ``results.<time>.stale.jsonl``."""
    if backend not in ("local", "ray"):
        raise ValueError(f"unknown backend {backend!r}: expected 'local' or 'ray'")
    if backend == "ray":
        check_ray_address(ray_address)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "results.jsonl")
    codes = {t.key: task_code(t) for t in tasks}
    if fresh and os.path.exists(path):
        aside = os.path.join(out_dir, f"results.{time.strftime('%Y%m%d-%H%M%S')}.stale.jsonl")
        os.replace(path, aside)
        print(f"moved the old results to {aside}", file=sys.stderr)
    rows, problems = read_results(path)
    for p in problems:
        print(f"warning: {p}", file=sys.stderr)
    keys = {t.key for t in tasks}
    stale = [r for r in rows if r.get("key") in keys and r.get("code") != codes[r["key"]]]
    if stale:
        made = sorted({str(r.get("code")) for r in stale})
        now = sorted({codes[r["key"]] for r in stale})
        pairs = sorted({f"{r.get('agent')} on {r.get('env')}" for r in stale})
        raise StaleResultsError(
            f"{path} holds {len(stale)} rows of these runs made by other code ({'; '.join(pairs[:4])}"
            f"{' ...' if len(pairs) > 4 else ''}: code {', '.join(made)}; this code is {', '.join(now)}): "
            f"rerun with --fresh to move that file aside and run everything again")
    done = {r.get("key") for r in rows}
    todo = [t for t in tasks if t.key not in done]
    counts = {"total": len(tasks), "skipped_done": len(tasks) - len(todo), "ran": 0, "failed": 0}
    if not todo:
        return counts
    results = _run_local(todo, workers) if backend == "local" else _run_ray(todo, ray_address, workers)
    with _Progress(len(tasks), counts["skipped_done"], enabled=progress) as bar:
        for task, row, error in results(bar):
            if error is not None:
                counts["failed"] += 1
                bar.log(f"[red]FAILED[/red] {task.env} {task.agent} seed {task.seed}: {error}")
                continue
            if row.get("code") != codes[task.key]:
                counts["failed"] += 1
                bar.log(f"[red]FAILED[/red] {task.env} {task.agent} seed {task.seed}: the worker ran other code "
                        f"({row.get('code')}, this checkout is {codes[task.key]}): install the same robomaze "
                        f"on every node")
                continue
            append_row(path, row)
            counts["ran"] += 1
            bar.advance()
    if counts["failed"]:
        raise RuntimeError(f"{counts['failed']} of {len(todo)} runs failed (see messages above); "
                           f"the {counts['ran']} that finished are saved in {path} — rerun to retry the rest")
    return counts


def _die_with_parent(parent: int) -> None:
    """Pool initializer: a worker whose driver was killed exits instead of finishing a
    run nobody will write (the rerun does it again)."""
    import threading

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="die-with-parent").start()


def _run_local(todo: list[Task], workers: int | None):
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    n = max(1, min(workers or os.cpu_count() or 1, len(todo)))

    def results(bar):
        # spawn: MuJoCo's GL context and torch's threads do not survive fork() well.
        with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"),
                                 initializer=_die_with_parent, initargs=(os.getpid(),)) as pool:
            pending = {pool.submit(execute, t): t for t in todo}
            bar.running(min(n, len(pending)))
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    task = pending.pop(fut)
                    exc = fut.exception()
                    bar.running(min(n, len(pending)))
                    yield task, (None if exc else fut.result()), (None if exc is None else repr(exc))

    return results


def check_ray_address(address: str | None, timeout: float = 5.0) -> None:
    """Fail within ``timeout`` seconds, in one line, when nothing listens at a Ray address
    (``ray.init`` itself can wait minutes). None / "auto" / "local" are left to Ray."""
    import importlib.util
    import socket

    if importlib.util.find_spec("ray") is None:
        raise ValueError("the ray backend needs the 'ray' extra: pip install 'robomaze[ray]'")
    if address in (None, "", "auto", "local"):
        return
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"--ray-address {address!r} is not HOST:PORT (e.g. 10.0.0.1:6379, the head's "
                         f"'ray start --head' address)")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(f"no Ray cluster answers at {address} ({exc.strerror or exc}): start one with "
                         f"'ray start --head --port {port}' on that machine, or check the address") from exc


def _run_ray(todo: list[Task], address: str | None, workers: int | None):
    if address:
        # Ray retries a GCS that does not answer for ~20 s by default; 10 s keeps a dead
        # address under the 30 s the CLI promises (set the variable to wait longer).
        os.environ.setdefault("RAY_gcs_server_port_wait_time_s", "10")
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        kw = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        try:
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(num_cpus=workers or os.cpu_count(), **kw)
        except (ConnectionError, RuntimeError) as exc:
            # Something listens at the address but no Ray GCS answers.
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            where = f"at {address}" if address else "on this machine (a local Ray)"
            raise ValueError(f"no Ray cluster answers {where}: {first}") from exc

    def results(bar):
        try:
            remote = ray.remote(execute)
            refs = {remote.remote(t): t for t in todo}
            while refs:
                bar.running(len(refs))
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    task = refs.pop(ref)
                    try:
                        yield task, ray.get(ref), None
                    except ray.exceptions.RayTaskError as exc:
                        yield task, None, str(exc).splitlines()[-1]
        finally:
            if started_here:
                ray.shutdown()

    return results


class _Progress:
    """Runs done / running / left with elapsed and estimated time (rich)."""

    def __init__(self, total: int, already: int, enabled: bool = True):
        self.total, self.done, self.enabled = total, already, enabled
        self._running = 0
        self._t0 = time.perf_counter()

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
            from rich.progress import TimeRemainingColumn

            self._p = Progress(TextColumn("[bold]leaderboard"), BarColumn(), MofNCompleteColumn(),
                               TextColumn("running {task.fields[running]}, left {task.fields[left]}"),
                               TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
                               transient=False)
            self._p.__enter__()
            self._id = self._p.add_task("runs", total=self.total, completed=self.done, running=0,
                                        left=self.total - self.done)
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self._p.__exit__(*exc)

    def running(self, n: int) -> None:
        self._running = n
        self._update()

    def advance(self) -> None:
        self.done += 1
        self._update()

    def log(self, msg: str) -> None:
        if self.enabled:
            self._p.console.print(msg)
        else:
            print(msg, file=sys.stderr)

    def _update(self):
        if self.enabled:
            self._p.update(self._id, completed=self.done, running=self._running,
                           left=self.total - self.done - self._running)
