"""A correlation study against another model (``[reference]``): parsing, the responses against an
independent computation, the reference store and its reuse, failures, the bundled FE study."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from tiremodels.data import resolve_tire
from tiremodels.fetire import FETire
from tiremodels.rigidring import RigidRingTire, SolverOptions
from tiremodels.rigs import RoadRun
from tiremodels.road import parse_road_spec
from tiremodels.signals import correlation
from tiremodels.study import StudyError, StudySpec, load_study, run_study

CLEAT = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"

STUDY = f"""
[study]
name = "small_fe"
title = "A small enveloping study against the FE tire"
fidelity = "rigid-ring"
array = "L4"
sn = "larger"

[[factors]]
name = "ELLIPS_SHIFT"
levels = [0.7, 0.95]

[[factors]]
name = "Q_RA2"
levels = [0.8, 1.1]

[noise]
tire = ["205/60R15"]
road = ["{CLEAT}"]
load = [4000.0]

[rig]
speed_kph = 5.0
start = 0.8
after = 0.1
sample_rate = 200.0

[response]
kind = "correlation"
signal = "contact_normal_force"

[reference]
fidelity = "fe"
options = {{ mesh = "coarse", cavity = false }}
signal = "Fz"
"""


def _write(folder: Path, text: str = STUDY) -> Path:
    path = folder / "study.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('kind = "correlation"', 'kind = "spectrum"'), "response.kind = 'correlation'"),
        (('fidelity = "fe"', 'fidelity = "fea"'), "reference.fidelity: = 'fea' must be one of"),
        (('fidelity = "fe"', 'fidelity = "npt"'), "is not built from a tire file"),
        (('signal = "Fz"', 'signal = "Fy"'), "reference.signal: = 'Fy' must be one of"),
        (('signal = "Fz"', 'signl = "Fz"'), "reference.signl: unknown key"),
        (("cavity = false", "cavity = false, meshes = 1"), "meshes"),
        (('fidelity = "fe"', 'fidelity = "fe-mem"'), "needs options.reduction = path"),
        (('signal = "Fz"', 'signal = "axle_z"'), "reference.signal: = 'axle_z' must be one of"),
    ],
)
def test_a_bad_reference_table_names_the_key(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    with pytest.raises(StudyError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_study(_write(tmp_path, STUDY.replace(*change)))


def test_the_responses_are_the_correlations_with_the_fe_run_and_with_the_ring_own_run(
    tmp_path: Path,
) -> None:
    result = run_study(_write(tmp_path), tmp_path / "out", progress=False)
    runs = result.runs  # type: ignore[union-attr]
    assert (runs["status"] == "ok").all()
    vs_fe = "contact_normal_force_correlation_vs_fe"
    vs_self = "contact_normal_force_correlation_vs_self"
    assert {vs_fe, vs_self} <= set(runs.columns)

    # the same numbers computed here, without the study machinery
    tire = resolve_tire("205/60R15")
    rig = RoadRun.past_feature(
        parse_road_spec(CLEAT), 5.0 / 3.6, after=0.1, start=0.8, load=4000.0, sample_rate=200.0
    )
    fe = FETire.from_tir(tire, mesh="coarse", cavity=False).run(rig).timeseries
    ring = RigidRingTire.from_tir(tire, solver=SolverOptions(integrator="rk4"))  # the study's
    own = ring.run(rig).timeseries
    design = load_study(tmp_path / "study.toml")
    assert isinstance(design, StudySpec)
    for run in design.design().runs():
        row = runs[runs["inner_row"] == run.inner_row + 1].iloc[0]
        table = ring.with_parameters(**run.settings).run(rig).timeseries
        assert row[vs_fe] == pytest.approx(
            correlation(table.x, table.contact_normal_force, fe.x, fe.Fz), abs=1e-9
        )
        assert row[vs_self] == pytest.approx(
            correlation(table.x, table.contact_normal_force, own.x, own.contact_normal_force),
            abs=1e-9,
        )
    # the FE reference is another tire model: the two responses differ
    assert (runs[vs_fe] - runs[vs_self]).abs().max() > 1e-3

    report = (tmp_path / "out" / "report.html").read_text()
    assert "Reference model: fe" in report
    assert "Spearman rank correlation" in report
    assert (tmp_path / "out" / "figures" / "reference_signals.png").is_file()
    ranking = pd.read_csv(tmp_path / "out" / "tables" / "ranking_reference_vs_self.csv")
    assert set(ranking["factor"]) == {"ELLIPS_SHIFT", "Q_RA2"}
    assert list(ranking.columns) == ["factor", "index vs_fe", "rank vs_fe", "index vs_self",
                                     "rank vs_self"]  # fmt: skip


def test_a_rerun_reuses_the_reference_runs_and_one_without_its_tables_runs_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    study = _write(tmp_path)
    out = tmp_path / "out"
    first = run_study(study, out, progress=False)
    records = sorted((out / "references" / "runs").glob("*.json"))
    assert len(records) == 1
    started = json.loads(records[0].read_text())["started"]

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("the FE reference ran again")

    monkeypatch.setattr(FETire, "run", refuse)
    second = run_study(study, out, progress=False)
    assert second.reused == len(second.runs)  # type: ignore[union-attr]
    assert json.loads(records[0].read_text())["started"] == started
    pd.testing.assert_frame_equal(first.runs, second.runs)  # type: ignore[union-attr]

    monkeypatch.undo()
    (out / "references" / "results" / records[0].stem / "info.json").unlink()
    run_study(study, out, progress=False)
    assert json.loads(records[0].read_text())["started"] != started


def test_a_failed_reference_stops_the_study_with_its_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*_args: object, **_kwargs: object) -> None:
        raise RuntimeError("the FE solver diverged")

    monkeypatch.setattr(FETire, "run", broken)
    with pytest.raises(StudyError, match=r"1 of 1 reference runs \(fe\) failed.*diverged"):
        run_study(_write(tmp_path), tmp_path / "out", progress=False)
    assert not (tmp_path / "out" / "runs").exists() or not list(
        (tmp_path / "out" / "runs").glob("*.json")
    )


def test_the_bundled_fe_enveloping_study_parses_with_both_responses() -> None:
    spec = load_study("rigid_ring_enveloping_l18_fe")
    assert isinstance(spec, StudySpec)
    assert spec.reference is not None and spec.reference.fidelity == "fe"
    assert spec.response_names == [
        "contact_normal_force_correlation_vs_fe",
        "contact_normal_force_correlation_vs_self",
    ]
    # the same experiment as the self-reference study: factors, levels, noise and rig
    self_reference = load_study("rigid_ring_enveloping_l18")
    assert isinstance(self_reference, StudySpec)
    assert spec.factors == self_reference.factors
    assert spec.noise == self_reference.noise
    assert (spec.speeds_kph, spec.start, spec.after, spec.sample_rate) == (
        self_reference.speeds_kph, self_reference.start, self_reference.after,
        self_reference.sample_rate,
    )  # fmt: skip
    assert {tuple(f.responses) for f in spec.findings} == {
        ("contact_normal_force_correlation_vs_fe",),
        ("contact_normal_force_correlation_vs_self",),
    }


def test_turning_the_self_reference_off_reruns_the_doe_and_keeps_the_fe_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    first = run_study(_write(tmp_path), out, progress=False)
    assert first.reused == 0  # type: ignore[union-attr]

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("the FE reference ran again")

    monkeypatch.setattr(FETire, "run", refuse)  # the reference runs do not depend on it
    text = STUDY + "self_reference = false\n"
    second = run_study(_write(tmp_path, text), out, progress=False)
    runs = second.runs  # type: ignore[union-attr]
    assert second.reused == 0  # type: ignore[union-attr]  # other responses: other run keys
    assert "contact_normal_force_correlation_vs_self" not in runs.columns
    pd.testing.assert_series_equal(
        runs["contact_normal_force_correlation_vs_fe"],
        first.runs["contact_normal_force_correlation_vs_fe"],  # type: ignore[union-attr]
    )
    assert "Ranking against fe" not in (out / "report.html").read_text()


def test_a_study_at_two_speeds_ranks_each_speed_against_its_own_self_reference(
    tmp_path: Path,
) -> None:
    text = STUDY.replace("speed_kph = 5.0", "speed_kph = [5.0, 10.0]")
    run_study(_write(tmp_path, text), tmp_path / "out", progress=False)
    report = (tmp_path / "out" / "report.html").read_text()
    for speed in ("5", "10"):
        assert f"Ranking against fe and against the self-reference at {speed} km/h" in report
        ranking = pd.read_csv(
            tmp_path / "out" / "tables" / f"ranking_reference_vs_self_at_{speed}.csv"
        )
        assert list(ranking.columns)[1:] == [
            f"index vs_fe@{speed}", f"rank vs_fe@{speed}",
            f"index vs_self@{speed}", f"rank vs_self@{speed}",
        ]  # fmt: skip
