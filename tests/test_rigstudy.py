"""Rig studies: named rigs on named models, result tables, published numbers, a resumable run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from tiremodels.cli import main
from tiremodels.rigstudy import RigStudySpec, _metric
from tiremodels.study import StudyError, load_study, run_study

SMALL = """
[study]
kind = "rigs"
name = "npt_static"
title = "NPT static rigs"

[[models]]
name = "NPT"
fidelity = "npt"
options = { mesh = "coarse" }

[[rigs]]
name = "curve"
rig = "StaticLoad"
deflections = [0.01, 0.02]

[[rigs]]
name = "press"
rig = "StaticLoad"
loads = [3500.0]

[[rigs]]
name = "modes"
rig = "Modal"
max_frequency = 100.0

[[published]]
quantity = "force at 20 mm"
model = "NPT"
rig = "curve"
column = "Fz"
at = { deflection = 0.02 }
value = 3563.5
uncertainty = 167.0
unit = "N"
source = "seeds/002 section 3.2"

[[published]]
quantity = "contact area at 3500 N"
model = "NPT"
rig = "press"
column = "contact_area"
scale = 1e6
value = 5495.26
unit = "mm^2"

[markers]
model = "NPT"
rig = "press"
spoke = 2
paper_dY = [20.35, 20.97, 20.35, 15.15, 13.91]
paper_dX = [0.0, -2.72, -3.816, 2.59, 3.56]
"""


def test_the_bundled_npt_study_parses_with_every_published_number() -> None:
    spec = load_study("npt_footprint_and_rolling")
    assert isinstance(spec, RigStudySpec)
    assert spec.run_count == 7
    quantities = " ".join(item.quantity for item in spec.published)
    for word in ("force", "contact area", "rolling radius", "spin", "linear", "braking", "Fz"):
        assert word in quantities


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ('rig = "Modal"', 'rig = "Shaker"', "rigs[2].rig"),
        ('fidelity = "npt"', 'fidelity = "ftire"', "models[0].fidelity"),
        ("max_frequency = 100.0", "max_frequency = -1.0", "rigs[2]"),
        ('column = "contact_area"', 'metric = "grip"', "metric"),
        ('rig = "press"\nspoke', 'rig = "nowhere"\nspoke', "markers"),
    ],
)
def test_bad_rig_studies_name_the_key(tmp_path: Path, old: str, new: str, key: str) -> None:
    file = tmp_path / "bad.toml"
    file.write_text(SMALL.replace(old, new, 1))
    with pytest.raises(StudyError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_study(file)


def test_a_rig_study_runs_reports_published_numbers_and_resumes(tmp_path: Path) -> None:
    file = tmp_path / "small.toml"
    file.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["-q", "study", "run", str(file), "--out", str(out)]) == 0
    result = run_study(file, out, progress=False)
    assert result.reused == 3
    status = dict(zip(result.runs["rig"], result.runs["status"], strict=True))
    assert status == {"curve": "ok", "press": "ok", "modes": "failed"}  # the NPT has no Modal
    assert "UnsupportedRigError" in result.runs.set_index("rig").loc["modes", "error"]
    published = result.published.set_index("quantity")
    assert published.loc["force at 20 mm", "ours"].endswith(" N")
    assert "within +-167" in published.loc["force at 20 mm", "difference"]
    assert "%" in published.loc["contact area at 3500 N", "difference"]
    page = (out / "report.html").read_text()
    for text in ("Against the published numbers", "Spoke markers", "StaticLoad", "<img"):
        assert text in page
    markers = pd.read_csv(out / "tables" / "markers.csv")
    assert list(markers["paper dY"]) == [20.35, 20.97, 20.35, 15.15, 13.91]
    # a run whose tables were removed is run again, the others are kept
    press = next((out / "results").glob("NPT-press-*"))
    shutil.rmtree(press)
    third = run_study(file, out, progress=False)
    assert third.reused == 2 and (press / "curve.csv").is_file()


def test_slip_metrics_read_a_sweep() -> None:
    sweep = pd.DataFrame(
        {
            "slip_ratio": [-0.2, -0.05, -0.01, 0.0, 0.01, 0.05, 0.2],
            "Fx": [-2000.0, -1500.0, -300.0, 0.0, 300.0, 1400.0, 1800.0],
            "Fz": [3900.0, 3800.0, 3600.0, 3500.0, 3600.0, 3700.0, 3800.0],
            "deflection": [0.02] * 7,
        }
    )
    static = pd.DataFrame({"deflection": [0.01, 0.03], "Fz": [3000.0, 4200.0]})
    linear, _ = _metric("linear_limit", sweep, None, 1.0)
    assert linear == "driving 5 % / braking 5 %"  # 300/0.01 * 0.05 = 1500: within 10 %
    asymmetry, _ = _metric("asymmetry", sweep, None, 1.0)
    assert asymmetry == pytest.approx(0.9)
    lower, _ = _metric("Fz_free_vs_static", sweep, static, 1.0)
    assert lower == pytest.approx(3500.0 - 3600.0)
    rise, _ = _metric("Fz_rise", sweep, None, 1.0)
    assert rise == "+400 N braking / +300 N driving"


def test_the_bundled_cross_fidelity_study_runs_every_rig_on_the_pneumatic_models() -> None:
    spec = load_study("cross_fidelity")
    assert isinstance(spec, RigStudySpec)
    runs = {(task.labels["model"], task.labels["rig"]) for task in spec.tasks()}
    pneumatic = {m.name for m in spec.models if m.fidelity != "npt"}
    assert {"rigid ring", "FE", "reduced FE"} == pneumatic
    for model in pneumatic:
        assert {rig for m, rig in runs if m == model} == {rig.name for rig in spec.rigs}
    assert {rig for m, rig in runs if m == "X-Tweel UTV (NPT)"} == {"static"}
    reduced = next(m for m in spec.models if m.fidelity == "fe-mem")
    assert reduced.reduction is not None and reduced.reduction.speed_kph == 30.0


TWO_MODELS = """
[study]
kind = "rigs"
name = "two"
[[models]]
name = "thin spokes"
fidelity = "npt"
parameters = { spoke_thickness = 1.5e-3 }
[[models]]
name = "thick spokes"
fidelity = "npt"
parameters = { spoke_thickness = 1.9e-3 }
[[rigs]]
name = "press"
rig = "StaticLoad"
deflections = [0.01, 0.02]
"""


def test_two_models_share_one_figure_per_rig_and_a_summary(tmp_path: Path) -> None:
    file = tmp_path / "two.toml"
    file.write_text(TWO_MODELS)
    result = run_study(file, tmp_path / "out", progress=False)
    assert (tmp_path / "out" / "figures" / "press.png").is_file()
    summary = pd.read_csv(tmp_path / "out" / "tables" / "summary.csv").set_index("rig: metric")
    stiffness = summary.loc["press: radial_stiffness"].astype(float)
    assert stiffness["thick spokes"] > stiffness["thin spokes"]
    assert result.reused == 0 and len(result.runs) == 2
