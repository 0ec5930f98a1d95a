"""The rigid-ring calibration: identifiability on a known ring, the FE reference, the outputs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tiremodels.calibrate import (
    CalibrationError,
    CalibrationPlan,
    CalibrationResult,
    calibrate_ring,
    run_reference_tests,
)
from tiremodels.calibrate.spec import parse_model_spec
from tiremodels.cli import main
from tiremodels.data import tire_file
from tiremodels.rigidring import RigidRingTire, SolverOptions
from tiremodels.rigs import Modal

from ..conftest import REPO_ROOT

# A ring that differs from the prior in every calibrated key, its rim held as the plan holds
# the calibrated ring's (so that both see the same test and the truth is reachable).
TRUTH = {
    "VERTICAL_STIFFNESS": 230000.0, "Q_RA1": 0.6, "Q_RA2": 0.9, "FREQ_LONG": 72.0,
    "FREQ_WINDUP": 45.0, "DAMP_LONG": 0.07, "DAMP_WINDUP": 0.03, "BELT_MASS": 8.5,
    "ELLIPS_SHIFT": 0.75, "ELLIPS_LENGTH": 1.2, "ELLIPS_HEIGHT": 1.1, "ELLIPS_ORDER": 1.8,
    "DAMP_RESIDUAL": 0.004,
}  # fmt: skip


@pytest.fixture(scope="module")
def prior() -> RigidRingTire:
    return RigidRingTire.from_tir(tire_file("205/55R16"), solver=SolverOptions(integrator="rk4"))


@pytest.fixture(scope="module")
def known(prior: RigidRingTire) -> tuple[RigidRingTire, CalibrationResult]:
    gyration = prior.parameters["BELT_IYY"] / prior.parameters["BELT_MASS"]
    truth = prior.with_parameters(
        **TRUTH, BELT_IYY=TRUTH["BELT_MASS"] * gyration, rim_inertia=1.0e4
    )
    return truth, calibrate_ring(truth, prior, progress=False)


def test_the_algebraic_stages_recover_a_known_ring_exactly(
    known: tuple[RigidRingTire, CalibrationResult],
) -> None:
    truth, result = known
    for key in ("VERTICAL_STIFFNESS", "Q_RA1", "Q_RA2", "FREQ_LONG", "FREQ_WINDUP", "BELT_MASS"):
        assert result.values[key] == pytest.approx(truth.parameters[key], rel=1e-6), key
    modes = result.stage("modes").values
    assert modes["DAMP_LONG"] == pytest.approx(0.07, rel=1e-6)
    assert modes["DAMP_WINDUP"] == pytest.approx(0.03, rel=1e-6)
    fitted = result.targets[result.targets["fitted"]]
    assert np.all(np.abs(fitted["error_calibrated"]) < 1e-6)
    assert np.all(np.abs(fitted["error_prior"]) > 0.04)  # the prior was really elsewhere


def test_the_enveloping_and_dynamic_fits_reproduce_the_known_ring(
    known: tuple[RigidRingTire, CalibrationResult],
) -> None:
    _, result = known
    envelope = result.stage("enveloping").errors.set_index("metric")
    fz = envelope.loc["cleat at 1.12 km/h: Fz correlation"]
    assert fz["after"] > 0.999 and fz["after"] > fz["before"]
    # the cam parameters are strongly correlated (LENGTH, HEIGHT, ORDER trade off); the shift
    # is not
    assert result.values["ELLIPS_SHIFT"] == pytest.approx(0.75, rel=0.03)
    # the damping the modal stage found exactly stays; the residual damping moves from the
    # prior's 0.002 s towards the truth's 0.004 s (the pull towards the start keeps it short)
    assert 0.0022 < result.values["DAMP_RESIDUAL"] < 0.0045
    assert result.values["DAMP_LONG"] == pytest.approx(0.07, rel=0.15)
    dynamic = result.stage("dynamic")
    assert dynamic.correlation is not None and dynamic.notes[0].startswith("ipopt Solve_")
    held = result.validation.set_index("metric")["calibrated"]
    assert held["held out: cleat at 60 km/h: Fz correlation"] > 0.98  # measured 0.989
    assert held["held out: cleat at 60 km/h: Fx correlation"] > 0.95


def test_the_tir_and_the_report_are_written(
    known: tuple[RigidRingTire, CalibrationResult], tmp_path: Path
) -> None:
    _, result = known
    path = result.write_tir(tmp_path / "ring.tir")
    text = path.read_text()
    assert "calibrated (modes stage) from RigidRingTire" in text
    reread = RigidRingTire.from_tir(path)
    assert reread.vertical_stiffness == pytest.approx(230000.0, rel=1e-9)
    modes = reread.run(Modal()).modes.set_index("label")
    assert modes.loc["wind-up", "frequency"] == pytest.approx(45.0, rel=1e-9)
    folder = result.write_report(tmp_path / "report")
    assert folder.name == "report.html"
    html = folder.read_text()
    folder = folder.parent
    assert "Held-out validation" in html
    for figure in ("static", "modes", "validation_run", "fit_quasi_static", "fit_dynamic"):
        assert (folder / "figures" / f"{figure}.png").is_file()
    with pytest.raises(FileNotFoundError, match="does not exist"):
        result.write_tir(tmp_path / "missing" / "ring.tir")


#: The worked example of the theory page; the FE calibration test runs it (and so tests it).
DOCS_EXAMPLE = REPO_ROOT / "docs" / "theory" / "calibration.md"


def test_the_fe_tire_calibrates_within_two_percent_on_stiffness_and_modes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    text = DOCS_EXAMPLE.read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.DOTALL | re.MULTILINE)
    assert len(blocks) == 1 and "calibrate_ring(fe, prior)" in blocks[0]
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "docs_example"}
    exec(compile(blocks[0], str(DOCS_EXAMPLE), "exec"), namespace)
    assert (tmp_path / "ring.tir").is_file()
    assert (tmp_path / "ring_report" / "report.html").is_file()
    result = namespace["result"]
    assert isinstance(result, CalibrationResult)
    targets = result.targets.set_index("metric")
    for metric in (
        "stiffness at 4000 N",
        "contact length at 4000 N",
        "fore-aft, unloaded mode",
        "vertical, unloaded mode",
        "rotation, unloaded mode",
        "vertical, loaded mode",
    ):
        assert abs(targets.loc[metric, "error_calibrated"]) < 0.02, metric  # fmt: skip
        assert abs(targets.loc[metric, "error_prior"]) > 0.05, metric  # the prior did not
    held = result.validation.set_index("metric")
    fx = held.loc["held out: cleat at 60 km/h: Fx correlation"]
    assert fx["calibrated"] > fx["prior"] + 0.3  # measured: 0.55 against -0.19
    assert held.loc["held out: cleat at 60 km/h: Fz correlation", "calibrated"] > 0.75


def test_bad_plans_and_specs_say_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="static_fractions"):
        CalibrationPlan(static_fractions=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"cleat = 'flat'.*feature"):
        CalibrationPlan(cleat="flat")
    with pytest.raises(ValueError, match="load"):
        CalibrationPlan(load=-1.0)
    with pytest.raises(ValueError, match="FIDELITY:TIRE"):
        parse_model_spec("fe")
    with pytest.raises(ValueError, match="not registered"):
        parse_model_spec("fem:205/55R16")
    with pytest.raises(ValueError, match="key=value"):
        parse_model_spec("fe:205/55R16:coarse")
    spec = parse_model_spec("fe:205/55R16:mesh=coarse,cavity=false,window=1.5")
    assert spec.options == {"mesh": "coarse", "cavity": False, "window": 1.5}


def test_a_reference_without_the_modes_is_refused(prior: RigidRingTire) -> None:
    plan = CalibrationPlan(max_frequency=30.0)  # below every belt mode of the ring
    tests = run_reference_tests(prior, plan, progress=False)
    with pytest.raises(CalibrationError, match="no fore-aft mode unloaded"):
        calibrate_ring(tests, prior, plan, progress=False)


def test_the_command_line_writes_the_tir_and_the_report(tmp_path: Path) -> None:
    out = tmp_path / "ring.tir"
    assert main(["calibrate", "--from-model", "rigid-ring:205/60R15", "--out", str(out),
                 "--prior", "205/55R16"]) == 0  # fmt: skip
    assert out.is_file() and (tmp_path / "ring_report" / "report.html").is_file()
    assert RigidRingTire.from_tir(out).parameters["FREQ_LONG"] == pytest.approx(76.63, rel=1e-6)
    assert main(["calibrate", "--from-model", "fe", "--out", str(out)]) == 2
    assert (
        main(["calibrate", "--from-model", "fe:205/55R16", "--out", str(tmp_path / "x.txt")]) == 2
    )
