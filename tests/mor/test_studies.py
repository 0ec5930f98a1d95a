"""Studies over the reduced FE tire: the ``[reduction]`` table, training once, DOE from the CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from tiremodels.cli import main
from tiremodels.mor.training import TrainingSpec, ensure_reduction, parse_training
from tiremodels.study import StudyError, StudySpec, bundled_studies, load_study, run_study

#: A small DOE over the reduced coarse FE tire: 4 runs of an L4 over a cleat, reduction trained
#: on 6 configurations.
SMALL_DOE = """
[study]
name = "small_mem"
fidelity = "fe-mem"
array = "L4"
sn = "larger"
sensitivity = "means"

[model]
mesh = "coarse"

[reduction]
count = 6
modes = 12
basis_tolerance = 1e-4
sampling_tolerance = 2e-3

[[factors]]
name = "inflation_pressure"
levels = [1.8e5, 2.4e5]

[[factors]]
name = "damping_ratio"
levels = [0.03, 0.06]

[noise]
tire = ["205/55R16"]
road = ["trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"]
load = [4000.0]

[rig]
speed_kph = 40.0
start = 0.8
after = 1.5
sample_rate = 2000.0

[response]
kind = "spectrum"
signals = ["Fz"]
f_min = 30.0
f_max = 200.0
"""


def _study(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_reduction_table_is_parsed_with_clear_errors() -> None:
    spec = parse_training({"count": 8, "basis_tolerance": 1e-3, "road": "flat"}, "s.toml")
    assert spec == TrainingSpec(count=8, basis_tolerance=1e-3, road="flat")
    with pytest.raises(ValueError, match=r"s.toml: reduction.cuont: unknown key; allowed: road"):
        parse_training({"cuont": 8}, "s.toml")
    with pytest.raises(ValueError, match=r"reduction.count = 0 must be an integer >= 1"):
        parse_training({"count": 0}, "s.toml")
    with pytest.raises(ValueError, match=r"reduction.distance = -1.0 must be > 0"):
        parse_training({"distance": -1.0}, "s.toml")
    with pytest.raises(ValueError, match=r"reduction.road = 'bump:1': "):
        parse_training({"road": "bump:1"}, "s.toml")
    with pytest.raises(ValueError, match=r"basis_tolerance = 2.0 must be in \(0, 1\)"):
        parse_training({"basis_tolerance": 2.0}, "s.toml")
    assert parse_training({}, "s.toml").settings().form == "remainder"
    legacy = parse_training({"form": "increment"}, "s.toml").settings()
    assert (legacy.form, legacy.perturbed_mode_count, legacy.tangent_mode_count) == (
        "increment", 12, 0,
    )  # fmt: skip
    with pytest.raises(ValueError, match=r"s.toml: reduction: form = 'linear' must be one of"):
        parse_training({"form": "linear"}, "s.toml")
    with pytest.raises(ValueError, match=r"reduction.form = 2 must be a string"):
        parse_training({"form": 2}, "s.toml")
    plan = TrainingSpec(count=4).plan(
        road="flat", speed_kph=36.0, load=3000.0, start=1.0, distance=2.0, sample_rate=1000.0
    )
    assert (plan.speed, plan.load, plan.start, plan.distance, plan.count) == (
        10.0,
        3000.0,
        1.0,
        2.0,
        4,
    )


def test_a_reduced_study_needs_a_reduction_and_only_it_takes_one(tmp_path: Path) -> None:
    without = re.sub(r"\[reduction\].*?\n\n", "", SMALL_DOE, flags=re.S)
    with pytest.raises(StudyError, match=r"reduction: fidelity 'fe-mem' needs \[model\] reduction"):
        load_study(_study(tmp_path, without))
    rigid = SMALL_DOE.replace('fidelity = "fe-mem"', 'fidelity = "rigid-ring"').replace(
        '[model]\nmesh = "coarse"\n', ""
    )
    with pytest.raises(StudyError, match=r"reduction: is for fidelity 'fe-mem', not 'rigid-ring'"):
        load_study(_study(tmp_path, rigid))
    both = SMALL_DOE.replace('mesh = "coarse"', 'mesh = "coarse"\nreduction = "nowhere.npz"')
    with pytest.raises(StudyError, match=r"give \[model\] reduction = path or \[reduction\]"):
        load_study(_study(tmp_path, both))
    missing = without.replace('mesh = "coarse"', 'mesh = "coarse"\nreduction = "nowhere.npz"')
    with pytest.raises(StudyError, match=r"model.reduction: = 'nowhere.npz': no such file"):
        load_study(_study(tmp_path, missing))
    bad = SMALL_DOE.replace("count = 6", "count = 'six'")
    with pytest.raises(StudyError, match=r"reduction.count = 'six' must be an integer >= 1"):
        load_study(_study(tmp_path, bad))


def test_the_bundled_reduced_studies_parse() -> None:
    studies = bundled_studies()
    assert {"fe_mem_l9", "fe_mem_inflation_pressure"} <= set(studies)
    doe = load_study("fe_mem_l9")
    assert isinstance(doe, StudySpec) and doe.training is not None
    assert doe.design().array_name.startswith("L9") and len(doe.design().runs()) == 18
    comparison = load_study("fe_mem_inflation_pressure")
    assert comparison.fidelity == "fe-mem" and comparison.training is not None
    assert not any(case.options.get("rim") for case in comparison.cases)  # type: ignore[union-attr]


def test_a_doe_over_the_reduced_model_runs_from_the_cli_and_trains_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _study(tmp_path, SMALL_DOE)
    out = tmp_path / "out"
    assert main(["-q", "study", "run", str(spec), "--out", str(out)]) == 0
    assert "4 runs (0 failed)" in capsys.readouterr().out
    trained = sorted((out / "reduction").glob("*/reduction.npz"))
    assert len(trained) == 1 and trained[0].parent.name.startswith("205_55R16-")
    runs = sorted((out / "runs").glob("*.json"))
    assert len(runs) == 4
    records = [json.loads(path.read_text()) for path in runs]
    assert all(record["status"] == "ok" for record in records)
    frequencies = [record["responses"]["Fz_peak_frequency"] for record in records]
    # the vertical mode of the locked-axle tire rings after the cleat (coarse mesh: ~70-80 Hz)
    assert all(50.0 < f < 110.0 for f in frequencies)
    # the higher pressure stiffens the tire: its runs ring higher (rows 3, 4 of the L4)
    by_pressure: dict[float, list[float]] = {}
    design = load_study(spec).design()  # type: ignore[union-attr]
    for record in records:
        row = design.runs()[record["labels"]["run"] - 1]
        by_pressure.setdefault(row.settings["inflation_pressure"], []).append(
            record["responses"]["Fz_peak_frequency"]
        )
    assert min(by_pressure[2.4e5]) > max(by_pressure[1.8e5])
    stamp = trained[0].stat().st_mtime_ns
    result = run_study(spec, out, progress=False)
    assert result.reused == 4
    assert trained[0].stat().st_mtime_ns == stamp  # the reduction is reused, not retrained


def test_ensure_reduction_keys_the_folder_by_what_it_depends_on(tmp_path: Path) -> None:
    from tiremodels.data import tire_file
    from tiremodels.mor import ReductionSettings, SnapshotPlan

    plan = SnapshotPlan(
        road="flat", speed=10.0, load=3000.0, start=0.0, distance=0.1, count=1, modes=6,
        cavity_modes=3, sample_rate=1000.0,
    )  # fmt: skip
    settings = ReductionSettings(perturbed_modes=2, static_loads=(1.0,))
    tire = tire_file("205/55R16")
    first = ensure_reduction(tire, {"mesh": "coarse"}, plan, settings, tmp_path, progress=False)
    assert first.is_file()
    again = ensure_reduction(tire, {"mesh": "coarse"}, plan, settings, tmp_path, progress=False)
    assert again == first
    other = ensure_reduction(
        tire, {"mesh": "coarse", "cavity": False}, plan, settings, tmp_path, progress=False
    )
    assert other != first and other.is_file()


REDUCED_COMPARISON = """
[study]
kind = "comparison"
name = "mem_cleat"
fidelity = "fe-mem"
tire = "205/55R16"

