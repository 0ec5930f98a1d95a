"""Read and write MF-Tyre / MF-Swift ``.tir`` tire property files (MF 5.2, 6.1, 6.2).

A ``.tir`` file is a sequence of ``[SECTION]`` headers, each followed by ``KEY = value`` entries
with an optional trailing ``$comment``; the ``[UNITS]`` section names the units in which the
dimensional entries are written. `parse_tir` and `read_tir` return a `TirFile` whose numeric values
are converted to SI units (meter, newton, radian, kilogram, second, pascal) with the factors of
`tiremodels.io.units`; `format_tir` and `write_tir` write such a file back with an SI ``[UNITS]``
section.

Which entries carry a dimension is listed in `KEY_DIMENSIONS` (key -> exponents over the six base
quantities). Keys that are not listed, notably the Magic Formula coefficients such as ``PKX1``, are
dimensionless by construction of the Magic Formula and are never converted. The syntax accepted is
described in ``docs/theory/tir_format.md``.
"""

from __future__ import annotations

import logging
import math
import os
import re
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TypeAlias

from tiremodels.io.units import QUANTITIES, SI_UNIT_NAMES, UnitError, to_si_factor

__all__ = [
    "KEY_DIMENSIONS",
    "UNCONVERTED_SECTIONS",
    "TirFile",
    "TirFormatError",
    "TirShape",
    "TirValue",
    "dimension_of",
    "format_tir",
    "parse_tir",
    "read_tir",
    "write_tir",
]

logger = logging.getLogger(__name__)

TirValue: TypeAlias = float | int | str
"""A value of a ``.tir`` entry: a number (int when written without '.' or exponent) or a string."""

STRING_SOURCE = "<string>"

# --------------------------------------------------------------------------------------------
# dimensions of the entries


def _exponents(**exponents: int) -> Mapping[str, int]:
    unknown = set(exponents) - set(QUANTITIES)
    if unknown:  # pragma: no cover - guards the table below
        raise ValueError(f"unknown quantities {sorted(unknown)}")
    return MappingProxyType(exponents)


_LENGTH = _exponents(length=1)
_FORCE = _exponents(force=1)
_ANGLE = _exponents(angle=1)
_MASS = _exponents(mass=1)
_TIME = _exponents(time=1)
_PRESSURE = _exponents(pressure=1)
_FREQUENCY = _exponents(time=-1)
_SPEED = _exponents(length=1, time=-1)
_ACCELERATION = _exponents(length=1, time=-2)
_STIFFNESS = _exponents(force=1, length=-1)
_DAMPING = _exponents(force=1, time=1, length=-1)
_ROTATIONAL_STIFFNESS = _exponents(force=1, length=1, angle=-1)
_MOMENT_OF_INERTIA = _exponents(mass=1, length=2)

