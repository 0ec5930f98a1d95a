"""Comparison studies: parsing and its errors, a tiny run end to end, resume, the CLI, a generic
fidelity built with from_tir(path, **options) and with_options, and the bundled example."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import ClassVar, Self

import numpy as np
import pandas as pd
import pytest
import scipy.signal

import tiremodels.comparison as comparison
from tiremodels.cli import main
from tiremodels.comparison import ComparisonResult, ComparisonSpec, run_comparison
from tiremodels.data import tire_file
from tiremodels.doe.runner import RunStore
from tiremodels.model import TireModel, check_parameter_values, registered_models
from tiremodels.properties import TireProperties
from tiremodels.rigs import Rig, RigResult, RoadRun, RoadRunResult
from tiremodels.study import StudyError, StudySpec, bundled_studies, load_study, run_study

TINY = """
[study]
kind = "comparison"
name = "tiny"
title = "A tiny comparison"
fidelity = "rigid-ring"
tire = "205/55R16"

[model]
integrator = "rk4"

[rig]
load = 4000.0
speed_kph = 30.0
duration = 0.5
settle = 0.1
sample_rate = 1000.0
start = 1.0

[[roads]]
name = "iso_c"
spec = "iso8608:class=C,length=20,seed=1,n_min=0.5"
note = "ISO 8608 class C"

[[cases]]
name = "soft belt"
parameters = { FREQ_LONG = 60.0 }

[[cases]]
name = "stiff belt"
parameters = { FREQ_LONG = 90.0 }

[response]
signals = ["Fz", "Fx"]
f_min = 0.0
f_max = 400.0
segment = 0.25

