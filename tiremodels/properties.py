"""``TireProperties``: a typed, validated parameter set of one tire, in SI units.

The sections and key names are those of MF-Tyre/MF-Swift ``.tir`` property files, so a property
set reads from and writes to a ``.tir`` file without a mapping table in between. Each typed field
records its ``.tir`` section and key, its unit and its rule; the rules are checked at
construction and the error names the field, the value and the rule::

    ValueError: [INERTIA] BELT_MASS = -1 kg must be > 0

Models read values by ``.tir`` key (:meth:`TireProperties.value`), which is also how their
``parameters`` are named, and change them with :meth:`TireProperties.replace`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, TypeVar

from tiremodels.io.tir import TirFile, TirShape, TirValue, read_tir
from tiremodels.size import TireSize, parse_size

logger = logging.getLogger(__name__)

__all__ = [
    "ContactPatch",
    "Dimensions",
    "Inertia",
    "MissingPropertyError",
    "OperatingConditions",
    "Structural",
    "TireProperties",
    "Vertical",
]

K = TypeVar("K")
V = TypeVar("V")

Rule = Literal["positive", "non_negative", "any", "fraction", "count"]


class MissingPropertyError(KeyError):
    """A model needs a property that the parameter set does not hold."""

    def __init__(self, key: str, section: str | None, source: str) -> None:
        self.key = key
        self.section = section
        self.source = source
        where = f"[{section}] " if section else ""
        self.message = f"{where}{key} is not in the tire properties from {source}"
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


def _tir(section: str, key: str, unit: str, rule: Rule, *, required: bool = False) -> Any:
    """Declare a field read from ``[section] key`` with its unit and rule."""
    metadata = {"section": section, "key": key, "unit": unit, "rule": rule}
    if required:
        return field(metadata=metadata)
    return field(default=None, metadata=metadata)


def _check_rule(section: str, key: str, unit: str, rule: Rule, value: float) -> None:
    shown = f"[{section}] {key} = {value:.6g}{f' {unit}' if unit not in ('', '-') else ''}"
    if not math.isfinite(value):
        raise ValueError(f"{shown} must be finite")
    if rule == "positive" and value <= 0.0:
        raise ValueError(f"{shown} must be > 0")
    if rule == "non_negative" and value < 0.0:
        raise ValueError(f"{shown} must be >= 0")
    if rule == "fraction" and not 0.0 <= value < 1.0:
        raise ValueError(f"{shown} must lie in [0, 1)")
    if rule == "count" and (value < 1 or value != int(value)):
        raise ValueError(f"{shown} must be a whole number >= 1")


class _Section:
    """Shared behaviour of the typed sections: validation and key lookup from field metadata."""

    def __post_init__(self) -> None:
        for spec in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, spec.name)
            if value is None:
                continue
            meta = spec.metadata
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"[{meta['section']}] {meta['key']} = {value!r} must be a number")
            _check_rule(meta["section"], meta["key"], meta["unit"], meta["rule"], float(value))

    @classmethod
    def keys(cls) -> dict[str, tuple[str, str, str]]:
        """Map ``.tir`` key -> (field name, section, unit) for this section."""
        return {
            spec.metadata["key"]: (spec.name, spec.metadata["section"], spec.metadata["unit"])
            for spec in dataclasses.fields(cls)  # type: ignore[arg-type]
        }


@dataclass(frozen=True, kw_only=True)
class Dimensions(_Section):
    """``[DIMENSION]``: nominal geometry [m]."""

    unloaded_radius: float = _tir("DIMENSION", "UNLOADED_RADIUS", "m", "positive", required=True)
    width: float = _tir("DIMENSION", "WIDTH", "m", "positive", required=True)
    rim_radius: float = _tir("DIMENSION", "RIM_RADIUS", "m", "positive", required=True)
    rim_width: float | None = _tir("DIMENSION", "RIM_WIDTH", "m", "positive")
    aspect_ratio: float | None = _tir("DIMENSION", "ASPECT_RATIO", "-", "positive")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rim_radius >= self.unloaded_radius:
            raise ValueError(
                f"[DIMENSION] RIM_RADIUS = {self.rim_radius:.6g} m must be < "
                f"UNLOADED_RADIUS = {self.unloaded_radius:.6g} m"
            )


@dataclass(frozen=True, kw_only=True)
class OperatingConditions(_Section):
    """``[OPERATING_CONDITIONS]``: inflation pressure [Pa]."""

    inflation_pressure: float | None = _tir("OPERATING_CONDITIONS", "INFLPRES", "Pa", "positive")
    nominal_pressure: float | None = _tir("OPERATING_CONDITIONS", "NOMPRES", "Pa", "positive")


@dataclass(frozen=True, kw_only=True)
class Inertia(_Section):
    """``[INERTIA]``: tire and belt (ring) mass [kg] and inertias [kg m^2]."""

    mass: float | None = _tir("INERTIA", "MASS", "kg", "positive")
    ixx: float | None = _tir("INERTIA", "IXX", "kg m^2", "positive")
    iyy: float | None = _tir("INERTIA", "IYY", "kg m^2", "positive")
    belt_mass: float | None = _tir("INERTIA", "BELT_MASS", "kg", "positive")
    belt_ixx: float | None = _tir("INERTIA", "BELT_IXX", "kg m^2", "positive")
    belt_iyy: float | None = _tir("INERTIA", "BELT_IYY", "kg m^2", "positive")
    gravity: float | None = _tir("INERTIA", "GRAVITY", "m/s^2", "any")


@dataclass(frozen=True, kw_only=True)
class Vertical(_Section):
    """``[VERTICAL]``: load [N], vertical stiffness [N/m] and damping [N s/m], bottoming."""

    nominal_load: float | None = _tir("VERTICAL", "FNOMIN", "N", "positive")
    vertical_stiffness: float | None = _tir("VERTICAL", "VERTICAL_STIFFNESS", "N/m", "positive")
    vertical_damping: float | None = _tir("VERTICAL", "VERTICAL_DAMPING", "N s/m", "non_negative")
    q_fz2: float | None = _tir("VERTICAL", "Q_FZ2", "-", "any")
    q_fcx: float | None = _tir("VERTICAL", "Q_FCX", "-", "any")
    q_v2: float | None = _tir("VERTICAL", "Q_V2", "-", "any")
    pfz1: float | None = _tir("VERTICAL", "PFZ1", "-", "any")
    bottom_offset: float | None = _tir("VERTICAL", "BOTTOM_OFFST", "m", "non_negative")
    bottom_stiffness: float | None = _tir("VERTICAL", "BOTTOM_STIFF", "N/m", "non_negative")


@dataclass(frozen=True, kw_only=True)
class Structural(_Section):
    """``[STRUCTURAL]``: in-plane ring modes [Hz], damping ratios [-], overall stiffnesses."""

    longitudinal_stiffness: float | None = _tir(
        "STRUCTURAL", "LONGITUDINAL_STIFFNESS", "N/m", "positive"
    )
    freq_long: float | None = _tir("STRUCTURAL", "FREQ_LONG", "Hz", "positive")
    freq_windup: float | None = _tir("STRUCTURAL", "FREQ_WINDUP", "Hz", "positive")
    damp_long: float | None = _tir("STRUCTURAL", "DAMP_LONG", "-", "fraction")
    damp_windup: float | None = _tir("STRUCTURAL", "DAMP_WINDUP", "-", "fraction")
    damp_residual: float | None = _tir("STRUCTURAL", "DAMP_RESIDUAL", "s", "non_negative")
    damp_vlow: float | None = _tir("STRUCTURAL", "DAMP_VLOW", "s", "non_negative")
    q_bvx: float | None = _tir("STRUCTURAL", "Q_BVX", "-", "non_negative")
    q_bvt: float | None = _tir("STRUCTURAL", "Q_BVT", "-", "non_negative")


@dataclass(frozen=True, kw_only=True)
class ContactPatch(_Section):
    """``[CONTACT_PATCH]``: contact length/width coefficients and the enveloping cams [-]."""

    q_ra1: float | None = _tir("CONTACT_PATCH", "Q_RA1", "-", "any")
    q_ra2: float | None = _tir("CONTACT_PATCH", "Q_RA2", "-", "any")
    q_rb1: float | None = _tir("CONTACT_PATCH", "Q_RB1", "-", "any")
    q_rb2: float | None = _tir("CONTACT_PATCH", "Q_RB2", "-", "any")
    ellips_shift: float | None = _tir("CONTACT_PATCH", "ELLIPS_SHIFT", "-", "positive")
    ellips_length: float | None = _tir("CONTACT_PATCH", "ELLIPS_LENGTH", "-", "positive")
    ellips_height: float | None = _tir("CONTACT_PATCH", "ELLIPS_HEIGHT", "-", "positive")
    ellips_order: float | None = _tir("CONTACT_PATCH", "ELLIPS_ORDER", "-", "positive")
    ellips_max_step: float | None = _tir("CONTACT_PATCH", "ELLIPS_MAX_STEP", "m", "positive")
    ellips_nwidth: float | None = _tir("CONTACT_PATCH", "ELLIPS_NWIDTH", "-", "count")
    ellips_nlength: float | None = _tir("CONTACT_PATCH", "ELLIPS_NLENGTH", "-", "count")


_SECTION_TYPES: dict[str, type[_Section]] = {
    "dimensions": Dimensions,
    "operating": OperatingConditions,
    "inertia": Inertia,
    "vertical": Vertical,
    "structural": Structural,
    "contact_patch": ContactPatch,
}
_TIR_SECTION_OF: dict[str, str] = {
    "dimensions": "DIMENSION",
    "operating": "OPERATING_CONDITIONS",
    "inertia": "INERTIA",
    "vertical": "VERTICAL",
    "structural": "STRUCTURAL",
    "contact_patch": "CONTACT_PATCH",
}
# Sections held as plain coefficient tables (every value a number, no individual rule).
_COEFFICIENT_SECTIONS: dict[str, str] = {
    "longitudinal": "LONGITUDINAL_COEFFICIENTS",
    "scaling": "SCALING_COEFFICIENTS",
}


def _rebuild_properties(fields: Mapping[str, Any]) -> TireProperties:
    """Unpickle a :class:`TireProperties`."""
    return TireProperties(**fields)


def _frozen(mapping: Mapping[K, V]) -> Mapping[K, V]:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True, kw_only=True)
class TireProperties:
    """A validated parameter set of one tire, SI units, sections as in ``.tir`` files.

    Build it with :meth:`from_tir` (a property file) or :meth:`from_size` (geometry only, from a
    size designation). Typed sections that the source does not give are None.

    Attributes
    ----------
    name : str
        Short name (size designation or file stem).
    source : str
        Where the values came from (a path, or ``"size 205/55R16"``).
    dimensions : Dimensions
        Geometry [m].
    operating, inertia, vertical, structural, contact_patch : section or None
        Typed sections.
    longitudinal : Mapping[str, float]
        ``[LONGITUDINAL_COEFFICIENTS]`` (PCX1, PDX1, ..., PPX4) [-].
    scaling : Mapping[str, float]
        ``[SCALING_COEFFICIENTS]`` (LFZO, LCX, LMUX, ...) [-].
    other_sections : Mapping[str, Mapping[str, TirValue]]
        Every other ``.tir`` section, kept as read so that writing back loses nothing.
    shape : TirShape or None
        The ``[SHAPE]`` cross-section table, if the file has one.
    comments : Mapping[tuple[str, str], str]
        Trailing comments of the entries, by (section, key), kept for writing back.
    """

    name: str
    source: str
    dimensions: Dimensions
    operating: OperatingConditions | None = None
    inertia: Inertia | None = None
    vertical: Vertical | None = None
    structural: Structural | None = None
    contact_patch: ContactPatch | None = None
    longitudinal: Mapping[str, float] = field(default_factory=dict)
    scaling: Mapping[str, float] = field(default_factory=dict)
    other_sections: Mapping[str, Mapping[str, TirValue]] = field(default_factory=dict)
    shape: TirShape | None = None
    comments: Mapping[tuple[str, str], str] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        for attribute, tir_section in _COEFFICIENT_SECTIONS.items():
            table = dict(getattr(self, attribute))
            for key, value in table.items():
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise ValueError(f"[{tir_section}] {key} = {value!r} must be a number")
                _check_rule(tir_section, key, "-", "any", float(value))
            object.__setattr__(self, attribute, _frozen({k: float(v) for k, v in table.items()}))
        object.__setattr__(
            self,
            "other_sections",
            _frozen({name: _frozen(values) for name, values in self.other_sections.items()}),
        )
        object.__setattr__(self, "comments", _frozen(self.comments))

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        # the read-only mappings do not pickle: rebuild from plain dicts (worker processes)
        fields = {
            "name": self.name,
            "source": self.source,
            "dimensions": self.dimensions,
            "operating": self.operating,
            "inertia": self.inertia,
            "vertical": self.vertical,
            "structural": self.structural,
            "contact_patch": self.contact_patch,
            "longitudinal": dict(self.longitudinal),
            "scaling": dict(self.scaling),
            "other_sections": {name: dict(v) for name, v in self.other_sections.items()},
            "shape": self.shape,
            "comments": dict(self.comments),
        }
        return (_rebuild_properties, (fields,))

    def __hash__(self) -> int:
        return hash((self.name, self.source, tuple(self.items())))

    # ---------------------------------------------------------------- construction

    @classmethod
    def from_tir(cls, source: str | os.PathLike[str] | TirFile) -> TireProperties:
        """Build from a ``.tir`` file (a path or a parsed :class:`~tiremodels.io.tir.TirFile`).

        Raises
        ------
        TirFormatError
            If the file is malformed.
        ValueError
            If a value breaks its rule (names section, key, value and rule).
        """
        tir = source if isinstance(source, TirFile) else read_tir(source)
        sections = {name.upper(): dict(values) for name, values in tir.sections.items()}
        typed: dict[str, Any] = {}
        for attribute, section_type in _SECTION_TYPES.items():
            tir_section = _TIR_SECTION_OF[attribute]
            values = sections.pop(tir_section, None)
            if values is None:
                if attribute == "dimensions":
                    raise ValueError(f"{tir.source}: the [DIMENSION] section is missing")
                continue
            kwargs = {}
            for key, (field_name, _, _) in section_type.keys().items():
                if key in values:
                    kwargs[field_name] = values.pop(key)
            if attribute == "dimensions":
                missing = [
                    key
                    for key in ("UNLOADED_RADIUS", "WIDTH", "RIM_RADIUS")
                    if section_type.keys()[key][0] not in kwargs
                ]
                if missing:
                    raise ValueError(f"{tir.source}: [DIMENSION] lacks {', '.join(missing)}")
            typed[attribute] = section_type(**kwargs)
            if values:  # keys of a typed section that have no typed field are kept verbatim
                sections[tir_section] = values
        coefficient_tables: dict[str, Any] = {
            attribute: sections.pop(tir_section, {})
            for attribute, tir_section in _COEFFICIENT_SECTIONS.items()
        }
        stem = Path(tir.source).stem if tir.source not in ("", "<string>") else "tir"
        return cls(
            name=stem,
            source=tir.source,
            **typed,
            **coefficient_tables,
            other_sections=sections,
            shape=tir.shape,
            comments=dict(tir.comments),
        )

    @classmethod
    def from_size(cls, designation: str | TireSize) -> TireProperties:
        """Geometry-only properties from a size designation such as ``"205/55R16"``.

        Every section but ``dimensions`` is None: a model that needs stiffness or inertia raises
        :class:`MissingPropertyError` naming what is missing.
        """
        size = designation if isinstance(designation, TireSize) else parse_size(designation)
        return cls(
            name=size.designation,
            source=f"size {size.designation}",
            dimensions=Dimensions(
                unloaded_radius=size.unloaded_radius,
                width=size.width,
                rim_radius=size.rim_radius,
                aspect_ratio=size.aspect_ratio,
            ),
        )

    # ---------------------------------------------------------------- access by .tir key

    def _locate(self, key: str) -> tuple[str, str | None]:
        """Return (where, field) for a key: a typed section attribute or a coefficient table."""
        for attribute, section_type in _SECTION_TYPES.items():
            found = section_type.keys().get(key)
            if found is not None:
                return attribute, found[0]
        for attribute in _COEFFICIENT_SECTIONS:
            if key in getattr(self, attribute):
                return attribute, None
        raise MissingPropertyError(key, None, self.source)

    def value(self, key: str) -> float:
        """The value of a ``.tir`` key in SI units.

        Raises
        ------
        MissingPropertyError
            If the parameter set does not hold the key; the message names key, section, source.
        """
        key = key.upper()
        try:
            where, field_name = self._locate(key)
        except MissingPropertyError:
            return self._other_value(key)
        if field_name is None:
            table: Mapping[str, float] = getattr(self, where)
            return table[key]
        section = getattr(self, where)
        result = None if section is None else getattr(section, field_name)
        if result is None:
            raise MissingPropertyError(key, _TIR_SECTION_OF[where], self.source)
        return float(result)

    def _other_value(self, key: str) -> float:
        """A numeric key from the untyped sections ([UNITS] holds unit names, never values)."""
        for name, values in self.other_sections.items():
            if name != "UNITS" and key in values:
                raw = values[key]
                if isinstance(raw, str):
                    raise ValueError(f"[{name}] {key} = {raw!r} is text, not a number")
                return float(raw)
        raise MissingPropertyError(key, None, self.source)

    def get(self, key: str, default: float | None = None) -> float | None:
        """The value of a ``.tir`` key, or ``default`` when the parameter set does not hold it."""
        try:
            return self.value(key)
        except MissingPropertyError:
            return default

    def items(self) -> Iterator[tuple[str, float]]:
        """Every numeric value as (``.tir`` key, SI value), typed sections first."""
        for attribute, section_type in _SECTION_TYPES.items():
            section = getattr(self, attribute)
            if section is None:
                continue
            for key, (field_name, _, _) in section_type.keys().items():
                value = getattr(section, field_name)
                if value is not None:
                    yield key, float(value)
        for attribute in _COEFFICIENT_SECTIONS:
            yield from getattr(self, attribute).items()

    def replace(self, **values: float) -> TireProperties:
        """Return a copy with some ``.tir`` keys changed (re-validated); self is unchanged.

        Any key of a typed section may be set, including one the set does not hold yet (a missing
        typed section is created); coefficient-table keys (PKX1, LMUX, ...) must already exist.

        Raises
        ------
        MissingPropertyError
            If a key is not a known ``.tir`` key of these sections.
        ValueError
            If a new value breaks its rule.
        """
        changes: dict[str, dict[str, Any]] = {}
        for raw_key, value in values.items():
            key = raw_key.upper()
            where, field_name = self._locate(key)
            changes.setdefault(where, {})[field_name if field_name is not None else key] = value
        updated: dict[str, Any] = {}
        for where, fields in changes.items():
            if where in _COEFFICIENT_SECTIONS:
                updated[where] = {**getattr(self, where), **fields}
                continue
            section = getattr(self, where)
            if section is None:
                updated[where] = _SECTION_TYPES[where](**fields)
            else:
                updated[where] = dataclasses.replace(section, **fields)
        return dataclasses.replace(self, **updated)

    def require(self, *keys: str) -> dict[str, float]:
        """Return the values of several keys at once; raise naming every missing one."""
        missing = [key for key in keys if self.get(key) is None]
        if missing:
            raise MissingPropertyError(", ".join(missing), None, self.source)
        return {key: self.value(key) for key in keys}

    # ---------------------------------------------------------------- writing

    def to_tir(self) -> TirFile:
        """This parameter set as a :class:`~tiremodels.io.tir.TirFile` (SI units)."""
        sections: dict[str, dict[str, TirValue]] = {}
        header = self.other_sections.get("MDI_HEADER")
        sections["MDI_HEADER"] = (
            dict(header)
            if header is not None
            else {"FILE_TYPE": "tir", "FILE_VERSION": 3.0, "FILE_FORMAT": "ASCII"}
        )
        sections["UNITS"] = {
            "LENGTH": "meter",
            "FORCE": "newton",
            "ANGLE": "radians",
            "MASS": "kg",
            "TIME": "second",
        }
        for name, values in self.other_sections.items():
            if name not in ("MDI_HEADER", "UNITS"):
                sections[name] = dict(values)
        for attribute, section_type in _SECTION_TYPES.items():
            section = getattr(self, attribute)
            if section is None:
                continue
            target = sections.setdefault(_TIR_SECTION_OF[attribute], {})
            for key, (field_name, _, _) in section_type.keys().items():
                value = getattr(section, field_name)
                if value is not None:
                    target[key] = value
        for attribute, tir_section in _COEFFICIENT_SECTIONS.items():
            table = getattr(self, attribute)
            if table:
                sections.setdefault(tir_section, {}).update(table)
        units = {key: str(value) for key, value in sections["UNITS"].items()}
        return TirFile(
            sections=sections,
            units=units,
            comments=dict(self.comments),
            shape=self.shape,
            source=self.source,
        )

    def write_tir(self, path: str | os.PathLike[str]) -> None:
        """Write this parameter set to a ``.tir`` file in SI units (atomically)."""
        from tiremodels.io.tir import write_tir

        write_tir(self.to_tir(), path)