KEY_DIMENSIONS: Mapping[str, Mapping[str, int]] = MappingProxyType(
    {
        # [MODEL]
        "LONGVL": _SPEED,  # reference speed
        "VXLOW": _SPEED,  # lower speed boundary of the slip calculation
        "ROAD_INCREMENT": _LENGTH,  # road sampling increment
        "HMAX_LOCAL": _TIME,  # local integration time step
        # [DIMENSION]
        "UNLOADED_RADIUS": _LENGTH,
        "WIDTH": _LENGTH,
        "RIM_RADIUS": _LENGTH,
        "RIM_WIDTH": _LENGTH,
        # [OPERATING_CONDITIONS]
        "INFLPRES": _PRESSURE,
        "NOMPRES": _PRESSURE,
        # [INERTIA] (MASS in [UNITS] is a unit name and is never converted)
        "MASS": _MASS,
        "IXX": _MOMENT_OF_INERTIA,
        "IYY": _MOMENT_OF_INERTIA,
        "BELT_MASS": _MASS,
        "BELT_IXX": _MOMENT_OF_INERTIA,
        "BELT_IYY": _MOMENT_OF_INERTIA,
        "GRAVITY": _ACCELERATION,
        # [VERTICAL]
        "FNOMIN": _FORCE,
        "VERTICAL_STIFFNESS": _STIFFNESS,
        "VERTICAL_DAMPING": _DAMPING,
        "MC_CONTOUR_A": _LENGTH,
        "MC_CONTOUR_B": _LENGTH,
        "BOTTOM_OFFST": _LENGTH,
        "BOTTOM_STIFF": _STIFFNESS,
        # [STRUCTURAL]
        "LONGITUDINAL_STIFFNESS": _STIFFNESS,
        "LATERAL_STIFFNESS": _STIFFNESS,
        "YAW_STIFFNESS": _ROTATIONAL_STIFFNESS,
        "FREQ_LONG": _FREQUENCY,
        "FREQ_LAT": _FREQUENCY,
        "FREQ_YAW": _FREQUENCY,
        "FREQ_WINDUP": _FREQUENCY,
        "DAMP_RESIDUAL": _TIME,  # damping proportional to stiffness: c = DAMP_RESIDUAL * k
        "DAMP_VLOW": _TIME,
        # [CONTACT_PATCH]
        "ELLIPS_MAX_STEP": _LENGTH,
        # [INFLATION_PRESSURE_RANGE]
        "PRESMIN": _PRESSURE,
        "PRESMAX": _PRESSURE,
        # [VERTICAL_FORCE_RANGE]
        "FZMIN": _FORCE,
        "FZMAX": _FORCE,
        # [SLIP_ANGLE_RANGE]
        "ALPMIN": _ANGLE,
        "ALPMAX": _ANGLE,
        # [INCLINATION_ANGLE_RANGE]
        "CAMMIN": _ANGLE,
        "CAMMAX": _ANGLE,
    }
)
"""Key -> exponents over ``length, force, angle, mass, time, pressure``.

A numeric entry's SI value is ``file value * prod(factor[q] ** exponent)``. Keys not listed are
dimensionless and are read unchanged. Entries of the sections in `UNCONVERTED_SECTIONS` are never
converted, whatever their key.
"""

UNCONVERTED_SECTIONS: frozenset[str] = frozenset({"UNITS", "MDI_HEADER", "SHAPE"})
"""Sections whose entries are never unit-converted (``[UNITS]`` holds unit names, ``MASS`` among
them; ``[MDI_HEADER]`` holds file metadata; ``[SHAPE]`` holds dimensionless ratios)."""

_DIMENSIONLESS: Mapping[str, int] = MappingProxyType({})


def dimension_of(section: str, key: str) -> Mapping[str, int]:
    """Return the dimension of the entry `key` of `section`.

    Parameters
    ----------
    section, key : str
        Section name (without brackets) and key, case-insensitive.

    Returns
    -------
    Mapping[str, int]
        Exponents over ``length, force, angle, mass, time, pressure``; empty when dimensionless
        (always empty for the sections in `UNCONVERTED_SECTIONS`).
    """
    if section.upper() in UNCONVERTED_SECTIONS:
        return _DIMENSIONLESS
    return KEY_DIMENSIONS.get(key.upper(), _DIMENSIONLESS)


# --------------------------------------------------------------------------------------------
# errors and data


class TirFormatError(ValueError):
    """A ``.tir`` text that cannot be read or a `TirFile` that cannot be written.

    Parameters
    ----------
    reason : str
        What is wrong, e.g. ``"duplicate key"``.
    path : str
        File the text came from; ``"<string>"`` when parsed from a string.
    line : int or None
        1-based line number, when the error belongs to a line.
    section, key : str or None
        Section (upper case, no brackets) and key concerned, when known.

    Notes
    -----
    ``str(error)`` is ``"{path}:{line}: [{section}] {key}: {reason}"`` with the parts that are
    None left out.
    """

    def __init__(
        self,
        reason: str,
        *,
        path: str = STRING_SOURCE,
        line: int | None = None,
        section: str | None = None,
        key: str | None = None,
    ) -> None:
        self.reason = reason
        self.path = path
        self.line = line
        self.section = section
        self.key = key
        super().__init__(self._message())

    def _message(self) -> str:
        location = self.path if self.line is None else f"{self.path}:{self.line}"
        parts = [location + ":"]
        if self.section is not None:
            parts.append(f"[{self.section}]")
        if self.key is not None:
            parts.append(f"{self.key}:")
        parts.append(self.reason)
        return " ".join(parts)

    def __str__(self) -> str:
        return self._message()

    def __reduce__(
        self,
    ) -> tuple[object, tuple[str], dict[str, object]]:
        # keep the keyword-only fields through pickling (e.g. errors raised in worker processes)
        return (self.__class__, (self.reason,), dict(self.__dict__))


