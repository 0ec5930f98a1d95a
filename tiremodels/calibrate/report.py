"""The fit report of a calibration: what was identified, how well, and a held-out check."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from tiremodels.report import Report

if TYPE_CHECKING:
    from tiremodels.calibrate.calibration import CalibrationResult

__all__ = ["calibration_report"]

_STYLES = {
    "reference": {"color": "black", "linewidth": 2.0, "label": "reference"},
    "prior": {"color": "tab:gray", "linestyle": "--", "linewidth": 1.2, "label": "ring, prior"},
    "calibrated": {"color": "tab:red", "linewidth": 1.4, "label": "ring, calibrated"},
}


def _static_figure(result: CalibrationResult) -> Figure:
    figure = Figure(figsize=(9.0, 3.6), layout="constrained")
    force, contact = figure.subplots(1, 2)
    reference = result.reference.static.curve.sort_values("Fz")
    curves = {"reference": reference}
    for who, model in (("prior", result.prior), ("calibrated", result.ring)):
        curves[who] = model.run(result.plan.static).curve.sort_values("Fz")  # type: ignore[attr-defined]
    for who, curve in curves.items():
        style = dict(_STYLES[who])
        marker = "o" if who == "reference" else None
        force.plot(curve["deflection"] * 1e3, curve["Fz"] / 1e3, marker=marker, **style)
        contact.plot(curve["Fz"] / 1e3, curve["contact_length"] * 1e3, marker=marker, **style)
    force.set(xlabel="deflection [mm]", ylabel="Fz [kN]", title="static press")
    contact.set(xlabel="Fz [kN]", ylabel="contact length [mm]", title="contact length")
    force.axhline(result.plan.load / 1e3, color="tab:blue", linewidth=0.6, linestyle=":")
    force.legend(fontsize=8)
    for axis in (force, contact):
        axis.grid(alpha=0.3)
    return figure


def _modes_figure(result: CalibrationResult) -> Figure:
    table = result.targets[result.targets["unit"] == "Hz"]
    figure = Figure(figsize=(9.0, 3.6), layout="constrained")
    axis = figure.subplots()
    positions = np.arange(len(table))
    width = 0.27
    for offset, who in ((-1, "reference"), (0, "prior"), (1, "calibrated")):
        style = _STYLES[who]
        axis.bar(
            positions + offset * width, table[who], width, color=style["color"],
            label=str(style["label"]), alpha=0.85,
        )  # fmt: skip
    labels = [
        metric.replace(" mode", "") + ("" if fitted else "\n(predicted)")
        for metric, fitted in zip(table["metric"], table["fitted"], strict=True)
    ]
    axis.set_xticks(positions, labels, fontsize=8)
    axis.set(ylabel="frequency [Hz]", title="modes, rim clamped")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3, axis="y")
    return figure


def _run_figure(result: CalibrationResult, name: str, title: str) -> Figure:
    signals = result.signals[name]
    rig = getattr(result.plan, name)
    x = rig.start + rig.speed * signals["t"]
    figure = Figure(figsize=(9.0, 5.0), layout="constrained")
    axes = figure.subplots(2, 1, sharex=True)
    for row, (axis, channel) in enumerate(zip(axes, ("Fz", "Fx"), strict=True)):
        for who in ("reference", "prior", "calibrated"):
            axis.plot(x, signals[who][row], **_STYLES[who])
        axis.set(ylabel=f"{channel} - {channel}(0) [N]")
        axis.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=9)
    axes[0].legend(fontsize=8)
    axes[1].set(xlabel="road position of the wheel centre [m]")
    return figure


def _summary(result: CalibrationResult) -> str:
    targets = result.targets
    fitted = targets[targets["fitted"]]
    worst = float(np.nanmax(np.abs(fitted["error_calibrated"])))
    prefix = f"held out: cleat at {result.plan.validation_speed_kph:g} km/h: "
    calibrated = dict(
        zip(result.validation["metric"], result.validation["calibrated"], strict=True)
    )
    prior = dict(zip(result.validation["metric"], result.validation["prior"], strict=True))
    fz, fx = calibrated[prefix + "Fz correlation"], calibrated[prefix + "Fx correlation"]
    fz0, fx0 = prior[prefix + "Fz correlation"], prior[prefix + "Fx correlation"]
    return (
        f"Rigid-ring parameters identified from the virtual tests of {result.reference.model}, "
        f"starting from {result.prior.describe()}. {len(result.values)} .tir keys in "
        f"{len(result.stages)} stages; largest error on a fitted target "
        f"{100 * worst:.2f} %. Held-out cleat at {result.plan.validation_speed_kph:g} km/h "
        f"(not used by any fit): correlation of Fz {fz:.3f} (prior {fz0:.3f}), of Fx {fx:.3f} "
        f"(prior {fx0:.3f}). Calibration {result.wall_times['total']:.0f} s after "
        f"{result.wall_times['reference tests']:.0f} s of reference tests."
    )


def calibration_report(result: CalibrationResult) -> Report:
    """The report of a calibration (figures, tables, notes)."""
    report = Report(title="Rigid-ring calibration", summary=_summary(result))
    report.add_section(
        "Calibrated parameters",
        "Every identified .tir key, its prior and calibrated value, the standard error from the "
        "Jacobian of the stage's fit (empty where the value follows exactly from its targets) "
        "and what it was identified from.",
    )
    report.add_table("parameters", result.parameters)
    report.add_section(
        "Targets",
        "The calibrated ring on every target, beside the prior; rows marked not fitted are "
        "predictions.",
    )
    report.add_table("targets", result.targets)
    report.add_figure("static", _static_figure(result), "Static press and contact length.")
    report.add_figure("modes", _modes_figure(result), "Mode frequencies with the rim clamped.")
    report.add_section(
        "Held-out validation",
        f"A cleat run at {result.plan.validation_speed_kph:g} km/h that no stage used. Force "
        "deviations from the value at the start; the ring's rim is held as the reference's "
        f"spin is (rim inertia {result.plan.held_rim_inertia:g} kg m^2 in every cleat run).",
    )
    report.add_table("validation", result.validation)
    report.add_figure(
        "validation_run",
        _run_figure(
            result,
            "validation",
            f"held out: cleat at {result.plan.validation_speed_kph:g} km/h, "
            f"Fz = {result.plan.load:.0f} N, axle fixed",
        ),
    )
    for stage in result.stages:
        report.add_section(f"Stage: {stage.name}", " ".join(stage.notes))
        report.add_table(f"stage_{stage.name}_errors", stage.errors)
        if stage.correlation is not None:
            report.add_table(
                f"stage_{stage.name}_correlation",
                stage.correlation.reset_index(names="parameter"),
                "Correlation of the parameter estimates.",
            )
        if stage.name in ("enveloping", "dynamic"):
            name = "quasi_static" if stage.name == "enveloping" else "dynamic"
            rig = getattr(result.plan, name)
            title = f"fitted: cleat at {rig.speed * 3.6:g} km/h, Fz = {result.plan.load:.0f} N"
            report.add_figure(f"fit_{name}", _run_figure(result, name, title))
    report.add_section("Wall times")
    times = pd.DataFrame(
        [{"step": step, "seconds": seconds} for step, seconds in result.wall_times.items()]
        + [
            {"step": f"reference: {rig}", "seconds": seconds}
            for rig, seconds in result.reference.wall_times.items()
        ]
    )
    report.add_table("wall_times", times, float_format="{:.2f}")
    return report
