"""Road profiles: flat, cleats, steps, sampled, ISO 8608 random, coarse texture, OpenCRG.

Every road is a frozen, hashable value that maps the travelled distance ``x`` [m] along
the road to the surface height ``z`` [m], z up (ISO-W axes)::

    road.height(x)      # vectorised, same shape as x
    road.x_range        # (x_start, x_end) where the road is defined [m]
    road.describe()     # one line for titles and logs
    road.plot()         # matplotlib Figure of z [mm] over x [m]

Random roads (:class:`ISO8608Road`, :class:`TextureRoad`) are built once at construction
from a seed and are deterministic; they are periodic with period ``length``. Sampled
and CRG roads hold their end values outside ``x_range``. See ``docs/theory/roads.md``
for the equations.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_finite, require_non_negative, require_positive
from tiremodels.io.crg import CRGData, read_crg

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "ISO8608_CLASSES",
    "ISO8608_N0",
    "THIRD_OCTAVE_BANDWIDTH",
    "AveragedRoad",
    "CRGRoad",
    "ExactlyAveraged",
    "FlatRoad",
    "ISO8608Road",
    "RectangularCleat",
    "Road",
    "SampledRoad",
    "StepRoad",
    "TextureRoad",
    "TrapezoidCleat",
    "TriangleCleat",
    "high_pass",
    "iso8608_psd",
    "parse_road_spec",
    "plot_road",
    "psd_to_texture_level",
    "texture_level_to_psd",
]

logger = logging.getLogger(__name__)

#: Reference spatial frequency of ISO 8608 [cycles/m].
ISO8608_N0 = 0.1
#: ISO 8608 road classes -> G_d(n0) [m^3]: 16e-6 * 4**k for A, B, C, ... H.
ISO8608_CLASSES: Mapping[str, float] = {
    name: 16e-6 * 4.0**index for index, name in enumerate("ABCDEFGH")
}
#: Relative bandwidth of a third-octave band, (2**(1/6) - 2**(-1/6)) = 0.2316.
THIRD_OCTAVE_BANDWIDTH = 2.0 ** (1.0 / 6.0) - 2.0 ** (-1.0 / 6.0)
#: Reference displacement of texture levels [m] (ISO 13473-4: dB re 1e-6 m).
TEXTURE_REFERENCE = 1e-6


@runtime_checkable
class Road(Protocol):
    """What every road offers: heights along the travelled distance x [m]."""

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Surface height z [m] at travelled distance ``x`` [m]; same shape as ``x``."""
        ...

    @property
    def x_range(self) -> tuple[float, float]:
        """Interval of x [m] where the road is defined (may be infinite)."""
        ...

    def describe(self) -> str:
        """One-line description for titles and logs."""
        ...


@runtime_checkable
class ExactlyAveraged(Protocol):
    """A road that gives its exact moving average (profiles linear between samples)."""

    def average(self, x: ArrayLike, width: float) -> NDArray[np.float64]:
        """Mean height [m] over ``[x - width / 2, x + width / 2]``; same shape as ``x``."""
        ...


# --------------------------------------------------------------------------- helpers


def _as_float_array(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=np.float64)


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def _mm(value: float) -> str:
    return f"{value * 1e3:g} mm"


def _set_fields(instance: object, **values: float) -> None:
    """Set the fields of a frozen dataclass from a hand-written ``__init__``."""
    for name, value in values.items():
        object.__setattr__(instance, name, float(value))


class _Plottable:
    """Mixin giving every road a ``plot`` method."""

    def plot(self, x: ArrayLike | None = None, ax: Axes | None = None) -> Figure:
        """Plot height [mm] over x [m]; see :func:`plot_road`."""
        return plot_road(cast(Road, self), x=x, ax=ax)


# --------------------------------------------------------------------------- simple shapes


@dataclass(frozen=True)
class FlatRoad(_Plottable):
    """A flat road at constant height.

    Parameters
    ----------
    level : float
        Height of the surface [m].
    """

    level: float = 0.0

    def __post_init__(self) -> None:
        require_finite("level", self.level, "m")

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m]: ``level`` everywhere."""
        return np.full_like(_as_float_array(x), self.level)

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, inf)``."""
        return (-math.inf, math.inf)

    def describe(self) -> str:
        """One-line description."""
        return f"flat road at z={_mm(self.level)}"

    @property
    def feature_extent(self) -> tuple[float, float]:
        """Default plotting window [m]."""
        return (0.0, 1.0)


@dataclass(frozen=True, init=False)
class TrapezoidCleat(_Plottable):
    """A trapezoidal cleat on a flat road (z = 0 away from the cleat).

    The surface is 0 before ``start``, rises linearly to ``height`` over
    ``ramp_length``, stays at ``height`` over ``top_length`` and falls back to 0 over
    another ``ramp_length``. Its cross-section area is ``height * (top_length +
    ramp_length)``. Cleats are bumps (``height > 0``); use :class:`StepRoad` or
    :class:`SampledRoad` for depressions.

    Parameters
    ----------
    height : float
        Cleat height [m], > 0.
    top_length : float
        Length of the flat top [m], >= 0 (0 gives a triangle).
    ramp_length : float
        Length of each ramp [m], > 0 (use :class:`RectangularCleat` for vertical flanks).
    start : float
        x where the up-ramp begins [m].
    Notes
    -----
    The height is stored as ``cleat_height`` because ``height(x)`` is the :class:`Road` method.
    """

    cleat_height: float
    top_length: float
    ramp_length: float
    start: float = 0.0

    def __init__(
        self, height: float, top_length: float, ramp_length: float, start: float = 0.0
    ) -> None:
        require_positive("height", height, "m")
        require_non_negative("top_length", top_length, "m")
        require_positive("ramp_length", ramp_length, "m")
        require_finite("start", start, "m")
        _set_fields(
            self, cleat_height=height, top_length=top_length, ramp_length=ramp_length, start=start
        )

    @property
    def end(self) -> float:
        """x where the down-ramp ends [m]."""
        return self.start + 2.0 * self.ramp_length + self.top_length

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m]."""
        xs = _as_float_array(x)
        rising = (xs - self.start) / self.ramp_length
        falling = (self.end - xs) / self.ramp_length
        result: NDArray[np.float64] = self.cleat_height * np.clip(np.minimum(rising, falling), 0, 1)
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, inf)``: flat at 0 away from the cleat."""
        return (-math.inf, math.inf)

    @property
    def feature_extent(self) -> tuple[float, float]:
        """x interval [m] occupied by the cleat."""
        return (self.start, self.end)

    def describe(self) -> str:
        """One-line description."""
        return (
            f"trapezoid cleat h={_mm(self.cleat_height)}, top {_mm(self.top_length)}, "
            f"ramps {_mm(self.ramp_length)} at x={self.start:.3f} m"
        )


