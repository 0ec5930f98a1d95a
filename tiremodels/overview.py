"""The overview report: the bundled tires side by side, the reference roads, the rigid ring.

This is what ``tiremodels overview`` writes (the README's main job until the study command lands).
It reads only data the package ships:

* the three bundled ``.tir`` files: geometry, inertia, stiffness, in-plane ring frequencies, and
  the contact patch at the nominal load from the MF contact-length law
  (``docs/theory/magic_formula.md``);
* the source papers' cleats and an ISO 8608 class C road, whose Welch PSD is compared with the
  class lines, and a coarse texture road whose third-octave levels are compared with its targets;
* the rigid-ring model of each tire: its modes, and the trapezoidal cleat run at the paper's speeds
  (1.12, 30, 60 km/h).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from tiremodels.data import available_tires
from tiremodels.plots import plot_road_run
from tiremodels.properties import TireProperties
from tiremodels.report import Report
from tiremodels.rigidring import RigidRingTire, SolverOptions
from tiremodels.rigs import Modal, RoadRun, RoadRunResult
from tiremodels.road import (
    ISO8608_CLASSES,
    ISO8608Road,
    Road,
    TextureRoad,
    TrapezoidCleat,
    TriangleCleat,
    iso8608_psd,
    plot_road,
)
from tiremodels.signals import band_levels, power_spectral_density

logger = logging.getLogger(__name__)

__all__ = ["build_overview", "tire_table"]


def tire_table(tires: dict[str, TireProperties]) -> pd.DataFrame:
    """Key properties of several tires, one row each, SI units in the column names."""
    rows = []
    for name, tire in tires.items():
        dims = tire.dimensions
        load = tire.value("FNOMIN")
        stiffness = tire.value("VERTICAL_STIFFNESS")
        deflection = load / stiffness
        r0 = dims.unloaded_radius
        ratio = deflection / r0
        half_length = r0 * (tire.value("Q_RA2") * ratio + tire.value("Q_RA1") * math.sqrt(ratio))
        rows.append(
            {
                "tire": name,
                "unloaded_radius_m": r0,
                "width_m": dims.width,
                "rim_radius_m": dims.rim_radius,
                "inflation_pressure_Pa": tire.value("INFLPRES"),
                "nominal_load_N": load,
                "vertical_stiffness_N_per_m": stiffness,
                "static_deflection_m": deflection,
                "contact_length_m": 2.0 * half_length,
                "tire_mass_kg": tire.value("MASS"),
                "belt_mass_kg": tire.value("BELT_MASS"),
                "belt_iyy_kg_m2": tire.value("BELT_IYY"),
                "freq_long_Hz": tire.value("FREQ_LONG"),
                "freq_windup_Hz": tire.value("FREQ_WINDUP"),
            }
        )
    return pd.DataFrame(rows)


def _cleat_figure() -> Figure:
    figure = Figure(figsize=(8.0, 3.2), layout="constrained")
    ax = figure.subplots()
    x = np.linspace(0.0, 0.4, 2001)
    cleats: tuple[Road, ...] = (
        TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=0.1),
        TriangleCleat(height=0.01, base_length=0.1, start=0.1),
    )
    for road in cleats:
        plot_road(road, x=x, ax=ax)
    for line, road in zip(ax.get_lines(), cleats, strict=True):
        line.set_label(road.describe())
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Cleats of the rigid-ring / Taguchi study")
    return figure


def _iso_figure(road: ISO8608Road) -> tuple[Figure, pd.DataFrame]:
    dx = road.dx
    x = np.arange(0.0, road.length, dx)
    spectrum = power_spectral_density(road.height(x), 1.0 / dx, segment_length=2048)
    band = (spectrum.frequency >= 0.05) & (spectrum.frequency <= 10.0)
    n = spectrum.frequency[band]
    figure = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax = figure.subplots()
    ax.loglog(n, spectrum.density[band], color="k", lw=1.0, label=f"synthesised: {road.describe()}")
    for name in "ABCDE":
        ax.loglog(n, iso8608_psd(n, ISO8608_CLASSES[name]), lw=0.8, ls="--", label=f"class {name}")
    ax.set_xlabel("spatial frequency n [cycles/m]")
    ax.set_ylabel("displacement PSD G_d(n) [m^3]")
    ax.set_title("ISO 8608 class C road: Welch PSD against the class lines")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    target = iso8608_psd(n, ISO8608_CLASSES[str(road.road_class)])
    mid = (n >= 0.1) & (n <= 5.0)
    check = pd.DataFrame(
        {
            "quantity": ["mean log10 ratio PSD / G_d in 0.1-5 cycles/m", "rms height [m]"],
            "value": [
                float(np.mean(np.log10(spectrum.density[band][mid] / target[mid]))),
                float(np.std(road.height(x))),
            ],
        }
    )
    return figure, check


def _nearest(values: list[float], target: float) -> float:
    """The value closest to ``target`` on a logarithmic scale."""
    return min(values, key=lambda value: abs(math.log(value / target)))


def _texture_figure(road: TextureRoad) -> tuple[Figure, pd.DataFrame]:
    dx = road.dx
    x = np.arange(0.0, road.length, dx)
    spectrum = power_spectral_density(road.height(x), 1.0 / dx, segment_length=8192)
    assert road.band_levels is not None
    centres = sorted(road.band_levels)
    levels = band_levels(spectrum, centres[0], centres[-1], reference=1e-6)
    targets = [road.band_levels[_nearest(centres, float(n))] for n in levels["center_Hz"]]
    table = pd.DataFrame(
        {
            "band_centre_cycles_per_m": levels["center_Hz"],
            "wavelength_mm": 1e3 / levels["center_Hz"],
            "target_level_dB": targets,
            "synthesised_level_dB": levels["level_dB"],
        }
    )
    table["difference_dB"] = table["synthesised_level_dB"] - table["target_level_dB"]
    figure = Figure(figsize=(8.0, 5.0), layout="constrained")
    top, bottom = figure.subplots(2, 1)
    plot_road(road, x=x[x <= 2.0], ax=top)
    bottom.semilogx(table["wavelength_mm"], table["target_level_dB"], "o-", label="target")
    bottom.semilogx(
        table["wavelength_mm"], table["synthesised_level_dB"], "s--", label="synthesised"
    )
    bottom.invert_xaxis()
    bottom.set_xlabel("wavelength [mm]")
    bottom.set_ylabel("texture level [dB re 1 um]")
    bottom.set_title("third-octave texture levels: target and synthesised", fontsize=10)
    bottom.legend()
    bottom.grid(True, which="both", alpha=0.3)
    return figure, table


PAPER_CLEAT = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
PAPER_SPEEDS_KPH = (1.12, 30.0, 60.0)


def _rigid_ring_section(report: Report, tires: dict[str, TireProperties]) -> None:
    """Modes of every tire's rigid ring, and the cleat runs of the 205/60 R15 (TNO values)."""
    modes: list[dict[str, object]] = []
    peaks: list[dict[str, object]] = []
    for name, properties in tires.items():
        model = RigidRingTire(properties, solver=SolverOptions(integrator="rk4"))
        load = properties.value("FNOMIN")
        table = model.run(Modal(load=load, rim="free")).modes  # type: ignore[attr-defined]
        modes.extend(
            {"tire": name, "load_N": load, "mode": row["label"], "frequency_Hz": row["frequency"],
             "damping_ratio": row["damping_ratio"]}
            for _, row in table.iterrows()
        )  # fmt: skip
        for kph in PAPER_SPEEDS_KPH:
            result = model.run(_cleat_rig(kph, load))
            assert isinstance(result, RoadRunResult)
            series = result.timeseries
            peaks.append(
                {"tire": name, "speed_kph": kph, "Fz_max_N": series["Fz"].max(),
                 "Fz_min_N": series["Fz"].min(), "Fx_min_N": series["Fx"].min(),
                 "Fx_max_N": series["Fx"].max(), "wall_time_ms": 1e3 * result.wall_time}
            )  # fmt: skip
            if name == "205/60R15":
                report.add_figure(
                    f"cleat_{kph:g}kph".replace(".", "_"),
                    plot_road_run(result),
                    f"205/60 R15 rigid ring over the 10 mm trapezoidal cleat at {kph:g} km/h.",
                )
    report.add_table("rigid_ring_modes", pd.DataFrame(modes))
    report.add_table("rigid_ring_cleat_peaks", pd.DataFrame(peaks))


