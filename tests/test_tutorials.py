"""Every tutorial in docs/tutorials runs to the end as a script and writes its figures."""

from __future__ import annotations

import runpy
from pathlib import Path

import matplotlib
import pytest

from .conftest import REPO_ROOT

matplotlib.use("Agg")

import matplotlib.pyplot as plt

TUTORIALS = sorted((REPO_ROOT / "docs" / "tutorials").glob("*.py"))
JUPYTEXT_HEADER = "# ---\n# jupyter:\n#   jupytext:\n#     text_representation:\n"
#: Figures a tutorial must write (tutorials not listed must write at least one PNG).
EXPECTED_FIGURES = {
    "rigid_ring_cleat": {
        f"tutorial_rigid_ring_{name}.png"
        for name in (
            "static", "enveloping", "low_speed", "high_speed", "parameter_change", "solvers",
        )
    },
}  # fmt: skip


def test_there_are_tutorials() -> None:
    assert TUTORIALS


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda path: path.stem)
def test_tutorial_is_a_percent_notebook(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.startswith(JUPYTEXT_HEADER)
    header = text.split("# ---", 2)[1]
    # jupytext needs both to read the file as percent cells rather than as a "light" script
    assert "extension: .py" in header and "format_name: percent" in header
    assert "# %% [markdown]" in text and "\n# %%\n" in text


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda path: path.stem)
def test_tutorial_runs_and_writes_its_figures(
    path: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setenv("TIREMODELS_TUTORIAL_FAST", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.chdir(tmp_path)
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")
    figures = sorted(tmp_path.glob("*.png"))
    assert figures, f"{path.name} wrote no figure"
    names = {figure.name for figure in figures}
    assert EXPECTED_FIGURES.get(path.stem, set()) <= names, sorted(names)
    for figure in figures:
        assert figure.name.startswith("tutorial_"), figure.name
        assert figure.stat().st_size > 10_000, f"{figure.name} looks empty"
    capsys.readouterr()  # the tutorial's printed tables are not checked


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda path: path.stem)
def test_tutorial_opens_as_a_notebook(path: Path) -> None:
    jupytext = pytest.importorskip("jupytext")
    notebook = jupytext.read(path)
    kinds = [cell.cell_type for cell in notebook.cells]
    assert kinds[0] == "markdown" and "code" in kinds
    assert not any(cell.source.startswith("%%") for cell in notebook.cells)