[[comparisons]]
name = "belt"
title = "Belt mode"
cases = ["soft belt", "stiff belt"]
signal = "Fz"
band = [40.0, 105.0]
expect = { shift = "up" }
"""


def _write(folder: Path, text: str = TINY, name: str = "tiny.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------ parsing


def test_a_comparison_file_parses_into_a_comparison_spec(tmp_path: Path) -> None:
    spec = load_study(_write(tmp_path))
    assert isinstance(spec, ComparisonSpec)
    assert spec.kind == "comparison" and spec.run_count == 2
    assert Path(spec.tire).name == "205_55R16.tir"
    assert spec.model_options == {"integrator": "rk4"}
    assert spec.rig.settle == 0.1 and spec.rig.axle == "fixed"
    assert spec.cases[1].parameters == {"FREQ_LONG": 90.0}
    assert spec.response.segment == 0.25
    (belt,) = spec.comparisons
    assert belt.roads == ("iso_c",) and belt.band == (40.0, 105.0)
    assert belt.expect == {"shift": "up"}


def test_a_file_without_kind_is_still_a_doe_study() -> None:
    assert isinstance(load_study("rigid_ring_enveloping_l18"), StudySpec)


def test_without_comparisons_every_signal_overlays_every_case(tmp_path: Path) -> None:
    text = TINY[: TINY.index("[[comparisons]]")]
    spec = load_study(_write(tmp_path, text))
    assert isinstance(spec, ComparisonSpec)
    assert [(o.signal, o.cases) for o in spec.comparisons] == [
        ("Fz", ("soft belt", "stiff belt")),
        ("Fx", ("soft belt", "stiff belt")),
    ]


def test_a_crg_road_next_to_the_study_file_is_found_from_any_working_directory(
    tmp_path: Path,
) -> None:
    fixture = Path(__file__).parent / "io" / "fixtures" / "crg" / "minimal_lrfi.crg"
    (tmp_path / "road.crg").write_bytes(fixture.read_bytes())
    text = TINY.replace("iso8608:class=C,length=20,seed=1,n_min=0.5", "crg:road.crg,v=0")
    spec = load_study(_write(tmp_path, text))
    assert isinstance(spec, ComparisonSpec)
    assert spec.roads[0].spec == f"crg:{(tmp_path / 'road.crg').resolve()},v=0"


@pytest.mark.parametrize(
    ("change", "key", "value"),
    [
        (('kind = "comparison"', 'kind = "survey"'), "study.kind", "survey"),
        (("[model]", "[modell]"), "modell", "unknown key"),
        (('fidelity = "rigid-ring"', 'fidelity = "wheel"'), "study.fidelity", "wheel"),
        (('tire = "205/55R16"', 'tire = "999/99R99"'), "study.tire", "999/99R99"),
        (('integrator = "rk4"', 'stepper = "rk4"'), "model.stepper", "integrator"),
        (('integrator = "rk4"', 'integrator = "euler"'), "model", "euler"),
        (("duration = 0.5", "duration = -0.5"), "rig.duration", "-0.5"),
        (("duration = 0.5", 'duration = "long"'), "rig.duration", "long"),
        (("load = 4000.0\n", "load = 4000.0\nspeed = 3.0\n"), "rig.speed", "unknown key"),
        (("start = 1.0", 'start = 1.0\naxle = "loose"'), "rig.axle", "loose"),
        (("seed=1,n_min=0.5", "seed=1,bumps=3"), "roads[0].spec", "bumps"),
        (('name = "iso_c"', 'name = "iso c"'), "roads[0].name", "iso c"),
        (('name = "stiff belt"', 'name = "soft belt"'), "cases[1].name", "soft belt"),
        (("FREQ_LONG = 60.0", 'FREQ_LONG = "high"'), "cases[0].parameters.FREQ_LONG", "high"),
        (("FREQ_LONG = 60.0 }", 'FREQ_LONG = 60.0 }\noptions = { rim = "flexible" }'),
         "cases[0].options", "with_options"),
        (('signals = ["Fz", "Fx"]', 'signals = ["Fz", "Fy"]'), "response.signals", "Fy"),
        (("f_max = 400.0", "f_max = 600.0"), "response.f_max", "600"),
        (("segment = 0.25", "segment = 2.0"), "response.segment", "2"),
        (("segment = 0.25", "segment = 0.25\nresolution = 4.0"), "response.segment", "not both"),
        (('cases = ["soft belt", "stiff belt"]', 'cases = ["soft belt", "firm belt"]'),
         "comparisons[0].cases", "firm belt"),
        (('signal = "Fz"', 'signal = "Fz"\nroads = ["cobbles"]'), "comparisons[0].roads",
         "cobbles"),
        (('signal = "Fz"', 'signal = "My"'), "comparisons[0].signal", "My"),
        (("band = [40.0, 105.0]", "band = [40.0, 500.0]"), "comparisons[0].band", "500"),
        (('expect = { shift = "up" }', 'expect = { shift = "sideways" }'),
         "comparisons[0].expect.shift", "sideways"),
        (('expect = { shift = "up" }', 'expect = { peak = "up" }'), "comparisons[0].expect.peak",
         "unknown key"),
    ],
)  # fmt: skip
def test_bad_comparison_files_name_the_file_the_key_and_the_value(
    tmp_path: Path, change: tuple[str, str], key: str, value: str
) -> None:
    assert change[0] in TINY
    path = _write(tmp_path, TINY.replace(*change, 1))
    with pytest.raises(StudyError) as caught:
        load_study(path)
    message = str(caught.value)
    assert str(path) in message
    assert f"{key}:" in message
    assert value in message


def test_an_unknown_parameter_is_refused_before_any_run(tmp_path: Path) -> None:
    path = _write(tmp_path, TINY.replace("FREQ_LONG = 60.0", "FREQ_SHORT = 60.0"))
    out = tmp_path / "out"
    with pytest.raises(StudyError, match=r"cases\[0\]\.parameters\.FREQ_SHORT.*FREQ_LONG"):
        run_comparison(path, out, progress=False)
    assert not (out / "runs").exists()


# ------------------------------------------------------------------------------ running


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ComparisonResult]:
    folder = tmp_path_factory.mktemp("tiny")
    path = _write(folder)
    out = folder / "out"
    result = run_study(path, out, progress=False)
    assert isinstance(result, ComparisonResult)
    return path, out, result


def test_a_tiny_comparison_runs_end_to_end(tiny_run: tuple[Path, Path, ComparisonResult]) -> None:
    _, out, result = tiny_run
    assert len(result.runs) == 2 and (result.runs["status"] == "ok").all()
    assert result.reused == 0
    assert set(result.runs["case"]) == {"soft belt", "stiff belt"}
    assert result.runs["Fz_mean"].between(3000.0, 6000.0).all()
    psd = result.spectra[("soft belt", "iso_c", "Fz")]
    assert psd.frequency[0] == 0.0 and psd.frequency[-1] == 400.0
    assert np.allclose(np.diff(psd.frequency), 4.0)  # 0.25 s segments
    assert set(result.expectations["verdict"]) <= {"holds", "does not hold", "not evaluated"}
    page = result.report.read_text()
    assert result.report == out / "report.html"
    assert "Expectations" in page and "Belt mode" in page and page.count("<img") == 1
    assert (out / "figures" / "psd_belt_iso_c.png").stat().st_size > 10_000
    for table in ("cases", "roads", "runs", "expectations", "peaks_belt_iso_c",
                  "levels_belt_iso_c"):  # fmt: skip
        assert (out / "tables" / f"{table}.csv").is_file()
    peaks = pd.read_csv(out / "tables" / "peaks_belt_iso_c.csv")
    assert list(peaks["case"]) == ["soft belt", "stiff belt"]
    spectra = pd.read_csv(out / "spectra.csv")
    assert set(spectra["signal"]) == {"Fz", "Fx"} and len(spectra) == 2 * 2 * 101


def test_the_stiffer_belt_moves_the_vertical_force_peak_up(
    tiny_run: tuple[Path, Path, ComparisonResult],
) -> None:
    _, _, result = tiny_run
    (verdict,) = result.expectations.to_dict("records")
    assert verdict["verdict"] == "holds", verdict["detail"]
    peaks = result.peaks.set_index("case")["dominant peak [Hz]"]
    assert 55.0 < peaks["soft belt"] < 75.0 and 80.0 < peaks["stiff belt"] < 100.0


def test_a_rerun_skips_finished_runs_and_reruns_only_what_changed_or_is_missing(
    tiny_run: tuple[Path, Path, ComparisonResult],
) -> None:
    path, out, first = tiny_run
    store = RunStore(out)
    before = {record.key: record.started for record in store.read_all()}
    assert len(before) == 2

    again = run_study(path, out, progress=False)
    assert isinstance(again, ComparisonResult) and again.reused == 2
    assert {r.key: r.started for r in RunStore(out).read_all()} == before
    pd.testing.assert_series_equal(first.runs["started"], again.runs["started"])

    stiff = next(key for key in before if key.startswith("stiff belt@"))
    store.path(stiff).unlink()  # as if the study had been stopped before this run finished
    resumed = run_study(path, out, progress=False)
    assert isinstance(resumed, ComparisonResult) and resumed.reused == 1
    after = {r.key: r.started for r in RunStore(out).read_all()}
    assert after[stiff] != before[stiff]
    assert {k: v for k, v in after.items() if k != stiff} == {
        k: v for k, v in before.items() if k != stiff
    }

    changed = _write(path.parent, TINY.replace("FREQ_LONG = 90.0", "FREQ_LONG = 95.0"), "v2.toml")
    edited = run_study(changed, out, progress=False)
    assert isinstance(edited, ComparisonResult) and edited.reused == 1  # only the soft belt


def test_a_failed_run_is_reported_and_its_expectation_not_evaluated(tmp_path: Path) -> None:
    path = _write(tmp_path, TINY.replace("FREQ_LONG = 90.0", "FREQ_LONG = -90.0"))
    result = run_comparison(path, tmp_path / "out", progress=False)
    status = result.runs.set_index("case")["status"]
    assert status["soft belt"] == "ok" and status["stiff belt"] == "failed"
    assert "FREQ_LONG" in result.runs.set_index("case")["error"]["stiff belt"]
    (verdict,) = result.expectations.to_dict("records")
    assert verdict["verdict"] == "not evaluated" and "stiff belt" in verdict["detail"]
    assert "Not shown (failed or missing runs): stiff belt" in result.report.read_text()


def test_the_cli_runs_a_comparison_file_and_lists_both_kinds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path)
    out = tmp_path / "cli"
    assert main(["-q", "study", "run", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 runs (0 failed)" in printed
    assert "expect: Belt mode [iso_c]: dominant Fz peak in 40-105 Hz moves up" in printed
    assert (out / "report.html").is_file()
    assert main(["study", "list"]) == 0
    listing = capsys.readouterr().out.splitlines()
    row = next(line for line in listing if line.startswith("rigid_ring_speed_comparison"))
    assert " comparison " in row and "10 runs" in row
    assert any(line.startswith("rigid_ring_dynamics_l18") and " doe " in line for line in listing)


def test_a_bad_comparison_file_is_a_one_line_cli_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, TINY.replace("duration = 0.5", "duration = 0.0"))
    assert main(["study", "run", str(path), "--out", str(tmp_path / "x")]) == 2
    assert "rig.duration: = 0 s must be > 0" in capsys.readouterr().err


# ------------------------------------------------------------------------------ generic fidelity


class OscillatorTire(TireModel):
    """A test double of a fidelity built like the FE tire: from_tir(path, **options),
    with_options(**options). Fz rings at ``mode_frequency`` (x 0.8 on a flexible rim), driven
    by the road's vertical velocity under the wheel centre."""

    fidelity: ClassVar[str] = "test-oscillator"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (RoadRun,)

    def __init__(
        self, properties: TireProperties, parameters: Mapping[str, float], options: dict[str, str]
    ) -> None:
        self.properties = properties
        self._parameters = MappingProxyType(dict(parameters))
        self.options = options

    @classmethod
    def from_tir(cls, path: str | Path, *, structure: str = "nonlinear") -> Self:
        parameters = {"mode_frequency": 80.0, "damping_ratio": 0.05}
        options = {"structure": structure, "rim": "rigid"}
        return cls(TireProperties.from_tir(path), parameters, options)

    @classmethod
    def example(cls) -> Self:
        return cls.from_tir(tire_file("205/55R16"))

    @property
    def parameters(self) -> Mapping[str, float]:
        return self._parameters

    def with_parameters(self, **values: float) -> Self:
        merged = check_parameter_values(type(self).__name__, self._parameters, values)
        return type(self)(self.properties, merged, self.options)

    def with_options(self, *, structure: str | None = None, rim: str | None = None) -> Self:
        options = dict(self.options)
        options.update({k: v for k, v in (("structure", structure), ("rim", rim)) if v})
        return type(self)(self.properties, self._parameters, options)

    def _run(self, rig: Rig) -> RigResult:
        assert isinstance(rig, RoadRun) and rig.load is not None
        t = rig.times
        x = rig.start + rig.speed * t
        velocity = np.gradient(rig.road.height(x), t)
        frequency = self._parameters["mode_frequency"] * (0.8 if self.options["rim"] == "flexible"
                                                          else 1.0)  # fmt: skip
        quality = 0.5 / self._parameters["damping_ratio"]
        b, a = scipy.signal.iirpeak(frequency, quality, fs=rig.sample_rate)
        force = 2.0e4 * scipy.signal.lfilter(b, a, velocity)
        table = pd.DataFrame({"t": t, "x": x, "Fx": 0.1 * force, "Fz": rig.load + force,
                              "contact_normal_force": rig.load + force})  # fmt: skip
        return RoadRunResult(rig=rig, model=self.describe(), timeseries=table)


