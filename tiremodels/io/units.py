"""Unit conversion table for tire property files.

The one place in the project that knows how to turn a unit name found in a ``.tir`` ``[UNITS]``
section (or a command-line option) into a factor to SI units. Every factor satisfies::

    value_SI = value * factor

so a length of 313.5 mm becomes ``313.5 * 1e-3 = 0.3135`` m and a force of 4 kN becomes
``4 * 1000 = 4000`` N (multiply; do not divide).

Quantities and their SI units:

============  =========  ==========================================
quantity      SI unit    names accepted (case-insensitive)
============  =========  ==========================================
length        meter      meter, metre, m, mm, cm, km, inch, in, foot, ft, ...
force         newton     newton, n, kn, kilonewton, lbf, pound_force, kgf, ...
angle         radian     radian, radians, rad, degree, degrees, deg
mass          kilogram   kg, kilogram, gram, g, pound, lb, lbm, slug, ...
time          second     second, s, sec, millisecond, ms, minute, hour
pressure      pascal     pascal, pa, kpa, kilopascal, bar, mbar, psi, mpa, ...
============  =========  ==========================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

__all__ = [
    "QUANTITIES",
    "SI_UNIT_NAMES",
    "UNIT_FACTORS",
    "UnitError",
    "normalise_unit_name",
    "to_si_factor",
]

# Exact definitions (SI brochure / international yard and pound agreement of 1959).
_INCH_IN_METERS = 0.0254
_FOOT_IN_METERS = 0.3048
_POUND_IN_KILOGRAMS = 0.45359237
_STANDARD_GRAVITY = 9.80665  # m/s^2, defines the kilogram-force and pound-force
_POUND_FORCE_IN_NEWTONS = 4.4482216152605  # = 0.45359237 kg * 9.80665 m/s^2
_PSI_IN_PASCALS = _POUND_FORCE_IN_NEWTONS / _INCH_IN_METERS**2  # 1 lbf / in^2 = 6894.757293168 Pa
_SLUG_IN_KILOGRAMS = _POUND_FORCE_IN_NEWTONS / _FOOT_IN_METERS  # 1 lbf s^2 / ft

_LENGTH: dict[str, float] = {
    "meter": 1.0,
    "meters": 1.0,
    "metre": 1.0,
    "metres": 1.0,
    "m": 1.0,
    "millimeter": 1e-3,
    "millimeters": 1e-3,
    "millimetre": 1e-3,
    "millimetres": 1e-3,
    "mm": 1e-3,
    "centimeter": 1e-2,
    "centimeters": 1e-2,
    "centimetre": 1e-2,
    "centimetres": 1e-2,
    "cm": 1e-2,
    "kilometer": 1e3,
    "kilometre": 1e3,
    "km": 1e3,
    "inch": _INCH_IN_METERS,
    "inches": _INCH_IN_METERS,
    "in": _INCH_IN_METERS,
    "foot": _FOOT_IN_METERS,
    "feet": _FOOT_IN_METERS,
    "ft": _FOOT_IN_METERS,
}

_FORCE: dict[str, float] = {
    "newton": 1.0,
    "newtons": 1.0,
    "n": 1.0,
    "kilonewton": 1e3,
    "kilonewtons": 1e3,
    "kilo_newton": 1e3,
    "kn": 1e3,
    "lbf": _POUND_FORCE_IN_NEWTONS,
    "pound_force": _POUND_FORCE_IN_NEWTONS,
    "poundforce": _POUND_FORCE_IN_NEWTONS,
    "kgf": _STANDARD_GRAVITY,
    "kilogram_force": _STANDARD_GRAVITY,
}

_ANGLE: dict[str, float] = {
    "radian": 1.0,
    "radians": 1.0,
    "rad": 1.0,
    "degree": math.pi / 180.0,
    "degrees": math.pi / 180.0,
    "deg": math.pi / 180.0,
}

_MASS: dict[str, float] = {
    "kg": 1.0,
    "kilogram": 1.0,
    "kilograms": 1.0,
    "gram": 1e-3,
    "grams": 1e-3,
    "g": 1e-3,
    "tonne": 1e3,
    "megagram": 1e3,
    "pound": _POUND_IN_KILOGRAMS,
    "pounds": _POUND_IN_KILOGRAMS,
    "pound_mass": _POUND_IN_KILOGRAMS,
    "lb": _POUND_IN_KILOGRAMS,
    "lbs": _POUND_IN_KILOGRAMS,
    "lbm": _POUND_IN_KILOGRAMS,
    "slug": _SLUG_IN_KILOGRAMS,
}

_TIME: dict[str, float] = {
    "second": 1.0,
    "seconds": 1.0,
    "s": 1.0,
    "sec": 1.0,
    "millisecond": 1e-3,
    "milliseconds": 1e-3,
    "ms": 1e-3,
    "minute": 60.0,
    "min": 60.0,
    "hour": 3600.0,
    "h": 3600.0,
}

_PRESSURE: dict[str, float] = {
    "pascal": 1.0,
    "pascals": 1.0,
    "pa": 1.0,
    "n/m^2": 1.0,
    "n/m2": 1.0,
    "kilopascal": 1e3,
    "kilo_pascal": 1e3,
    "kpascal": 1e3,
    "kpa": 1e3,
    "megapascal": 1e6,
    "mpa": 1e6,
    "n/mm^2": 1e6,
    "n/mm2": 1e6,
    "bar": 1e5,
    "mbar": 1e2,
    "psi": _PSI_IN_PASCALS,
}

UNIT_FACTORS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "length": MappingProxyType(_LENGTH),
        "force": MappingProxyType(_FORCE),
        "angle": MappingProxyType(_ANGLE),
        "mass": MappingProxyType(_MASS),
        "time": MappingProxyType(_TIME),
        "pressure": MappingProxyType(_PRESSURE),
    }
)
"""Quantity -> lower-case unit name -> factor to SI (``value_SI = value * factor``)."""

QUANTITIES: tuple[str, ...] = tuple(UNIT_FACTORS)
"""The quantities a ``[UNITS]`` section may name, lower case."""

SI_UNIT_NAMES: Mapping[str, str] = MappingProxyType(
    {
        "length": "meter",
        "force": "newton",
        "angle": "radians",
        "mass": "kg",
        "time": "second",
        "pressure": "pascal",
    }
)
"""The unit names written to a ``[UNITS]`` section of a file in SI units."""


class UnitError(ValueError):
    """An unknown quantity or unit name.

    The message names the quantity and the unit and lists the names that are known.
    """


def normalise_unit_name(name: str) -> str:
    """Return a unit or quantity name in the form used as a key of `UNIT_FACTORS`.

    Parameters
    ----------
    name : str
        Name as written, e.g. ``"'Meter'"`` or ``' kN '``.

    Returns
    -------
    str
        The name lower case, with surrounding spaces and single or double quotes removed.
    """
    return name.strip().strip("'\"").strip().lower()


def to_si_factor(quantity: str, unit: str) -> float:
    """Return the factor that converts a value in `unit` to SI units.

    Parameters
    ----------
    quantity : str
        One of ``length, force, angle, mass, time, pressure`` (case-insensitive).
    unit : str
        Unit name, e.g. ``"mm"``, ``"'kN'"``, ``"Degrees"`` (case-insensitive; quotes and
        surrounding spaces are ignored).

    Returns
    -------
    float
        Factor such that ``value_SI = value * factor`` (e.g. 1000.0 for ``kN``, 0.0254 for
        ``inch``, pi/180 for ``degree``).

    Raises
    ------
    UnitError
        If the quantity or the unit is unknown; the message lists the known names.
    """
    quantity_key = normalise_unit_name(quantity)
    units = UNIT_FACTORS.get(quantity_key)
    if units is None:
        raise UnitError(
            f"unknown quantity {quantity!r} (unit {unit!r}); "
            f"known quantities: {', '.join(QUANTITIES)}"
        )
    unit_key = normalise_unit_name(unit)
    factor = units.get(unit_key)
    if factor is None:
        raise UnitError(
            f"unknown {quantity_key} unit {unit!r}; known {quantity_key} units: "
            f"{', '.join(sorted(units))}"
        )
    return factor
