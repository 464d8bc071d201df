"""Which code made a leaderboard row: a hash of the sources a run can execute.

A hash of the whole package would call every row stale as soon as any family
changes, so a full board could never be gathered over several sessions while
the other families are still being worked on. A row's fingerprint is instead
the hash of the package sources its run can reach:

* the modules reachable by import from the row-making runner (`bench/run.py`), the agent's runner
  and policy modules and the env's entry-point module. Reachability is read
  statically from every ``import`` statement anywhere in a file (function
  bodies included, so lazy imports count), which over-approximates what runs:
  a change that could not affect the row may still mark it stale, never the
  reverse;
* every package ``__init__.py`` on the way, since importing a module runs them;
* the two lookup tables — the agent catalog and the env registry — as the
  task's own entries (the agent's entry, the env's registered spec), not as
  whole files, so adding another family's agent or env does not touch this
  family's rows.

Preset files are not hashed: a run reads nothing from them but its budget and
hyperparameters, which are in the row's key already (a changed budget is a new
key, so a new run).

Modules referenced only as strings (``"module:function"`` in the tables) are
followed for the task's entries only; the tables' other strings are not code
this run executes.
"""

from __future__ import annotations

import ast
import hashlib
from functools import lru_cache
from pathlib import Path

# Tables: their content enters a fingerprint as the task's entries, not as files.
_TABLES = ("agents/catalog.py", "registry.py")


def _root() -> Path:
    import robomaze

    return Path(robomaze.__file__).parent


def _module_file(root: Path, module: str) -> Path | None:
    """The source file of ``robomaze.x.y`` (module or package), or None."""
    parts = module.split(".")
    if parts[0] != "robomaze":
        return None
    base = root.joinpath(*parts[1:])
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _module_name(root: Path, path: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = ["robomaze", *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(root: Path, path: Path) -> set[str]:
    """Every robomaze module named by an import statement in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    here = _module_name(root, path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            # `from robomaze.x import y` may name a submodule y.
            out.update(f"{mod}.{a.name}" for a in node.names)
    return {m for m in out if m == "robomaze" or m.startswith("robomaze.")}


def closure(modules: list[str]) -> list[Path]:
    """The source files reachable by import from ``modules``, package inits included."""
    root = _root()
    seen: set[Path] = set()
    todo = list(modules)
    while todo:
        mod = todo.pop()
        parts = mod.split(".")
        # Importing a.b.c runs a/__init__, a/b/__init__ first.
        for i in range(1, len(parts) + 1):
            f = _module_file(root, ".".join(parts[:i]))
            if f is None or f in seen:
                continue
            seen.add(f)
            if f.relative_to(root).as_posix() in _TABLES:
                continue
            todo.extend(_imports(root, f))
    return sorted(seen)


@lru_cache(maxsize=None)
def task_fingerprint(env_id: str, agent: str) -> str:
    """The fingerprint of the code that a run of ``agent`` on ``env_id`` can execute."""
    import gymnasium as gym

    import robomaze  # noqa: F401  (registers the envs)
    from robomaze.agents.catalog import get_agent

    entry = get_agent(agent, env_id)
    spec = gym.spec(env_id)
    entry_point = spec.entry_point if isinstance(spec.entry_point, str) else (
        f"{spec.entry_point.__module__}:{spec.entry_point.__qualname__}")
    roots = ["robomaze.bench.run", entry_point.split(":")[0],
             entry.runner.split(":")[0]]
    if entry.policy:
        roots.append(entry.policy.split(":")[0])
    root = _root()
    h = hashlib.sha1()
    for p in closure(roots):
        rel = p.relative_to(root).as_posix()
        h.update(rel.encode())
        if rel not in _TABLES:
            h.update(p.read_bytes())
    h.update(repr(entry).encode())
    h.update(repr((spec.id, entry_point, sorted(spec.kwargs.items()), spec.max_episode_steps)).encode())
    return h.hexdigest()[:12]