GENERIC = (
    TINY.replace('fidelity = "rigid-ring"', 'fidelity = "test-oscillator"')
    .replace('integrator = "rk4"', 'structure = "linear"')
    .replace("parameters = { FREQ_LONG = 60.0 }", 'options = { rim = "flexible" }')
    .replace("parameters = { FREQ_LONG = 90.0 }", "parameters = { mode_frequency = 80.0 }")
)


@pytest.fixture
def oscillator(monkeypatch: pytest.MonkeyPatch) -> None:
    models = {**registered_models(), OscillatorTire.fidelity: OscillatorTire}
    monkeypatch.setattr(comparison, "registered_models", lambda: models)


@pytest.mark.usefixtures("oscillator")
def test_any_fidelity_is_built_with_from_tir_options_and_with_options(tmp_path: Path) -> None:
    result = run_comparison(_write(tmp_path, GENERIC), tmp_path / "out", progress=False)
    assert (result.runs["status"] == "ok").all(), result.runs["error"].tolist()
    assert comparison.build_model("test-oscillator", result.spec.tire, {"structure": "linear"})
    peaks = result.peaks.set_index("case")["dominant peak [Hz]"]
    assert peaks["soft belt"] == pytest.approx(64.0, abs=4.0)  # flexible rim: 0.8 x 80 Hz
    assert peaks["stiff belt"] == pytest.approx(80.0, abs=4.0)
    assert result.expectations["verdict"].tolist() == ["holds"]
    record = json.loads(next((tmp_path / "out" / "runs").glob("soft*.json")).read_text())
    assert record["labels"]["case"] == "soft belt"


