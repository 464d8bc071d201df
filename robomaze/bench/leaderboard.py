"""The leaderboard: every agent on every env over seeds, resumable, local or on Ray.

Each (env, agent, seed) run is one `robomaze.bench.run.run_one` row, appended to
``DIR/results.jsonl`` as one line written with a single ``write`` on an
``O_APPEND`` descriptor and fsynced, by the parent process only: a killed run
loses at most the runs in flight. A rerun skips every run whose key (env,
agent, seed, preset and a hash of its budget and hyperparameters) is already
in the file. Every row also carries a fingerprint of the code that made it
(`code_fingerprint`): rows of other code are never silently reused; a rerun
over them stops and says so, and ``fresh=True`` (``--fresh``) moves the old
file aside and starts again.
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

    @property
    def config_hash(self) -> str:
        blob = json.dumps({"budget": self.budget, "hp": self.hyperparameters}, sort_keys=True)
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


def load_agent_configs() -> dict[tuple[str, str], dict]:
    """{(agent, env): {preset: {budget?, **hyperparameters}}} from every agent-family file."""
    out: dict[tuple[str, str], dict] = {}
    for entry in sorted(presets_dir().iterdir(), key=lambda p: p.name):
        if not entry.name.endswith(".toml") or entry.name in ("presets.toml", "fidelity.toml"):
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


def build_matrix(preset: str, *, envs: str = "*", agents: str = "*", seeds: int | None = None
                 ) -> tuple[list[Task], list[str]]:
    """Tasks of the preset, plus notes on (env, agent) pairs that are skipped and why."""
    import robomaze  # noqa: F401  (registers the envs)
    from robomaze.agents.catalog import AGENTS
    from robomaze.registry import ENVS

    presets = load_presets()["presets"]
    if preset not in presets:
        raise ValueError(f"unknown preset {preset!r}: expected one of {sorted(presets)}")
    n_seeds = presets[preset]["seeds"] if seeds is None else int(seeds)
    if n_seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {n_seeds}")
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
            missing = _missing_extra(a.extra)
            if missing:
                skipped.append(f"{a.name} on {e.id}: needs the '{a.extra}' extra ({missing} is not installed: "
                               f"pip install 'robomaze[{a.extra}]')")
                continue
            cfg = configs.get((a.name, e.id))
            if cfg is None or preset not in cfg:
                skipped.append(f"{a.name} on {e.id}: no '{preset}' entry in the presets files")
                continue
            hp = dict(cfg[preset])
            budget = hp.pop("budget", None)
            for seed in range(n_seeds):
                tasks.append(Task(e.id, a.name, seed, preset, budget, hp))
    if not tasks:
        raise ValueError(f"no runs match --envs {envs!r} and --agents {agents!r} in preset {preset!r}")
    return tasks, skipped


_EXTRA_MODULES = {"deep": ("torch", "stable_baselines3"), "multiagent": ("pettingzoo",), "ray": ("ray",)}


def _missing_extra(extra: str | None) -> str | None:
    """The first module of a pip extra that cannot be imported here, or None."""
    import importlib.util

    for mod in _EXTRA_MODULES.get(extra or "", ()):
        if importlib.util.find_spec(mod) is None:
            return mod
    return None


# ------------------------------------------------------------------ results
def code_fingerprint() -> str:
    """A hash of the package's Python sources and preset files: which code made a row."""
    from pathlib import Path

    import robomaze

    root = Path(robomaze.__file__).parent
    h = hashlib.sha1()
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts:
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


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
    row.update(preset=task.preset, key=task.key)
    return row


# ------------------------------------------------------------------ running
class StaleResultsError(ValueError):
    """The results file holds rows of these tasks made by other code."""


def run_matrix(tasks: list[Task], out_dir: str, *, backend: str = "local", workers: int | None = None,
               ray_address: str | None = None, progress: bool = True, fresh: bool = False) -> dict:
    """Run every task not yet in ``out_dir/results.jsonl``; returns counts.

    Raises `StaleResultsError` when rows of these tasks were made by other code
    (see the module docstring) unless ``fresh``, which first renames the file to
    ``results.<time>.stale.jsonl``."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "results.jsonl")
    code = code_fingerprint()
    if fresh and os.path.exists(path):
        aside = os.path.join(out_dir, f"results.{time.strftime('%Y%m%d-%H%M%S')}.stale.jsonl")
        os.replace(path, aside)
        print(f"moved the old results to {aside}", file=sys.stderr)
    rows, problems = read_results(path)
    for p in problems:
        print(f"warning: {p}", file=sys.stderr)
    keys = {t.key for t in tasks}
    stale = [r for r in rows if r.get("key") in keys and r.get("code") != code]
    if stale:
        made = sorted({str(r.get("code")) for r in stale})
        raise StaleResultsError(
            f"{path} holds {len(stale)} rows of these runs made by other code (code {', '.join(made)}; "
            f"this code is {code}): rerun with --fresh to move that file aside and run everything again")
    done = {r.get("key") for r in rows}
    todo = [t for t in tasks if t.key not in done]
    counts = {"total": len(tasks), "skipped_done": len(tasks) - len(todo), "ran": 0, "failed": 0}
    if not todo:
        return counts
    if backend == "local":
        results = _run_local(todo, workers)
    elif backend == "ray":
        results = _run_ray(todo, ray_address, workers)
    else:
        raise ValueError(f"unknown backend {backend!r}: expected 'local' or 'ray'")
    with _Progress(len(tasks), counts["skipped_done"], enabled=progress) as bar:
        for task, row, error in results(bar):
            if error is not None:
                counts["failed"] += 1
                bar.log(f"[red]FAILED[/red] {task.env} {task.agent} seed {task.seed}: {error}")
                continue
            row["code"] = code
            append_row(path, row)
            counts["ran"] += 1
            bar.advance()
    if counts["failed"]:
        raise RuntimeError(f"{counts['failed']} of {len(todo)} runs failed (see messages above); "
                           f"the {counts['ran']} that finished are saved in {path} — rerun to retry the rest")
    return counts


def _run_local(todo: list[Task], workers: int | None):
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    n = max(1, min(workers or os.cpu_count() or 1, len(todo)))

    def results(bar):
        # spawn: MuJoCo's GL context and torch's threads do not survive fork() well.
        with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn")) as pool:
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


def _run_ray(todo: list[Task], address: str | None, workers: int | None):
    try:
        import ray
    except ImportError as exc:
        raise ValueError("the ray backend needs the 'ray' extra: pip install 'robomaze[ray]'") from exc

    def results(bar):
        started_here = not ray.is_initialized()
        if started_here:
            kw = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
            if address:
                ray.init(address=address, **kw)
            else:
                ray.init(num_cpus=workers or os.cpu_count(), **kw)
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
