"""TireProperties: typed, validated, SI, addressed by .tir key."""

from __future__ import annotations

from pathlib import Path

import pytest

from tiremodels.data import available_tires, tire_file
from tiremodels.io.tir import parse_tir, read_tir
from tiremodels.properties import MissingPropertyError, TireProperties

from .conftest import needs_shared_data

# REFERENCE.md section 1: values of TNO_car205_60R15.tir
TNO_VALUES = {
    "UNLOADED_RADIUS": 0.3135, "WIDTH": 0.205, "RIM_RADIUS": 0.1905, "INFLPRES": 220000,
    "NOMPRES": 220000, "FNOMIN": 4000, "VERTICAL_STIFFNESS": 209651.5, "BELT_MASS": 7.698,
    "BELT_IXX": 0.3519, "BELT_IYY": 0.4889, "FREQ_LONG": 76.63, "FREQ_WINDUP": 67.73,
    "DAMP_LONG": 0.04881, "DAMP_WINDUP": 0.05157, "DAMP_RESIDUAL": 0.0020, "DAMP_VLOW": 0.0010,
    "Q_BVX": 0, "Q_BVT": 0, "LONGITUDINAL_STIFFNESS": 381913.4, "Q_RA1": 0.6715,
    "Q_RA2": 0.7308, "Q_RB1": 1.0588, "Q_RB2": -1.1863, "ELLIPS_SHIFT": 0.8328,
    "ELLIPS_LENGTH": 1.4634, "ELLIPS_HEIGHT": 0.9551, "ELLIPS_ORDER": 1.5257,
    "ELLIPS_MAX_STEP": 0.025, "ELLIPS_NWIDTH": 10, "ELLIPS_NLENGTH": 10, "PKX1": 21.69,
}  # fmt: skip


@needs_shared_data
def test_tno_file_gives_the_published_values(tno_tir: Path) -> None:
    tire = TireProperties.from_tir(tno_tir)
    for key, expected in TNO_VALUES.items():
        assert tire.value(key) == pytest.approx(expected, abs=1e-12), key
    assert tire.inertia is not None and tire.inertia.mass == pytest.approx(9.3)
    assert tire.structural is not None and tire.structural.freq_long == pytest.approx(76.63)


@needs_shared_data
def test_tno_file_round_trips_through_properties(tno_tir: Path, tmp_path: Path) -> None:
    tire = TireProperties.from_tir(tno_tir)
    out = tmp_path / "copy.tir"
    tire.write_tir(out)
    again = TireProperties.from_tir(out)
    assert dict(again.items()) == dict(tire.items())
    # sections without a typed view are kept verbatim
    assert again.other_sections["LATERAL_COEFFICIENTS"]["PKY1"] == pytest.approx(-15.314)
    assert read_tir(out)["ALIGNING_COEFFICIENTS"]["QBZ1"] == pytest.approx(11.692)


@pytest.mark.parametrize("designation", ["205/55R16", "265/45R21", "205/60R15"])
def test_bundled_tire_files_load_and_match_their_size(designation: str) -> None:
    tire = TireProperties.from_tir(tire_file(designation))
    from tiremodels.size import parse_size

    size = parse_size(designation)
    assert tire.dimensions.unloaded_radius == pytest.approx(size.unloaded_radius)
    assert tire.dimensions.rim_radius == pytest.approx(size.rim_radius)
    for key in ("VERTICAL_STIFFNESS", "BELT_MASS", "BELT_IYY", "FREQ_LONG", "FREQ_WINDUP",
                "Q_RA1", "Q_RA2", "ELLIPS_SHIFT", "PKX1", "FNOMIN", "INFLPRES"):  # fmt: skip
        assert tire.value(key) > 0, key


def test_every_bundled_value_says_where_it_comes_from() -> None:
    for path in available_tires().values():
        tir = read_tir(path)
        for section, values in tir.sections.items():
            if section in ("MDI_HEADER", "UNITS"):
                continue
            for key in values:
                assert tir.comments.get((section, key)), f"{path.name}: [{section}] {key}"


@needs_shared_data
def test_bundled_205_60r15_equals_the_published_file(tno_tir: Path) -> None:
    published = read_tir(tno_tir)
    ours = read_tir(tire_file("205/60R15"))
    for section, values in ours.sections.items():
        if section in ("MDI_HEADER", "UNITS"):
            continue
        for key, value in values.items():
            assert value == pytest.approx(published[section][key]), f"[{section}] {key}"