@pytest.mark.usefixtures("oscillator")
@pytest.mark.parametrize(
    ("change", "key"),
    [
        (('structure = "linear"', 'mesh = "fine"'), "model.mesh"),
        (('options = { rim = "flexible" }', 'options = { tyre = "flexible" }'),
         "cases[0].options.tyre"),
    ],
)  # fmt: skip
def test_options_a_fidelity_does_not_take_are_refused(
    tmp_path: Path, change: tuple[str, str], key: str
) -> None:
    with pytest.raises(StudyError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load_study(_write(tmp_path, GENERIC.replace(*change)))


# ------------------------------------------------------------------------------ bundled example


def test_the_bundled_comparison_shows_the_belt_mode_moving_up(tmp_path: Path) -> None:
    assert "rigid_ring_speed_comparison" in bundled_studies()
    result = run_study("rigid_ring_speed_comparison", tmp_path / "bundled", progress=False)
    assert isinstance(result, ComparisonResult) and len(result.runs) == 10
    assert (result.runs["status"] == "ok").all()
    assert result.expectations["verdict"].tolist() == ["holds", "holds", "holds"]
    belt = result.peaks[(result.peaks["comparison"] == "belt_mode")
                        & (result.peaks["road"] == "iso_c")]  # fmt: skip
    assert belt["dominant peak [Hz]"].tolist() == pytest.approx([64.3, 88.5], abs=0.5)
