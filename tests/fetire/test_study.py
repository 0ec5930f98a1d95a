"""The FE paper study ``fe_inflation_pressure``: it parses; a cut-down copy runs from the CLI."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tiremodels.cli import main
from tiremodels.comparison import ComparisonSpec
from tiremodels.study import bundled_studies, load_study


def _bundled() -> Path:
    return bundled_studies()["fe_inflation_pressure"]


def test_the_paper_study_is_bundled_with_its_cases_and_comparisons() -> None:
    spec = load_study(_bundled())
    assert isinstance(spec, ComparisonSpec)
    assert spec.fidelity == "fe"
    assert [case.name for case in spec.cases] == [
        "2.0 bar", "2.5 bar", "2.0 bar, linearised", "2.0 bar, flexible rim",
    ]  # fmt: skip
    assert spec.rig.load == 4000.0 and spec.rig.speed_kph == 80.0 and spec.rig.duration == 1.0
    assert {road.name for road in spec.roads} | {n for n, _ in spec.skipped_roads} == {
        "texture",
        "belgian_block",
    }
    assert spec.model_options["mesh"] == "medium"


def test_an_optional_road_whose_file_is_missing_is_skipped(tmp_path: Path) -> None:
    text = _bundled().read_text(encoding="utf-8")
    text = text.replace("crg:../shared/data/crg/belgian_block.crg", "crg:no/such/file.crg")
    study = tmp_path / "study.toml"
    study.write_text(text, encoding="utf-8")
    spec = load_study(study)
    assert isinstance(spec, ComparisonSpec)
    assert [road.name for road in spec.roads] == ["texture"]
    assert spec.skipped_roads[0][0] == "belgian_block"


def test_a_cut_down_copy_runs_from_the_cli_and_writes_the_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = _bundled().read_text(encoding="utf-8")
    text = text.replace('mesh = "medium"', 'mesh = "coarse"').replace(
        "lead_in = 0.05", "lead_in = 0.01"
    )
    text = re.sub(r"duration = 1\.0 ", "duration = 0.03 ", text)
    text = re.sub(r"segment = 0\.25 ", "segment = 0.015 ", text)
    text = text.replace("crg:../shared/data/crg/belgian_block.crg", "crg:no/such/file.crg")
    # keep the two pressures only: the other cases cost the same and test nothing new here
    head, _, _ = text.partition('[[cases]]\nname = "2.0 bar, linearised"')
    _, _, tail = text.partition("[response]")
    tail = tail.split('[[comparisons]]\nname = "pressure_fx"')[0]
    study = tmp_path / "fe_quick.toml"
    study.write_text(head + "[response]" + tail, encoding="utf-8")
    out = tmp_path / "report"
    assert main(["study", "run", str(study), "--out", str(out)]) == 0
    assert (out / "report.html").is_file()
    assert any((out / "figures").glob("*.png"))
    assert "2 runs (0 failed)" in capsys.readouterr().out