@dataclass
class TirShape:
    """The ``[SHAPE]`` table of a ``.tir`` file: the tire cross-section contour.

    Attributes
    ----------
    header : tuple of str
        Column names as written in the ``{...}`` header line, e.g. ``("radial", "width")``.
    rows : tuple of tuple of float
        One tuple per table row, ``len(header)`` values each. The values are dimensionless ratios
        (radial position over unloaded radius, lateral position over half the width) and are
        never unit-converted.
    """

    header: tuple[str, ...]
    rows: tuple[tuple[float, ...], ...]


@dataclass
class TirFile:
    """The content of a ``.tir`` file, numbers in SI units.

    Attributes
    ----------
    sections : dict
        Section name (upper case, no brackets) -> key (upper case) -> value. Numeric values are in
        SI units (m, N, rad, kg, s, Pa and their products); strings are unquoted. A file with a
        ``[SHAPE]`` table has an empty ``sections["SHAPE"]`` that keeps the section's position;
        the table itself is in `shape`.
    units : dict
        The ``[UNITS]`` section as read, e.g. ``{"LENGTH": "mm", "FORCE": "kN"}``.
    comments : dict
        ``(section, key)`` -> trailing comment text of that entry (without the ``$``/``!``).
    shape : TirShape or None
        The ``[SHAPE]`` table, if the file has one.
    source : str
        Path the file was read from, or ``"<string>"``.
    """

    sections: dict[str, dict[str, TirValue]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    comments: dict[tuple[str, str], str] = field(default_factory=dict)
    shape: TirShape | None = None
    source: str = STRING_SOURCE

    def __getitem__(self, section: str) -> dict[str, TirValue]:
        """Return the entries of `section` (case-insensitive).

        Raises
        ------
        KeyError
            If the section is absent; the message lists the sections present.
        """
        name = section.upper()
        try:
            return self.sections[name]
        except KeyError:
            present = ", ".join(self.sections) or "none"
            raise KeyError(
                f"{self.source}: no section [{name}]; sections present: {present}"
            ) from None

    def get(self, section: str, key: str, default: TirValue | None = None) -> TirValue | None:
        """Return the value of `key` in `section` (both case-insensitive), or `default`.

        Numbers are in SI units.
        """
        entries = self.sections.get(section.upper())
        if entries is None:
            return default
        return entries.get(key.upper(), default)

    def value(self, section: str, key: str) -> float:
        """Return the numeric value of `key` in `section` in SI units.

        Parameters
        ----------
        section, key : str
            Section and key, case-insensitive.

        Returns
        -------
        float
            The value in SI units (e.g. ``UNLOADED_RADIUS`` in m, ``FNOMIN`` in N).

        Raises
        ------
        TirFormatError
            With ``reason="missing key"`` if the section or the key is absent, with
            ``reason="not a number"`` if the value is a string.
        """
        section_name, key_name = section.upper(), key.upper()
        entry = self.get(section_name, key_name)
        if entry is None:
            raise TirFormatError(
                "missing key", path=self.source, section=section_name, key=key_name
            )
        if isinstance(entry, str):
            raise TirFormatError(
                "not a number", path=self.source, section=section_name, key=key_name
            )
        return float(entry)

    @property
    def fittyp(self) -> int | None:
        """The Magic Formula fit type ``[MODEL] FITTYP`` (6/21: MF 5.2, 61: 6.1, 62: 6.2)."""
        entry = self.get("MODEL", "FITTYP")
        if entry is None:
            return None
        if isinstance(entry, int):
            return entry
        if isinstance(entry, float) and entry.is_integer():
            return int(entry)
        raise TirFormatError(
            f"FITTYP must be an integer, got {entry!r}",
            path=self.source,
            section="MODEL",
            key="FITTYP",
        )

    @property
    def mf_version(self) -> str | None:
        """The Magic Formula version, ``"5.2"``, ``"6.1"`` or ``"6.2"``; None if unknown."""
        fittyp = self.fittyp
        return None if fittyp is None else _MF_VERSION_OF_FITTYP.get(fittyp)


_MF_VERSION_OF_FITTYP: Mapping[int, str] = MappingProxyType(
    {6: "5.2", 21: "5.2", 61: "6.1", 62: "6.2"}
)

# --------------------------------------------------------------------------------------------
# parsing

_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_SECTION_HEADER = re.compile(r"\[\s*([A-Za-z_][A-Za-z0-9_]*)\s*\]\s*(?:[$!].*)?")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_INTEGER = re.compile(r"[+-]?[0-9]+")
_REAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eEdD][+-]?[0-9]+)?")
_COMMENT_MARKERS = "$!"
_NUMBER_START = "0123456789+-."
_QUOTES = "'\""


