"""DESIGN.md's one-way import rule: worlds know nothing of Gymnasium, envs, agents or bench."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "robomaze"
WORLDS = ["maze", "robot", "vision", "crowd", "swingy", "gridnav", "explore"]
FORBIDDEN = ("gymnasium", "pettingzoo", "stable_baselines3", "robomaze.envs", "robomaze.agents", "robomaze.bench")
LAYERS = {"envs": ("robomaze.agents", "robomaze.bench"), "agents": ("robomaze.bench",)}


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module


def _violations(package: str, forbidden) -> list[str]:
    out = []
    for f in sorted((PKG / package).rglob("*.py")):
        for line, mod in _imports(f):
            if any(mod == bad or mod.startswith(bad + ".") for bad in forbidden):
                out.append(f"{f.relative_to(PKG.parent)}:{line} imports {mod}")
    return out


@pytest.mark.parametrize("world", [w for w in WORLDS if (PKG / w).is_dir()])
def test_worlds_import_nothing_above_them(world):
    assert _violations(world, FORBIDDEN) == []


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_layers_import_only_downward(layer):
    assert _violations(layer, LAYERS[layer]) == []
