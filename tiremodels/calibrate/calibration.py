"""Calibrate a rigid ring from another model's virtual tests: the stages, the check, the output.

``calibrate_ring(reference, prior)`` runs the plan's rigs on the reference (any ``TireModel``
that answers them: the FE tire, its MEM reduction, another ring), fits the ring stage by stage
(:mod:`.stages`, :mod:`.dynamic`), then checks the calibrated ring on every target and on a
held-out cleat run no fit has seen. :class:`CalibrationResult` writes the ``.tir`` and the fit
report.
"""

from __future__ import annotations

import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from tqdm import tqdm

from tiremodels.calibrate.dynamic import fit_damping
from tiremodels.calibrate.plan import CalibrationPlan
from tiremodels.calibrate.reference import ReferenceTests, run_reference_tests
from tiremodels.calibrate.stages import (
    ROTATION_LABELS,
    StageFit,
    _error_row,
    _static_metrics,
    fit_enveloping,
    fit_modes,
    fit_static,
    force_deviations,
    mode_frequency,
    signal_error_rows,
    signal_errors,
)
from tiremodels.io.tir import write_tir
from tiremodels.model import TireModel
from tiremodels.rigidring import RigidRingTire
from tiremodels.rigs import ModalResult, RoadRun, RoadRunResult, StaticLoadResult

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

__all__ = ["STAGE_NAMES", "CalibrationResult", "calibrate_ring"]

