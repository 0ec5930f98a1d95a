"""Tandem elliptical cam enveloping: from a road profile to the effective road of a 2-D ring.

A row of ``cam_count`` identical super-elliptical cams, spread over the tandem base
``ls = 2 * ELLIPS_SHIFT * a`` around the wheel-centre position ``x`` (``a`` the contact half
length), rides over the road. Each cam rests on the road at the height of the grey-scale
dilation of the road by the cam's lower contour; the mean of the cam heights is the effective road
height ``w``, their least-squares slope over the cam offsets is ``tan(beta_y)``, and
``d^2 w / dx^2`` is the effective road curvature::

    cams = TandemCams(CamShape.from_tir(0.3135, 1.4634, 0.9551, 1.5257), shift=0.8328,
                      max_step=0.025)
    effective = cams.effective_road(TrapezoidCleat(0.01, 0.05, 0.01, start=1.0),
                                    x=np.arange(0.5, 1.5, 1e-3), half_length=0.066)
    effective.to_frame()   # x, w, beta_y, curvature, cam_1 .. cam_N

Axes are ISO-W (x forward along the road, z up); all lengths in m, angles in rad. The equations
as implemented, and which of them are interpretations, are in ``docs/theory/enveloping.md``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_finite, require_positive
from tiremodels.road import Road

__all__ = ["CamShape", "EffectiveRoad", "TandemCams"]

logger = logging.getLogger(__name__)

#: Upper bound on the size of the road-sample block evaluated at once [bytes]. A block holds
#: ``rows * window_points`` float64 values; a few temporaries of that size exist at once.
_CHUNK_BYTES = 50_000_000
#: Number of block-sized float64 temporaries alive at once (positions, heights, difference).
_TEMPORARIES_PER_BLOCK = 3


def _read_only(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class CamShape:
    """One super-elliptical cam: ``(|x|/ae)**ce + (|z|/be)**ce = 1``, centred at the origin.

    Parameters
    ----------
    semi_length : float
        Horizontal semi-axis ``ae`` [m], > 0.
    semi_height : float
        Vertical semi-axis ``be`` [m], > 0.
    order : float
        Exponent ``ce`` [-], > 0 (2 is an ellipse).
    """

    semi_length: float
    semi_height: float
    order: float

    def __post_init__(self) -> None:
        for name, value, unit in (
            ("semi_length", self.semi_length, "m"),
            ("semi_height", self.semi_height, "m"),
            ("order", self.order, ""),
        ):
            object.__setattr__(self, name, require_positive(name, value, unit))

    @classmethod
    def from_tir(
        cls,
        unloaded_radius: float,
        ellips_length: float,
        ellips_height: float,
        ellips_order: float,
    ) -> CamShape:
        """Build the cam from the dimensionless MF-Swift ``.tir`` values.

        Parameters
        ----------
        unloaded_radius : float
            ``UNLOADED_RADIUS`` R0 [m], > 0.
        ellips_length : float
            ``ELLIPS_LENGTH`` [-], > 0; ``ae = ELLIPS_LENGTH * R0``.
        ellips_height : float
            ``ELLIPS_HEIGHT`` [-], > 0; ``be = ELLIPS_HEIGHT * R0``.
        ellips_order : float
            ``ELLIPS_ORDER`` [-], > 0; ``ce = ELLIPS_ORDER``.

        Returns
        -------
        CamShape
            The cam with ``semi_length = ae``, ``semi_height = be``, ``order = ce``.
        """
        radius = require_positive("UNLOADED_RADIUS", unloaded_radius, "m")
        length = require_positive("ELLIPS_LENGTH", ellips_length)
        height = require_positive("ELLIPS_HEIGHT", ellips_height)
        order = require_positive("ELLIPS_ORDER", ellips_order)
        return cls(semi_length=length * radius, semi_height=height * radius, order=order)

    def lift(self, offset: ArrayLike) -> NDArray[np.float64]:
        """Height of the lower contour above its lowest point at horizontal offset ``s``.

        ``r(s) = be * (1 - (1 - (|s|/ae)**ce)**(1/ce))`` for ``|s| <= ae``.

        Parameters
        ----------
        offset : array_like
            Horizontal offset ``s`` [m] from the cam centre (either sign).

        Returns
        -------
        numpy.ndarray
            ``r(s)`` [m], same shape as ``offset``; 0 at ``s = 0``, ``be`` at ``|s| = ae`` and
            ``+inf`` for ``|s| > ae`` (the cam does not reach there).
        """
        ratio = np.abs(np.asarray(offset, dtype=np.float64)) / self.semi_length
        inside = ratio <= 1.0
        clipped = np.where(inside, ratio, 1.0)
        lift = self.semi_height * (1.0 - (1.0 - clipped**self.order) ** (1.0 / self.order))
        result: NDArray[np.float64] = np.where(inside, lift, np.inf)
        return result

    def window(self, max_step: float) -> float:
        """Half width ``s_max`` [m] of the search window for a road step of ``max_step``.

        ``s_max = ae * (1 - (1 - Hstep/be)**ce)**(1/ce)``: the offset at which the cam's lower
        contour has risen by ``Hstep``; road points further away cannot lift a cam by more
        than ``Hstep`` and are ignored.

        Parameters
        ----------
        max_step : float
            ``ELLIPS_MAX_STEP`` Hstep [m], > 0. For ``Hstep >= be`` the window is the whole cam,
            ``s_max = ae``.

        Returns
        -------
        float
            ``s_max`` [m], in ``(0, ae]``.
        """
        step = require_positive("max_step", max_step, "m")
        if step >= self.semi_height:
            logger.debug(
                "max_step = %g m >= cam semi_height = %g m: search window is the whole cam",
                step,
                self.semi_height,
            )
            return self.semi_length
        order = self.order
        lowered = 1.0 - (1.0 - step / self.semi_height) ** order
        return float(self.semi_length * lowered ** (1.0 / order))


@dataclass(frozen=True, eq=False)
class EffectiveRoad:
    """The effective road seen by the ring along a series of wheel-centre positions.

    Arrays are read-only. Axes ISO-W: x forward along the road, z up.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
        Wheel-centre positions along the road [m], strictly increasing.
    height : numpy.ndarray, shape (n,)
        Effective road height ``w`` [m]: mean of the cam heights, z up.
    slope : numpy.ndarray, shape (n,)
        Effective forward slope ``beta_y`` [rad]: ``arctan`` of the least-squares slope of the
        cam heights over the cam offsets; > 0 when the effective road rises ahead (+x). This is
        the road-angle convention of the enveloping model, i.e. the opposite sign of a
        right-handed rotation about the ISO-W +y axis.
    curvature : numpy.ndarray, shape (n,)
        ``d^2 w / dx^2`` [1/m] by central differences on ``x`` (end points: the value of the
        neighbouring interior point); zeros if ``n < 3``.
    cam_heights : numpy.ndarray, shape (cam_count, n)
        Height of each cam [m], rear (row 0) to front (last row).
    half_length : numpy.ndarray, shape (n,)
        Contact half length ``a`` used at each position [m].
    """

    x: NDArray[np.float64]
    height: NDArray[np.float64]
    slope: NDArray[np.float64]
    curvature: NDArray[np.float64]
    cam_heights: NDArray[np.float64]
    half_length: NDArray[np.float64]

    @property
    def cam_count(self) -> int:
        """Number of cams."""
        return int(self.cam_heights.shape[0])

    def to_frame(self) -> pd.DataFrame:
        """The effective road as a table, one row per wheel-centre position.

        Returns
        -------
        pandas.DataFrame
            Columns ``x`` [m] (wheel-centre position), ``w`` [m] (effective height, z up),
            ``beta_y`` [rad] (effective slope, > 0 rising ahead), ``curvature`` [1/m]
            (``d^2 w / dx^2``) and ``cam_1`` .. ``cam_N`` [m] (cam heights, rear to front).
        """
        columns: dict[str, NDArray[np.float64]] = {
            "x": self.x,
            "w": self.height,
            "beta_y": self.slope,
            "curvature": self.curvature,
        }
        for index, heights in enumerate(self.cam_heights, start=1):
            columns[f"cam_{index}"] = heights
        return pd.DataFrame({name: np.array(values) for name, values in columns.items()})


@dataclass(frozen=True)
class TandemCams:
    """A row of identical cams spread over the tandem base, rear to front.

    Parameters
    ----------
    cam : CamShape
        Shape of every cam.
    shift : float
        ``ELLIPS_SHIFT`` [-], > 0: the tandem base is ``ls = 2 * shift * a`` for a contact
        half length ``a``.
    max_step : float
        ``ELLIPS_MAX_STEP`` Hstep [m], > 0: sets the search window ``cam.window(max_step)``.
    cam_count : int
        Number of cams N >= 2, equally spaced over ``[-ls/2, +ls/2]`` (N = 2: the classic tandem
        at ``+-shift * a``; N = 3 adds a middle cam).
    """

    cam: CamShape
    shift: float
    max_step: float
    cam_count: int = 2

    def __post_init__(self) -> None:
        if not isinstance(self.cam, CamShape):
            raise ValueError(f"cam = {self.cam!r} must be a CamShape")
        object.__setattr__(self, "shift", require_positive("shift", self.shift))
        object.__setattr__(self, "max_step", require_positive("max_step", self.max_step, "m"))
        count = self.cam_count
        if isinstance(count, bool) or not isinstance(count, int | np.integer):
            raise ValueError(f"cam_count = {count!r} must be an integer >= 2")
        if count < 2:
            raise ValueError(f"cam_count = {count} must be >= 2")
        object.__setattr__(self, "cam_count", int(count))

    @property
    def search_window(self) -> float:
        """Half width ``s_max`` [m] of each cam's search window."""
        return self.cam.window(self.max_step)

    def tandem_base(self, half_length: ArrayLike) -> NDArray[np.float64]:
        """Tandem base ``ls = 2 * shift * a`` [m] for contact half lengths ``a`` [m] (>= 0)."""
        return 2.0 * self.shift * _checked_half_length(half_length)

    def cam_offsets(self, half_length: ArrayLike) -> NDArray[np.float64]:
        """Cam positions relative to the wheel centre.

        Parameters
        ----------
        half_length : array_like
            Contact half length ``a`` [m], >= 0; a scalar or shape (n,).

        Returns
        -------
        numpy.ndarray, shape (cam_count, n)
            Offsets [m] along +x (forward), rear (row 0, ``-ls/2``) to front (last row,
            ``+ls/2``), equally spaced; ``n = 1`` for a scalar ``half_length``.
        """
        base = np.atleast_1d(self.tandem_base(half_length))
        fractions = np.linspace(-0.5, 0.5, self.cam_count)
        offsets: NDArray[np.float64] = fractions[:, np.newaxis] * base[np.newaxis, :]
        return offsets

    def window_offsets(self, resolution: float = 1e-3) -> NDArray[np.float64]:
        """Offsets ``s_j`` [m] of the road samples inside one cam's search window.

        ``s_j = k * resolution`` for ``|k * resolution| < s_max``, plus both window ends
        ``+-s_max``; symmetric, increasing, always containing ``s = 0``.

        Parameters
        ----------
        resolution : float
            Sample spacing [m], > 0.
        """
        spacing = require_positive("resolution", resolution, "m")
        half_width = self.search_window
        steps = math.floor(half_width / spacing * (1.0 + 1e-12))
        inner = np.arange(-steps, steps + 1, dtype=np.float64) * spacing
        inner = inner[np.abs(inner) < half_width]
        return np.concatenate(([-half_width], inner, [half_width]))

    def cam_heights(
        self,
        road: Road,
        x: ArrayLike,
        half_length: float | ArrayLike,
        resolution: float = 1e-3,
    ) -> NDArray[np.float64]:
        """Height of every cam resting on the road, for each wheel-centre position.

        ``h_i = max over |s_j| <= s_max of [z_r(x_i + s_j) - r(s_j)]`` with ``x_i`` the cam
        centre (wheel centre plus the cam offset): a grey-scale dilation of the road by the
        cam's lower contour. Exactly the road level on a flat road.

        Parameters
        ----------
        road : Road
            The road profile ``z_r(x)`` [m], z up; evaluated through ``road.height``.
        x : array_like, shape (n,)
            Wheel-centre positions along the road [m], finite, any order.
        half_length : float or array_like, shape (n,)
            Contact half length ``a`` [m], >= 0, broadcastable to ``x``.
        resolution : float
            Spacing [m] of the road samples inside each search window, > 0.

        Returns
        -------
        numpy.ndarray, shape (cam_count, n)
            Cam heights [m], rear (row 0) to front (last row).
        """
        positions = _checked_positions(x)
        half_lengths = _broadcast_half_length(half_length, positions)
        window = self.window_offsets(resolution)
        window_lift = self.cam.lift(window)
        offsets = self.cam_offsets(half_lengths)
        _log_outside_road(road, positions, offsets, window)
        heights = np.empty((self.cam_count, positions.size), dtype=np.float64)
        rows_per_chunk = max(1, _CHUNK_BYTES // (8 * window.size * _TEMPORARIES_PER_BLOCK))
        for start in range(0, positions.size, rows_per_chunk):
            stop = min(start + rows_per_chunk, positions.size)
            for cam_index in range(self.cam_count):
                centres = positions[start:stop] + offsets[cam_index, start:stop]
                road_heights = np.asarray(
                    road.height(centres[:, np.newaxis] + window[np.newaxis, :]), dtype=np.float64
                )
                heights[cam_index, start:stop] = np.max(
                    road_heights - window_lift[np.newaxis, :], axis=1
                )
        return heights

    def effective_road(
        self,
        road: Road,
        x: ArrayLike,
        half_length: float | ArrayLike,
        resolution: float = 1e-3,
    ) -> EffectiveRoad:
        """The effective road height, slope and curvature along ``x``.

        ``w = mean_i h_i``; ``tan(beta_y)`` = least-squares slope of ``h_i`` over the cam
        offsets (N = 2: exactly ``(h_front - h_rear) / ls``; 0 where ``ls = 0``);
        ``curvature = d^2 w / dx^2`` by central differences on ``x``.

        Parameters
        ----------
        road : Road
            The road profile ``z_r(x)`` [m], z up.
        x : array_like, shape (n,)
            Wheel-centre positions along the road [m], finite and strictly increasing (the
            curvature is a derivative along x).
        half_length : float or array_like, shape (n,)
            Contact half length ``a`` [m], >= 0, broadcastable to ``x``.
        resolution : float
            Spacing [m] of the road samples inside each search window, > 0.

        Returns
        -------
        EffectiveRoad
            ``height`` [m], ``slope`` beta_y [rad] (> 0 rising ahead), ``curvature`` [1/m],
            ``cam_heights`` [m], ``half_length`` [m] at each ``x``.
        """
        positions = _checked_positions(x)
        steps = np.diff(positions)
        if not np.all(steps > 0):
            bad = int(np.argmax(steps <= 0))
            raise ValueError(
                f"x[{bad + 1}] = {positions[bad + 1]:.6g} m <= x[{bad}] = {positions[bad]:.6g} m: "
                "x must be strictly increasing"
            )
        half_lengths = _broadcast_half_length(half_length, positions)
        heights = self.cam_heights(road, positions, half_lengths, resolution)
        offsets = self.cam_offsets(half_lengths)
        effective_height = np.mean(heights, axis=0)
        tan_slope = self._least_squares_slope(offsets, heights)
        logger.debug(
            "effective road over %s: %d positions, %d cams, resolution %g m",
            road.describe(),
            positions.size,
            self.cam_count,
            resolution,
        )
        return EffectiveRoad(
            x=_read_only(positions.copy()),
            height=_read_only(effective_height),
            slope=_read_only(np.arctan(tan_slope)),
            curvature=_read_only(_second_derivative(positions, effective_height)),
            cam_heights=_read_only(heights),
            half_length=_read_only(half_lengths.copy()),
        )

    def _least_squares_slope(
        self, offsets: NDArray[np.float64], heights: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Slope of the least-squares line through (offset, height) per column; 0 if ls = 0."""
        base = offsets[-1] - offsets[0]
        has_base = base > 0.0
        safe_base = np.where(has_base, base, 1.0)
        if self.cam_count == 2:
            # The classic tandem: written as the paper's difference so it is exact.
            slope = (heights[1] - heights[0]) / safe_base
        else:
            centred = offsets - np.mean(offsets, axis=0)
            spread = np.sum(centred**2, axis=0)
            # A base so short that its squares underflow behaves like ls = 0.
            has_base &= spread > 0.0
            safe_spread = np.where(has_base, spread, 1.0)
            slope = np.sum(centred * (heights - np.mean(heights, axis=0)), axis=0) / safe_spread
        result: NDArray[np.float64] = np.where(has_base, slope, 0.0)
        return result


# --------------------------------------------------------------------------- helpers


def _checked_positions(x: ArrayLike) -> NDArray[np.float64]:
    try:
        positions = np.array(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"x = {x!r} must be a 1-D array of real numbers in m") from None
    if positions.ndim != 1:
        raise ValueError(f"x has shape {positions.shape}; it must be 1-D")
    finite = np.isfinite(positions)
    if not np.all(finite):
        bad = int(np.argmin(finite))
        raise ValueError(f"x[{bad}] = {positions[bad]} m must be finite")
    return positions


def _checked_half_length(half_length: ArrayLike) -> NDArray[np.float64]:
    try:
        values = np.array(half_length, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"half_length = {half_length!r} must be real numbers in m") from None
    if values.ndim == 0:
        require_finite("half_length", float(values), "m")
        if values < 0.0:
            raise ValueError(f"half_length = {float(values):.6g} m must be >= 0")
        return values
    valid = np.isfinite(values) & (values >= 0.0)
    if not np.all(valid):
        bad = int(np.argmin(valid.ravel()))
        value = float(values.ravel()[bad])
        rule = "be finite" if not math.isfinite(value) else "be >= 0"
        raise ValueError(f"half_length[{bad}] = {value:.6g} m must {rule}")
    return values


def _broadcast_half_length(
    half_length: ArrayLike, positions: NDArray[np.float64]
) -> NDArray[np.float64]:
    values = _checked_half_length(half_length)
    try:
        return np.array(np.broadcast_to(values, positions.shape), dtype=np.float64)
    except ValueError:
        raise ValueError(
            f"half_length has shape {values.shape}; it must be a scalar or match x "
            f"{positions.shape}"
        ) from None


def _log_outside_road(
    road: Road,
    positions: NDArray[np.float64],
    offsets: NDArray[np.float64],
    window: NDArray[np.float64],
) -> None:
    if positions.size == 0:
        return
    low = float(np.min(positions + offsets[0]) + window[0])
    high = float(np.max(positions + offsets[-1]) + window[-1])
    start, end = road.x_range
    if low < start or high > end:
        logger.debug(
            "cam windows span x = %.4g..%.4g m beyond %s (x_range %.4g..%.4g m); the road "
            "decides the heights there",
            low,
            high,
            road.describe(),
            start,
            end,
        )


def _second_derivative(x: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``d^2 values / dx^2`` by three-point central differences on a (non-uniform) grid.

    Interior points use the second derivative of the parabola through the point and its two
    neighbours; each end point takes its neighbour's value (the parabola through the first or
    last three points). Fewer than three points give zeros.
    """
    result = np.zeros_like(values)
    if x.size < 3:
        return result
    left = x[1:-1] - x[:-2]
    right = x[2:] - x[1:-1]
    result[1:-1] = (
        2.0
        * ((values[2:] - values[1:-1]) / right - (values[1:-1] - values[:-2]) / left)
        / (left + right)
    )
    result[0] = result[1]
    result[-1] = result[-2]
    return result
