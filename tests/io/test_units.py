"""Tests of the unit conversion table `tiremodels.io.units`."""

from __future__ import annotations

import math

import pytest

from tiremodels.io.units import (
    QUANTITIES,
    SI_UNIT_NAMES,
    UNIT_FACTORS,
    UnitError,
    to_si_factor,
)

# Expected factors written independently of the module, from the definitions:
# 1 in = 2.54 cm, 1 ft = 12 in, 1 lb = 0.45359237 kg, 1 lbf = 1 lb * 9.80665 m/s^2,
# 1 psi = 1 lbf / in^2, 1 slug = 1 lbf s^2 / ft, 1 kgf = 1 kg * 9.80665 m/s^2.
_G0 = 9.80665
_LB = 0.45359237
_LBF = _LB * _G0
_IN = 2.54 / 100
_FT = 12 * _IN
_DEG = math.pi / 180

EXPECTED_FACTORS: dict[str, dict[str, float]] = {
    "length": {
        **dict.fromkeys(["meter", "meters", "metre", "metres", "m"], 1.0),
        **dict.fromkeys(["millimeter", "millimeters", "millimetre", "millimetres", "mm"], 0.001),
        **dict.fromkeys(["centimeter", "centimeters", "centimetre", "centimetres", "cm"], 0.01),
        **dict.fromkeys(["kilometer", "kilometre", "km"], 1000.0),
        **dict.fromkeys(["inch", "inches", "in"], _IN),
        **dict.fromkeys(["foot", "feet", "ft"], _FT),
    },
    "force": {
        **dict.fromkeys(["newton", "newtons", "n"], 1.0),
        **dict.fromkeys(["kilonewton", "kilonewtons", "kilo_newton", "kn"], 1000.0),
        **dict.fromkeys(["lbf", "pound_force", "poundforce"], _LBF),
        **dict.fromkeys(["kgf", "kilogram_force"], _G0),
    },
    "angle": {
        **dict.fromkeys(["radian", "radians", "rad"], 1.0),
        **dict.fromkeys(["degree", "degrees", "deg"], _DEG),
    },
    "mass": {
        **dict.fromkeys(["kg", "kilogram", "kilograms"], 1.0),
        **dict.fromkeys(["gram", "grams", "g"], 0.001),
        **dict.fromkeys(["tonne", "megagram"], 1000.0),
        **dict.fromkeys(["pound", "pounds", "pound_mass", "lb", "lbs", "lbm"], _LB),
        "slug": _LBF / _FT,
    },
    "time": {
        **dict.fromkeys(["second", "seconds", "s", "sec"], 1.0),
        **dict.fromkeys(["millisecond", "milliseconds", "ms"], 0.001),
        **dict.fromkeys(["minute", "min"], 60.0),
        **dict.fromkeys(["hour", "h"], 3600.0),
    },
    "pressure": {
        **dict.fromkeys(["pascal", "pascals", "pa", "n/m^2", "n/m2"], 1.0),
        **dict.fromkeys(["kilopascal", "kilo_pascal", "kpascal", "kpa"], 1000.0),
        **dict.fromkeys(["megapascal", "mpa", "n/mm^2", "n/mm2"], 1e6),
        "bar": 100000.0,
        "mbar": 100.0,
        "psi": _LBF / _IN**2,
    },
}

ALL_ENTRIES = [
    (quantity, unit, factor)
    for quantity, units in EXPECTED_FACTORS.items()
    for unit, factor in units.items()
]


@pytest.mark.parametrize(("quantity", "unit", "expected"), ALL_ENTRIES)
def test_every_table_entry_matches_its_independent_definition(
    quantity: str, unit: str, expected: float
) -> None:
    assert UNIT_FACTORS[quantity][unit] == pytest.approx(expected, rel=1e-13)
    assert to_si_factor(quantity, unit) == pytest.approx(expected, rel=1e-13)


def test_table_has_exactly_the_entries_that_are_tested() -> None:
    assert set(UNIT_FACTORS) == set(EXPECTED_FACTORS)
    for quantity, units in UNIT_FACTORS.items():
        assert set(units) == set(EXPECTED_FACTORS[quantity]), quantity


def test_quantities_are_the_six_base_quantities_of_tir_files() -> None:
    assert set(QUANTITIES) == {"length", "force", "angle", "mass", "time", "pressure"}


def test_kn_force_unit_multiplies_by_1000() -> None:
    # a well-known C++ reader divides by 1000 here; 4 kN is 4000 N
    assert 4.0 * to_si_factor("force", "kN") == 4000.0


def test_published_factors_from_the_brief() -> None:
    assert to_si_factor("length", "inch") == 0.0254
    assert to_si_factor("length", "foot") == 0.3048
    assert to_si_factor("force", "lbf") == pytest.approx(4.4482216152605, rel=1e-15)
    assert to_si_factor("mass", "pound") == 0.45359237
    assert to_si_factor("pressure", "psi") == pytest.approx(6894.757293168, rel=1e-12)
    assert to_si_factor("pressure", "bar") == 1e5
    assert to_si_factor("pressure", "kPa") == 1e3
    assert to_si_factor("angle", "degree") == pytest.approx(math.pi / 180, rel=1e-15)
    assert to_si_factor("time", "ms") == 1e-3
    assert to_si_factor("mass", "gram") == 1e-3


@pytest.mark.parametrize("written", ["'meter'", '"METER"', "  Meter ", "' mm '", "MM"])
def test_unit_names_are_case_insensitive_and_quotes_and_spaces_are_ignored(written: str) -> None:
    expected = 1.0 if "meter" in written.lower() else 0.001
    assert to_si_factor("LENGTH", written) == expected


def test_si_unit_names_convert_with_factor_one() -> None:
    for quantity, unit in SI_UNIT_NAMES.items():
        assert to_si_factor(quantity, unit) == 1.0


def test_unknown_unit_raises_unit_error_naming_quantity_unit_and_known_units() -> None:
    with pytest.raises(UnitError) as caught:
        to_si_factor("length", "furlong")
    message = str(caught.value)
    assert "length" in message
    assert "furlong" in message
    assert "meter" in message and "inch" in message


def test_unknown_quantity_raises_unit_error_listing_known_quantities() -> None:
    with pytest.raises(UnitError) as caught:
        to_si_factor("temperature", "kelvin")
    message = str(caught.value)
    assert "temperature" in message and "kelvin" in message
    for quantity in QUANTITIES:
        assert quantity in message


def test_unit_error_is_a_value_error() -> None:
    assert issubclass(UnitError, ValueError)


def test_unit_table_is_read_only() -> None:
    with pytest.raises(TypeError):
        UNIT_FACTORS["length"]["mile"] = 1609.344  # type: ignore[index]
