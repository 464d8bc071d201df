"""A leaderboard row's code fingerprint covers what its run executes, and only its family."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import robomaze
from robomaze.bench.fingerprint import closure, task_fingerprint

ROOT = Path(robomaze.__file__).parent

_RUN_AND_LIST = """
import json, sys
from robomaze.bench.run import run_one
run_one("robomaze/TiltMaze-v0", "random", 0, None, eval_mazes=1, unsolvable=1)
files = sorted(m.__file__ for name, m in list(sys.modules.items())
               if (name == "robomaze" or name.startswith("robomaze.")) and getattr(m, "__file__", None))
print(json.dumps(files))
"""


def test_static_closure_holds_every_module_a_run_imports():
    import gymnasium as gym

    from robomaze.agents.catalog import get_agent

    out = subprocess.run([sys.executable, "-c", _RUN_AND_LIST], capture_output=True, text=True, check=True,
                         env=dict(os.environ, MUJOCO_GL="egl"))
    imported = {Path(f).resolve() for f in json.loads(out.stdout.strip().splitlines()[-1])}
    entry = get_agent("random", "robomaze/TiltMaze-v0")
    roots = ["robomaze.bench.run",
             gym.spec("robomaze/TiltMaze-v0").entry_point.split(":")[0], entry.runner.split(":")[0],
             entry.policy.split(":")[0]]
    static = {p.resolve() for p in closure(roots)}
    assert imported - static == set()
    # ... and the closure is narrower than the package: another family's world is not in it.
    # (parts below the package, so a checkout in a folder named "gridnav" still passes)
    package = ROOT.resolve()
    assert not any({"gridnav", "crowd"} & set(p.relative_to(package).parts) for p in static)


def _fingerprints(pkg_parent: Path) -> dict:
    code = ("import json; from robomaze.bench.fingerprint import task_fingerprint as f; "
            "print(json.dumps({'swingy': f('robomaze/SwingyMonkey-v0', 'tabular'), "
            "'gridnav': f('robomaze/GridNav-v0', 'astar')}))")
    env = dict(os.environ, PYTHONPATH=str(pkg_parent), MUJOCO_GL="egl")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env,
                         cwd=str(pkg_parent))
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_change_in_one_family_leaves_the_other_familys_rows_valid(tmp_path):
    shutil.copytree(ROOT, tmp_path / "robomaze", ignore=shutil.ignore_patterns("__pycache__"))
    before = _fingerprints(tmp_path)
    assert before == {"swingy": task_fingerprint("robomaze/SwingyMonkey-v0", "tabular"),
                      "gridnav": task_fingerprint("robomaze/GridNav-v0", "astar")}
    world = next((tmp_path / "robomaze" / "gridnav").glob("*.py"))
    world.write_text(world.read_text() + "\n# an edit\n")
    after = _fingerprints(tmp_path)
    assert after["swingy"] == before["swingy"]
    assert after["gridnav"] != before["gridnav"]


def test_the_task_entry_not_the_whole_catalog_enters_the_fingerprint(tmp_path):
    shutil.copytree(ROOT, tmp_path / "robomaze", ignore=shutil.ignore_patterns("__pycache__"))
    before = _fingerprints(tmp_path)
    catalog = tmp_path / "robomaze" / "agents" / "catalog.py"
    catalog.write_text(catalog.read_text() + "\n# another family's agent would be added here\n")
    assert _fingerprints(tmp_path) == before