@dataclass(frozen=True, init=False)
class TriangleCleat(_Plottable):
    """A triangular (isosceles) cleat on a flat road.

    Parameters
    ----------
    height : float
        Apex height [m], > 0.
    base_length : float
        Length of the base [m], > 0; the apex is at ``start + base_length / 2``.
    start : float
        x where the cleat begins [m].
    Notes
    -----
    The height is stored as ``cleat_height`` because ``height(x)`` is the :class:`Road` method.
    """

    cleat_height: float
    base_length: float
    start: float = 0.0

    def __init__(self, height: float, base_length: float, start: float = 0.0) -> None:
        require_positive("height", height, "m")
        require_positive("base_length", base_length, "m")
        require_finite("start", start, "m")
        _set_fields(self, cleat_height=height, base_length=base_length, start=start)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m]."""
        xs = _as_float_array(x)
        half = 0.5 * self.base_length
        result: NDArray[np.float64] = self.cleat_height * np.clip(
            1.0 - np.abs(xs - (self.start + half)) / half, 0.0, 1.0
        )
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, inf)``."""
        return (-math.inf, math.inf)

    @property
    def feature_extent(self) -> tuple[float, float]:
        """x interval [m] occupied by the cleat."""
        return (self.start, self.start + self.base_length)

    def describe(self) -> str:
        """One-line description."""
        return (
            f"triangle cleat h={_mm(self.cleat_height)}, base {_mm(self.base_length)} "
            f"at x={self.start:.3f} m"
        )


@dataclass(frozen=True, init=False)
class RectangularCleat(_Plottable):
    """A rectangular cleat (vertical flanks) on a flat road.

    ``z = height`` for ``start <= x < start + length``, 0 elsewhere.

    Parameters
    ----------
    height : float
        Cleat height [m], > 0.
    length : float
        Cleat length [m], > 0.
    start : float
        x of the leading edge [m].
    Notes
    -----
    The height is stored as ``cleat_height`` because ``height(x)`` is the :class:`Road` method.
    """

    cleat_height: float
    length: float
    start: float = 0.0

    def __init__(self, height: float, length: float, start: float = 0.0) -> None:
        require_positive("height", height, "m")
        require_positive("length", length, "m")
        require_finite("start", start, "m")
        _set_fields(self, cleat_height=height, length=length, start=start)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m]."""
        xs = _as_float_array(x)
        inside = (xs >= self.start) & (xs < self.start + self.length)
        return np.where(inside, self.cleat_height, 0.0)

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, inf)``."""
        return (-math.inf, math.inf)

    @property
    def feature_extent(self) -> tuple[float, float]:
        """x interval [m] occupied by the cleat."""
        return (self.start, self.start + self.length)

    def describe(self) -> str:
        """One-line description."""
        return (
            f"rectangular cleat h={_mm(self.cleat_height)}, length {_mm(self.length)} "
            f"at x={self.start:.3f} m"
        )


@dataclass(frozen=True, init=False)
class StepRoad(_Plottable):
    """A step: ``z = 0`` before ``position``, ``z = height`` from ``position`` on.

    Parameters
    ----------
    height : float
        Step height [m]; negative for a step down.
    position : float
        x of the step [m].
    Notes
    -----
    The height is stored as ``step_height`` because ``height(x)`` is the :class:`Road` method.
    """

    step_height: float
    position: float = 0.0

    def __init__(self, height: float, position: float = 0.0) -> None:
        require_finite("height", height, "m")
        require_finite("position", position, "m")
        _set_fields(self, step_height=height, position=position)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m]."""
        xs = _as_float_array(x)
        return np.where(xs >= self.position, self.step_height, 0.0)

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, inf)``."""
        return (-math.inf, math.inf)

    @property
    def feature_extent(self) -> tuple[float, float]:
        """Where the step is [m]."""
        return (self.position, self.position)

    def describe(self) -> str:
        """One-line description."""
        direction = "up" if self.step_height >= 0 else "down"
        return f"step {direction} h={_mm(self.step_height)} at x={self.position:.3f} m"


# --------------------------------------------------------------------------- sampled


