"""Responses: from a rig result to the named numbers a study analyses.

A response function takes a road-run result (and, for a correlation, a reference result of the same
rig) and returns named floats. Names are ``"<signal>_<metric>"``, e.g. ``"Fz_peak_frequency"``.

Metrics of a force spectrum (the paper's Experiment 2): the amplitude spectrum of the free
ringing after the road feature (from where the effective road is flat again; the whole record for a
model without an effective road), its last value removed, without a window (a free decay that
ends near rest, ``docs/theory/signals.md``) and zero-padded; in the band ``[f_min, f_max]``:
``peak_amplitude`` [N], ``peak_frequency`` [Hz] and ``damping_ratio`` [-] by the half-power
width (one-sided, from the crossing above the peak, when a heavily damped spectrum has none below
it). The impact itself has a broadband spectrum with no half-power width; the ringing after it
is what carries the tire's frequencies and damping.

Footprint responses (``kind = "footprint"``, any model with ``StaticLoad`` and, for the rolling
radius, ``FreeRolling``): the static press at the run's deflection or load gives
``radial_stiffness`` [N/m], ``contact_length`` [m], ``contact_area`` [m^2] and ``Fz`` [N]; free
rolling at the pressed deflection gives ``effective_rolling_radius`` [m].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tiremodels.model import TireModel
from tiremodels.rigs import (
    FreeRolling,
    FreeRollingResult,
    RoadRunResult,
    StaticLoad,
    StaticLoadResult,
)
from tiremodels.signals import (
    Peak,
    SignalError,
    Spectrum,
    amplitude_spectrum,
    correlation,
    find_peak,
    half_power_damping,
)

__all__ = [
    "FOOTPRINT_RESPONSES",
    "SPECTRUM_METRICS",
    "correlation_response",
    "footprint_responses",
    "spectrum_responses",
]

SPECTRUM_METRICS: tuple[str, ...] = ("peak_amplitude", "peak_frequency", "damping_ratio")
PADDING = 8


def _column(result: RoadRunResult, name: str) -> np.ndarray:
    table = result.timeseries
    if name not in table.columns:
        raise KeyError(f"signal {name!r} is not in the run; it has {list(table.columns)}")
    return table[name].to_numpy(dtype=float)


def correlation_response(
    result: RoadRunResult, reference: RoadRunResult, signal: str = "contact_normal_force"
) -> dict[str, float]:
    """Pearson correlation of one signal with the same signal of a reference run [-].

    The two are compared over road position ``x`` on their common range.
    """
    value = correlation(
        _column(result, "x"), _column(result, signal),
        _column(reference, "x"), _column(reference, signal),
    )  # fmt: skip
    return {f"{signal}_correlation": float(value)}


def spectrum_responses(
    result: RoadRunResult,
    signals: Sequence[str] = ("Fx", "Fz"),
    f_min: float = 20.0,
    f_max: float = 200.0,
) -> dict[str, float]:
    """Peak amplitude [N], peak frequency [Hz] and half-power damping ratio [-] per signal.

    Raises
    ------
    SignalError
        If a spectrum has no half-power crossing on both sides of its peak in the band (the
        run is then recorded as failed with that message).
    """
    rate = result.sample_rate
    begin = _free_ringing_start(result)
    responses: dict[str, float] = {}
    for signal in signals:
        values = _column(result, signal)[begin:]
        if len(values) < 16:
            raise SignalError(
                f"{signal}: only {len(values)} samples after the road feature; roll further"
            )
        values = values - values[-1]  # the level it settles to
        spectrum = amplitude_spectrum(
            values, rate, window="boxcar", detrend=None, pad_to=PADDING * len(values)
        )
        peak = find_peak(spectrum, f_min=f_min, f_max=f_max)
        try:
            damping = half_power_damping(spectrum, f_min=f_min, f_max=f_max)
        except SignalError:
            damping = _upper_half_power_damping(spectrum, peak, f_max, signal)
        responses[f"{signal}_peak_amplitude"] = peak.amplitude
        responses[f"{signal}_peak_frequency"] = peak.frequency
        responses[f"{signal}_damping_ratio"] = damping
    return responses


def _upper_half_power_damping(spectrum: Spectrum, peak: Peak, f_max: float, signal: str) -> float:
    """One-sided half-power damping, zeta = (f2 - f_peak) / f_peak, from the upper crossing.

    Used when the spectrum has no half-power crossing below its peak: a heavily damped ringing
    (the paper's damping levels reach 0.5) whose spectrum falls from the band's lower edge.
    """
    frequency, amplitude = spectrum.frequency, spectrum.amplitude
    level = peak.amplitude / np.sqrt(2.0)
    above = (frequency > peak.frequency) & (frequency <= f_max) & (amplitude <= level)
    if not np.any(above):
        raise SignalError(
            f"{signal}: no half-power crossing on either side of the peak at "
            f"{peak.frequency:.4g} Hz below {f_max:g} Hz"
        )
    index = int(np.flatnonzero(above)[0])
    f1, f2 = frequency[index - 1], frequency[index]
    a1, a2 = amplitude[index - 1], amplitude[index]
    crossing = f1 + (a1 - level) * (f2 - f1) / (a1 - a2) if a1 != a2 else f2
    return float((crossing - peak.frequency) / peak.frequency)


def _free_ringing_start(result: RoadRunResult) -> int:
    """Index of the first sample after the last one on a non-flat effective road (0 if none)."""
    table = result.timeseries
    if "effective_height" not in table.columns:
        return 0
    height = table["effective_height"].to_numpy(dtype=float)
    slope = table.get("effective_slope")
    active = np.abs(height - height[-1]) > 1e-9
    if slope is not None:
        active |= np.abs(slope.to_numpy(dtype=float)) > 1e-9
    indices = np.flatnonzero(active)
    return int(indices[-1] + 1) if len(indices) else 0


#: Footprint responses and their units; ``effective_rolling_radius`` needs a rolling run.
FOOTPRINT_RESPONSES: Mapping[str, str] = {
    "Fz": "N",
    "radial_stiffness": "N/m",
    "contact_length": "m",
    "contact_area": "m^2",
    "effective_rolling_radius": "m",
}


def footprint_responses(
    model: TireModel,
    names: Sequence[str],
    *,
    load: float | None = None,
    deflection: float | None = None,
    speed: float = 10.0 / 3.6,
) -> dict[str, float]:
    """Static press (and free rolling) responses of ``model`` at a load [N] or deflection [m].

    Parameters
    ----------
    model : TireModel
        Any model answering ``StaticLoad`` (and ``FreeRolling`` for the rolling radius).
    names : sequence of str
        Responses wanted, from :data:`FOOTPRINT_RESPONSES`.
    load, deflection : float, optional
        The operating point: give one. The free rolling holds the pressed deflection.
    speed : float
        Free-rolling speed [m/s].
    """
    unknown = [name for name in names if name not in FOOTPRINT_RESPONSES]
    if unknown:
        raise KeyError(
            f"unknown footprint response(s) {unknown}; known: {list(FOOTPRINT_RESPONSES)}"
        )
    if (load is None) == (deflection is None):
        raise ValueError("give exactly one of load and deflection")
    if deflection is not None:
        rig = StaticLoad(deflections=(deflection,))
    else:
        assert load is not None
        rig = StaticLoad(loads=(load,))
    static = model.run(rig)
    assert isinstance(static, StaticLoadResult)
    row = static.curve.iloc[0]
    values: dict[str, float] = {}
    for name in names:
        if name == "effective_rolling_radius":
            rolling = model.run(FreeRolling(speed=speed, deflection=float(row["deflection"])))
            assert isinstance(rolling, FreeRollingResult)
            values[name] = rolling.effective_rolling_radius
        elif name not in static.curve.columns:
            raise KeyError(f"{model.describe()} does not report {name!r} in its static curve")
        else:
            values[name] = float(row[name])
    return values


def response_names(kind: str, options: Mapping[str, object]) -> list[str]:
    """The names a response kind produces with these options."""
    if kind == "footprint":
        wanted = options.get("responses", ("radial_stiffness", "contact_area"))
        assert isinstance(wanted, Sequence)
        return [str(name) for name in wanted]
    if kind == "correlation":
        return [f"{options.get('signal', 'contact_normal_force')}_correlation"]
    signals = options.get("signals", ("Fx", "Fz"))
    assert isinstance(signals, Sequence)
    return [f"{signal}_{metric}" for signal in signals for metric in SPECTRUM_METRICS]