#: The stages in the order they run (each starts from the values of the ones before).
STAGE_NAMES: tuple[str, ...] = ("static", "modes", "enveloping", "dynamic")


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A calibrated ring, how it was obtained and how well it matches.

    Attributes
    ----------
    ring : RigidRingTire
        The calibrated ring (the prior with every identified key replaced).
    prior : RigidRingTire
        The ring the calibration started from.
    reference : ReferenceTests
        The reference model's virtual tests.
    plan : CalibrationPlan
        The settings.
    stages : tuple of StageFit
        What each stage identified, with its errors before and after.
    targets : pandas.DataFrame
        The final check on every target (stiffness, contact length, modes): ``metric``, ``unit``,
        ``reference``, ``prior``, ``calibrated``, ``error_prior``, ``error_calibrated`` and
        ``fitted`` (False: a prediction).
    validation : pandas.DataFrame
        The held-out cleat run: correlations, RMS errors and peak-to-peak, prior and calibrated.
    signals : dict
        Force deviations by run name (``"quasi_static"``, ``"dynamic"``, ``"validation"``):
        ``t`` [s] and (2, n) arrays ``reference``, ``prior``, ``calibrated`` (Fz, Fx) [N].
    wall_times : dict
        Seconds: the reference tests, each stage, the check, the total.
    """

    ring: RigidRingTire
    prior: RigidRingTire
    reference: ReferenceTests
    plan: CalibrationPlan
    stages: tuple[StageFit, ...]
    targets: pd.DataFrame
    validation: pd.DataFrame
    signals: dict[str, dict[str, FloatArray]]
    wall_times: dict[str, float]

    @property
    def values(self) -> dict[str, float]:
        """Every identified ``.tir`` key and its calibrated value (SI)."""
        merged: dict[str, float] = {}
        for stage in self.stages:
            merged.update(stage.values)
        return merged

    @property
    def parameters(self) -> pd.DataFrame:
        """The parameter tables of every stage, one row per identified key, with its stage."""
        return pd.concat(
            [stage.parameters.assign(stage=stage.name) for stage in self.stages],
            ignore_index=True,
        )

    def stage(self, name: str) -> StageFit:
        """One stage by name (see :data:`STAGE_NAMES`)."""
        for stage in self.stages:
            if stage.name == name:
                return stage
        raise KeyError(f"no stage {name!r}; the stages are {[s.name for s in self.stages]}")

    def write_tir(self, path: str | os.PathLike[str]) -> Path:
        """Write the calibrated ``.tir`` (atomically); each calibrated key says where it came from.

        Raises
        ------
        FileNotFoundError
            If the folder of ``path`` does not exist.
        """
        target = Path(path)
        if not target.parent.is_dir():
            raise FileNotFoundError(f"--out {target}: the folder {target.parent} does not exist")
        tir = self.ring.properties.to_tir()
        stage_of = {key: stage.name for stage in self.stages for key in stage.values}
        for section, entries in tir.sections.items():
            for key in entries:
                if key in stage_of:
                    tir.comments[(section, key)] = (
                        f"calibrated ({stage_of[key]} stage) from {self.reference.model}"
                    )
        write_tir(tir, target)
        return target

    def write_report(self, folder: str | os.PathLike[str]) -> Path:
        """Write the fit report into ``folder`` (whole or not at all); return its report.html."""
        from tiremodels.calibrate.report import calibration_report

        return calibration_report(self).write(folder)


def _target_table(
    tests: ReferenceTests, prior: RigidRingTire, ring: RigidRingTire, plan: CalibrationPlan
) -> pd.DataFrame:
    rows = []
    static = {
        "reference": _static_metrics(tests.static, plan.load),
        "prior": _static_metrics(_static(prior, plan), plan.load),
        "calibrated": _static_metrics(_static(ring, plan), plan.load),
    }
    for name, unit, fitted in (
        ("stiffness", "N/m", True),
        ("contact_length", "m", True),
        ("deflection", "m", False),
    ):
        row = _error_row(
            f"{name.replace('_', ' ')} at {plan.load:.0f} N", unit, static["reference"][name],
            static["prior"][name], static["calibrated"][name],
        )  # fmt: skip
        rows.append({**row, "fitted": fitted})
    modes = {
        "reference": (tests.modes_unloaded, tests.modes_loaded),
        "prior": (_modal(prior, plan, False), _modal(prior, plan, True)),
        "calibrated": (_modal(ring, plan, False), _modal(ring, plan, True)),
    }
    for where, index, labels, fitted in (
        ("fore-aft, unloaded", 0, ("fore-aft",), True),
        ("vertical, unloaded", 0, ("vertical",), True),
        ("rotation, unloaded", 0, ROTATION_LABELS, True),
        ("vertical, loaded", 1, ("vertical",), True),
        ("fore-aft, loaded", 1, ("fore-aft",), False),
        ("rotation, loaded", 1, ROTATION_LABELS, False),
    ):
        found = {who: mode_frequency(results[index], labels)[0] for who, results in modes.items()}
        values = {who: math.nan if v is None else v for who, v in found.items()}
        row = _error_row(
            f"{where} mode", "Hz", values["reference"], values["prior"], values["calibrated"]
        )
        rows.append({**row, "fitted": fitted})
    table = pd.DataFrame(rows).rename(
        columns={"before": "prior", "after": "calibrated", "error_before": "error_prior",
                 "error_after": "error_calibrated"}
    )  # fmt: skip
    return table


def _static(model: RigidRingTire, plan: CalibrationPlan) -> StaticLoadResult:
    result = model.run(plan.static)
    assert isinstance(result, StaticLoadResult)
    return result


def _modal(model: RigidRingTire, plan: CalibrationPlan, loaded: bool) -> ModalResult:
    result = model.run(plan.modes_loaded if loaded else plan.modes_unloaded)
    assert isinstance(result, ModalResult)
    return result


def _road(model: RigidRingTire, rig: RoadRun, plan: CalibrationPlan) -> RoadRunResult:
    result = model.with_parameters(rim_inertia=plan.held_rim_inertia).run(rig)
    assert isinstance(result, RoadRunResult)
    return result


def calibrate_ring(
    reference: TireModel | ReferenceTests,
    prior: RigidRingTire,
    plan: CalibrationPlan | None = None,
    *,
    progress: bool = True,
) -> CalibrationResult:
    """Identify the ring's parameters from a reference model's virtual tests.

    Parameters
    ----------
    reference : TireModel or ReferenceTests
        The model to reproduce (its rigs are run first), or its tests already run.
    prior : RigidRingTire
        The ring to start from: the parameters no stage identifies (radius, Magic Formula,
        masses of the rim and wheel, ...) stay as it has them.
    plan : CalibrationPlan, optional
        The virtual tests and their settings (defaults: 4000 N, a 10 mm cleat at 1.12, 30 and,
        held out, 60 km/h).
    progress : bool
        Show progress bars.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    CalibrationError
        When a stage cannot identify its parameters (the message says which and why).
    """
    plan = plan if plan is not None else CalibrationPlan()
    started = time.perf_counter()
    if isinstance(reference, ReferenceTests):
        tests = reference
        wall_times = {"reference tests": 0.0}
    else:
        tests = run_reference_tests(reference, plan, progress=progress)
        wall_times = {"reference tests": sum(tests.wall_times.values())}
    current = prior
    stages: list[StageFit] = []
    bar = tqdm(STAGE_NAMES, desc="calibration", unit="stage", disable=not progress, leave=False)
    for name in bar:
        bar.set_postfix_str(name)
        if name == "static":
            stage = fit_static(tests, prior, plan)
        elif name == "modes":
            stage = fit_modes(tests, prior, current, plan)
        elif name == "enveloping":
            stage = fit_enveloping(tests, prior, current, plan, progress=progress)
        else:
            stage = fit_damping(tests, prior, current, plan)
        current = current.with_parameters(**stage.values)
        stages.append(stage)
        wall_times[f"stage {name}"] = stage.wall_time
        logger.info("calibration stage %s: %s", name, stage.values)

    check_start = time.perf_counter()
    targets = _target_table(tests, prior, current, plan)
    signals: dict[str, dict[str, FloatArray]] = {}
    for name in ("quasi_static", "dynamic", "validation"):
        rig = getattr(plan, name)
        result = getattr(tests, name)
        signals[name] = {
            "t": rig.times,
            "reference": force_deviations(result, rig.times),
            "prior": force_deviations(_road(prior, rig, plan), rig.times),
            "calibrated": force_deviations(_road(current, rig, plan), rig.times),
        }
    held_out = signals["validation"]
    validation = pd.DataFrame(
        signal_error_rows(
            held_out["reference"], held_out["prior"], held_out["calibrated"],
            f"held out: cleat at {plan.validation_speed_kph:g} km/h",
        )
    ).rename(
        columns={"before": "prior", "after": "calibrated", "error_before": "error_prior",
                 "error_after": "error_calibrated"}
    )  # fmt: skip
    wall_times["check"] = time.perf_counter() - check_start
    wall_times["total"] = time.perf_counter() - started
    errors = signal_errors(held_out["reference"], held_out["calibrated"])
    logger.info(
        "held-out cleat: Fz correlation %.3f, Fx correlation %.3f",
        errors["Fz correlation"], errors["Fx correlation"],
    )  # fmt: skip
    return CalibrationResult(
        ring=current,
        prior=prior,
        reference=tests,
        plan=plan,
        stages=tuple(stages),
        targets=targets,
        validation=validation,
        signals=signals,
        wall_times=wall_times,
    )