def _read_only(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class SampledRoad(_Plottable):
    """A road given by samples, linearly interpolated.

    Outside ``[x[0], x[-1]]`` the end heights are held (no error, nothing logged).
    Equality and hash use the bytes of the samples, so sampled roads can sit in
    hashed rig specifications.

    Parameters
    ----------
    x : array_like, shape (n,)
        Sample positions [m], strictly increasing, n >= 2.
    z : array_like, shape (n,)
        Heights [m], finite.
    name : str
        Label used by :meth:`describe`.
    """

    x: NDArray[np.float64]
    z: NDArray[np.float64]
    name: str = "sampled"

    def __post_init__(self) -> None:
        xs = np.array(self.x, dtype=np.float64)
        zs = np.array(self.z, dtype=np.float64)
        _require(xs.ndim == 1, f"x has shape {xs.shape}; it must be 1-D")
        _require(zs.shape == xs.shape, f"z has shape {zs.shape}; it must match x {xs.shape}")
        _require(xs.size >= 2, f"x has {xs.size} samples; at least 2 are needed")
        _require(bool(np.all(np.isfinite(xs))), "x must be finite")
        _require(bool(np.all(np.isfinite(zs))), "z must be finite (no NaN or inf)")
        steps = np.diff(xs)
        if not np.all(steps > 0):
            bad = int(np.argmax(steps <= 0))
            raise ValueError(
                f"x must be strictly increasing: x[{bad + 1}] = {xs[bad + 1]} m "
                f"<= x[{bad}] = {xs[bad]} m"
            )
        object.__setattr__(self, "x", _read_only(xs))
        object.__setattr__(self, "z", _read_only(zs))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SampledRoad):
            return NotImplemented
        return (
            self.name == other.name
            and self.x.tobytes() == other.x.tobytes()
            and self.z.tobytes() == other.z.tobytes()
        )

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.name, self.x.tobytes(), self.z.tobytes()))

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m], linear interpolation, end values held outside."""
        xs = _as_float_array(x)
        return np.interp(xs, self.x, self.z)

    def average(self, x: ArrayLike, width: float) -> NDArray[np.float64]:
        """Exact mean height [m] over ``[x - width / 2, x + width / 2]`` (``x`` [m], ``width`` [m]).

        The profile is linear between its samples, so the mean is the difference of its
        piecewise-quadratic antiderivative over the width: :class:`AveragedRoad` uses it.
        """
        integrals = _cached(self, "_integrals", lambda: _trapezoid_integrals(self.x, self.z))
        return _moving_average(
            lambda at: _interpolant_integral(self.x, self.z, integrals, at), x, width
        )

    @property
    def x_range(self) -> tuple[float, float]:
        """``(x[0], x[-1])`` [m]."""
        return (float(self.x[0]), float(self.x[-1]))

    def describe(self) -> str:
        """One-line description."""
        return (
            f"sampled road {self.name!r}: {self.x.size} samples, "
            f"x {self.x[0]:.3f}..{self.x[-1]:.3f} m, "
            f"z {_mm(float(self.z.min()))}..{_mm(float(self.z.max()))}"
        )

    @classmethod
    def from_csv(
        cls,
        path: str | Path,
        x_column: int | str | None = None,
        z_column: int | str | None = None,
    ) -> SampledRoad:
        """Read a sampled road from a delimited text file.

        Parameters
        ----------
        path : str or Path
            File with at least two columns, x [m] and z [m]; comma, semicolon, tab or
            blank separated; an optional header line of column names; ``#`` comments.
        x_column, z_column : int or str, optional
            Column index or header name; default the first and second column.

        Returns
        -------
        SampledRoad
            Named after the file stem.
        """
        source = Path(path)
        lines = [
            line.split("#", 1)[0].strip()
            for line in source.read_text(encoding="utf-8").splitlines()
        ]
        lines = [line for line in lines if line]
        if not lines:
            raise ValueError(f"{source}: no data lines")
        separator = _guess_separator(lines[0])
        rows = [_split_fields(line, separator) for line in lines]
        names: list[str] | None = None
        if not _all_numbers(rows[0]):
            names = rows[0]
            rows = rows[1:]
        if len(rows) < 2:
            raise ValueError(f"{source}: {len(rows)} data rows; at least 2 are needed")
        x_index = _column_index(source, "x_column", x_column, 0, names)
        z_index = _column_index(source, "z_column", z_column, 1, names)
        try:
            table = np.array([[float(row[x_index]), float(row[z_index])] for row in rows])
        except (ValueError, IndexError) as error:
            raise ValueError(
                f"{source}: cannot read columns {x_index}/{z_index}: {error}"
            ) from None
        return cls(x=table[:, 0], z=table[:, 1], name=source.stem)


def _guess_separator(line: str) -> str | None:
    for separator in (",", ";", "\t"):
        if separator in line:
            return separator
    return None


def _split_fields(line: str, separator: str | None) -> list[str]:
    return [part.strip().strip('"') for part in line.split(separator)]


def _all_numbers(fields: list[str]) -> bool:
    try:
        for text in fields:
            float(text)
    except ValueError:
        return False
    return True


def _column_index(
    source: Path, argument: str, column: int | str | None, default: int, names: list[str] | None
) -> int:
    if column is None:
        return default
    if isinstance(column, int):
        return column
    if names is None or column not in names:
        raise ValueError(
            f"{source}: {argument} = {column!r} is not a column name; names: {names or 'none'}"
        )
    return names.index(column)


# --------------------------------------------------------------------------- random roads


def iso8608_psd(
    n: ArrayLike, gd_n0: float, waviness: float = 2.0, n0: float = ISO8608_N0
) -> NDArray[np.float64]:
    """ISO 8608 displacement PSD ``G_d(n) = G_d(n0) (n/n0)^-w`` [m^3].

    Parameters
    ----------
    n : array_like
        Spatial frequency [cycles/m], > 0.
    gd_n0 : float
        ``G_d(n0)`` [m^3].
    waviness : float
        Exponent w (2 in ISO 8608).
    n0 : float
        Reference spatial frequency [cycles/m], 0.1.
    """
    ns = _as_float_array(n)
    result: NDArray[np.float64] = gd_n0 * (ns / n0) ** (-waviness)
    return result


def texture_level_to_psd(level_db: ArrayLike, band_centre: ArrayLike) -> NDArray[np.float64]:
    """One-sided PSD [m^3] from a third-octave texture level.

    ``G(n_c) = (1e-6 * 10**(L/20))**2 / (0.2316 n_c)``.

    Parameters
    ----------
    level_db : array_like
        Texture level L [dB re 1e-6 m].
    band_centre : array_like
        Band centre spatial frequency n_c [cycles/m].
    """
    levels = _as_float_array(level_db)
    centres = _as_float_array(band_centre)
    result: NDArray[np.float64] = (TEXTURE_REFERENCE * 10.0 ** (levels / 20.0)) ** 2 / (
        THIRD_OCTAVE_BANDWIDTH * centres
    )
    return result


def psd_to_texture_level(psd: ArrayLike, band_centre: ArrayLike) -> NDArray[np.float64]:
    """Third-octave texture level L [dB re 1e-6 m] of a PSD value [m^3] at n_c [cycles/m].

    Inverse of :func:`texture_level_to_psd`.
    """
    values = _as_float_array(psd)
    centres = _as_float_array(band_centre)
    result: NDArray[np.float64] = 10.0 * np.log10(
        values * THIRD_OCTAVE_BANDWIDTH * centres / TEXTURE_REFERENCE**2
    )
    return result


def _synthesise_periodic_profile(
    psd: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    length: float,
    sample_count: int,
    seed: int,
) -> NDArray[np.float64]:
    """Sum of cosines ``sqrt(2 G(n_i) dn) cos(2 pi n_i x + phi_i)`` on a periodic grid.

    Lines ``n_i = i / length`` for ``1 <= i < sample_count / 2`` (the Nyquist line is
    left out); phases uniform in [0, 2 pi) from ``numpy.random.default_rng(seed)``,
    one per line whatever the PSD, so changing the band does not reshuffle the other
    lines. Evaluated exactly by an inverse real FFT; returns ``sample_count + 1``
    heights at ``x_k = k length / sample_count`` (the last equals the first).
    """
    line_count = (sample_count - 1) // 2
    indices = np.arange(1, line_count + 1, dtype=np.float64)
    frequencies = indices / length
    spacing = 1.0 / length
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=line_count)
    densities = np.asarray(psd(frequencies), dtype=np.float64)
    if densities.shape != frequencies.shape or not np.all(np.isfinite(densities)):
        raise ValueError("the PSD must return finite values of the same shape as n")
    if np.any(densities < 0):
        raise ValueError("the PSD must be >= 0")
    amplitudes = np.sqrt(2.0 * densities * spacing)
    spectrum = np.zeros(sample_count // 2 + 1, dtype=np.complex128)
    spectrum[1 : line_count + 1] = 0.5 * sample_count * amplitudes * np.exp(1j * phases)
    heights = np.fft.irfft(spectrum, n=sample_count)
    return np.append(heights, heights[0])


def _periodic_interpolation(
    grid_heights: NDArray[np.float64], length: float, x: ArrayLike
) -> NDArray[np.float64]:
    xs = _as_float_array(x)
    sample_count = grid_heights.size - 1
    position = np.mod(xs, length) * (sample_count / length)
    # np.clip's Python wrapper costs more than the two ufuncs: the road lookups are the hot
    # spot of a reduced road run
    lower = np.minimum(np.maximum(np.floor(position).astype(np.intp), 0), sample_count - 1)
    fraction = position - lower
    result: NDArray[np.float64] = (1.0 - fraction) * grid_heights[lower] + fraction * grid_heights[
        lower + 1
    ]
    return result


def _trapezoid_integrals(x: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    """``int_{x_0}^{x_i} h ds`` [m^2] at every sample of the linear interpolant of ``(x, z)``."""
    return _read_only(np.concatenate([[0.0], np.cumsum(0.5 * np.diff(x) * (z[1:] + z[:-1]))]))


def _periodic_integral(
    grid_heights: NDArray[np.float64],
    integrals: NDArray[np.float64],
    length: float,
    x: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``int_0^x h ds`` [m^2] of the periodic profile linear between its grid heights.

    ``integrals`` are :func:`_trapezoid_integrals` of one period; whole periods add
    ``integrals[-1]`` each.
    """
    sample_count = grid_heights.size - 1
    spacing = length / sample_count
    periods = np.floor(x / length)
    position = (x - periods * length) / spacing
    lower = np.minimum(np.maximum(np.floor(position).astype(np.intp), 0), sample_count - 1)
    fraction = position - lower
    low = grid_heights[lower]
    within = spacing * fraction * (low + 0.5 * fraction * (grid_heights[lower + 1] - low))
    result: NDArray[np.float64] = periods * integrals[-1] + integrals[lower] + within
    return result


