"""A non-editable install carries the assets and makes every registered id.

Builds the wheel without network (no build isolation, no deps), installs it into
a scratch folder, and imports robomaze from *there* (with the source tree and any
editable install of it kept off the path), then gym.make()s every id.
"""

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

BOOT = r"""
import os, sys, site
target, purelib = sys.argv[1], sys.argv[2]
# Process the site folder's .pth files (compiled packages such as pin rely on
# them), then drop what an editable install of robomaze itself put there.
site.addsitedir(purelib)
sys.meta_path[:] = [f for f in sys.meta_path if "robomaze" not in getattr(f, "__module__", "")
                    and "robomaze" not in type(f).__module__]
src = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[3])))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != src]
sys.path.insert(0, target)
import robomaze, gymnasium as gym
from robomaze.registry import ENVS
assert robomaze.__file__.startswith(target), robomaze.__file__
from importlib.resources import files
layouts = [p.name for p in files("robomaze").joinpath("assets", "layouts").iterdir()]
assert layouts, "no layouts shipped"
for e in ENVS:
    env = gym.make(e.id)
    env.reset(seed=0)
    env.close()
print("OK", len(ENVS), robomaze.__file__)
"""


@pytest.mark.slow
def test_wheel_installs_and_makes_every_env(tmp_path):
    pytest.importorskip("wheel")
    wheel_dir, target = tmp_path / "wheel", tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheel_dir), str(ROOT)], check=True, cwd=tmp_path)
    (whl,) = wheel_dir.glob("robomaze-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    assert any(n.startswith("robomaze/assets/layouts/") for n in names)
    assert not any(n.startswith("tests/") for n in names)
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target",
                    str(target), str(whl)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-S", "-c", BOOT, str(target), sysconfig.get_paths()["purelib"],
                           str(ROOT / "robomaze" / "__init__.py")],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("OK")
