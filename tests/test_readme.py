"""The README stays true: every python block runs; the two commands are the documented ones."""

from __future__ import annotations

import re

import pytest

from .conftest import REPO_ROOT

README = (REPO_ROOT / "README.md").read_text(encoding="utf-8")
PYTHON_BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.DOTALL)
BASH_BLOCKS = re.findall(r"```bash\n(.*?)```", README, flags=re.DOTALL)


def test_readme_has_python_examples() -> None:
    assert PYTHON_BLOCKS


@pytest.mark.parametrize("block", PYTHON_BLOCKS, ids=lambda b: b.splitlines()[0][:40])
def test_readme_python_block_runs(block: str, capsys: pytest.CaptureFixture[str]) -> None:
    exec(compile(block, "README.md", "exec"), {})


def test_readme_has_exactly_the_two_setup_commands() -> None:
    setup = [b.strip() for b in BASH_BLOCKS if "pip install" in b]
    assert len(setup) == 2
    assert setup[0].endswith("tiremodels study run rigid_ring_dynamics_l18 --out report")
    assert setup[1].endswith('pip install ".[test]" && pytest')


def test_ci_runs_the_readme_test_command() -> None:
    ci = (REPO_ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install --quiet ".[test]"' in ci and "python -m pytest" in ci