def _interpolant_integral(
    xp: NDArray[np.float64],
    zp: NDArray[np.float64],
    integrals: NDArray[np.float64],
    x: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``int_{xp_0}^x h ds`` [m^2] of ``np.interp(x, xp, zp)`` (end heights held outside)."""
    inside = np.clip(x, xp[0], xp[-1])
    lower = np.clip(np.searchsorted(xp, inside, side="right") - 1, 0, xp.size - 2)
    run = inside - xp[lower]
    slope = (zp[lower + 1] - zp[lower]) / (xp[lower + 1] - xp[lower])
    result: NDArray[np.float64] = (
        integrals[lower]
        + run * (zp[lower] + 0.5 * slope * run)
        + (x - inside) * np.where(x < xp[0], zp[0], zp[-1])  # the held end heights
    )
    return result


def _cached(instance: object, name: str, build: Callable[[], NDArray[np.float64]]) -> Any:
    """``instance.<name>``, built once and kept on the (frozen) instance."""
    value = instance.__dict__.get(name)
    if value is None:
        value = build()
        object.__setattr__(instance, name, value)
    return value


def _periodic_grid_integrals(grid_heights: NDArray[np.float64], length: float) -> Any:
    spacing = length / (grid_heights.size - 1)
    stations = spacing * np.arange(grid_heights.size, dtype=np.float64)
    return _trapezoid_integrals(stations, grid_heights)


def _periodic_average(
    road: object, grid_heights: NDArray[np.float64], length: float, x: ArrayLike, width: float
) -> NDArray[np.float64]:
    """Exact moving average [m] of a periodic grid road (its integrals cached on ``road``)."""
    integrals = _cached(road, "_integrals", lambda: _periodic_grid_integrals(grid_heights, length))
    return _moving_average(
        lambda at: _periodic_integral(grid_heights, integrals, length, at), x, width
    )


def _moving_average(
    integral: Callable[[NDArray[np.float64]], NDArray[np.float64]], x: ArrayLike, width: float
) -> NDArray[np.float64]:
    """``(P(x + w/2) - P(x - w/2)) / w`` [m] from the antiderivative ``P`` [m^2]."""
    xs = _as_float_array(x)
    flat = xs.ravel()
    half = 0.5 * width
    ends = integral(np.concatenate([flat + half, flat - half]))  # one lookup for both ends
    result: NDArray[np.float64] = ((ends[: flat.size] - ends[flat.size :]) / width).reshape(
        xs.shape
    )
    return result


def _sample_count(length: float, dx: float) -> int:
    count = round(length / dx)
    _require(count >= 8, f"length / dx = {length / dx:g} must be >= 8 samples")
    if abs(count * dx - length) > 1e-9 * length:
        logger.debug(
            "length %g m is not a multiple of dx %g m; dx set to %g m", length, dx, length / count
        )
    return count


@dataclass(frozen=True)
class ISO8608Road(_Plottable):
    """A random road with the ISO 8608 displacement PSD.

    ``G_d(n) = G_d(n0) (n/n0)^-w`` with ``n0 = 0.1`` cycles/m for ``n_min <= n <= n_max``
    (0 outside), synthesised as a sum of cosines at ``n_i = i / length`` with seeded
    random phases (see ``docs/theory/roads.md``). The profile is built once at
    construction, evaluated by linear interpolation and periodic with period
    ``length`` (``x_range = (0, length)``; outside it the profile repeats smoothly).

    Parameters
    ----------
    road_class : str or None
        ISO 8608 class ``"A"`` .. ``"H"`` (G_d(n0) = 16e-6 * 4**k m^3); ``None`` when
        ``gd_n0`` is given. Exactly one of ``road_class`` and ``gd_n0``.
    gd_n0 : float or None
        G_d(n0) [m^3] directly.
    length : float
        Length (and period) of the profile [m].
    seed : int
        Seed of the phases.
    dx : float
        Sample spacing [m] (adjusted to ``length / round(length / dx)``).
    n_min : float
        Lowest spatial frequency [cycles/m].
    n_max : float or None
        Highest spatial frequency [cycles/m]; default and upper limit ``1 / (2 dx)``.
    waviness : float
        Exponent w (2 in ISO 8608).
    """

    road_class: str | None = "C"
    gd_n0: float | None = None
    length: float = 100.0
    seed: int = 0
    dx: float = 0.01
    n_min: float = 0.01
    n_max: float | None = None
    waviness: float = 2.0
    _heights: NDArray[np.float64] = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        if (self.road_class is None) == (self.gd_n0 is None):
            raise ValueError(
                f"give exactly one of road_class (= {self.road_class!r}) and gd_n0 "
                f"(= {self.gd_n0!r}); pass road_class=None with gd_n0"
            )
        if self.road_class is not None:
            _require(
                self.road_class.upper() in ISO8608_CLASSES,
                f"road_class = {self.road_class!r} must be one of {', '.join(ISO8608_CLASSES)}",
            )
        else:
            assert self.gd_n0 is not None
            require_positive("gd_n0", self.gd_n0, "m^3")
        require_positive("length", self.length, "m")
        require_positive("dx", self.dx, "m")
        _require(isinstance(self.seed, int | np.integer), f"seed = {self.seed!r} must be an int")
        require_positive("n_min", self.n_min, "cycles/m")
        nyquist = 0.5 / self.dx
        if self.n_max is not None:
            require_positive("n_max", self.n_max, "cycles/m")
            _require(
                self.n_max <= nyquist * (1 + 1e-12),
                f"n_max = {self.n_max} cycles/m must be <= 1/(2 dx) = {nyquist:g} cycles/m",
            )
        _require(
            self.n_min < self.upper_frequency,
            f"n_min = {self.n_min} cycles/m must be < n_max = {self.upper_frequency:g} cycles/m",
        )
        require_finite("waviness", self.waviness, "")
        sample_count = _sample_count(self.length, self.dx)
        heights = _synthesise_periodic_profile(self.psd, self.length, sample_count, int(self.seed))
        object.__setattr__(self, "_heights", _read_only(heights))

    @property
    def reference_psd(self) -> float:
        """G_d(n0) [m^3] of this road."""
        if self.gd_n0 is not None:
            return float(self.gd_n0)
        assert self.road_class is not None
        return ISO8608_CLASSES[self.road_class.upper()]

    @property
    def upper_frequency(self) -> float:
        """Highest synthesised spatial frequency [cycles/m]."""
        return 0.5 / self.dx if self.n_max is None else float(self.n_max)

    def psd(self, n: ArrayLike) -> NDArray[np.float64]:
        """Target one-sided displacement PSD [m^3] at ``n`` [cycles/m], 0 outside the band."""
        ns = _as_float_array(n)
        inside = (ns >= self.n_min) & (ns <= self.upper_frequency)
        safe = np.where(inside, ns, 1.0)
        return np.where(inside, iso8608_psd(safe, self.reference_psd, self.waviness), 0.0)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m] (periodic with period ``length``)."""
        return _periodic_interpolation(self._heights, self.length, x)

    def average(self, x: ArrayLike, width: float) -> NDArray[np.float64]:
        """Exact mean height [m] over ``[x - width / 2, x + width / 2]`` (``x`` [m], ``width`` [m]).

        The profile is linear between its samples, so the mean is the difference of its
        piecewise-quadratic antiderivative over the width: :class:`AveragedRoad` uses it.
        """
        return _periodic_average(self, self._heights, self.length, x, width)

    @property
    def x_range(self) -> tuple[float, float]:
        """``(0, length)`` [m]; the profile repeats outside."""
        return (0.0, float(self.length))

    def describe(self) -> str:
        """One-line description."""
        label = (
            f"class {self.road_class.upper()}"
            if self.road_class is not None
            else f"G_d(n0)={self.reference_psd:.3g} m^3"
        )
        return (
            f"ISO 8608 {label} road, w={self.waviness:g}, "
            f"n {self.n_min:g}..{self.upper_frequency:g} cycles/m, "
            f"{self.length:g} m, seed {self.seed}"
        )


#: Third-octave band centre wavelengths of ISO 13473-4 from 500 mm to 5 mm [m].
TEXTURE_WAVELENGTHS: tuple[float, ...] = (
    0.5, 0.4, 0.315, 0.25, 0.2, 0.16, 0.125, 0.1, 0.08, 0.063, 0.05,
    0.04, 0.0315, 0.025, 0.02, 0.016, 0.0125, 0.01, 0.008, 0.0063, 0.005,
)  # fmt: skip


def _default_coarse_levels() -> dict[float, float]:
    """[assumed] 52 dB re 1 um at 500 mm falling linearly in log(wavelength) to 40 dB at 5 mm."""
    levels: dict[float, float] = {}
    for wavelength in TEXTURE_WAVELENGTHS:
        fraction = math.log10(0.5 / wavelength) / 2.0
        levels[1.0 / wavelength] = round(52.0 - 12.0 * fraction, 3)
    return levels


@dataclass(frozen=True, eq=False)
class TextureRoad(_Plottable):
    """Coarse road texture (megatexture and long macrotexture) as a random profile.

    The PSD comes either from third-octave texture levels L [dB re 1e-6 m] at band
    centres n_c [cycles/m], converted with ``G(n_c) = (1e-6 10^(L/20))^2 / (0.2316 n_c)``
    and interpolated log-log between the centres (held at the end bands, zero beyond
    their band edges), or from a PSD callable. Synthesis, periodicity and determinism
    as for :class:`ISO8608Road`. With neither given, :meth:`default_coarse` levels are
    used.

    Parameters
    ----------
    band_levels : mapping of float to float, optional
        Band centre n_c [cycles/m] -> texture level L [dB re 1e-6 m].
    psd : callable, optional
        One-sided PSD G(n) [m^3] of spatial frequency n [cycles/m] (vectorised).
    length : float
        Length (and period) of the profile [m].
    seed : int
        Seed of the phases.
    dx : float
        Sample spacing [m].
    """

    band_levels: Mapping[float, float] | None = None
    psd: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None
    length: float = 50.0
    seed: int = 0
    dx: float = 0.002
    _heights: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.band_levels is not None and self.psd is not None:
            raise ValueError("give band_levels or psd, not both")
        if self.band_levels is None and self.psd is None:
            object.__setattr__(self, "band_levels", _default_coarse_levels())
        if self.band_levels is not None:
            _require(len(self.band_levels) >= 1, "band_levels must hold at least one band")
            for centre, level in self.band_levels.items():
                require_positive("band_levels centre", centre, "cycles/m")
                require_finite(f"band_levels[{centre}]", level, "dB")
            object.__setattr__(
                self,
                "band_levels",
                dict(sorted((float(c), float(v)) for c, v in self.band_levels.items())),
            )
        require_positive("length", self.length, "m")
        require_positive("dx", self.dx, "m")
        _require(isinstance(self.seed, int | np.integer), f"seed = {self.seed!r} must be an int")
        if self.band_levels is not None:
            top_edge = max(self.band_levels) * 2.0 ** (1.0 / 6.0)
            _require(
                top_edge <= 0.5 / self.dx,
                f"dx = {self.dx} m is too coarse: the highest band edge {top_edge:g} cycles/m "
                f"needs dx <= {0.5 / top_edge:g} m",
            )
        sample_count = _sample_count(self.length, self.dx)
        heights = _synthesise_periodic_profile(
            self.target_psd, self.length, sample_count, int(self.seed)
        )
        object.__setattr__(self, "_heights", _read_only(heights))

    @classmethod
    def default_coarse(cls, length: float = 50.0, seed: int = 0, dx: float = 0.002) -> TextureRoad:
        """A generic coarse road texture [assumed levels].

        Third-octave bands from 500 mm to 5 mm wavelength; L = 52 dB re 1e-6 m at
        500 mm falling linearly in log(wavelength) to 40 dB at 5 mm (a plausible dense
        asphalt; see ``docs/theory/roads.md``).
        """
        return cls(band_levels=_default_coarse_levels(), length=length, seed=seed, dx=dx)

    def _key(self) -> tuple[Any, ...]:
        levels = None if self.band_levels is None else tuple(self.band_levels.items())
        return (levels, self.psd, self.length, self.seed, self.dx)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TextureRoad):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash((type(self).__name__, *self._key()))

    def target_psd(self, n: ArrayLike) -> NDArray[np.float64]:
        """One-sided PSD [m^3] the profile is synthesised from, at ``n`` [cycles/m]."""
        ns = _as_float_array(n)
        if self.psd is not None:
            return np.asarray(self.psd(ns), dtype=np.float64)
        assert self.band_levels is not None
        centres = np.array(list(self.band_levels), dtype=np.float64)
        levels = np.array(list(self.band_levels.values()), dtype=np.float64)
        log_psd = np.log(texture_level_to_psd(levels, centres))
        low_edge = centres[0] * 2.0 ** (-1.0 / 6.0)
        high_edge = centres[-1] * 2.0 ** (1.0 / 6.0)
        inside = (ns >= low_edge) & (ns < high_edge)
        safe = np.where(inside, ns, centres[0])
        return np.where(inside, np.exp(np.interp(np.log(safe), np.log(centres), log_psd)), 0.0)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Height [m] at ``x`` [m] (periodic with period ``length``)."""
        return _periodic_interpolation(self._heights, self.length, x)

    def average(self, x: ArrayLike, width: float) -> NDArray[np.float64]:
        """Exact mean height [m] over ``[x - width / 2, x + width / 2]`` (``x`` [m], ``width`` [m]).

        The profile is linear between its samples, so the mean is the difference of its
        piecewise-quadratic antiderivative over the width: :class:`AveragedRoad` uses it.
        """
        return _periodic_average(self, self._heights, self.length, x, width)

    @property
    def x_range(self) -> tuple[float, float]:
        """``(0, length)`` [m]; the profile repeats outside."""
        return (0.0, float(self.length))

    def describe(self) -> str:
        """One-line description."""
        rms = float(np.std(self._heights[:-1]))
        if self.band_levels is not None:
            centres = list(self.band_levels)
            source = (
                f"{len(centres)} third-octave bands, "
                f"{_mm(1.0 / centres[-1])}..{_mm(1.0 / centres[0])} wavelength"
            )
        else:
            source = "PSD callable"
        return (
            f"texture road ({source}), rms {rms * 1e3:.3g} mm, {self.length:g} m, seed {self.seed}"
        )


# --------------------------------------------------------------------------- CRG


@dataclass(frozen=True)
class CRGRoad(_Plottable):
    """A road read from an OpenCRG file, seen along its reference line.

    ``x = u - u_start``: x is measured from the first data row. ``height(x)`` is the
    profile at lateral position ``lateral_offset`` (linear between the neighbouring
    long sections) or, with ``band``, the mean over the long sections in
    ``[v_min, v_max]`` (NaN samples ignored). NaN gaps left in the profile are filled
    by linear interpolation along x (a warning is logged); the end values are held
    outside ``x_range``. ``height(x, y)`` evaluates the surface bilinearly at lateral
    position ``y = v`` (NaN where the file has no data, y clipped to the grid).

    Parameters
    ----------
    path : str or Path
        The ``.crg`` file.
    lateral_offset : float
        Lateral position v of the profile [m], right negative.
    band : tuple of float, optional
        ``(v_min, v_max)`` [m] to average over instead of a single section.
    relative : bool
        Subtract the profile height at x = 0 so that the road starts at z = 0 (the
        same constant is subtracted by ``height(x, y)``). ``False`` keeps the absolute
        heights of the file (the Belgian block is at about 2.1 m).
    include_reference_line : bool
        Add the reference-line elevation (integrated slope channel) and banking, as
        OpenCRG evaluates the surface. ``False`` uses the long-section grid alone.
    """

    path: str | Path
    lateral_offset: float = 0.0
    band: tuple[float, float] | None = None
    relative: bool = True
    include_reference_line: bool = True
    _data: CRGData = field(init=False, repr=False, compare=False, hash=False)
    _profile: NDArray[np.float64] = field(init=False, repr=False, compare=False, hash=False)
    _offset: float = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        require_finite("lateral_offset", self.lateral_offset, "m")
        if self.band is not None:
            _require(
                len(self.band) == 2 and self.band[0] <= self.band[1],
                f"band = {self.band} m must be (v_min, v_max) with v_min <= v_max",
            )
            _require(
                self.lateral_offset == 0.0,
                f"lateral_offset = {self.lateral_offset} m and band = {self.band} m: give one",
            )
        data = read_crg(self.path)
        if self.band is not None:
            profile = data.band_average(*self.band, self.include_reference_line)
            where = f"band v={self.band[0]}..{self.band[1]} m"
        else:
            profile = data.long_section(self.lateral_offset, self.include_reference_line)
            where = f"v={self.lateral_offset} m"
        valid = np.isfinite(profile)
        if not valid.any():
            raise ValueError(f"{self.path}: no valid heights at {where}")
        if not valid.all():
            logger.warning(
                "%s: %d of %d heights at %s are NaN; filled by linear interpolation along x",
                self.path,
                int((~valid).sum()),
                profile.size,
                where,
            )
            profile = np.interp(data.u, data.u[valid], profile[valid])
        offset = float(profile[0]) if self.relative else 0.0
        object.__setattr__(self, "_data", data)
        object.__setattr__(self, "_profile", _read_only(profile - offset))
        object.__setattr__(self, "_offset", offset)

    @property
    def data(self) -> CRGData:
        """The file contents."""
        return self._data

    @property
    def u_start(self) -> float:
        """u of the first data row [m] (x = 0)."""
        return float(self._data.u[0])

    def height(self, x: ArrayLike, y: ArrayLike | None = None) -> NDArray[np.float64]:
        """Height [m] at travelled distance ``x`` [m] (and lateral position ``y`` [m]).

        Parameters
        ----------
        x : array_like
            Distance from the first data row along the reference line [m].
        y : array_like, optional
            Lateral position v [m], right negative, broadcast against ``x``; when given,
            the surface is interpolated bilinearly (NaN where the file has NaN).
        """
        xs = _as_float_array(x)
        if y is None:
            return np.interp(xs, self._data.u - self.u_start, self._profile)
        return self._surface_height(xs, _as_float_array(y))

    def average(self, x: ArrayLike, width: float) -> NDArray[np.float64]:
        """Exact mean height [m] over ``[x - width / 2, x + width / 2]`` (``x`` [m], ``width`` [m]).

        The profile is linear between its samples, so the mean is the difference of its
        piecewise-quadratic antiderivative over the width: :class:`AveragedRoad` uses it.
        """
        stations = _cached(self, "_stations", lambda: _read_only(self._data.u - self.u_start))
        integrals = _cached(
            self, "_integrals", lambda: _trapezoid_integrals(stations, self._profile)
        )
        return _moving_average(
            lambda at: _interpolant_integral(stations, self._profile, integrals, at), x, width
        )

    def _surface_height(
        self, xs: NDArray[np.float64], ys: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        data = self._data
        grid = data.surface(self.include_reference_line)
        xs, ys = np.broadcast_arrays(xs, ys)
        u = np.clip(xs + self.u_start, data.u[0], data.u[-1])
        v = np.clip(ys, data.v[0], data.v[-1])
        row = np.clip(np.searchsorted(data.u, u, side="right") - 1, 0, data.u.size - 2)
        row_weight = (u - data.u[row]) / (data.u[row + 1] - data.u[row])
        if data.v.size == 1:
            column = np.zeros(v.shape, dtype=np.intp)
            columns = (column, column)
            column_weight = np.zeros(v.shape)
        else:
            column = np.clip(np.searchsorted(data.v, v, side="right") - 1, 0, data.v.size - 2)
            columns = (column, column + 1)
            column_weight = (v - data.v[column]) / (data.v[column + 1] - data.v[column])

        def blend(
            low: NDArray[np.float64], high: NDArray[np.float64], weight: NDArray[np.float64]
        ) -> NDArray[np.float64]:
            # weight 0 or 1 must not pick up NaN from the unused neighbour
            blended: NDArray[np.float64] = np.where(
                weight <= 0, low, np.where(weight >= 1, high, (1 - weight) * low + weight * high)
            )
            return blended

        near = blend(grid[row, columns[0]], grid[row, columns[1]], column_weight)
        far = blend(grid[row + 1, columns[0]], grid[row + 1, columns[1]], column_weight)
        return blend(near, far, row_weight) - self._offset

    @property
    def x_range(self) -> tuple[float, float]:
        """``(0, u_end - u_start)`` [m]."""
        return (0.0, float(self._data.u[-1] - self._data.u[0]))

    def describe(self) -> str:
        """One-line description."""
        where = (
            f"band v={self.band[0]:.3f}..{self.band[1]:.3f} m"
            if self.band is not None
            else f"v={self.lateral_offset:.3f} m"
        )
        heights = "relative to x=0" if self.relative else "absolute"
        return (
            f"CRG road {Path(self.path).name} ({self._data.format}), {where}, "
            f"x 0..{self.x_range[1]:.3f} m, heights {heights}"
        )


# --------------------------------------------------------------------------- spec parsing

_SPEC_KEYS: dict[str, dict[str, str]] = {
    "flat": {"level": "level"},
    "trapezoid": {
        "height": "height",
        "top_length": "top_length",
        "ramp_length": "ramp_length",
        "start": "start",
    },
    "triangle": {"height": "height", "base_length": "base_length", "start": "start"},
    "step": {"height": "height", "position": "position"},
    "rectangle": {"height": "height", "length": "length", "start": "start"},
    "iso8608": {
        "class": "road_class",
        "gd_n0": "gd_n0",
        "length": "length",
        "seed": "seed",
        "dx": "dx",
        "n_min": "n_min",
        "n_max": "n_max",
        "waviness": "waviness",
    },
    "texture": {"length": "length", "seed": "seed", "dx": "dx"},
    "crg": {
        "v": "lateral_offset",
        "band": "band",
        "relative": "relative",
        "include_reference_line": "include_reference_line",
        "highpass": "highpass",
    },
    "csv": {"x": "x_column", "z": "z_column", "highpass": "highpass"},
}
_INTEGER_KEYS = {"seed"}
_TEXT_KEYS = {"road_class"}
_BOOLEAN_KEYS = {"relative", "include_reference_line"}
_PATH_KINDS = {"crg", "csv"}
_OPTION = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=(.*)$")


# --------------------------------------------------------------------------- filters

#: Gauss-Legendre points and weights on [-1/2, 1/2] for :class:`AveragedRoad`.
_AVERAGE_POINTS, _AVERAGE_WEIGHTS = np.polynomial.legendre.leggauss(24)
_AVERAGE_POINTS = 0.5 * _AVERAGE_POINTS
_AVERAGE_WEIGHTS = 0.5 * _AVERAGE_WEIGHTS


@dataclass(frozen=True)
class AveragedRoad(_Plottable):
    """A road seen through a moving average of length ``width``: ``(1/w) int h ds``.

    A contact discretised with nodes a distance ``d`` apart cannot resolve road features shorter
    than ``d``; averaging over about that length removes the slope jumps of cleat edges and
    sampled profiles (the exact average of a kinked profile has a continuous slope), which
    penalty contact with slope and curvature terms needs. Roads linear between samples
    (:class:`SampledRoad`, :class:`ISO8608Road`, :class:`TextureRoad`, :class:`CRGRoad`: the
    :class:`ExactlyAveraged` ones) give the exact average from their antiderivative; its slope
    is continuous. Other roads are averaged with a 24-point Gauss-Legendre rule, so a kink of
    the road leaves slope jumps of at most 6.4 % of its own (the largest weight) as it passes
    the quadrature points; on a sampled profile with ten samples in the width, those jumps are
    as large as the slope itself (``docs/theory/fe.md``, section 6). Wavelengths ``lambda`` are
    attenuated by ``sinc(w / lambda)``, 1 - (pi w / lambda)^2 / 6 for long ones.

    Parameters
    ----------
    road : Road
        The road to average.
    width : float
        Averaging length [m], > 0.
    """

    road: Road
    width: float

    def __post_init__(self) -> None:
        require_positive("width", self.width, "m")
        # decided once: the check of a runtime protocol costs more than a lookup
        exact = self.road.average if isinstance(self.road, ExactlyAveraged) else None
        object.__setattr__(self, "_exact", exact)

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        """Averaged height [m] at ``x`` [m]: exact for :class:`ExactlyAveraged` roads."""
        s = _as_float_array(x)
        exact = self.__dict__["_exact"]
        if exact is not None:
            return np.asarray(exact(s, self.width), dtype=np.float64)
        samples = s[..., None] + self.width * _AVERAGE_POINTS
        heights = np.asarray(self.road.height(samples), dtype=np.float64)
        result: NDArray[np.float64] = heights @ _AVERAGE_WEIGHTS
        return result

    @property
    def x_range(self) -> tuple[float, float]:
        """The averaged road's interval shrunk by half the width at both ends [m]."""
        low, high = self.road.x_range
        return (low + 0.5 * self.width, high - 0.5 * self.width)

    def describe(self) -> str:
        """One-line description."""
        return f"{self.road.describe()}, averaged over {_mm(self.width)}"

    @property
    def feature_extent(self) -> tuple[float, float]:
        """The plotting window of the averaged road [m]."""
        extent = getattr(self.road, "feature_extent", None)
        return (0.0, 1.0) if extent is None else cast(tuple[float, float], extent)