class _LineError(Exception):
    """A syntax error inside one line; turned into a TirFormatError with the location."""

    def __init__(self, reason: str, key: str | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.key = key


def _parse_number(text: str) -> int | float:
    """Parse a number written in a ``.tir`` file (``62``, ``2.5E-4``, ``-.5``, ``1.0D-3``)."""
    if _INTEGER.fullmatch(text):
        try:
            return int(text)
        except ValueError:  # more digits than Python converts
            raise _LineError(f"number out of range: {text[:40]!r}") from None
    if _REAL.fullmatch(text):
        number = float(text.replace("D", "e").replace("d", "e"))
        if not math.isfinite(number):
            raise _LineError(f"number out of range: {text[:40]!r}")
        return number
    raise _LineError(f"malformed number {text!r}")


def _split_comment(text: str) -> tuple[str, str | None]:
    """Split unquoted text at the first ``$`` or ``!`` into (body, comment or None)."""
    positions = [pos for pos in (text.find(marker) for marker in _COMMENT_MARKERS) if pos >= 0]
    if not positions:
        return text.strip(), None
    cut = min(positions)
    return text[:cut].strip(), text[cut + 1 :].strip()


def _parse_value(text: str) -> tuple[TirValue, str | None]:
    """Parse the right-hand side of ``KEY = value $comment`` into (value, comment or None)."""
    text = text.strip()
    if text and text[0] in _QUOTES:
        quote = text[0]
        end = text.find(quote, 1)
        if end < 0:
            raise _LineError(f"unterminated {quote} quoted string")
        string_value = text[1:end]
        tail = text[end + 1 :].strip()
        if tail and tail[0] not in _COMMENT_MARKERS:
            raise _LineError(f"unexpected text after the quoted string: {tail[:40]!r}")
        return string_value, (tail[1:].strip() if tail else None)
    body, comment = _split_comment(text)
    if not body:
        raise _LineError("missing value after '='")
    if body[0] in _NUMBER_START:
        return _parse_number(body), comment
    return body, comment


@dataclass
class _RawFile:
    """What the line parser collects before unit conversion."""

    sections: dict[str, dict[str, TirValue]] = field(default_factory=dict)
    comments: dict[tuple[str, str], str] = field(default_factory=dict)
    line_of: dict[tuple[str, str], int] = field(default_factory=dict)
    shape_header: tuple[str, ...] | None = None
    shape_rows: list[tuple[float, ...]] = field(default_factory=list)


def _parse_shape_line(text: str, raw: _RawFile) -> None:
    """Parse one line of a ``[SHAPE]`` section: the ``{...}`` header or a row of numbers."""
    body, _ = _split_comment(text)
    if not body:
        return
    if raw.shape_header is None:
        if not (body.startswith("{") and body.endswith("}")):
            raise _LineError("expected a '{column column}' header line first in [SHAPE]")
        names = tuple(body[1:-1].split())
        if not names:
            raise _LineError("empty '{}' header in [SHAPE]")
        if any(char in name for name in names for char in "{}"):
            raise _LineError(f"malformed [SHAPE] header {body!r}")
        raw.shape_header = names
        return
    if body.startswith("{"):
        raise _LineError("second '{...}' header in [SHAPE]")
    row: list[float] = []
    for token in body.split():
        number = _parse_number(token)
        try:
            row.append(float(number))
        except OverflowError:
            raise _LineError(f"number out of range: {token[:40]!r}") from None
    if len(row) != len(raw.shape_header):
        raise _LineError(
            f"[SHAPE] row has {len(row)} values, the header {raw.shape_header} names "
            f"{len(raw.shape_header)}"
        )
    raw.shape_rows.append(tuple(row))


def _parse_entry(text: str, section: str, line_number: int, raw: _RawFile) -> None:
    """Parse one ``KEY = value $comment`` line into `raw`."""
    key_text, equals, value_text = text.partition("=")
    key = key_text.strip()
    if not equals:
        raise _LineError(f"expected 'KEY = value', got {text[:60]!r}")
    if not key:
        raise _LineError("empty key before '='")
    if not _KEY.fullmatch(key):
        problem = "key contains spaces" if any(c.isspace() for c in key) else "invalid key"
        raise _LineError(f"{problem}: {key[:60]!r}", key=key[:60])
    key = key.upper()
    value, comment = _parse_value_for(key, value_text)
    entries = raw.sections[section]
    if key in entries:
        first = raw.line_of[(section, key)]
        raise _LineError(f"duplicate key (first defined on line {first})", key=key)
    entries[key] = value
    raw.line_of[(section, key)] = line_number
    if comment:
        raw.comments[(section, key)] = comment


def _parse_value_for(key: str, value_text: str) -> tuple[TirValue, str | None]:
    try:
        return _parse_value(value_text)
    except _LineError as error:
        error.key = key
        raise


def _parse_lines(text: str, source: str) -> _RawFile:
    raw = _RawFile()
    section: str | None = None
    for line_number, line in enumerate(_LINE_BREAK.split(text.removeprefix("\ufeff")), start=1):
        stripped = line.strip()
        try:
            if not stripped or stripped[0] in _COMMENT_MARKERS:
                continue
            if stripped.startswith("["):
                match = _SECTION_HEADER.fullmatch(stripped)
                if match is None:
                    raise _LineError(f"malformed section header {stripped[:60]!r}")
                name = match.group(1).upper()
                if name in raw.sections:
                    raise _LineError(f"duplicate section [{name}]")
                raw.sections[name] = {}
                section = name
                continue
            if section is None:
                raise _LineError("entry before the first [SECTION] header")
            if section == "SHAPE":
                _parse_shape_line(stripped, raw)
            else:
                _parse_entry(stripped, section, line_number, raw)
        except _LineError as error:
            raise TirFormatError(
                error.reason, path=source, line=line_number, section=section, key=error.key
            ) from None
    return raw


def _unit_factors(raw: _RawFile, source: str) -> tuple[dict[str, str], dict[str, float]]:
    """Read ``[UNITS]``: return (units as read, quantity -> factor to SI)."""
    units: dict[str, str] = {}
    factors = dict.fromkeys(QUANTITIES, 1.0)
    for key, unit in raw.sections.get("UNITS", {}).items():
        line = raw.line_of.get(("UNITS", key))
        if not isinstance(unit, str):
            raise TirFormatError(
                f"a unit must be a name, got {unit!r}",
                path=source,
                line=line,
                section="UNITS",
                key=key,
            )
        units[key] = unit
        quantity = key.lower()
        if quantity not in factors:
            logger.warning(
                "%s: [UNITS] %s = %r is not a known quantity, ignored", source, key, unit
            )
            continue
        try:
            factors[quantity] = to_si_factor(quantity, unit)
        except UnitError as error:
            raise TirFormatError(
                str(error), path=source, line=line, section="UNITS", key=key
            ) from None
    if "PRESSURE" not in units:
        # no PRESSURE entry: pressures are in the file's force per length squared
        factors["pressure"] = factors["force"] / factors["length"] ** 2
    return units, factors


def _convert_to_si(raw: _RawFile, factors: Mapping[str, float], source: str) -> None:
    """Multiply every dimensional numeric entry of `raw` by its factor to SI, in place."""
    for section, entries in raw.sections.items():
        for key, value in entries.items():
            dimension = dimension_of(section, key)
            if isinstance(value, str) or not dimension:
                continue
            factor = math.prod(factors[q] ** exponent for q, exponent in dimension.items())
            if factor == 1.0:
                continue
            try:
                converted = float(value) * factor
            except OverflowError:
                converted = math.inf
            if not math.isfinite(converted):
                raise TirFormatError(
                    f"value {value!r} is out of range in SI units",
                    path=source,
                    line=raw.line_of.get((section, key)),
                    section=section,
                    key=key,
                )
            entries[key] = converted


def parse_tir(text: str, source: str = STRING_SOURCE) -> TirFile:
    """Parse the text of a ``.tir`` file and convert its numbers to SI units.

    Parameters
    ----------
    text : str
        The file content; lines may end in LF, CRLF or CR.
    source : str
        Name used in error messages and stored as `TirFile.source`.

    Returns
    -------
    TirFile
        Sections in file order; dimensional values (see `KEY_DIMENSIONS`) in SI units.

    Raises
    ------
    TirFormatError
        On any syntax error (malformed line or section header, duplicate key or section, entry
        before the first section, unterminated quote, malformed number, bad ``[SHAPE]`` row) or an
        unknown unit in ``[UNITS]``; the error names the source, line, section and key.
    """
    raw = _parse_lines(text, source)
    units, factors = _unit_factors(raw, source)
    _convert_to_si(raw, factors, source)
    shape = None
    if raw.shape_header is not None:
        shape = TirShape(header=raw.shape_header, rows=tuple(raw.shape_rows))
    logger.debug("%s: parsed %d sections", source, len(raw.sections))
    return TirFile(
        sections=raw.sections, units=units, comments=raw.comments, shape=shape, source=source
    )


def _decode(data: bytes) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_tir(path: str | os.PathLike[str]) -> TirFile:
    """Read a ``.tir`` file and convert its numbers to SI units.

    Parameters
    ----------
    path : str or os.PathLike
        File to read. UTF-8 (with or without a byte-order mark) or, failing that, latin-1; LF,
        CRLF or CR line ends.

    Returns
    -------
    TirFile
        See `parse_tir`; `TirFile.source` is ``str(path)``.

    Raises
    ------
    TirFormatError
        If the content is malformed (see `parse_tir`).
    OSError
        If the file cannot be read.
    """
    source = os.fspath(path)
    return parse_tir(_decode(Path(source).read_bytes()), source=source)


# --------------------------------------------------------------------------------------------
# writing

_KEY_WIDTH = 25
_VALUE_WIDTH = 18


def _format_value(value: TirValue, section: str, key: str) -> str:
    if isinstance(value, bool):
        raise TirFormatError("a value cannot be a bool", section=section, key=key)
    if isinstance(value, int):
        try:
            return str(value)
        except ValueError:  # more digits than Python converts
            raise TirFormatError("integer too large to write", section=section, key=key) from None
    if isinstance(value, float):
        if not math.isfinite(value):
            raise TirFormatError(
                f"cannot write the non-finite number {value!r}", section=section, key=key
            )
        return repr(value)
    if isinstance(value, str):
        if "\n" in value or "\r" in value:
            raise TirFormatError(
                "a string value cannot hold a line break", section=section, key=key
            )
        if "'" not in value:
            return f"'{value}'"
        if '"' not in value:
            return f'"{value}"'
        raise TirFormatError(
            "a string value cannot hold both ' and \" quotes", section=section, key=key
        )
    raise TirFormatError(  # pragma: no cover - guarded by the type
        f"unsupported value type {type(value).__name__}", section=section, key=key
    )


def _format_entry(key: str, value_text: str, comment: str | None) -> str:
    line = f"{key:<{_KEY_WIDTH}}= {value_text}"
    if comment:
        one_line_comment = comment.replace("\r", " ").replace("\n", " ")
        line = f"{line:<{_KEY_WIDTH + 2 + _VALUE_WIDTH}} ${one_line_comment}"
    return line.rstrip()


def _check_name(name: str, what: str, section: str | None = None) -> None:
    if not _KEY.fullmatch(name):
        raise TirFormatError(
            f"cannot write the {what} name {name!r}",
            section=section,
            key=name if section is not None else None,
        )


def _si_units_section(tir: TirFile) -> list[str]:
    written = {key.upper(): value for key, value in tir.sections.get("UNITS", {}).items()}
    lines = ["[UNITS]"]
    for quantity in QUANTITIES:
        key = quantity.upper()
        lines.append(
            _format_entry(key, f"'{SI_UNIT_NAMES[quantity]}'", tir.comments.get(("UNITS", key)))
        )
        written.pop(key, None)
    for key, value in written.items():  # unknown quantities are kept as they were
        _check_name(key, "key", "UNITS")
        lines.append(
            _format_entry(key, _format_value(value, "UNITS", key), tir.comments.get(("UNITS", key)))
        )
    return lines


def _shape_section(shape: TirShape | None) -> list[str]:
    lines = ["[SHAPE]"]
    if shape is None:
        return lines
    if not shape.header or any(
        not name or any(c.isspace() or c in "{}$!" for c in name) for name in shape.header
    ):
        raise TirFormatError(f"cannot write the [SHAPE] header {shape.header!r}", section="SHAPE")
    lines.append("{" + " ".join(shape.header) + "}")
    for row in shape.rows:
        if len(row) != len(shape.header):
            raise TirFormatError(
                f"[SHAPE] row {row!r} does not have {len(shape.header)} values", section="SHAPE"
            )
        lines.append(" " + "  ".join(_format_value(float(v), "SHAPE", "row") for v in row))
    return lines


def format_tir(tir: TirFile) -> str:
    """Return the text of a ``.tir`` file holding `tir`, in SI units.

    The ``[UNITS]`` section is written as meter, newton, radians, kg, second, pascal (after
    ``[MDI_HEADER]`` when that section is first, else first); the other sections follow in the
    order of `TirFile.sections`, entries in their order, with their trailing comments. Floats are
    written with ``repr`` so that `parse_tir` reads back the identical numbers; strings are
    quoted. A `TirFile.shape` is written as the ``[SHAPE]`` section.

    Parameters
    ----------
    tir : TirFile
        Values in SI units.

    Returns
    -------
    str
        The file text, LF line ends, ending in a newline.

    Raises
    ------
    TirFormatError
        If a value cannot be written so that it reads back the same (non-finite number, string
        with a line break or with both quote characters, invalid section or key name).
    """
    order = [name for name in tir.sections if name != "UNITS"]
    if tir.shape is not None and "SHAPE" not in order:
        order.append("SHAPE")
    units_at = 1 if order[:1] == ["MDI_HEADER"] else 0
    order.insert(units_at, "UNITS")
    lines: list[str] = []
    for name in order:
        if lines:
            lines.append("$" + f" {name.lower()} ".center(70, "-"))
        if name == "UNITS":
            lines.extend(_si_units_section(tir))
            continue
        _check_name(name, "section")
        if name == "SHAPE":
            if tir.sections.get("SHAPE"):
                raise TirFormatError("[SHAPE] holds a table, not entries", section="SHAPE")
            lines.extend(_shape_section(tir.shape))
            continue
        lines.append(f"[{name}]")
        for key, value in tir.sections[name].items():
            _check_name(key, "key", name)
            lines.append(
                _format_entry(key, _format_value(value, name, key), tir.comments.get((name, key)))
            )
    return "\n".join(lines) + "\n"


def write_tir(tir: TirFile, path: str | os.PathLike[str]) -> None:
    """Write `tir` to `path` as a ``.tir`` file in SI units, atomically.

    The text (see `format_tir`) is written to a temporary file in the same folder, flushed to disk
    and moved over `path` with `os.replace`, so `path` holds either its old content or the
    complete new file, never a partial one.

    Parameters
    ----------
    tir : TirFile
        Values in SI units.
    path : str or os.PathLike
        Destination file; its folder must exist.

    Raises
    ------
    TirFormatError
        If `tir` cannot be written (see `format_tir`); nothing is written then.
    OSError
        If the file cannot be written; the temporary file is removed.
    """
    data = format_tir(tir).encode("utf-8")
    target = Path(os.fspath(path))
    temporary = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
    descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    logger.debug("wrote %s (%d bytes)", target, len(data))
