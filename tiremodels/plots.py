"""Figures of rig results that people would rather look at than read.

Every function returns a :class:`matplotlib.figure.Figure` built with the object-oriented API (no
pyplot state), so it works in scripts, reports, notebooks and tests alike.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from tiremodels.rigs import RoadRunResult

__all__ = ["plot_road_run", "plot_road_run_spectra"]


def plot_road_run(result: RoadRunResult, title: str | None = None) -> Figure:
    """Axle and contact forces, and the effective road, against road position.

    Parameters
    ----------
    result : RoadRunResult
        A road run (columns of :data:`tiremodels.rigs.ROAD_RUN_TABLE`).
    title : str, optional
        Figure title; the rig's description by default.
    """
    table = result.timeseries
    has_road = "effective_height" in table.columns
    figure = Figure(figsize=(9.0, 7.5 if has_road else 5.5), layout="constrained")
    axes = figure.subplots(3 if has_road else 2, 1, sharex=True)
    x = table["x"]
    axes[0].plot(x, table["Fz"], label="axle Fz")
    axes[0].plot(x, table["contact_normal_force"], label="contact normal force", lw=0.9)
    axes[0].set_ylabel("vertical force [N]")
    axes[1].plot(x, table["Fx"], label="axle Fx", color="C2")
    axes[1].axhline(0.0, color="0.6", lw=0.6)
    axes[1].set_ylabel("longitudinal force [N]")
    if has_road:
        axes[2].plot(x, 1e3 * table["effective_height"], label="effective height w", color="C3")
        axes[2].set_ylabel("w [mm]")
        slope = axes[2].twinx()
        slope.plot(x, np.degrees(table["effective_slope"]), color="C4", lw=0.9,
                   label="effective slope beta_y")  # fmt: skip
        slope.set_ylabel("beta_y [deg]")
        lines = axes[2].get_lines() + slope.get_lines()
        axes[2].legend(lines, [line.get_label() for line in lines], loc="upper right")
    axes[-1].set_xlabel("road position of the wheel centre x [m]")
    for ax in axes[:2]:
        ax.legend(loc="upper right")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    figure.suptitle(title or result.rig.describe(), fontsize=9)
    return figure


def plot_road_run_spectra(
    result: RoadRunResult,
    columns: Sequence[str] = ("Fz", "Fx"),
    modal: pd.DataFrame | None = None,
    max_frequency: float = 200.0,
) -> Figure:
    """Amplitude spectra of force columns (mean removed, no window, zero-padded 8x).

    The record of a cleat run is a transient that starts and ends at rest, so it is analysed
    without a window (``docs/theory/signals.md``).

    Parameters
    ----------
    result : RoadRunResult
        A road run.
    columns : sequence of str
        Columns to analyse.
    modal : pandas.DataFrame, optional
        A ``ModalResult.modes`` table; its frequencies are marked with dashed lines.
    max_frequency : float
        Upper end of the frequency axis [Hz].
    """
    figure = Figure(figsize=(9.0, 3.2 * len(columns)), layout="constrained")
    axes = np.atleast_1d(figure.subplots(len(columns), 1, sharex=True))
    rate = result.sample_rate
    for ax, column in zip(axes, columns, strict=True):
        samples = len(result.timeseries)
        # a cleat response is a transient: no window (a window would cut the impact away),
        # only the mean removed
        spectrum = result.spectrum(column, window="boxcar", detrend="constant", pad_to=8 * samples)
        keep = spectrum.frequency <= max_frequency
        ax.plot(spectrum.frequency[keep], spectrum.amplitude[keep], label=column)
        ax.set_ylabel(f"|{column}| [N]")
        if modal is not None:
            for _, mode in modal.iterrows():
                if mode["frequency"] <= max_frequency:
                    ax.axvline(mode["frequency"], color="0.5", ls="--", lw=0.8)
                    ax.text(mode["frequency"], ax.get_ylim()[1] * 0.92, f" {mode['label']}",
                            rotation=90, va="top", fontsize=7, color="0.35")  # fmt: skip
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("frequency [Hz]")
    figure.suptitle(
        f"amplitude spectra ({rate:g} Hz sampling, mean removed, no window, zero-padded); "
        "dashed: modal frequencies",
        fontsize=9,
    )
    return figure