def high_pass(road: Road, wavelength: float, dx: float = 0.001) -> SampledRoad:
    """A measured road with its waves longer than about ``wavelength`` removed.

    ``h - (1/L) int_{x-L/2}^{x+L/2} h`` with ``L = wavelength``, the moving average taken
    exactly on the road sampled every ``dx`` over its finite ``x_range`` (windows are shortened
    at the ends). Use it to mount the roughness of a test-track profile on a drum: a rig with a
    locked axle cannot follow the metre-scale undulations of, e.g., the Belgian block.

    Parameters
    ----------
    road : Road
        A road with a finite ``x_range`` (CRG, CSV).
    wavelength : float
        Averaging length ``L`` [m], > 0; waves of length ``L`` and longer are removed, with a
        gain of ``1 - sinc(L / lambda)`` for wavelength ``lambda``.
    dx : float
        Sampling step [m], > 0.

    Returns
    -------
    SampledRoad
        The high-passed profile, sampled every ``dx``.
    """
    require_positive("wavelength", wavelength, "m")
    require_positive("dx", dx, "m")
    low, high = road.x_range
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"high_pass needs a road with a finite x_range, got {road.x_range}")
    x = np.arange(low, high + 0.5 * dx, dx)
    z = np.asarray(road.height(x), dtype=np.float64)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (z[1:] + z[:-1]) * dx)])
    half = 0.5 * wavelength
    left = np.clip(x - half, x[0], x[-1])
    right = np.clip(x + half, x[0], x[-1])
    mean = (np.interp(right, x, integral) - np.interp(left, x, integral)) / (right - left)
    name = f"{road.describe()}, waves over {wavelength:g} m removed"
    return SampledRoad(x, z - mean, name=name)