[model]
mesh = "coarse"

[reduction]
count = 6

[rig]
load = 3000.0
speed_kph = 36.0
duration = 0.2
sample_rate = 1000.0
start = 0.5

[[roads]]
name = "cleat"
spec = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"

[[cases]]
name = "2.0 bar"
parameters = { inflation_pressure = 2.0e5 }

[[cases]]
name = "2.0 bar, flexible rim"
parameters = { inflation_pressure = 2.0e5 }
options = { rim = "flexible" }

[response]
signals = ["Fz"]

[[comparisons]]
name = "rim"
title = "Rigid against flexible rim"
cases = ["2.0 bar", "2.0 bar, flexible rim"]
signal = "Fz"
"""


def test_a_reduced_comparison_trains_over_the_cleat_and_refuses_a_mesh_change(
    tmp_path: Path,
) -> None:
    with pytest.raises(StudyError, match=r"cases\[1\].options.rim: changes the mesh"):
        load_study(_study(tmp_path, REDUCED_COMPARISON))
    rigid = REDUCED_COMPARISON.replace('options = { rim = "flexible" }', "")
    spec = load_study(_study(tmp_path, rigid.replace("flexible rim", "again"), "ok.toml"))
    plan = spec.training_plan()  # type: ignore[union-attr]
    # the cleat spans 1.0-1.07 m: the configurations cover it with 0.15 m either side
    assert plan.start == pytest.approx(0.85) and plan.distance == pytest.approx(0.37)
    assert (plan.count, plan.speed, plan.load) == (6, 10.0, 3000.0)