def _cleat_rig(speed_kph: float, load: float) -> RoadRun:
    quasi_static = speed_kph < 5.0
    return RoadRun.past_feature(
        PAPER_CLEAT, speed_kph / 3.6, start=0.6, after=0.43,
        min_duration=0.0 if quasi_static else 0.5, load=load,
        sample_rate=200.0 if quasi_static else 2000.0,
    )  # fmt: skip


def build_overview(folder: Path) -> Path:
    """Write the overview report folder and return the path of its ``report.html``.

    Parameters
    ----------
    folder : Path
        Report folder to write (replaced atomically if it exists).
    """
    tires = {name: TireProperties.from_tir(path) for name, path in available_tires().items()}
    report = Report(
        "tiremodels overview: bundled tires, reference roads, rigid ring",
        summary=(
            "The tire property files shipped with tiremodels (how each number was obtained: "
            "docs/data.md), the road inputs of the source papers, checked against the "
            "spectra they are built from, and the rigid-ring model of each tire. Studies join "
            "this report as they land."
        ),
    )
    report.add_section(
        "Tires",
        "Key values per tire; static deflection and contact length at the nominal load from "
        "the MF contact-length law.",
    )
    report.add_table("tires", tire_table(tires))
    report.add_section("Cleats", "The trapezoidal and triangular cleats (10 mm high).")
    report.add_figure("cleats", _cleat_figure(), "Cleat profiles, heights in mm.")
    iso_road = ISO8608Road(road_class="C", length=200.0, seed=1, dx=0.02)
    iso_figure, iso_check = _iso_figure(iso_road)
    report.add_section("ISO 8608 random road", "A class C road synthesised with seed 1.")
    report.add_figure("iso8608_psd", iso_figure, "Synthesised PSD against the ISO 8608 classes.")
    report.add_table("iso8608_check", iso_check)
    texture = TextureRoad.default_coarse(length=20.0, seed=3)
    texture_figure, texture_table = _texture_figure(texture)
    report.add_section(
        "Coarse texture road",
        "Megatexture and long macrotexture for the 0-400 Hz hub-force studies.",
    )
    report.add_figure("texture", texture_figure, "Texture profile and third-octave levels.")
    report.add_table("texture_levels", texture_table)
    report.add_section(
        "Rigid ring",
        "The 2-D SWIFT-type rigid ring of each tire (docs/theory/rigid_ring.md): its modes at the "
        "nominal load (axle locked), and the 10 mm trapezoidal cleat at the paper's speeds.",
    )
    _rigid_ring_section(report, tires)
    return report.write(folder)