def _spec_error(spec: str, part: str, reason: str) -> ValueError:
    kinds = "; ".join(
        f"{kind}:{'PATH,' if kind in _PATH_KINDS else ''}{','.join(keys)}"
        for kind, keys in _SPEC_KEYS.items()
    )
    return ValueError(f"road spec {spec!r}: {part!r} {reason}. Valid kinds and keys: {kinds}")


def _convert_option(spec: str, part: str, argument: str, text: str) -> object:
    text = text.strip()
    try:
        if argument in _INTEGER_KEYS:
            return int(text)
        if argument in _TEXT_KEYS:
            return text
        if argument in _BOOLEAN_KEYS:
            lowered = text.lower()
            if lowered in {"1", "true", "yes", "on"}:
                return True
            if lowered in {"0", "false", "no", "off"}:
                return False
            raise ValueError(text)
        if argument == "band":
            low, high = re.split(r"[:;/]", text)
            return (float(low), float(high))
        if argument in {"x_column", "z_column"}:
            return int(text) if re.fullmatch(r"\d+", text) else text
        return float(text)
    except ValueError:
        raise _spec_error(spec, part, "has a value that cannot be read") from None


def parse_road_spec(spec: str) -> Road:
    """Build a road from a short text specification (used by the CLI).

    Forms (lengths in m)::

        flat | flat:level=0.0
        trapezoid:height=0.01,top_length=0.05,ramp_length=0.01[,start=1]
        triangle:height=0.01,base_length=0.1[,start=..]
        step:height=0.01[,position=..]
        rectangle:height=0.01,length=0.05[,start=..]
        iso8608:class=C,length=100,seed=1   (or gd_n0=..; dx, n_min, n_max, waviness)
        texture:length=20,seed=3[,dx=..]    (default coarse texture levels)
        crg:PATH[,v=0.5 | ,band=-0.2:0.2][,relative=false][,include_reference_line=false]
             [,highpass=1.0]   (remove waves longer than 1 m, see high_pass)
        csv:PATH[,x=COLUMN,z=COLUMN][,highpass=..]

    Raises
    ------
    ValueError
        Naming the bad part and listing the valid kinds and keys.
    """
    text = spec.strip()
    kind, _, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind not in _SPEC_KEYS:
        raise _spec_error(spec, kind, "is not a road kind")
    keys = _SPEC_KEYS[kind]
    parts = [part for part in rest.split(",")] if rest.strip() else []
    path: str | None = None
    if kind in _PATH_KINDS:
        options_start = len(parts)
        while options_start > 1:
            match = _OPTION.match(parts[options_start - 1])
            if match is None or match.group(1).lower() not in keys:
                break
            options_start -= 1
        path = ",".join(parts[:options_start]).strip()
        parts = parts[options_start:]
        if not path:
            raise _spec_error(spec, text, "needs a file path after the colon")
    arguments: dict[str, object] = {}
    for part in parts:
        if not part.strip():
            continue
        match = _OPTION.match(part)
        if match is None:
            raise _spec_error(spec, part, "is not of the form key=value")
        key = match.group(1).lower()
        if key not in keys:
            raise _spec_error(spec, part, f"has a key that {kind!r} does not take")
        argument = keys[key]
        arguments[argument] = _convert_option(spec, part, argument, match.group(2))
    try:
        if kind == "flat":
            return FlatRoad(**cast(dict[str, Any], arguments))
        if kind == "trapezoid":
            return TrapezoidCleat(**cast(dict[str, Any], arguments))
        if kind == "triangle":
            return TriangleCleat(**cast(dict[str, Any], arguments))
        if kind == "step":
            return StepRoad(**cast(dict[str, Any], arguments))
        if kind == "rectangle":
            return RectangularCleat(**cast(dict[str, Any], arguments))
        if kind == "iso8608":
            if "gd_n0" in arguments and "road_class" not in arguments:
                arguments["road_class"] = None
            return ISO8608Road(**cast(dict[str, Any], arguments))
        if kind == "texture":
            return TextureRoad(**cast(dict[str, Any], arguments))
        assert path is not None
        highpass = cast(float | None, arguments.pop("highpass", None))
        measured: Road = (
            CRGRoad(path, **cast(dict[str, Any], arguments))
            if kind == "crg"
            else SampledRoad.from_csv(path, **cast(dict[str, Any], arguments))
        )
        return measured if highpass is None else high_pass(measured, highpass)
    except TypeError as error:  # missing mandatory keys
        raise _spec_error(spec, text, f"is incomplete ({error})") from None
    except ValueError as error:
        if kind in _PATH_KINDS:
            raise  # file errors (CRGFormatError, bad CSV) already name the file
        raise ValueError(f"road spec {spec!r}: {error}") from error