@needs_shared_data
def test_bundled_files_are_what_the_derivation_script_writes() -> None:
    import subprocess
    import sys

    from .conftest import REPO_ROOT

    done = subprocess.run(
        [sys.executable, str(REPO_ROOT / "tools" / "derive_tire_files.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr


def test_from_size_gives_geometry_only_and_names_what_is_missing() -> None:
    tire = TireProperties.from_size("205/55R16")
    assert tire.dimensions.width == pytest.approx(0.205)
    assert tire.structural is None
    with pytest.raises(MissingPropertyError, match=r"\[STRUCTURAL\] FREQ_LONG .* size 205/55R16"):
        tire.value("FREQ_LONG")
    assert tire.get("FREQ_LONG") is None


def test_replace_returns_a_new_validated_set() -> None:
    tire = TireProperties.from_tir(tire_file("205/55R16"))
    stiffer = tire.replace(VERTICAL_STIFFNESS=2.5e5, freq_long=80.0)
    assert stiffer.value("VERTICAL_STIFFNESS") == 2.5e5
    assert stiffer.value("FREQ_LONG") == 80.0
    assert tire.value("VERTICAL_STIFFNESS") != 2.5e5
    assert stiffer.replace(PKX1=20.0).value("PKX1") == 20.0


def test_replace_creates_a_missing_section() -> None:
    tire = TireProperties.from_size("205/55R16").replace(BELT_MASS=7.0)
    assert tire.value("BELT_MASS") == 7.0


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("BELT_MASS", -1.0, r"\[INERTIA\] BELT_MASS = -1 kg must be > 0"),
        ("UNLOADED_RADIUS", 0.0, r"\[DIMENSION\] UNLOADED_RADIUS = 0 m must be > 0"),
        ("RIM_RADIUS", 0.5, r"RIM_RADIUS = 0.5 m must be < UNLOADED_RADIUS"),
        ("DAMP_LONG", 1.5, r"\[STRUCTURAL\] DAMP_LONG = 1.5 must lie in \[0, 1\)"),
        ("ELLIPS_NWIDTH", 2.5, r"ELLIPS_NWIDTH = 2.5 must be a whole number"),
        ("FREQ_LONG", float("inf"), r"FREQ_LONG = inf Hz must be finite"),
    ],
)
def test_invalid_values_name_section_key_value_and_rule(
    key: str, value: float, message: str
) -> None:
    tire = TireProperties.from_tir(tire_file("205/55R16"))
    with pytest.raises(ValueError, match=message):
        tire.replace(**{key: value})


def test_unknown_key_is_refused() -> None:
    tire = TireProperties.from_tir(tire_file("205/55R16"))
    with pytest.raises(MissingPropertyError, match="NOT_A_KEY"):
        tire.replace(NOT_A_KEY=1.0)


def test_a_file_with_a_negative_mass_is_refused_with_its_key() -> None:
    text = (
        tire_file("205/55R16")
        .read_text()
        .replace("BELT_MASS                = 7.75816", "BELT_MASS                = -7.75816")
    )
    with pytest.raises(ValueError, match=r"\[INERTIA\] BELT_MASS = -7.75816 kg must be > 0"):
        TireProperties.from_tir(parse_tir(text, source="negative.tir"))


def test_a_file_without_dimensions_is_refused() -> None:
    with pytest.raises(ValueError, match=r"\[DIMENSION\] section is missing"):
        TireProperties.from_tir(parse_tir("[UNITS]\nLENGTH = 'meter'\n[VERTICAL]\nFNOMIN = 1\n"))


def test_require_names_every_missing_key() -> None:
    tire = TireProperties.from_size("205/55R16")
    with pytest.raises(MissingPropertyError, match="FREQ_LONG, BELT_MASS"):
        tire.require("WIDTH", "FREQ_LONG", "BELT_MASS")


def test_properties_are_hashable_and_compare_by_value() -> None:
    a = TireProperties.from_tir(tire_file("205/55R16"))
    b = TireProperties.from_tir(tire_file("205/55R16"))
    assert a == b and hash(a) == hash(b)
    assert a != a.replace(FNOMIN=4100.0)


def test_coefficient_tables_are_read_only() -> None:
    tire = TireProperties.from_tir(tire_file("205/55R16"))
    with pytest.raises(TypeError):
        tire.longitudinal["PKX1"] = 1.0  # type: ignore[index]
