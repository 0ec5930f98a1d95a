"""Virtual test rigs: what to run (frozen specs) and what came out (results of pandas DataFrames).

Every fidelity is driven through these rigs, so a study is ``model x rig x response`` whatever the
model. A rig is a frozen, validated, hashable dataclass; its result holds DataFrames whose columns
are fixed by a documented schema (name, unit, meaning), in SI units.

Axes and signs (ISO-W / TYDEX, see ``docs/decisions/0003-units-and-axes.md``): x forward, y left,
z up. ``Fz`` is the vertical force of the road on the tire, positive when the tire is pressed onto
the road. ``Fx`` is the longitudinal force of the road on the tire, positive forward (driving).
``My`` is the moment about the wheel axis y, ISO-W sign (rolling resistance gives ``My < 0`` when
rolling forward). Slip ratio ``kappa = (Omega * Re - V) / V``: > 0 driving, < 0 braking. Deflection
is the radial compression of the tire, positive when pressed.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
import pandas as pd

from tiremodels._validation import (
    as_float_tuple,
    require_choice,
    require_exactly_one,
    require_finite,
    require_non_negative,
    require_positive,
)

if TYPE_CHECKING:
    from tiremodels.fields import FieldHistory
    from tiremodels.road import Road
    from tiremodels.signals import PowerSpectrum, Spectrum

logger = logging.getLogger(__name__)

__all__ = [
    "Column",
    "FieldsUnavailableError",
    "FreeRolling",
    "FreeRollingResult",
    "Modal",
    "ModalResult",
    "ResultSchemaError",
    "Rig",
    "RigResult",
    "RoadRun",
    "RoadRunResult",
    "SlipSweep",
    "SlipSweepResult",
    "StaticLoad",
    "StaticLoadResult",
    "result_type_for",
]


# --------------------------------------------------------------------------------------------
# Result schema
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Column:
    """One documented result column.

    Attributes
    ----------
    name : str
        Column name in the DataFrame.
    unit : str
        SI unit ("-" for dimensionless).
    meaning : str
        What the column holds, with its sign convention.
    required : bool
        Whether every model must fill it (optional columns may be absent).
    """

    name: str
    unit: str
    meaning: str
    required: bool = True


class ResultSchemaError(ValueError):
    """A model produced a result table that does not match its documented schema."""


class FieldsUnavailableError(TypeError):
    """A rig asked for fields (``fields=True``) from a model that does not produce them.

    Models that know about fields raise it (or a subclass) before running; for every other
    model the result raises it when it is made without the fields asked for.
    """


def _check_table(
    owner: str, table_name: str, table: pd.DataFrame, schema: tuple[Column, ...]
) -> None:
    if not isinstance(table, pd.DataFrame):
        raise ResultSchemaError(
            f"{owner}.{table_name} must be a pandas DataFrame, got {type(table).__name__}"
        )
    known = {column.name for column in schema}
    missing = [c.name for c in schema if c.required and c.name not in table.columns]
    if missing:
        raise ResultSchemaError(
            f"{owner}.{table_name} lacks required column(s) {missing}; it has {list(table.columns)}"
        )
    unknown = [str(c) for c in table.columns if c not in known]
    if unknown:
        raise ResultSchemaError(
            f"{owner}.{table_name} has undocumented column(s) {unknown}; "
            f"documented: {sorted(known)}"
        )


def schema_frame(schema: tuple[Column, ...]) -> pd.DataFrame:
    """Return a schema as a table (name, unit, meaning, required) for docs and notebooks."""
    return pd.DataFrame(
        [(c.name, c.unit, c.meaning, c.required) for c in schema],
        columns=["name", "unit", "meaning", "required"],
    )


# --------------------------------------------------------------------------------------------
# Rigs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Rig:
    """Base class of every virtual test rig (a frozen, validated, hashable specification)."""

    label: ClassVar[str] = "rig"

    def describe(self) -> str:
        """Return a one-line human description of the rig."""
        return self.label


def _require_flag(name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{name} = {value!r} must be True or False")


def _load_or_deflection(load: float | None, deflection: float | None) -> None:
    require_exactly_one(("load", "deflection"), (load, deflection))
    if load is not None:
        require_positive("load", load, "N")
    if deflection is not None:
        require_non_negative("deflection", deflection, "m")


def _operating_point(load: float | None, deflection: float | None) -> str:
    if load is not None:
        return f"Fz = {load:.0f} N"
    assert deflection is not None
    return f"deflection = {deflection * 1e3:.1f} mm"


@dataclass(frozen=True, kw_only=True)
class StaticLoad(Rig):
    """Flat-plate press test: the tire is pressed onto a flat road, not rolling.

    Parameters
    ----------
    loads : tuple of float, optional
        Vertical loads to reach [N], each > 0. Give ``loads`` or ``deflections``.
    deflections : tuple of float, optional
        Radial deflections to impose [m], each >= 0.
    camber : float, optional
        Inclination angle [rad]; 0 for the in-plane models.
    fields : bool, optional
        Also return the field history, one frame per load or deflection (deformed mesh,
        displacement, stress, contact pressure; ``result.fields``, written to ParaView by
        ``result.fields.write(folder)``). FE models only; ``docs/theory/fe.md``, section 14.
    """

    label: ClassVar[str] = "static load"
    loads: tuple[float, ...] | None = None
    deflections: tuple[float, ...] | None = None
    camber: float = 0.0
    fields: bool = False

    def __post_init__(self) -> None:
        require_exactly_one(("loads", "deflections"), (self.loads, self.deflections))
        if self.loads is not None:
            object.__setattr__(
                self, "loads", as_float_tuple("loads", self.loads, "N", minimum=0.0, strict=True)
            )
        if self.deflections is not None:
            object.__setattr__(
                self,
                "deflections",
                as_float_tuple("deflections", self.deflections, "m", minimum=0.0),
            )
        object.__setattr__(self, "camber", require_finite("camber", self.camber, "rad"))
        _require_flag("fields", self.fields)

    @property
    def controlled(self) -> Literal["load", "deflection"]:
        """Which quantity the rig imposes."""
        return "load" if self.loads is not None else "deflection"

    @property
    def targets(self) -> tuple[float, ...]:
        """The imposed loads [N] or deflections [m], in the order given."""
        values = self.loads if self.loads is not None else self.deflections
        assert values is not None
        return values

    def describe(self) -> str:
        """Return a one-line description."""
        unit, scale = ("N", 1.0) if self.controlled == "load" else ("mm", 1e3)
        shown = ", ".join(f"{v * scale:g}" for v in self.targets)
        fields = ", with fields" if self.fields else ""
        return (
            f"static load, {self.controlled} = [{shown}] {unit}, camber = {self.camber:g} rad"
            f"{fields}"
        )


@dataclass(frozen=True, kw_only=True)
class FreeRolling(Rig):
    """Free-rolling search: the spin at which the longitudinal force vanishes.

    Parameters
    ----------
    speed : float
        Forward speed V [m/s], > 0.
    load : float, optional
        Vertical load [N]. Give ``load`` or ``deflection``.
    deflection : float, optional
        Imposed radial deflection [m].
    """

    label: ClassVar[str] = "free rolling"
    speed: float
    load: float | None = None
    deflection: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", require_positive("speed", self.speed, "m/s"))
        _load_or_deflection(self.load, self.deflection)

    def describe(self) -> str:
        """Return a one-line description."""
        return (
            f"free rolling at {self.speed * 3.6:g} km/h, "
            f"{_operating_point(self.load, self.deflection)}"
        )


@dataclass(frozen=True, kw_only=True)
class SlipSweep(Rig):
    """Steady-state drum or flat-track test at a series of longitudinal slip ratios.

    Parameters
    ----------
    speed : float
        Forward speed V [m/s], > 0.
    slip_ratios : tuple of float
        Slip ratios kappa = (Omega Re - V) / V [-]; > 0 driving, < 0 braking; each in (-1, 1].
    load : float, optional
        Vertical load [N]. Give ``load`` or ``deflection``.
    deflection : float, optional
        Imposed radial deflection [m].
    """

    label: ClassVar[str] = "slip sweep"
    speed: float
    slip_ratios: tuple[float, ...]
    load: float | None = None
    deflection: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", require_positive("speed", self.speed, "m/s"))
        ratios = as_float_tuple("slip_ratios", self.slip_ratios, "-", minimum=-1.0, strict=True)
        for index, ratio in enumerate(ratios):
            if ratio > 1.0:
                raise ValueError(f"slip_ratios[{index}] = {ratio:g} must be <= 1")
        object.__setattr__(self, "slip_ratios", ratios)
        _load_or_deflection(self.load, self.deflection)

    def describe(self) -> str:
        """Return a one-line description."""
        return (
            f"slip sweep at {self.speed * 3.6:g} km/h, "
            f"{_operating_point(self.load, self.deflection)}, "
            f"kappa {min(self.slip_ratios):g} .. {max(self.slip_ratios):g} "
            f"({len(self.slip_ratios)} points)"
        )


@dataclass(frozen=True, kw_only=True)
class RoadRun(Rig):
    """A drum or track run over a road (cleat, texture, random or measured road).

    The tire is first set on the road at the start position (statically, under ``load`` or at
    ``axle_height``), then rolls at constant forward speed.

    Parameters
    ----------
    road : Road
        The road profile (see :mod:`tiremodels.road`); x is the travelled distance [m].
    speed : float
        Forward speed V [m/s], > 0.
    load : float, optional
        Vertical load [N] set before rolling. Give ``load`` or ``axle_height``.
    axle_height : float, optional
        Height of the axle above the undisturbed road level [m], > 0.
    duration : float, optional
        Length of the run [s]. Give ``duration`` or ``distance``.
    distance : float, optional
        Distance to travel [m].
    axle : {"fixed", "free"}
        ``"fixed"``: the axle height is locked after the static set-up (drum cleat test);
        ``"free"``: the axle carries the constant load and moves vertically.
    sample_rate : float
        Output sample rate [Hz].
    start : float
        Road position x under the wheel centre at t = 0 [m].
    fields : bool
        Also return the field history (``result.fields``): deformed mesh, displacement,
        stress, contact and cavity pressure at every ``field_stride``-th output sample. FE
        models only; ``docs/theory/fe.md``, section 14.
    field_stride : int
        Output samples per field frame, >= 1 (frames at ``sample_rate / field_stride``).
    """

    label: ClassVar[str] = "road run"
    road: Road
    speed: float
    load: float | None = None
    axle_height: float | None = None
    duration: float | None = None
    distance: float | None = None
    axle: Literal["fixed", "free"] = "fixed"
    sample_rate: float = 2000.0
    start: float = 0.0
    fields: bool = False
    field_stride: int = 1

    def __post_init__(self) -> None:
        from tiremodels.road import Road

        if not isinstance(self.road, Road):
            raise ValueError(
                f"road = {self.road!r} must be a tiremodels.road.Road "
                "(an object with height(x), x_range and describe())"
            )
        object.__setattr__(self, "speed", require_positive("speed", self.speed, "m/s"))
        require_exactly_one(("load", "axle_height"), (self.load, self.axle_height))
        if self.load is not None:
            object.__setattr__(self, "load", require_positive("load", self.load, "N"))
        if self.axle_height is not None:
            object.__setattr__(
                self, "axle_height", require_positive("axle_height", self.axle_height, "m")
            )
        require_exactly_one(("duration", "distance"), (self.duration, self.distance))
        if self.duration is not None:
            object.__setattr__(self, "duration", require_positive("duration", self.duration, "s"))
        if self.distance is not None:
            object.__setattr__(self, "distance", require_positive("distance", self.distance, "m"))
        require_choice("axle", self.axle, ("fixed", "free"))
        if self.axle == "free" and self.load is None:
            raise ValueError("axle = 'free' needs a load (the axle carries it); got axle_height")
        object.__setattr__(
            self, "sample_rate", require_positive("sample_rate", self.sample_rate, "Hz")
        )
        object.__setattr__(self, "start", require_finite("start", self.start, "m"))
        _require_flag("fields", self.fields)
        stride = self.field_stride
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
            raise ValueError(f"field_stride = {stride!r} must be an integer >= 1")

    @property
    def field_times(self) -> np.ndarray:
        """Times [s] of the field frames (every ``field_stride``-th of :attr:`times`)."""
        return self.times[:: self.field_stride]

    @classmethod
    def past_feature(
        cls,
        road: Road,
        speed: float,
        *,
        after: float = 1.0,
        before: float = 0.5,
        start: float | None = None,
        min_duration: float = 0.0,
        **options: Any,
    ) -> RoadRun:
        """A run that starts before a road feature (a cleat, a step) and ends past it.

        Parameters
        ----------
        road : Road
            A road with a ``feature_extent`` (x_begin, x_end) [m], such as the cleats of
            :mod:`tiremodels.road`; other roads start at ``start`` (default 0) and roll ``after``.
        speed : float
            Forward speed [m/s].
        after : float
            Distance rolled past the end of the feature [m].
        before : float
            Distance from the start to the feature, when ``start`` is not given [m].
        start : float, optional
            Road position at t = 0 [m].
        min_duration : float
            Shortest run [s] (e.g. 1 s for a spectrum with 1 Hz resolution).
        **options
            ``load`` or ``axle_height``, ``axle``, ``sample_rate`` as for the constructor.
        """
        extent = getattr(road, "feature_extent", None)
        if extent is None:
            begin = start if start is not None else 0.0
            end = begin
        else:
            begin = start if start is not None else float(extent[0]) - before
            end = float(extent[1])
        distance = max(end + after - begin, speed * min_duration)
        if distance <= 0.0:
            raise ValueError(
                f"after = {after:g} m ends the run before it starts (start {begin:g} m, "
                f"feature end {end:g} m)"
            )
        return cls(road=road, speed=speed, start=begin, distance=distance, **options)

    @property
    def run_duration(self) -> float:
        """Length of the run [s]."""
        if self.duration is not None:
            return self.duration
        assert self.distance is not None
        return self.distance / self.speed

    @property
    def times(self) -> np.ndarray:
        """Output times [s]: 0 to ``run_duration`` at ``sample_rate``."""
        count = int(np.floor(self.run_duration * self.sample_rate + 1e-9)) + 1
        return np.arange(count) / self.sample_rate

    def describe(self) -> str:
        """Return a one-line description."""
        point = (
            f"Fz = {self.load:.0f} N"
            if self.load is not None
            else f"axle height = {self.axle_height:g} m"
        )
        fields = f", fields at {self.sample_rate / self.field_stride:g} Hz" if self.fields else ""
        return (
            f"road run over {self.road.describe()} at {self.speed * 3.6:g} km/h, {point}, "
            f"{self.axle} axle, {self.run_duration:g} s at {self.sample_rate:g} Hz{fields}"
        )


@dataclass(frozen=True, kw_only=True)
class Modal(Rig):
    """Eigenfrequencies and damping of the tire, optionally loaded and rolling.

    Parameters
    ----------
    speed : float
        Forward speed [m/s], >= 0 (0: not rolling).
    load : float, optional
        Vertical load [N] on a flat road; None for the free (unloaded) tire.
    max_frequency : float
        Highest frequency of interest [Hz], > 0.
    rim : {"fixed", "free"}
        ``"fixed"``: the rim is clamped (the condition of the ``.tir`` FREQ_LONG and
        FREQ_WINDUP, and of the FE models); ``"free"``: the rim may turn about the axle (a
        rigid-ring model then shows an in-phase rotation besides the wind-up mode).
    """

    label: ClassVar[str] = "modal"
    speed: float = 0.0
    load: float | None = None
    max_frequency: float = 400.0
    rim: Literal["fixed", "free"] = "fixed"

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", require_non_negative("speed", self.speed, "m/s"))
        if self.load is not None:
            object.__setattr__(self, "load", require_positive("load", self.load, "N"))
        object.__setattr__(
            self, "max_frequency", require_positive("max_frequency", self.max_frequency, "Hz")
        )
        require_choice("rim", self.rim, ("fixed", "free"))

    def describe(self) -> str:
        """Return a one-line description."""
        state = "unloaded" if self.load is None else f"Fz = {self.load:.0f} N"
        return (
            f"modal, {state}, {self.speed * 3.6:g} km/h, rim {self.rim}, "
            f"up to {self.max_frequency:g} Hz"
        )


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class RigResult:
    """Base class of every rig result.

    Attributes
    ----------
    rig : Rig
        The rig that was run.
    model : str
        One-line description of the model that produced the result.
    wall_time : float
        Wall-clock time of the run [s] (filled by :meth:`TireModel.run`).
    info : Mapping[str, object]
        Free-form solver facts (iterations, step counts, warnings) for reports.
    """

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {}
    rig: Rig
    model: str
    wall_time: float = float("nan")
    info: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for table_name, schema in self.tables.items():
            table = getattr(self, table_name)
            if table is None and not _table_required(type(self), table_name):
                continue
            _check_table(type(self).__name__, table_name, table, schema)
        if getattr(self.rig, "fields", False) and getattr(self, "fields", None) is None:
            raise FieldsUnavailableError(
                f"{self.model} does not produce fields: {type(self.rig).__name__}(fields=True) "
                "asks for the field history, which the FE tire (fidelity 'fe') and the NPT "
                "write; run the rig with fields=False"
            )

    @classmethod
    def schema(cls, table: str | None = None) -> pd.DataFrame:
        """Return the documented columns of a result table (name, unit, meaning, required).

        Parameters
        ----------
        table : str, optional
            Table name; the first (main) table by default.
        """
        name = table if table is not None else next(iter(cls.tables))
        return schema_frame(cls.tables[name])


def _table_required(cls: type[RigResult], table_name: str) -> bool:
    return table_name not in getattr(cls, "optional_tables", ())


STATIC_CURVE: tuple[Column, ...] = (
    Column("deflection", "m", "radial deflection of the tire, > 0 pressed"),
    Column("Fz", "N", "vertical force of the road on the tire, > 0 pressing"),
    Column("radial_stiffness", "N/m", "tangent stiffness dFz/d(deflection)"),
    Column("contact_length", "m", "length of the contact patch along x"),
    Column("contact_width", "m", "width of the contact patch along y", required=False),
    Column("contact_area", "m^2", "area of the contact patch", required=False),
    Column("camber", "rad", "inclination angle", required=False),
)

STATIC_PRESSURE: tuple[Column, ...] = (
    Column("point", "-", "row index into the curve table"),
    Column("x", "m", "position along the contact patch, x forward, 0 below the axle"),
    Column("pressure", "Pa", "contact pressure (normal force per unit area), >= 0"),
)


@dataclass(frozen=True, kw_only=True)
class StaticLoadResult(RigResult):
    """Result of :class:`StaticLoad`.

    Attributes
    ----------
    curve : pandas.DataFrame
        One row per load or deflection; columns in :data:`STATIC_CURVE`.
    pressure : pandas.DataFrame or None
        Contact pressure along x for each row of ``curve`` (long form, :data:`STATIC_PRESSURE`);
        None when the model has no pressure distribution.
    fields : FieldHistory or None
        With ``StaticLoad(fields=True)``: one frame per row of ``curve``
        (:class:`~tiremodels.fields.FieldHistory`; ``fields.write(folder)`` for ParaView).
    """

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {
        "curve": STATIC_CURVE,
        "pressure": STATIC_PRESSURE,
    }
    optional_tables: ClassVar[tuple[str, ...]] = ("pressure",)
    curve: pd.DataFrame
    pressure: pd.DataFrame | None = None
    fields: FieldHistory | None = None

    def stiffness_at(self, load: float) -> float:
        """Radial stiffness [N/m] interpolated at a vertical load [N]."""
        curve = self.curve.sort_values("Fz")
        return float(np.interp(load, curve["Fz"], curve["radial_stiffness"]))


FREE_ROLLING_TABLE: tuple[Column, ...] = (
    Column("speed", "m/s", "forward speed V"),
    Column("Fz", "N", "vertical force, > 0 pressing"),
    Column("deflection", "m", "radial deflection, > 0 pressed"),
    Column("omega_free", "rad/s", "spin at which Fx = 0"),
    Column("effective_rolling_radius", "m", "Re = V / omega_free"),
    Column("Fx_residual", "N", "Fx at the returned spin (solver residual)", required=False),
)


@dataclass(frozen=True, kw_only=True)
class FreeRollingResult(RigResult):
    """Result of :class:`FreeRolling`: one row, columns in :data:`FREE_ROLLING_TABLE`."""

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {"table": FREE_ROLLING_TABLE}
    table: pd.DataFrame

    @property
    def omega_free(self) -> float:
        """Free-rolling spin [rad/s]."""
        return float(self.table["omega_free"].iloc[0])

    @property
    def effective_rolling_radius(self) -> float:
        """Effective rolling radius Re = V / omega_free [m]."""
        return float(self.table["effective_rolling_radius"].iloc[0])


SLIP_SWEEP_TABLE: tuple[Column, ...] = (
    Column("slip_ratio", "-", "kappa = (Omega Re - V) / V, > 0 driving, < 0 braking"),
    Column("Fx", "N", "longitudinal force of the road on the tire, > 0 forward"),
    Column("Fz", "N", "vertical force, > 0 pressing"),
    Column("My", "N m", "moment about the wheel axis, ISO-W sign", required=False),
    Column("omega", "rad/s", "wheel spin", required=False),
    Column("deflection", "m", "radial deflection, > 0 pressed", required=False),
)


@dataclass(frozen=True, kw_only=True)
class SlipSweepResult(RigResult):
    """Result of :class:`SlipSweep`: one row per slip ratio, :data:`SLIP_SWEEP_TABLE`."""

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {"table": SLIP_SWEEP_TABLE}
    table: pd.DataFrame


ROAD_RUN_TABLE: tuple[Column, ...] = (
    Column("t", "s", "time from the start of rolling"),
    Column("x", "m", "road position under the wheel centre"),
    Column("Fx", "N", "longitudinal axle force of the road on the tire, > 0 forward"),
    Column("Fz", "N", "vertical axle force of the road on the tire, > 0 pressing"),
    Column("My", "N m", "moment about the wheel axis at the axle, ISO-W sign", required=False),
    Column("contact_normal_force", "N", "normal force in the contact patch, >= 0"),
    Column("axle_z", "m", "axle height change from the static set-up, z up", required=False),
    Column("omega", "rad/s", "rim spin", required=False),
    Column("effective_height", "m", "effective road height (enveloping models)", required=False),
    Column("effective_slope", "rad", "effective road forward slope beta_y", required=False),
)


@dataclass(frozen=True, kw_only=True)
class RoadRunResult(RigResult):
    """Result of :class:`RoadRun`: time series, columns in :data:`ROAD_RUN_TABLE`.

    ``fields`` holds the field history with ``RoadRun(fields=True)``: one frame per
    ``field_stride`` samples (:class:`~tiremodels.fields.FieldHistory`), None otherwise.
    """

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {"timeseries": ROAD_RUN_TABLE}
    timeseries: pd.DataFrame
    fields: FieldHistory | None = None

    @property
    def sample_rate(self) -> float:
        """Sample rate of the time series [Hz], from its time column."""
        t = self.timeseries["t"].to_numpy()
        if t.size < 2:
            raise ValueError("the time series has fewer than two samples")
        return float(1.0 / np.mean(np.diff(t)))

    def _column(self, column: str) -> np.ndarray:
        if column not in self.timeseries.columns:
            raise KeyError(
                f"column {column!r} is not in this result; it has {list(self.timeseries.columns)}"
            )
        return self.timeseries[column].to_numpy(dtype=float)

    def spectrum(self, column: str = "Fz", **options: object) -> Spectrum:
        """Amplitude spectrum of one column (see :func:`tiremodels.signals.amplitude_spectrum`)."""
        from tiremodels.signals import amplitude_spectrum

        return amplitude_spectrum(self._column(column), self.sample_rate, **options)  # type: ignore[arg-type]

    def psd(self, column: str = "Fz", **options: object) -> PowerSpectrum:
        """Welch power spectral density of one column [unit^2/Hz]."""
        from tiremodels.signals import power_spectral_density

        return power_spectral_density(self._column(column), self.sample_rate, **options)  # type: ignore[arg-type]


MODAL_TABLE: tuple[Column, ...] = (
    Column("mode", "-", "mode number, by increasing frequency, from 1"),
    Column("frequency", "Hz", "undamped (or damped, see info) eigenfrequency"),
    Column("damping_ratio", "-", "modal damping ratio; NaN when the model has none"),
    Column("label", "-", "mode shape name, e.g. 'vertical', 'wind-up', 'cavity n=1'"),
)


@dataclass(frozen=True, kw_only=True)
class ModalResult(RigResult):
    """Result of :class:`Modal`: one row per mode, columns in :data:`MODAL_TABLE`."""

    tables: ClassVar[Mapping[str, tuple[Column, ...]]] = {"modes": MODAL_TABLE}
    modes: pd.DataFrame


_RESULT_TYPES: dict[type[Rig], type[RigResult]] = {
    StaticLoad: StaticLoadResult,
    FreeRolling: FreeRollingResult,
    SlipSweep: SlipSweepResult,
    RoadRun: RoadRunResult,
    Modal: ModalResult,
}

ALL_RIGS: tuple[type[Rig], ...] = tuple(_RESULT_TYPES)


def result_type_for(rig: Rig | type[Rig]) -> type[RigResult]:
    """Return the result class a rig produces.

    Raises
    ------
    TypeError
        If ``rig`` is not one of the rigs of this module.
    """
    rig_type = rig if isinstance(rig, type) else type(rig)
    for known, result in _RESULT_TYPES.items():
        if issubclass(rig_type, known):
            return result
    names = ", ".join(r.__name__ for r in _RESULT_TYPES)
    raise TypeError(f"{rig_type.__name__} is not a rig; the rigs are {names}")
