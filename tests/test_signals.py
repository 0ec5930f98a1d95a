"""Specifications of tiremodels.signals against analytic answers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from numpy.typing import NDArray

from tiremodels.signals import (
    Peak,
    PowerSpectrum,
    SignalError,
    Spectrum,
    amplitude_spectrum,
    band_levels,
    correlation,
    find_peak,
    half_power_damping,
    power_spectral_density,
    third_octave_bands,
)

FS = 1000.0  # Hz


def sine(
    amplitude: float, frequency: float, n: int, fs: float = FS, phase: float = 0.3
) -> NDArray[np.float64]:
    t = np.arange(n) / fs
    return np.asarray(amplitude * np.sin(2.0 * np.pi * frequency * t + phase))


def sdof_impulse_response(
    f_n: float, zeta: float, fs: float, duration: float
) -> tuple[NDArray[np.float64], float]:
    """x(t) = exp(-zeta w t) sin(w_d t), and the damped natural frequency f_d (Hz)."""
    omega = 2.0 * np.pi * f_n
    omega_d = omega * math.sqrt(1.0 - zeta**2)
    t = np.arange(round(duration * fs)) / fs
    return np.exp(-zeta * omega * t) * np.sin(omega_d * t), omega_d / (2.0 * np.pi)


# ------------------------------------------------------------------------------ amplitude


def test_sine_on_a_bin_gives_its_amplitude_and_frequency_exactly() -> None:
    spectrum = amplitude_spectrum(sine(3.0, 40.0, 1000), FS)
    peak = find_peak(spectrum)
    assert peak.frequency == pytest.approx(40.0, rel=1e-6)
    assert peak.amplitude == pytest.approx(3.0, rel=1e-5)
    assert spectrum.frequency[peak.index] == pytest.approx(40.0)


@pytest.mark.parametrize("n", [1010, 1012])  # 40 Hz falls 0.40 and 0.48 bins off a bin
def test_sine_off_a_bin_gives_its_frequency_within_1_percent_with_interpolation(n: int) -> None:
    spectrum = amplitude_spectrum(sine(3.0, 40.0, n), FS)
    peak = find_peak(spectrum, interpolate=True)
    assert peak.frequency == pytest.approx(40.0, rel=0.01)
    # the Hann scalloping loss (up to 15 % at half a bin) is only partly recovered ...
    assert peak.amplitude == pytest.approx(3.0, rel=0.07)


@pytest.mark.parametrize("n", [1010, 1012])
def test_sine_off_a_bin_with_zero_padding_gives_its_amplitude_within_1_percent(n: int) -> None:
    # ... zero-padding samples the window's main lobe finely enough for 1 %
    peak = find_peak(amplitude_spectrum(sine(3.0, 40.0, n), FS, pad_to=8 * n))
    assert peak.frequency == pytest.approx(40.0, rel=0.001)
    assert peak.amplitude == pytest.approx(3.0, rel=0.01)


def test_amplitude_spectrum_frequencies_are_the_rfft_grid() -> None:
    spectrum = amplitude_spectrum(np.ones(64) + sine(1.0, 100.0, 64), FS, pad_to=100)
    np.testing.assert_allclose(spectrum.frequency, np.fft.rfftfreq(100, 1.0 / FS))
    frame = spectrum.to_frame()
    assert list(frame.columns) == ["frequency_Hz", "amplitude"]
    assert len(frame) == 51


def test_constant_detrend_keeps_a_ramp_and_none_keeps_the_mean() -> None:
    x = np.full(128, 2.0)
    kept = amplitude_spectrum(x, FS, window="boxcar", detrend=None)
    removed = amplitude_spectrum(x, FS, window="boxcar", detrend="constant")
    assert kept.amplitude[0] == pytest.approx(2.0)
    assert removed.amplitude[0] == pytest.approx(0.0, abs=1e-12)


def test_a_distance_sampled_signal_gives_cycles_per_metre() -> None:
    # 10 samples per metre, wavelength 0.5 m -> 2 cycles/m
    x = sine(0.01, 2.0, 500, fs=10.0)
    peak = find_peak(amplitude_spectrum(x, 10.0))
    assert peak.frequency == pytest.approx(2.0, rel=1e-6)
    assert peak.amplitude == pytest.approx(0.01, rel=1e-4)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sample_rate": -5.0}, r"sample_rate = -5 Hz must be > 0"),
        ({"sample_rate": 0.0}, r"sample_rate = 0 Hz must be > 0"),
        ({"signal": [1.0, 2.0]}, r"signal has 2 samples; must have at least 4"),
        ({"signal": [1.0, np.nan, 2.0, 3.0, 4.0]}, r"signal must be finite"),
        ({"signal": np.ones((4, 4))}, r"signal must be 1-D"),
        ({"window": "no-such-window"}, r"window = 'no-such-window'"),
        ({"detrend": "quadratic"}, r"detrend = 'quadratic' must be one of"),
        ({"pad_to": 10}, r"pad_to = 10 must be >= the number of samples 64"),
    ],
)
def test_amplitude_spectrum_rejects_bad_input_naming_argument_value_and_rule(
    kwargs: dict[str, object], message: str
) -> None:
    arguments: dict[str, object] = {"signal": np.sin(np.arange(64.0)), "sample_rate": FS}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        amplitude_spectrum(**arguments)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ SDOF


@pytest.mark.parametrize("zeta", [0.02, 0.05])
def test_damped_sdof_response_gives_frequency_and_damping_within_2_percent(zeta: float) -> None:
    x, f_d = sdof_impulse_response(f_n=50.0, zeta=zeta, fs=1000.0, duration=20.0)
    spectrum = amplitude_spectrum(x, 1000.0, window="boxcar", detrend=None)
    peak = find_peak(spectrum, f_min=10.0, f_max=200.0)
    damping = half_power_damping(spectrum, f_min=10.0, f_max=200.0)
    assert peak.frequency == pytest.approx(f_d, rel=0.02)
    assert damping == pytest.approx(zeta, rel=0.02)
    # measured: frequency -0.02 % / -0.12 %, damping +0.09 % / +0.49 % (zeta 0.02 / 0.05)
    assert peak.frequency == pytest.approx(f_d, rel=0.002)
    assert damping == pytest.approx(zeta, rel=0.006)


def test_half_power_damping_of_a_psd_uses_half_the_peak_density() -> None:
    x, _ = sdof_impulse_response(f_n=50.0, zeta=0.03, fs=1000.0, duration=20.0)
    spectrum = amplitude_spectrum(x, 1000.0, window="boxcar", detrend=None)
    squared = PowerSpectrum(spectrum.frequency, spectrum.amplitude**2)
    assert half_power_damping(squared, 10.0, 200.0) == pytest.approx(
        half_power_damping(spectrum, 10.0, 200.0), rel=0.01
    )


def test_half_power_damping_fails_clearly_when_the_peak_is_at_the_band_edge() -> None:
    x, _ = sdof_impulse_response(f_n=50.0, zeta=0.02, fs=1000.0, duration=20.0)
    spectrum = amplitude_spectrum(x, 1000.0, window="boxcar", detrend=None)
    with pytest.raises(SignalError, match=r"no half-power crossing below the peak: band \[50"):
        half_power_damping(spectrum, f_min=50.0, f_max=200.0)
    with pytest.raises(SignalError, match=r"above the peak: band \[10, 49\.5\] Hz, peak"):
        half_power_damping(spectrum, f_min=10.0, f_max=49.5)


def test_find_peak_excludes_dc_by_default_and_honours_the_band() -> None:
    x = 10.0 + sine(1.0, 50.0, 1000) + sine(2.0, 200.0, 1000)
    # boxcar: with a Hann window the undetrended mean would leak into the first bin
    spectrum = amplitude_spectrum(x, FS, window="boxcar", detrend=None)
    assert find_peak(spectrum).frequency == pytest.approx(200.0)
    assert find_peak(spectrum, f_min=0.0).frequency == pytest.approx(0.0)
    banded = find_peak(spectrum, f_min=20.0, f_max=100.0, interpolate=False)
    assert banded == Peak(frequency=50.0, amplitude=banded.amplitude, index=50)
    with pytest.raises(ValueError, match=r"f_max = 10 Hz must be > f_min = 20 Hz"):
        find_peak(spectrum, f_min=20.0, f_max=10.0)
    with pytest.raises(SignalError, match=r"no spectral bin in the band"):
        find_peak(spectrum, f_min=20.2, f_max=20.8)


# ------------------------------------------------------------------------------ Welch


def test_welch_psd_of_white_noise_has_level_2_variance_over_rate_and_integrates_to_it() -> None:
    sigma = 2.0
    x = np.random.default_rng(1).normal(0.0, sigma, 2**16)
    psd = power_spectral_density(x, FS)
    assert np.mean(psd.density[1:-1]) == pytest.approx(2.0 * sigma**2 / FS, rel=0.03)
    assert np.trapezoid(psd.density, psd.frequency) == pytest.approx(np.var(x), rel=0.01)
    assert list(psd.to_frame().columns) == ["frequency_Hz", "psd"]


def test_welch_psd_of_a_sine_integrates_to_half_its_amplitude_squared() -> None:
    psd = power_spectral_density(sine(3.0, 40.0, 2**14), FS)
    assert np.trapezoid(psd.density, psd.frequency) == pytest.approx(4.5, rel=0.01)
    assert find_peak(psd).frequency == pytest.approx(40.0, rel=0.01)


def test_welch_segment_length_sets_the_resolution() -> None:
    psd = power_spectral_density(np.random.default_rng(2).normal(size=4096), FS, 512, 0.75)
    assert psd.frequency[1] == pytest.approx(FS / 512)
    assert psd.frequency.size == 257


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"segment_length": 2}, r"segment_length = 2 must be in \[4, 1000\]"),
        ({"segment_length": 2000}, r"segment_length = 2000 must be in"),
        ({"overlap": 1.0}, r"overlap = 1 must be in \[0, 1\)"),
        ({"sample_rate": -5.0}, r"sample_rate = -5 Hz must be > 0"),
    ],
)
def test_psd_rejects_bad_input(kwargs: dict[str, object], message: str) -> None:
    arguments: dict[str, object] = {"signal": np.sin(np.arange(1000.0)), "sample_rate": FS}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        power_spectral_density(**arguments)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ correlation


def test_correlation_of_identical_and_negated_signals_is_plus_and_minus_one() -> None:
    t = np.linspace(0.0, 1.0, 501)
    x = np.sin(2 * np.pi * 3 * t) + 0.3 * t
    assert correlation(t, x, t, x) == pytest.approx(1.0)
    assert correlation(t, x, t, -x) == pytest.approx(-1.0)


@pytest.mark.parametrize("phase", [0.0, 0.5, 1.2, np.pi / 2, 2.5])
def test_correlation_of_phase_shifted_sines_is_cos_phase(phase: float) -> None:
    t = np.linspace(0.0, 2.0, 4001)  # 10 whole periods of 5 Hz
    a = np.sin(2 * np.pi * 5 * t)
    b = np.sin(2 * np.pi * 5 * t + phase)
    assert correlation(t, a, t, b) == pytest.approx(math.cos(phase), abs=1e-3)


def test_correlation_handles_different_grids_on_their_overlap() -> None:
    t_a = np.linspace(-1.0, 2.0, 3001)
    t_b = np.sort(np.random.default_rng(3).uniform(0.0, 3.0, 2000))

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.sin(2 * np.pi * 2 * t))

    assert correlation(t_a, f(t_a), t_b, f(t_b)) == pytest.approx(1.0, abs=1e-3)
    assert correlation(t_a, f(t_a), t_b, f(t_b), n_points=50) == pytest.approx(1.0, abs=1e-2)


def test_correlation_errors_for_no_overlap_and_constant_input() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(SignalError, match=r"do not overlap"):
        correlation(t, t, t + 2.0, t)
    with pytest.raises(SignalError, match=r"values_b is constant over the overlap"):
        correlation(t, t, t, np.full(11, 3.0))
    with pytest.raises(SignalError, match=r"values_a is constant"):
        correlation(t, np.zeros(11), t, t)
    with pytest.raises(ValueError, match=r"time_a has 11 samples but values_a has 10"):
        correlation(t, t[:-1], t, t)
    with pytest.raises(ValueError, match=r"time_b must be strictly increasing"):
        correlation(t, t, t[::-1], t)
    with pytest.raises(ValueError, match=r"n_points = 2 must be >= 3"):
        correlation(t, t, t, t, n_points=2)


# ------------------------------------------------------------------------------ bands


def test_third_octave_bands_20_to_400_hz_are_the_14_nominal_bands() -> None:
    bands = third_octave_bands(20.0, 400.0)
    assert list(bands.columns) == ["center_Hz", "nominal_Hz", "lower_Hz", "upper_Hz"]
    assert bands["nominal_Hz"].tolist() == [
        20,
        25,
        31.5,
        40,
        50,
        63,
        80,
        100,
        125,
        160,
        200,
        250,
        315,
        400,
    ]
    assert bands["center_Hz"].iloc[0] == pytest.approx(19.953, rel=1e-4)
    assert bands["center_Hz"].iloc[-1] == pytest.approx(398.11, rel=1e-4)
    np.testing.assert_allclose(bands["lower_Hz"].iloc[1:], bands["upper_Hz"].iloc[:-1])
    np.testing.assert_allclose(bands["upper_Hz"] / bands["lower_Hz"], 10.0**0.1)
    np.testing.assert_allclose(np.sqrt(bands["upper_Hz"] * bands["lower_Hz"]), bands["center_Hz"])


def test_third_octave_nominal_labels_follow_the_standard_series() -> None:
    nominal = third_octave_bands(1.0, 20000.0)["nominal_Hz"].tolist()
    assert nominal[:11] == [1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10]
    assert nominal[-4:] == [10000, 12500, 16000, 20000]
    assert third_octave_bands(1000.0, 1000.0)["center_Hz"].tolist() == [1000.0]


def test_third_octave_bands_reject_bad_ranges() -> None:
    with pytest.raises(ValueError, match=r"f_min = 0 Hz must be > 0"):
        third_octave_bands(0.0, 100.0)
    with pytest.raises(ValueError, match=r"f_max = 10 Hz must be >= f_min = 100 Hz"):
        third_octave_bands(100.0, 10.0)
    with pytest.raises(SignalError, match=r"no third-octave band centre"):
        third_octave_bands(105.0, 110.0)


def test_band_levels_of_a_flat_density_are_proportional_to_bandwidth() -> None:
    frequency = np.linspace(0.0, 1000.0, 2001)
    psd = PowerSpectrum(frequency, np.full_like(frequency, 0.01))
    levels = band_levels(psd, 20.0, 400.0, reference=0.1)
    width = levels["upper_Hz"] - levels["lower_Hz"]
    np.testing.assert_allclose(levels["power"], 0.01 * width, rtol=1e-12)
    np.testing.assert_allclose(levels["level_dB"], 10 * np.log10(0.01 * width / 0.01))
    assert list(levels.columns) == [
        "center_Hz",
        "nominal_Hz",
        "lower_Hz",
        "upper_Hz",
        "power",
        "level_dB",
    ]


def test_band_levels_of_white_noise_add_up_to_the_integral_over_the_covered_range() -> None:
    x = np.random.default_rng(4).normal(0.0, 1.0, 2**18)
    psd = power_spectral_density(x, 2000.0, segment_length=4096)
    levels = band_levels(psd, 20.0, 400.0)
    per_hz = levels["power"] / (levels["upper_Hz"] - levels["lower_Hz"])
    np.testing.assert_allclose(per_hz, 2.0 / 2000.0, rtol=0.08)

    low, high = levels["lower_Hz"].iloc[0], levels["upper_Hz"].iloc[-1]
    fine = np.linspace(low, high, 200001)
    integral = np.trapezoid(np.interp(fine, psd.frequency, psd.density), fine)
    assert levels["power"].sum() == pytest.approx(integral, rel=1e-4)


def test_band_levels_need_a_psd_that_covers_the_bands() -> None:
    psd = power_spectral_density(np.random.default_rng(5).normal(size=4096), 500.0)
    with pytest.raises(SignalError, match=r"the PSD covers \[0, 250\] Hz but the bands span"):
        band_levels(psd, 20.0, 400.0)
    with pytest.raises(ValueError, match=r"reference = 0 must be > 0"):
        band_levels(psd, 20.0, 100.0, reference=0.0)


# ------------------------------------------------------------------------------ containers


def test_spectra_are_read_only_validated_copies() -> None:
    amplitude = np.array([0.0, 1.0, 0.5])
    spectrum = Spectrum(np.array([0.0, 1.0, 2.0]), amplitude)
    amplitude[1] = 99.0
    assert spectrum.amplitude[1] == 1.0
    with pytest.raises(ValueError, match=r"read-only"):
        spectrum.amplitude[0] = 1.0
    with pytest.raises(ValueError, match=r"frequency must be strictly increasing"):
        Spectrum(np.array([0.0, 2.0, 1.0]), amplitude)
    with pytest.raises(ValueError, match=r"density has shape \(2,\); must match"):
        PowerSpectrum(np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"amplitude must be >= 0"):
        Spectrum(np.array([0.0, 1.0]), np.array([1.0, -1.0]))
    assert isinstance(spectrum.to_frame(), pd.DataFrame)