# --------------------------------------------------------------------------- plotting


def _default_plot_x(road: Road) -> NDArray[np.float64]:
    start, end = road.x_range
    if math.isfinite(start) and math.isfinite(end):
        spacing = max((end - start) / 20000, float(getattr(road, "dx", 0.0)) / 2)
        count = int(min(20001, max(2, round((end - start) / spacing) + 1)))
        return np.linspace(start, end, count)
    extent = cast(tuple[float, float], getattr(road, "feature_extent", (0.0, 1.0)))
    width = max(extent[1] - extent[0], 0.05)
    return np.linspace(extent[0] - 0.5 * width, extent[1] + 0.5 * width, 2001)


def plot_road(road: Road, x: ArrayLike | None = None, ax: Axes | None = None) -> Figure:
    """Plot a road's height [mm] over x [m].

    Parameters
    ----------
    road : Road
        The road.
    x : array_like, optional
        Positions [m]; default: the whole ``x_range`` (finite roads) or a window around
        the cleat/step.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new :class:`matplotlib.figure.Figure` (no pyplot
        state is touched, so this works with any backend, including Agg).

    Returns
    -------
    matplotlib.figure.Figure
        The figure holding the axes.
    """
    from matplotlib.figure import Figure

    if ax is None:
        figure = Figure(figsize=(8.0, 3.5), layout="constrained")
        ax = figure.add_subplot()
    else:
        figure = cast(Figure, ax.get_figure(root=True))
    xs = _default_plot_x(road) if x is None else _as_float_array(x)
    ax.plot(xs, road.height(xs) * 1e3, linewidth=1.0)
    ax.set_xlabel("distance along road x [m]")
    ax.set_ylabel("height z [mm]")
    ax.set_title(road.describe(), fontsize="medium")
    ax.grid(True, alpha=0.3)
    return figure
