"""Signal analysis shared by every rig result and DOE response.

Spectra, power spectral densities, peak / frequency / damping estimation (half-power bandwidth),
correlation of two sampled signals and third-octave band levels.

The functions only see a sampling rate, so the independent variable need not be time: a road
profile sampled every ``dx`` metres has ``sample_rate = 1 / dx`` samples per metre and every
"frequency" below is then a spatial frequency in cycles per metre. Units are written for time
(s, Hz) throughout; read them as (m, 1/m) for distance-sampled signals.

The formulas implemented are written out in ``docs/theory/signals.md``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pandas as pd
import scipy.signal
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Peak",
    "PowerSpectrum",
    "SignalError",
    "Spectrum",
    "amplitude_spectrum",
    "band_levels",
    "correlation",
    "find_peak",
    "half_power_damping",
    "power_spectral_density",
    "third_octave_bands",
]

logger = logging.getLogger(__name__)

Detrend = Literal["constant", "linear"] | None

#: Fewest samples any analysis accepts.
MIN_SAMPLES = 4

#: Nominal third-octave centre frequencies of one decade (IEC 61260 / ISO 266), times 10**m.
_NOMINAL_DECADE = (10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)

_DETRENDS = ("constant", "linear", None)


class SignalError(ValueError):
    """A signal cannot be analysed as asked (missing crossing, no overlap, constant input...)."""


# --------------------------------------------------------------------------------------------
# containers
# --------------------------------------------------------------------------------------------


def _frozen_array(values: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return a read-only 1-D float copy of ``values``."""
    array = np.array(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(
            f"{name} must be finite; got {np.count_nonzero(~np.isfinite(array))} non-finite values"
        )
    array.setflags(write=False)
    return array


def _check_frequency_axis(
    frequency: NDArray[np.float64], values: NDArray[np.float64], name: str
) -> None:
    if frequency.size == 0:
        raise ValueError("frequency must have at least one value")
    if values.shape != frequency.shape:
        raise ValueError(
            f"{name} has shape {values.shape}; must match frequency shape {frequency.shape}"
        )
    if frequency[0] < 0.0:
        raise ValueError(f"frequency[0] = {frequency[0]:g} Hz must be >= 0")
    if np.any(np.diff(frequency) <= 0.0):
        raise ValueError("frequency must be strictly increasing")
    if np.any(values < 0.0):
        raise ValueError(f"{name} must be >= 0; minimum is {values.min():g}")


@dataclass(frozen=True, eq=False)
class Spectrum:
    """Single-sided amplitude spectrum.

    Parameters
    ----------
    frequency : NDArray
        Frequencies, Hz (cycles per unit of the independent variable), strictly increasing, >= 0.
    amplitude : NDArray
        Amplitude at each frequency, in the unit of the signal: a sine of amplitude ``A`` shows
        as a peak of height ``A``.

    Notes
    -----
    The arrays are stored as read-only float copies. Equality is identity (``eq=False``): two
    spectra are compared with ``numpy.allclose`` on their fields, not with ``==``.
    """

    frequency: NDArray[np.float64]
    amplitude: NDArray[np.float64]

    def __post_init__(self) -> None:
        frequency = _frozen_array(self.frequency, "frequency")
        amplitude = _frozen_array(self.amplitude, "amplitude")
        _check_frequency_axis(frequency, amplitude, "amplitude")
        object.__setattr__(self, "frequency", frequency)
        object.__setattr__(self, "amplitude", amplitude)

    def to_frame(self) -> pd.DataFrame:
        """Return the spectrum as a table.

        Returns
        -------
        pandas.DataFrame
            Columns ``frequency_Hz`` (Hz) and ``amplitude`` (signal unit).
        """
        return pd.DataFrame({"frequency_Hz": self.frequency, "amplitude": self.amplitude})


@dataclass(frozen=True, eq=False)
class PowerSpectrum:
    """One-sided power spectral density.

    Parameters
    ----------
    frequency : NDArray
        Frequencies, Hz (cycles per unit of the independent variable), strictly increasing, >= 0.
    density : NDArray
        Power spectral density, signal unit**2 / Hz; its integral over frequency is the
        mean-square (variance, once the mean is removed) of the signal.

    Notes
    -----
    The arrays are stored as read-only float copies. Equality is identity (``eq=False``).
    """

    frequency: NDArray[np.float64]
    density: NDArray[np.float64]

    def __post_init__(self) -> None:
        frequency = _frozen_array(self.frequency, "frequency")
        density = _frozen_array(self.density, "density")
        _check_frequency_axis(frequency, density, "density")
        object.__setattr__(self, "frequency", frequency)
        object.__setattr__(self, "density", density)

    def to_frame(self) -> pd.DataFrame:
        """Return the density as a table.

        Returns
        -------
        pandas.DataFrame
            Columns ``frequency_Hz`` (Hz) and ``psd`` (signal unit**2 / Hz).
        """
        return pd.DataFrame({"frequency_Hz": self.frequency, "psd": self.density})


@dataclass(frozen=True)
class Peak:
    """A spectral peak.

    Parameters
    ----------
    frequency : float
        Peak frequency, Hz (parabolically interpolated between bins when asked).
    amplitude : float
        Peak height, in the unit of the spectrum (signal unit, or unit**2/Hz for a PSD).
    index : int
        Index of the highest bin of the spectrum (the bin nearest the interpolated peak).
    """

    frequency: float
    amplitude: float
    index: int


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _check_sample_rate(sample_rate: float) -> float:
    rate = float(sample_rate)
    if not math.isfinite(rate) or rate <= 0.0:
        raise ValueError(f"sample_rate = {sample_rate:g} Hz must be > 0 and finite")
    return rate


def _as_signal(signal: ArrayLike, name: str = "signal") -> NDArray[np.float64]:
    array = np.asarray(signal, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D; got shape {array.shape}")
    if array.size < MIN_SAMPLES:
        raise ValueError(f"{name} has {array.size} samples; must have at least {MIN_SAMPLES}")
    bad = np.count_nonzero(~np.isfinite(array))
    if bad:
        raise ValueError(f"{name} must be finite; it has {bad} NaN or infinite samples")
    return array


def _check_detrend(detrend: Detrend) -> None:
    if detrend not in _DETRENDS:
        raise ValueError(f"detrend = {detrend!r} must be one of {_DETRENDS}")


def _window(window: str, n: int) -> NDArray[np.float64]:
    try:
        values = scipy.signal.get_window(window, n, fftbins=True)
    except (ValueError, TypeError) as error:
        raise ValueError(
            f"window = {window!r} is not a window scipy.signal.get_window knows: {error}"
        ) from error
    return np.asarray(values, dtype=np.float64)


def _band_mask(
    frequency: NDArray[np.float64], f_min: float | None, f_max: float | None
) -> tuple[NDArray[np.bool_], float, float]:
    """Return the mask of bins in the band and the band actually used, Hz."""
    if f_min is None:
        positive = frequency[frequency > 0.0]
        low = float(positive[0]) if positive.size else float(frequency[0])
    else:
        low = float(f_min)
    high = float(frequency[-1]) if f_max is None else float(f_max)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"band [f_min, f_max] = [{low:g}, {high:g}] Hz must be finite")
    if high <= low:
        raise ValueError(f"f_max = {high:g} Hz must be > f_min = {low:g} Hz")
    mask = (frequency >= low) & (frequency <= high)
    if np.count_nonzero(mask) < 1:
        raise SignalError(
            f"no spectral bin in the band [{low:g}, {high:g}] Hz; the spectrum "
            f"covers [{frequency[0]:g}, {frequency[-1]:g}] Hz"
        )
    return mask, low, high


def _values(spectrum: Spectrum | PowerSpectrum) -> NDArray[np.float64]:
    return spectrum.amplitude if isinstance(spectrum, Spectrum) else spectrum.density


# --------------------------------------------------------------------------------------------
# spectra
# --------------------------------------------------------------------------------------------


def amplitude_spectrum(
    signal: ArrayLike,
    sample_rate: float,
    window: str = "hann",
    detrend: Detrend = "linear",
    pad_to: int | None = None,
) -> Spectrum:
    """Single-sided amplitude spectrum, corrected for the window's coherent gain.

    A sine of amplitude ``A`` gives a peak of height ``A`` at its frequency: exactly when the
    frequency falls on a bin (to ~1e-6 with the default linear detrend, which removes the
    sine's small projection on a line), and reduced by the window's scalloping loss between
    bins (up to 15 % for Hann at half a bin; ``find_peak(interpolate=True)`` recovers most of
    it, zero-padding with ``pad_to`` the rest). ``amplitude = 2 |X_k| / sum(w)``, with ``X``
    the FFT of the detrended, windowed record and ``w`` the window.

    Parameters
    ----------
    signal : ArrayLike
        Uniformly sampled signal, any unit; at least ``MIN_SAMPLES`` finite samples.
    sample_rate : float
        Samples per second, Hz (or samples per metre for a distance-sampled signal), > 0.
    window : str, default "hann"
        Any name ``scipy.signal.get_window`` accepts; the periodic (DFT-even) form is used.
        Use ``"boxcar"`` (no window) for a transient that decays to zero inside the record,
        such as an impulse or cleat response: a window reshapes the decay envelope and biases
        the half-power damping (a Hann window roughly halves it for an impulse response).
    detrend : {"constant", "linear", None}, default "linear"
        Trend removed before windowing: the mean, a least-squares line, or nothing. Use
        ``None`` for a decaying transient (the fitted line is part of the response).
    pad_to : int, optional
        FFT length; zero-pads the windowed record to ``pad_to >= len(signal)`` samples to
        sample the spectrum more finely (it does not improve the resolution ``1 / duration``).

    Returns
    -------
    Spectrum
        Frequencies ``k * sample_rate / n_fft`` (Hz), ``k = 0 .. n_fft // 2``, and amplitudes in
        the signal unit. The DC and (even ``n_fft``) Nyquist bins are not doubled.

    Raises
    ------
    ValueError
        For a non-positive ``sample_rate``, a short or non-finite signal, an unknown window or
        detrend, or ``pad_to`` shorter than the signal.
    """
    rate = _check_sample_rate(sample_rate)
    x = _as_signal(signal)
    _check_detrend(detrend)
    n = x.size
    n_fft = n if pad_to is None else int(pad_to)
    if n_fft < n:
        raise ValueError(f"pad_to = {pad_to} must be >= the number of samples {n}")
    if detrend is not None:
        x = np.asarray(scipy.signal.detrend(x, type=detrend), dtype=np.float64)
    w = _window(window, n)
    coherent_gain = float(np.sum(w))
    if coherent_gain <= 0.0:
        raise ValueError(f"window = {window!r} has a non-positive sum; cannot scale amplitudes")
    amplitude = np.abs(np.fft.rfft(x * w, n=n_fft)) / coherent_gain
    last = amplitude.size if n_fft % 2 else amplitude.size - 1
    amplitude[1:last] *= 2.0
    frequency = np.fft.rfftfreq(n_fft, d=1.0 / rate)
    return Spectrum(frequency=np.asarray(frequency, dtype=np.float64), amplitude=amplitude)


def _segment_detrend(
    detrend: Detrend,
) -> Literal["constant", False] | Callable[[NDArray[Any]], NDArray[Any]]:
    """Translate a detrend choice into what ``scipy.signal.welch`` takes."""
    if detrend is None:
        return False
    if detrend == "constant":
        return "constant"

    def linear(segments: NDArray[Any]) -> NDArray[Any]:
        return np.asarray(scipy.signal.detrend(segments, type="linear", axis=-1))

    return linear


def _default_segment_length(n: int) -> int:
    """Largest power of two giving at least ~7 half-overlapped segments, at least 256."""
    if n <= 256:
        return n
    return max(256, 1 << math.floor(math.log2(n / 4)))


def power_spectral_density(
    signal: ArrayLike,
    sample_rate: float,
    segment_length: int | None = None,
    overlap: float = 0.5,
    window: str = "hann",
    detrend: Detrend = "constant",
) -> PowerSpectrum:
    """One-sided power spectral density by Welch's method (``scipy.signal.welch``).

    Parseval: the integral of the density over frequency equals the mean-square of the
    (detrended) signal, i.e. its variance with the default ``detrend="constant"``.

    Parameters
    ----------
    signal : ArrayLike
        Uniformly sampled signal, any unit; at least ``MIN_SAMPLES`` finite samples.
    sample_rate : float
        Samples per second, Hz (or samples per metre for a distance-sampled signal), > 0.
    segment_length : int, optional
        Samples per Welch segment, ``MIN_SAMPLES <= segment_length <= len(signal)``. Default:
        the whole record up to 256 samples, otherwise the largest power of two not above a
        quarter of the record (at least 256), i.e. about seven segments at 50 % overlap.
        The frequency resolution is ``sample_rate / segment_length``.
    overlap : float, default 0.5
        Fraction of a segment shared with the next one, ``0 <= overlap < 1``.
    window : str, default "hann"
        Any name ``scipy.signal.get_window`` accepts (periodic form).
    detrend : {"constant", "linear", None}, default "constant"
        Trend removed from each segment.

    Returns
    -------
    PowerSpectrum
        Frequencies (Hz) and density (signal unit**2 / Hz). White noise of variance ``s**2``
        has a level of ``2 s**2 / sample_rate``.

    Raises
    ------
    ValueError
        For invalid arguments (each message names the argument, its value and the rule).
    """
    rate = _check_sample_rate(sample_rate)
    x = _as_signal(signal)
    _check_detrend(detrend)
    n = x.size
    nperseg = _default_segment_length(n) if segment_length is None else int(segment_length)
    if not MIN_SAMPLES <= nperseg <= n:
        raise ValueError(
            f"segment_length = {segment_length} must be in "
            f"[{MIN_SAMPLES}, {n}] (the number of samples)"
        )
    overlap_fraction = float(overlap)
    if not 0.0 <= overlap_fraction < 1.0:
        raise ValueError(f"overlap = {overlap:g} must be in [0, 1)")
    noverlap = min(round(overlap_fraction * nperseg), nperseg - 1)
    _window(window, nperseg)  # validates the name; welch builds the same periodic window
    logger.debug("Welch PSD: %d samples, segments of %d, overlap %d", n, nperseg, noverlap)
    frequency, density = scipy.signal.welch(
        x,
        fs=rate,
        window=window,
        nperseg=nperseg,
        noverlap=noverlap,
        detrend=_segment_detrend(detrend),
        return_onesided=True,
        scaling="density",
    )
    return PowerSpectrum(frequency=np.asarray(frequency), density=np.asarray(density))


# --------------------------------------------------------------------------------------------
# peak and damping
# --------------------------------------------------------------------------------------------


def find_peak(
    spectrum: Spectrum | PowerSpectrum,
    f_min: float | None = None,
    f_max: float | None = None,
    interpolate: bool = True,
) -> Peak:
    """Highest bin of a spectrum in a frequency band, optionally refined between bins.

    Parameters
    ----------
    spectrum : Spectrum or PowerSpectrum
        Amplitude spectrum or PSD; the peak is taken on the amplitude (or the density).
    f_min : float, optional
        Lower band edge, Hz, inclusive. Default: the first bin above 0 Hz, so the DC bin is
        excluded (pass ``f_min=0`` to include it).
    f_max : float, optional
        Upper band edge, Hz, inclusive. Default: the last bin.
    interpolate : bool, default True
        Fit a parabola through the highest bin and its two neighbours (when both lie in the
        band and the three points are concave) and return its vertex: frequency
        ``f_k + p df``, height ``a_k - (a_{k-1} - a_{k+1}) p / 4`` with
        ``p = (a_{k-1} - a_{k+1}) / (2 (a_{k-1} - 2 a_k + a_{k+1}))`` in [-1/2, 1/2].

    Returns
    -------
    Peak
        Frequency (Hz), height (spectrum unit) and index of the highest bin.

    Raises
    ------
    ValueError
        For an empty or reversed band.
    SignalError
        When no bin lies in the band.
    """
    frequency = spectrum.frequency
    values = _values(spectrum)
    mask, _, _ = _band_mask(frequency, f_min, f_max)
    candidates = np.flatnonzero(mask)
    index = int(candidates[np.argmax(values[candidates])])
    peak_frequency = float(frequency[index])
    peak_value = float(values[index])
    if interpolate and 0 < index < frequency.size - 1 and mask[index - 1] and mask[index + 1]:
        a, b, c = values[index - 1], values[index], values[index + 1]
        curvature = a - 2.0 * b + c
        if curvature < 0.0:
            p = float(np.clip(0.5 * (a - c) / curvature, -0.5, 0.5))
            spacing = (
                frequency[index + 1] - frequency[index]
                if p > 0
                else (frequency[index] - frequency[index - 1])
            )
            peak_frequency = float(frequency[index] + p * spacing)
            peak_value = float(b - 0.25 * (a - c) * p)
    return Peak(frequency=peak_frequency, amplitude=peak_value, index=index)


def half_power_damping(
    spectrum: Spectrum | PowerSpectrum,
    f_min: float | None = None,
    f_max: float | None = None,
) -> float:
    """Damping ratio of the highest resonance in a band by the half-power bandwidth method.

    ``zeta = (f2 - f1) / (2 f_peak)``, where ``f1 < f_peak < f2`` are the nearest frequencies
    either side of the peak at which the amplitude falls to ``peak / sqrt(2)`` (the density
    to ``peak / 2`` for a PowerSpectrum), each found by linear interpolation between the two
    bins that bracket the crossing. The peak is the parabolically interpolated one
    (``find_peak(interpolate=True)``).

    The estimate is accurate to O(zeta**2) for a lightly damped, well separated mode and
    needs several bins inside the bandwidth ``2 zeta f_peak``: a record of duration ``T`` has
    bins ``1 / T`` apart. For an impulse or transient response use
    ``amplitude_spectrum(..., window="boxcar", detrend=None)`` on a record long enough for the
    response to decay: any taper reshapes the decay envelope and biases ``zeta`` (a Hann
    window on an impulse response underestimates it by about half).

    Parameters
    ----------
    spectrum : Spectrum or PowerSpectrum
        Amplitude spectrum (or PSD) around the resonance.
    f_min, f_max : float, optional
        Band searched for the peak and both crossings, Hz; defaults as in `find_peak`.

    Returns
    -------
    float
        Damping ratio zeta, dimensionless (fraction of critical).

    Raises
    ------
    SignalError
        When the amplitude does not fall to the half-power level on one side of the peak
        inside the band (for instance a peak at the band edge); the message gives the band
        and the peak.
    """
    frequency = spectrum.frequency
    values = _values(spectrum)
    mask, low, high = _band_mask(frequency, f_min, f_max)
    peak = find_peak(spectrum, f_min=f_min, f_max=f_max, interpolate=True)
    level = peak.amplitude / (math.sqrt(2.0) if isinstance(spectrum, Spectrum) else 2.0)
    below = mask & (values < level)
    k = peak.index
    where = (
        f"band [{low:g}, {high:g}] Hz, peak {peak.amplitude:g} at {peak.frequency:g} Hz, "
        f"half-power level {level:g}"
    )

    left = np.flatnonzero(below[:k])
    if left.size == 0:
        raise SignalError(
            f"no half-power crossing below the peak: {where}; widen the band "
            "towards lower frequencies"
        )
    j = int(left[-1])
    f1 = _crossing(frequency[j], frequency[j + 1], values[j], values[j + 1], level)

    right = np.flatnonzero(below[k + 1 :])
    if right.size == 0:
        raise SignalError(
            f"no half-power crossing above the peak: {where}; widen the band "
            "towards higher frequencies"
        )
    j = k + 1 + int(right[0])
    f2 = _crossing(frequency[j - 1], frequency[j], values[j - 1], values[j], level)
    return float((f2 - f1) / (2.0 * peak.frequency))


def _crossing(f_a: float, f_b: float, v_a: float, v_b: float, level: float) -> float:
    """Frequency where the straight line through (f_a, v_a), (f_b, v_b) reaches ``level``."""
    if v_b == v_a:
        return 0.5 * (f_a + f_b)
    return float(f_a + (level - v_a) * (f_b - f_a) / (v_b - v_a))


# --------------------------------------------------------------------------------------------
# correlation
# --------------------------------------------------------------------------------------------


def _as_series(
    time: ArrayLike, values: ArrayLike, label: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    t = np.asarray(time, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.ndim != 1 or v.ndim != 1:
        raise ValueError(
            f"time_{label} and values_{label} must be 1-D; got shapes {t.shape} and {v.shape}"
        )
    if t.size != v.size:
        raise ValueError(
            f"time_{label} has {t.size} samples but values_{label} has {v.size}; they must match"
        )
    if t.size < 2:
        raise ValueError(f"values_{label} has {t.size} samples; must have at least 2")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ValueError(f"time_{label} and values_{label} must be finite")
    if np.any(np.diff(t) <= 0.0):
        raise ValueError(f"time_{label} must be strictly increasing")
    return t, v


def correlation(
    time_a: ArrayLike,
    values_a: ArrayLike,
    time_b: ArrayLike,
    values_b: ArrayLike,
    n_points: int | None = None,
) -> float:
    """Pearson correlation of two sampled signals on their common interval.

    Both signals are linearly interpolated onto a uniform grid spanning the overlap
    ``[max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])]`` and correlated there. The abscissa may be
    time (s) or distance (m), as long as both signals use the same one.

    Parameters
    ----------
    time_a, values_a : ArrayLike
        Abscissa (s or m, strictly increasing) and values of the first signal.
    time_b, values_b : ArrayLike
        The same for the second signal; its grid may differ from the first one.
    n_points : int, optional
        Points of the common grid, >= 3. Default: the larger number of samples either signal
        has inside the overlap (at least 3).

    Returns
    -------
    float
        Pearson correlation coefficient, in [-1, 1].

    Raises
    ------
    ValueError
        For mismatched, non-finite or non-increasing inputs, or ``n_points < 3``.
    SignalError
        When the two abscissae do not overlap, or a signal is constant over the overlap.
    """
    t_a, v_a = _as_series(time_a, values_a, "a")
    t_b, v_b = _as_series(time_b, values_b, "b")
    start = max(t_a[0], t_b[0])
    stop = min(t_a[-1], t_b[-1])
    if stop <= start:
        raise SignalError(
            f"signals do not overlap: a spans [{t_a[0]:g}, {t_a[-1]:g}], "
            f"b spans [{t_b[0]:g}, {t_b[-1]:g}]"
        )
    if n_points is None:
        inside_a = np.count_nonzero((t_a >= start) & (t_a <= stop))
        inside_b = np.count_nonzero((t_b >= start) & (t_b <= stop))
        count = max(int(inside_a), int(inside_b), 3)
    else:
        count = int(n_points)
        if count < 3:
            raise ValueError(f"n_points = {n_points} must be >= 3")
    grid = np.linspace(start, stop, count)
    a = np.interp(grid, t_a, v_a)
    b = np.interp(grid, t_b, v_b)
    for label, interpolated in (("a", a), ("b", b)):
        scale = float(np.max(np.abs(interpolated)))
        if float(np.ptp(interpolated)) <= 1e-12 * scale or scale == 0.0:
            raise SignalError(
                f"values_{label} is constant over the overlap [{start:g}, "
                f"{stop:g}]; the correlation is undefined"
            )
    a -= a.mean()
    b -= b.mean()
    norm_a = float(np.sqrt(np.dot(a, a)))
    norm_b = float(np.sqrt(np.dot(b, b)))
    return float(np.clip(np.dot(a, b) / (norm_a * norm_b), -1.0, 1.0))


# --------------------------------------------------------------------------------------------
# third-octave bands
# --------------------------------------------------------------------------------------------


def _nominal(k: NDArray[np.int64]) -> NDArray[np.float64]:
    """Nominal centre frequency (Hz) of the base-10 third-octave band of index ``k``."""
    decade, step = np.divmod(k, 10)
    mantissa = np.asarray(_NOMINAL_DECADE)[step]
    exponent = decade + 2  # k = 0 -> 10 * 10**2 = 1000 Hz
    scale = np.where(exponent >= 0, 10.0 ** np.maximum(exponent, 0), 1.0)
    divisor = np.where(exponent < 0, 10.0 ** np.maximum(-exponent, 0), 1.0)
    return np.asarray(mantissa * scale / divisor, dtype=np.float64)


def third_octave_bands(f_min: float, f_max: float) -> pd.DataFrame:
    """Base-10 third-octave bands (IEC 61260-1) whose centre lies in a frequency range.

    Exact centres ``f_c = 1000 * 10**(k / 10)`` Hz for integer ``k``; edges
    ``f_c * 10**(-1/20)`` and ``f_c * 10**(1/20)``, so neighbouring bands share an edge. A band
    is included when its exact centre or its nominal centre (ISO 266: 12.5, 16, 20, 25, 31.5,
    40, 50, 63, 80, 100 ... Hz) lies in ``[f_min, f_max]``: ``third_octave_bands(20, 400)``
    gives the 14 bands labelled 20 to 400 Hz although their exact centres are 19.95 and
    398.1 Hz.

    Parameters
    ----------
    f_min, f_max : float
        Range of band centres, Hz (cycles per metre for spatial bands), ``0 < f_min <= f_max``.

    Returns
    -------
    pandas.DataFrame
        One row per band, increasing: ``center_Hz`` (exact), ``nominal_Hz``, ``lower_Hz``,
        ``upper_Hz``.

    Raises
    ------
    ValueError
        For a non-positive, non-finite or reversed range.
    SignalError
        When no band centre lies in the range.
    """
    low, high = float(f_min), float(f_max)
    if not math.isfinite(low) or low <= 0.0:
        raise ValueError(f"f_min = {f_min:g} Hz must be > 0 and finite")
    if not math.isfinite(high) or high < low:
        raise ValueError(f"f_max = {f_max:g} Hz must be >= f_min = {f_min:g} Hz and finite")
    k_low = math.floor(10.0 * math.log10(low / 1000.0)) - 1
    k_high = math.ceil(10.0 * math.log10(high / 1000.0)) + 1
    k = np.arange(k_low, k_high + 1, dtype=np.int64)
    center = 1000.0 * 10.0 ** (k / 10.0)
    nominal = _nominal(k)
    slack = 1e-9
    lo, hi = low * (1.0 - slack), high * (1.0 + slack)
    keep = ((center >= lo) & (center <= hi)) | ((nominal >= lo) & (nominal <= hi))
    if not np.any(keep):
        raise SignalError(f"no third-octave band centre in [{low:g}, {high:g}] Hz")
    center = center[keep]
    half = 10.0 ** (1.0 / 20.0)
    return pd.DataFrame(
        {
            "center_Hz": center,
            "nominal_Hz": nominal[keep],
            "lower_Hz": center / half,
            "upper_Hz": center * half,
        }
    )


def _cumulative_integral(
    frequency: NDArray[np.float64], density: NDArray[np.float64], at: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Integral of the piecewise-linear density from ``frequency[0]`` to each of ``at``."""
    steps = np.diff(frequency) * 0.5 * (density[1:] + density[:-1])
    cumulative = np.concatenate(([0.0], np.cumsum(steps)))
    i = np.clip(np.searchsorted(frequency, at, side="right") - 1, 0, frequency.size - 2)
    value_at = np.interp(at, frequency, density)
    partial = (at - frequency[i]) * 0.5 * (density[i] + value_at)
    return np.asarray(cumulative[i] + partial, dtype=np.float64)


def band_levels(
    psd: PowerSpectrum,
    f_min: float,
    f_max: float,
    reference: float = 1.0,
) -> pd.DataFrame:
    """Power and level in each third-octave band of a power spectral density.

    The band power is the integral of the density over the band, the density being taken as
    linear between bins (trapezoid rule, with partial bins at the band edges from linear
    interpolation), so band powers add up exactly to the integral over the covered range.
    The level is ``10 log10(power / reference**2)`` dB.

    Parameters
    ----------
    psd : PowerSpectrum
        One-sided density, unit**2 / Hz; must cover the edges of every band.
    f_min, f_max : float
        Range of band centres, Hz, as in `third_octave_bands`.
    reference : float, default 1.0
        Reference amplitude (signal unit), > 0; e.g. 2e-5 Pa for sound pressure level.

    Returns
    -------
    pandas.DataFrame
        Columns ``center_Hz``, ``nominal_Hz``, ``lower_Hz``, ``upper_Hz`` (Hz), ``power``
        (unit**2) and ``level_dB`` (dB re ``reference``; ``-inf`` for zero power).

    Raises
    ------
    ValueError
        For a non-positive reference or an invalid range.
    SignalError
        When the density does not cover the outer band edges.
    """
    ref = float(reference)
    if not math.isfinite(ref) or ref <= 0.0:
        raise ValueError(f"reference = {reference:g} must be > 0 and finite")
    bands = third_octave_bands(f_min, f_max)
    frequency, density = psd.frequency, psd.density
    lower = bands["lower_Hz"].to_numpy(dtype=np.float64)
    upper = bands["upper_Hz"].to_numpy(dtype=np.float64)
    if frequency.size < 2 or lower[0] < frequency[0] or upper[-1] > frequency[-1]:
        raise SignalError(
            f"the PSD covers [{frequency[0]:g}, {frequency[-1]:g}] Hz but the "
            f"bands span [{lower[0]:g}, {upper[-1]:g}] Hz; raise the sample "
            "rate or narrow [f_min, f_max]"
        )
    power = _cumulative_integral(frequency, density, upper) - _cumulative_integral(
        frequency, density, lower
    )
    power = np.maximum(power, 0.0)
    with np.errstate(divide="ignore"):
        level = 10.0 * np.log10(power / ref**2)
    result = bands.copy()
    result["power"] = power
    result["level_dB"] = level
    return result
