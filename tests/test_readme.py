"""The README's set-up commands stay true: CI runs exactly the test command."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _blocks():
    return re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def test_ci_runs_the_readme_test_command():
    blocks = _blocks()
    assert len(blocks) >= 2
    main, tests = blocks[0].strip(), blocks[1].strip()
    assert main.startswith("pip install . && ") and "robomaze solve" in main
    assert "pytest" in tests
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert tests in ci, "the README's test command is not a line of .ci/run"


def test_readme_links_exist():
    text = (ROOT / "README.md").read_text()
    for link in re.findall(r"\]\(((?:envs|robomaze)/[^)#]+)\)", text):
        assert (ROOT / link).exists(), link
