"""Every registered env documents every constructor argument, with the real default.

Gymnasium's hand-typed tables drift from the code; here the class docstring is
the env's page, so this test holds it to the signature: each argument of
``__init__`` must appear in the "## Arguments" section as ``name``, and where the
page gives a default in parentheses right after it -- ``name`` (16) -- that
default must equal the signature's.
"""

import ast
import importlib
import inspect
import re

import pytest

import robomaze  # noqa: F401
from robomaze.registry import ENVS

SECTIONS = ("Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End",
            "Arguments", "Version History")


def _cls(entry_point):
    module, name = entry_point.split(":")
    return getattr(importlib.import_module(module), name)


@pytest.mark.parametrize("entry", ENVS, ids=[e.id for e in ENVS])
def test_page_has_gymnasium_sections(entry):
    doc = inspect.getdoc(_cls(entry.entry_point)) or ""
    missing = [s for s in SECTIONS if f"## {s}" not in doc]
    assert not missing, f"{entry.id}: docstring lacks sections {missing}"


@pytest.mark.parametrize("entry", ENVS, ids=[e.id for e in ENVS])
def test_documented_defaults_match_the_signature(entry):
    cls = _cls(entry.entry_point)
    doc = inspect.getdoc(cls) or ""
    args = doc.split("## Arguments", 1)[1].split("\n## ", 1)[0] if "## Arguments" in doc else ""
    params = [p for p in inspect.signature(cls.__init__).parameters.values()
              if p.name != "self" and p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)]
    undocumented = [p.name for p in params if f"``{p.name}``" not in args]
    assert not undocumented, f"{entry.id}: arguments not documented in '## Arguments': {undocumented}"
    for p in params:
        for m in re.finditer(rf"``{re.escape(p.name)}``\s*\(([^()]*)\)", args):
            text = m.group(1).split(",")[0].strip().strip("`")
            try:
                documented = ast.literal_eval(text)
            except (ValueError, SyntaxError):
                continue  # prose such as (metres) or ("a", "b"): not a default
            if isinstance(documented, tuple) and not isinstance(p.default, tuple):
                continue  # a list of choices, not a default
            assert documented == p.default, (f"{entry.id}: ``{p.name}`` documented as ({text}) but the "
                                             f"default is {p.default!r}")
