"""The algebraic and quasi-static stages of a rigid-ring calibration.

1. :func:`fit_static`: VERTICAL_STIFFNESS from the reference's tangent stiffness at the operating
   load; Q_RA1, Q_RA2 by linear least squares of its contact half lengths.
2. :func:`fit_modes`: FREQ_LONG, FREQ_WINDUP, DAMP_LONG, DAMP_WINDUP from the unloaded clamped-rim
   modes; BELT_MASS from the loaded vertical mode (BELT_IYY keeps the prior's radius of gyration).
3. :func:`fit_enveloping`: ELLIPS_SHIFT, ELLIPS_LENGTH, ELLIPS_HEIGHT, ELLIPS_ORDER by bounded
   nonlinear least squares of the ring's quasi-static cleat forces on the reference's.

Equations and choices: ``docs/theory/calibration.md``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares
from tqdm import tqdm

from tiremodels.calibrate.plan import CalibrationError, CalibrationPlan
from tiremodels.calibrate.reference import ReferenceTests
from tiremodels.rigidring import RigidRingTire
from tiremodels.rigs import ModalResult, RoadRun, RoadRunResult, StaticLoadResult

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

__all__ = [
    "ENVELOPING_BOUNDS",
    "ROTATION_LABELS",
    "StageFit",
    "fit_enveloping",
    "fit_modes",
    "fit_static",
    "force_deviations",
    "mode_frequency",
    "signal_errors",
]

#: Labels a model may give the rotation of the belt against a clamped rim.
ROTATION_LABELS: tuple[str, ...] = ("rotational", "wind-up")

#: Bounds of the enveloping parameters [-] (the cams must stay convex and inside the tire).
ENVELOPING_BOUNDS: dict[str, tuple[float, float]] = {
    "ELLIPS_SHIFT": (0.3, 1.5),
    "ELLIPS_LENGTH": (0.4, 3.0),
    "ELLIPS_HEIGHT": (0.3, 3.0),
    "ELLIPS_ORDER": (1.05, 4.0),
}

#: Relative finite-difference step of the enveloping fit's Jacobian [-]. The effective road is
#: built from road samples inside each cam's search window, so the misfit is piecewise smooth
#: on the scale of the road resolution; steps of 2 % see through that.
ENVELOPING_DIFF_STEP = 0.02

#: Further starting points of the enveloping fit (SHIFT, LENGTH, HEIGHT, ORDER) [-].
ENVELOPING_STARTS: tuple[tuple[float, float, float, float], ...] = tuple(
    (shift, length, height, 1.5)
    for shift in (0.6, 0.9)
    for length in (1.0, 1.6, 2.4)
    for height in (0.7, 1.3)
)


@dataclass(frozen=True, eq=False)
class StageFit:
    """What one stage identified, and how well.

    Attributes
    ----------
    name : str
        The stage ("static", "modes", "enveloping", "dynamic").
    values : dict
        The identified ``.tir`` keys and their values (SI).
    parameters : pandas.DataFrame
        One row per identified key: ``parameter``, ``prior``, ``calibrated``, ``std_error`` (NaN
        where the value follows exactly from the targets), ``unit``, ``from``.
    errors : pandas.DataFrame
        ``metric``, ``unit``, ``reference``, ``before`` and ``after`` (the ring with the prior and
        with the calibrated values), ``error_before`` and ``error_after`` (relative, or the
        metric itself where the reference is a correlation).
    correlation : pandas.DataFrame or None
        Correlation matrix of the parameter estimates, where a Jacobian gives one.
    wall_time : float
        Seconds the stage took (its ring runs and solves; the reference runs not included).
    notes : list of str
        What the stage assumed or could not do.
    """

    name: str
    values: dict[str, float]
    parameters: pd.DataFrame
    errors: pd.DataFrame
    correlation: pd.DataFrame | None = None
    wall_time: float = 0.0
    notes: list[str] = field(default_factory=list)


_UNITS = {
    "VERTICAL_STIFFNESS": "N/m", "Q_RA1": "-", "Q_RA2": "-", "FREQ_LONG": "Hz",
    "FREQ_WINDUP": "Hz", "DAMP_LONG": "-", "DAMP_WINDUP": "-", "BELT_MASS": "kg",
    "BELT_IYY": "kg m^2", "DAMP_RESIDUAL": "s", "LKX": "-", "ELLIPS_SHIFT": "-",
    "ELLIPS_LENGTH": "-", "ELLIPS_HEIGHT": "-", "ELLIPS_ORDER": "-",
}  # fmt: skip


def _parameter_table(
    prior: Mapping[str, float],
    values: Mapping[str, float],
    errors: Mapping[str, float],
    sources: Mapping[str, str],
) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "parameter": key,
                "prior": float(prior[key]),
                "calibrated": float(value),
                "std_error": float(errors.get(key, math.nan)),
                "unit": _UNITS.get(key, "-"),
                "from": sources[key],
            }
            for key, value in values.items()
        ]
    )


def _relative(value: float, reference: float) -> float:
    return (value - reference) / reference if reference else math.nan


def _error_row(metric: str, unit: str, reference: float, before: float, after: float) -> dict:
    return {
        "metric": metric,
        "unit": unit,
        "reference": reference,
        "before": before,
        "after": after,
        "error_before": _relative(before, reference),
        "error_after": _relative(after, reference),
    }


def _covariance(jacobian: FloatArray, residual: FloatArray) -> FloatArray:
    """Parameter covariance s^2 (J^T J)^-1 of a least-squares fit (pseudo-inverse if singular)."""
    count, size = jacobian.shape
    dof = max(count - size, 1)
    variance = float(residual @ residual) / dof
    covariance: FloatArray = variance * np.linalg.pinv(jacobian.T @ jacobian)
    return covariance


def _correlation_table(names: Sequence[str], covariance: FloatArray) -> pd.DataFrame:
    scale = np.sqrt(np.clip(np.diag(covariance), 1e-300, None))
    matrix = covariance / np.outer(scale, scale)
    return pd.DataFrame(matrix, index=list(names), columns=list(names))


# ------------------------------------------------------------------------------ 1. static


def _static_metrics(result: StaticLoadResult, load: float) -> dict[str, float]:
    curve = result.curve.sort_values("Fz")
    return {
        "stiffness": result.stiffness_at(load),
        "deflection": float(np.interp(load, curve["Fz"], curve["deflection"])),
        "contact_length": float(np.interp(load, curve["Fz"], curve["contact_length"])),
    }


def fit_static(tests: ReferenceTests, prior: RigidRingTire, plan: CalibrationPlan) -> StageFit:
    """VERTICAL_STIFFNESS, Q_RA1 and Q_RA2 from the reference's static press.

    The ring is linear: its stiffness C_z is set to the reference's tangent stiffness at the
    operating load (divided by the PFZ1 pressure factor, which the ring multiplies back). The
    contact law ``a / R0 = Q_RA1 sqrt(rho / R0) + Q_RA2 rho / R0`` is fitted by least squares at
    the ring's own deflections ``rho = Fz / C_z`` of the reference's loads, so that the ring's
    contact length follows the reference's as a function of load.
    """
    start = time.perf_counter()
    curve = tests.static.curve.sort_values("Fz")
    if curve["contact_length"].isna().any() or len(curve) < 2:
        raise CalibrationError(
            f"the reference's static press ({tests.model}) needs contact lengths at two or "
            "more loads"
        )
    stiffness = tests.static.stiffness_at(plan.load)
    values0 = prior.parameters
    pressure_factor = prior.vertical_stiffness / values0["VERTICAL_STIFFNESS"]
    radius = values0["UNLOADED_RADIUS"]
    relative = curve["Fz"].to_numpy() / stiffness / radius
    design = np.column_stack([np.sqrt(relative), relative])
    half = curve["contact_length"].to_numpy() / 2.0 / radius
    coefficients, *_ = np.linalg.lstsq(design, half, rcond=None)
    residual = half - design @ coefficients
    covariance = _covariance(design, residual)
    values = {
        "VERTICAL_STIFFNESS": stiffness / pressure_factor,
        "Q_RA1": float(coefficients[0]),
        "Q_RA2": float(coefficients[1]),
    }
    std = np.sqrt(np.diag(covariance))
    errors = {"Q_RA1": float(std[0]), "Q_RA2": float(std[1])}
    sources = {
        "VERTICAL_STIFFNESS": f"tangent stiffness at {plan.load:.0f} N",
        "Q_RA1": "least squares of the contact half lengths",
        "Q_RA2": "least squares of the contact half lengths",
    }
    before = _static_metrics(prior.run(plan.static), plan.load)  # type: ignore[arg-type]
    calibrated = prior.with_parameters(**values)
    after = _static_metrics(calibrated.run(plan.static), plan.load)  # type: ignore[arg-type]
    reference = _static_metrics(tests.static, plan.load)
    rows = [
        _error_row(f"stiffness at {plan.load:.0f} N", "N/m", reference["stiffness"],
                   before["stiffness"], after["stiffness"]),
        _error_row(f"contact length at {plan.load:.0f} N", "m", reference["contact_length"],
                   before["contact_length"], after["contact_length"]),
        _error_row(f"deflection at {plan.load:.0f} N", "m", reference["deflection"],
                   before["deflection"], after["deflection"]),
    ]  # fmt: skip
    notes = [
        "the ring is linear: its deflection at the load differs from the reference's wherever "
        "the reference's force-deflection curve is curved (the deflection row, not fitted)"
    ]
    return StageFit(
        name="static",
        values=values,
        parameters=_parameter_table(values0, values, errors, sources),
        errors=pd.DataFrame(rows),
        correlation=_correlation_table(["Q_RA1", "Q_RA2"], covariance),
        wall_time=time.perf_counter() - start,
        notes=notes,
    )


# ------------------------------------------------------------------------------ 2. modes


def mode_frequency(
    result: ModalResult, labels: Sequence[str]
) -> tuple[float, float] | tuple[None, None]:
    """(frequency [Hz], damping ratio) of the lowest mode with one of ``labels``."""
    modes = result.modes
    rows = modes[modes["label"].isin(list(labels))].sort_values("frequency")
    if rows.empty:
        return None, None
    return float(rows["frequency"].iloc[0]), float(rows["damping_ratio"].iloc[0])


def _required_mode(result: ModalResult, labels: Sequence[str], where: str) -> tuple[float, float]:
    frequency, damping = mode_frequency(result, labels)
    if frequency is None or damping is None:
        found = sorted(set(result.modes["label"]))
        raise CalibrationError(
            f"the reference has no {' or '.join(labels)} mode {where} below "
            f"{result.rig.max_frequency:g} Hz (its modes: {found}); raise max_frequency"  # type: ignore[attr-defined]
        )
    return frequency, damping


def _modes(model: RigidRingTire, plan: CalibrationPlan, loaded: bool) -> ModalResult:
    result = model.run(plan.modes_loaded if loaded else plan.modes_unloaded)
    assert isinstance(result, ModalResult)
    return result


def _mode_metrics(unloaded: ModalResult, loaded: ModalResult) -> dict[str, float]:
    found = {
        "fore-aft, unloaded": mode_frequency(unloaded, ("fore-aft",))[0],
        "vertical, unloaded": mode_frequency(unloaded, ("vertical",))[0],
        "rotation, unloaded": mode_frequency(unloaded, ROTATION_LABELS)[0],
        "vertical, loaded": mode_frequency(loaded, ("vertical",))[0],
        "fore-aft, loaded": mode_frequency(loaded, ("fore-aft",))[0],
        "rotation, loaded": mode_frequency(loaded, ROTATION_LABELS)[0],
    }
    return {name: (math.nan if value is None else value) for name, value in found.items()}


def fit_modes(
    tests: ReferenceTests, prior: RigidRingTire, current: RigidRingTire, plan: CalibrationPlan
) -> StageFit:
    """FREQ_LONG, FREQ_WINDUP, DAMP_LONG, DAMP_WINDUP, BELT_MASS and BELT_IYY from the modes.

    Unloaded with the rim clamped, the ring's fore-aft and vertical modes are FREQ_LONG and its
    wind-up FREQ_WINDUP (``docs/theory/rigid_ring.md`` section 6): they take the reference's
    frequencies (FREQ_LONG the mean of its fore-aft and vertical ones) and damping ratios. Loaded
    and standing, the ring's vertical mode is ``w_v^2 = w_L^2 + c_rz / m_b`` with
    ``1 / C_z = 1 / (m_b w_L^2) + 1 / c_rz``; with C_z from the static stage this gives the belt
    mass ``m_b = C_z (1 / w_L^2 + 1 / (w_v^2 - w_L^2))``. BELT_IYY keeps the prior's radius of
    gyration ``sqrt(BELT_IYY / BELT_MASS)``.

    Raises
    ------
    CalibrationError
        If a mode is missing, or the loaded vertical mode is not above the unloaded one (then no
        positive belt mass reproduces both).
    """
    start = time.perf_counter()
    unloaded, loaded = tests.modes_unloaded, tests.modes_loaded
    fore_aft, fore_aft_damping = _required_mode(unloaded, ("fore-aft",), "unloaded")
    vertical, vertical_damping = _required_mode(unloaded, ("vertical",), "unloaded")
    rotation, rotation_damping = _required_mode(unloaded, ROTATION_LABELS, "unloaded")
    loaded_vertical, _ = _required_mode(loaded, ("vertical",), f"at {plan.load:.0f} N")
    omega_long = 2.0 * math.pi * 0.5 * (fore_aft + vertical)
    omega_loaded = 2.0 * math.pi * loaded_vertical
    rise = omega_loaded**2 - omega_long**2
    if rise <= 0.0:
        raise CalibrationError(
            f"the loaded vertical mode ({loaded_vertical:.2f} Hz) is not above the unloaded "
            f"translation ({omega_long / 2 / math.pi:.2f} Hz): no belt mass reproduces both"
        )
    stiffness = current.vertical_stiffness
    belt_mass = stiffness * (1.0 / omega_long**2 + 1.0 / rise)
    values0 = prior.parameters
    gyration_squared = values0["BELT_IYY"] / values0["BELT_MASS"]
    damping_long = 0.5 * (fore_aft_damping + vertical_damping)
    values = {
        "FREQ_LONG": omega_long / (2.0 * math.pi),
        "FREQ_WINDUP": rotation,
        "DAMP_LONG": damping_long if math.isfinite(damping_long) else values0["DAMP_LONG"],
        "DAMP_WINDUP": (
            rotation_damping if math.isfinite(rotation_damping) else values0["DAMP_WINDUP"]
        ),
        "BELT_MASS": belt_mass,
        "BELT_IYY": belt_mass * gyration_squared,
    }
    sources = {
        "FREQ_LONG": "unloaded fore-aft and vertical modes (mean)",
        "FREQ_WINDUP": "unloaded rotational mode",
        "DAMP_LONG": "their damping ratios (mean)",
        "DAMP_WINDUP": "its damping ratio",
        "BELT_MASS": f"loaded vertical mode at {plan.load:.0f} N",
        "BELT_IYY": "BELT_MASS x the prior's squared radius of gyration",
    }
    notes = []
    mass = values0.get("MASS")
    if mass is not None and belt_mass > mass:
        notes.append(
            f"the identified belt mass {belt_mass:.2f} kg exceeds the .tir's tire mass "
            f"{mass:.2f} kg: the ring's two springs in series hold the reference's stiffness "
            "and both vertical frequencies only with this effective mass"
        )
    calibrated = current.with_parameters(**values)
    reference = _mode_metrics(unloaded, loaded)
    before = _mode_metrics(_modes(prior, plan, False), _modes(prior, plan, True))
    after = _mode_metrics(_modes(calibrated, plan, False), _modes(calibrated, plan, True))
    rows = [
        _error_row(f"{name} mode", "Hz", reference[name], before[name], after[name])
        for name in reference
    ]
    notes.append(
        "fitted: the unloaded modes and the loaded vertical one; the loaded fore-aft and "
        "rotation modes are predictions (standing, the ring's tread sticks through its slip "
        "state, where a reference with velocity-regularised friction has no tangential "
        "stiffness at rest)"
    )
    return StageFit(
        name="modes",
        values=values,
        parameters=_parameter_table(values0, values, {}, sources),
        errors=pd.DataFrame(rows),
        wall_time=time.perf_counter() - start,
        notes=notes,
    )


# ------------------------------------------------------------------------------ 3. enveloping


def force_deviations(result: RoadRunResult, times: FloatArray | None = None) -> FloatArray:
    """(Fz - Fz(0), Fx - Fx(0)) of a road run [N], shape (2, n), optionally at other times."""
    table = result.timeseries
    t = table["t"].to_numpy(dtype=float)
    signals = np.vstack([table["Fz"].to_numpy(dtype=float), table["Fx"].to_numpy(dtype=float)])
    signals = signals - signals[:, :1]
    if times is not None:
        signals = np.vstack([np.interp(times, t, row) for row in signals])
    deviations: FloatArray = signals
    return deviations


def signal_errors(reference: FloatArray, model: FloatArray) -> dict[str, float]:
    """Correlation, RMS error / RMS reference and peak-to-peak ratio of Fz and Fx deviations."""
    metrics: dict[str, float] = {}
    for row, name in enumerate(("Fz", "Fx")):
        ref, mod = reference[row], model[row]
        metrics[f"{name} correlation"] = float(np.corrcoef(ref, mod)[0, 1])
        metrics[f"{name} rms error / rms"] = float(
            np.sqrt(np.mean((mod - ref) ** 2)) / max(np.sqrt(np.mean(ref**2)), 1e-12)
        )
        metrics[f"{name} peak-to-peak"] = float(np.ptp(mod))
        metrics[f"{name} peak-to-peak (reference)"] = float(np.ptp(ref))
    return metrics


def signal_error_rows(
    reference: FloatArray, before: FloatArray, after: FloatArray, label: str
) -> list[dict]:
    """Error-table rows comparing two ring runs with a reference run."""
    first, second = signal_errors(reference, before), signal_errors(reference, after)
    rows = []
    for name in ("Fz", "Fx"):
        for metric in ("correlation", "rms error / rms"):
            key = f"{name} {metric}"
            rows.append(
                {
                    "metric": f"{label}: {key}",
                    "unit": "-",
                    "reference": 1.0 if metric == "correlation" else 0.0,
                    "before": first[key],
                    "after": second[key],
                    "error_before": first[key],
                    "error_after": second[key],
                }
            )
        key = f"{name} peak-to-peak"
        rows.append(
            _error_row(f"{label}: {key}", "N", first[f"{key} (reference)"], first[key],
                       second[key])
        )  # fmt: skip
    return rows


def _scales(reference: FloatArray) -> FloatArray:
    scales: FloatArray = np.maximum(np.ptp(reference, axis=1), 1.0)
    return scales


def fit_enveloping(
    tests: ReferenceTests,
    prior: RigidRingTire,
    current: RigidRingTire,
    plan: CalibrationPlan,
    *,
    progress: bool = True,
) -> StageFit:
    """The ELLIPS_* cam parameters from the reference's quasi-static cleat response.

    Bounded nonlinear least squares (scipy's trust-region reflective) of the ring's force
    deviations ``(Fz - Fz(0), Fx - Fx(0))`` on the reference's over the slow cleat run, each
    channel scaled by the reference's peak-to-peak; the ring rolls with the rim held
    (``plan.held_rim_inertia``). ELLIPS_MAX_STEP is kept (it only bounds the cams' search
    window). Standard errors from the Jacobian at the optimum.
    """
    start = time.perf_counter()
    rig: RoadRun = plan.quasi_static
    reference = force_deviations(tests.quasi_static, rig.times)
    scale = _scales(reference)
    names = tuple(ENVELOPING_BOUNDS)
    held = {"rim_inertia": plan.held_rim_inertia}
    base = current.with_parameters(**held)
    lower = np.array([ENVELOPING_BOUNDS[n][0] for n in names])
    upper = np.array([ENVELOPING_BOUNDS[n][1] for n in names])
    initial = np.clip([current.parameters[n] for n in names], lower + 1e-6, upper - 1e-6)
    evaluations = [0]

    def simulate(theta: FloatArray) -> FloatArray:
        model = base.with_parameters(**dict(zip(names, map(float, theta), strict=True)))
        result = model.run(rig)
        assert isinstance(result, RoadRunResult)
        return force_deviations(result, rig.times)

    def residual(theta: FloatArray) -> FloatArray:
        evaluations[0] += 1
        deviation = (simulate(theta) - reference) / scale[:, None]
        return np.asarray(deviation.ravel() / math.sqrt(reference.shape[1]))

    prior_result = prior.with_parameters(**held).run(rig)
    assert isinstance(prior_result, RoadRunResult)
    before = force_deviations(prior_result, rig.times)
    # The misfit has several minima (the cams may ride the cleat together or one at a time):
    # start from the current values and from a coarse grid, keep the best.
    starts = [initial] + [
        np.clip(np.array(start), lower + 1e-6, upper - 1e-6) for start in ENVELOPING_STARTS
    ]
    fit = None
    bar = tqdm(starts, desc="enveloping fit", unit="start", disable=not progress, leave=False)
    for start_point in bar:
        trial = least_squares(
            residual, start_point, bounds=(lower, upper), x_scale=np.abs(start_point),
            diff_step=[ENVELOPING_DIFF_STEP] * len(names), xtol=1e-8, ftol=1e-10, max_nfev=80,
        )  # fmt: skip
        if fit is None or trial.cost < fit.cost:
            fit = trial
    assert fit is not None
    logger.info("enveloping fit: %s after %d ring runs, cost %.4g", fit.message,
                evaluations[0], fit.cost)  # fmt: skip
    values = dict(zip(names, map(float, fit.x), strict=True))
    covariance = _covariance(np.asarray(fit.jac, dtype=float), fit.fun)
    std = np.sqrt(np.diag(covariance))
    after = simulate(fit.x)
    rows = signal_error_rows(reference, before, after, f"cleat at {rig.speed * 3.6:g} km/h")
    sources = {n: f"quasi-static cleat at {rig.speed * 3.6:g} km/h" for n in names}
    notes = [f"{evaluations[0]} ring runs from {len(starts)} starting points; best: {fit.message}"]
    active = [n for n, x, lo, hi in zip(names, fit.x, lower, upper, strict=True)
              if x <= lo * 1.001 or x >= hi * 0.999]  # fmt: skip
    if active:
        notes.append(f"at a bound: {', '.join(active)} (its standard error is not meaningful)")
    return StageFit(
        name="enveloping",
        values=values,
        parameters=_parameter_table(
            prior.parameters, values, dict(zip(names, map(float, std), strict=True)), sources
        ),
        errors=pd.DataFrame(rows),
        correlation=_correlation_table(names, covariance),
        wall_time=time.perf_counter() - start,
        notes=notes,
    )
