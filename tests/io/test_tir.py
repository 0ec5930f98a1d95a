"""Tests of the ``.tir`` reader and writer `tiremodels.io.tir`."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import pytest

from tiremodels.io.tir import (
    KEY_DIMENSIONS,
    TirFile,
    TirFormatError,
    TirShape,
    dimension_of,
    format_tir,
    parse_tir,
    read_tir,
    write_tir,
)

FIXTURES = Path(__file__).resolve().parent / "fixtures"
REPO_ROOT = Path(__file__).resolve().parents[2]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
TNO_FILE = SHARED_DATA / "tir" / "TNO_car205_60R15.tir"

requires_shared_data = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason="../shared/data not present: real-data tests need the shared data folder",
)

FIXTURE_FILES = sorted(FIXTURES.glob("*.tir"))

SI_UNITS = {
    "LENGTH": "meter",
    "FORCE": "newton",
    "ANGLE": "radians",
    "MASS": "kg",
    "TIME": "second",
    "PRESSURE": "pascal",
}

# independent definitions for the expected SI values below
INCH = 0.0254
LBF = 0.45359237 * 9.80665
POUND = 0.45359237
PSI = LBF / INCH**2
DEGREE = math.pi / 180


def assert_same_content_except_units(first: TirFile, second: TirFile) -> None:
    """Sections (except [UNITS]), values (exactly), comments and shape are identical."""
    assert list(first.sections) == list(second.sections)
    for name, entries in first.sections.items():
        if name == "UNITS":
            continue
        assert list(entries) == list(second.sections[name]), name
        for key, value in entries.items():
            other = second.sections[name][key]
            assert type(other) is type(value), (name, key)
            assert other == value, (name, key)
    assert first.shape == second.shape
    assert {k: v for k, v in first.comments.items() if k[0] != "UNITS"} == {
        k: v for k, v in second.comments.items() if k[0] != "UNITS"
    }


# ---------------------------------------------------------------------------------------------
# the real TNO MF-Swift 6.2 file


@pytest.fixture(scope="module")
def tno() -> TirFile:
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data not present: real-data tests need the shared data folder")
    return read_tir(TNO_FILE)


TNO_VALUES = [
    ("DIMENSION", "UNLOADED_RADIUS", 0.3135),
    ("DIMENSION", "WIDTH", 0.205),
    ("DIMENSION", "RIM_RADIUS", 0.1905),
    ("OPERATING_CONDITIONS", "INFLPRES", 220000),
    ("OPERATING_CONDITIONS", "NOMPRES", 220000),
    ("VERTICAL", "FNOMIN", 4000),
    ("VERTICAL", "VERTICAL_STIFFNESS", 209651.5),
    ("INERTIA", "BELT_MASS", 7.698),
    ("INERTIA", "BELT_IXX", 0.3519),
    ("INERTIA", "BELT_IYY", 0.4889),
    ("STRUCTURAL", "FREQ_LONG", 76.63),
    ("STRUCTURAL", "FREQ_WINDUP", 67.73),
    ("STRUCTURAL", "DAMP_LONG", 0.04881),
    ("STRUCTURAL", "DAMP_WINDUP", 0.05157),
    ("STRUCTURAL", "DAMP_RESIDUAL", 0.0020),
    ("STRUCTURAL", "DAMP_VLOW", 0.0010),
    ("STRUCTURAL", "Q_BVX", 0),
    ("STRUCTURAL", "Q_BVT", 0),
    ("STRUCTURAL", "LONGITUDINAL_STIFFNESS", 381913.4),
    ("CONTACT_PATCH", "Q_RA1", 0.6715),
    ("CONTACT_PATCH", "Q_RA2", 0.7308),
    ("CONTACT_PATCH", "Q_RB1", 1.0588),
    ("CONTACT_PATCH", "Q_RB2", -1.1863),
    ("CONTACT_PATCH", "ELLIPS_SHIFT", 0.8328),
    ("CONTACT_PATCH", "ELLIPS_LENGTH", 1.4634),
    ("CONTACT_PATCH", "ELLIPS_HEIGHT", 0.9551),
    ("CONTACT_PATCH", "ELLIPS_ORDER", 1.5257),
    ("CONTACT_PATCH", "ELLIPS_MAX_STEP", 0.025),
    ("CONTACT_PATCH", "ELLIPS_NWIDTH", 10),
    ("CONTACT_PATCH", "ELLIPS_NLENGTH", 10),
    ("LONGITUDINAL_COEFFICIENTS", "PKX1", 21.69),
]

TNO_SECTIONS = [
    "MDI_HEADER",
    "UNITS",
    "MODEL",
    "DIMENSION",
    "OPERATING_CONDITIONS",
    "INERTIA",
    "VERTICAL",
    "STRUCTURAL",
    "CONTACT_PATCH",
    "INFLATION_PRESSURE_RANGE",
    "VERTICAL_FORCE_RANGE",
    "LONG_SLIP_RANGE",
    "SLIP_ANGLE_RANGE",
    "INCLINATION_ANGLE_RANGE",
    "SCALING_COEFFICIENTS",
    "LONGITUDINAL_COEFFICIENTS",
    "OVERTURNING_COEFFICIENTS",
    "LATERAL_COEFFICIENTS",
    "ROLLING_COEFFICIENTS",
    "ALIGNING_COEFFICIENTS",
    "TURNSLIP_COEFFICIENTS",
]


@requires_shared_data
@pytest.mark.parametrize(("section", "key", "expected"), TNO_VALUES)
def test_tno_file_values_match_the_reference_table(
    tno: TirFile, section: str, key: str, expected: float
) -> None:
    assert tno.value(section, key) == expected


@requires_shared_data
def test_tno_file_has_its_21_sections_in_file_order(tno: TirFile) -> None:
    assert list(tno.sections) == TNO_SECTIONS


@requires_shared_data
def test_tno_mass_is_a_unit_name_in_units_and_a_number_in_inertia(tno: TirFile) -> None:
    assert tno["UNITS"]["MASS"] == "kg"
    assert tno.units["MASS"] == "kg"
    assert tno["INERTIA"]["MASS"] == 9.3


@requires_shared_data
def test_tno_file_is_mf_62(tno: TirFile) -> None:
    assert tno.fittyp == 62
    assert tno.mf_version == "6.2"


@requires_shared_data
def test_tno_units_are_read_as_written(tno: TirFile) -> None:
    assert tno.units == {
        "LENGTH": "meter",
        "FORCE": "newton",
        "ANGLE": "radians",
        "MASS": "kg",
        "TIME": "second",
    }


@requires_shared_data
def test_tno_integers_stay_int_and_strings_are_unquoted(tno: TirFile) -> None:
    assert isinstance(tno["MODEL"]["FITTYP"], int)
    assert isinstance(tno["CONTACT_PATCH"]["ELLIPS_NWIDTH"], int)
    assert isinstance(tno["DIMENSION"]["UNLOADED_RADIUS"], float)
    assert tno["MODEL"]["HMAX_LOCAL"] == 2.5e-4
    assert tno["MODEL"]["FUNCTION_NAME"] == "TNO_DelftTyre_Adams_interface::TYR815"
    assert tno["MDI_HEADER"]["FILE_TYPE"] == "tir"


@requires_shared_data
def test_tno_trailing_comments_are_kept(tno: TirFile) -> None:
    assert tno.comments[("MODEL", "FITTYP")] == "Magic Formula Version number"
    assert tno.comments[("INERTIA", "MASS")] == "Tyre Mass"
    assert ("MODEL", "TYRESIDE") not in tno.comments


@requires_shared_data
@pytest.mark.parametrize("line_end", ["\r\n", "\r"])
def test_tno_text_with_crlf_or_cr_line_ends_reads_identically(
    tno: TirFile, line_end: str, tmp_path: Path
) -> None:
    text = TNO_FILE.read_text(encoding="utf-8").replace("\n", line_end)
    assert line_end in text
    from_text = parse_tir(text)
    assert from_text.sections == tno.sections
    assert from_text.comments == tno.comments
    copy = tmp_path / "tno_crlf.tir"
    copy.write_bytes(text.encode("utf-8"))
    from_file = read_tir(copy)
    assert from_file.sections == tno.sections
    assert from_file.units == tno.units


@requires_shared_data
def test_tno_text_with_utf8_byte_order_mark_reads_identically(tno: TirFile, tmp_path: Path) -> None:
    copy = tmp_path / "tno_bom.tir"
    copy.write_bytes(b"\xef\xbb\xbf" + TNO_FILE.read_bytes())
    assert read_tir(copy).sections == tno.sections


@requires_shared_data
def test_tno_round_trips_through_format_and_parse(tno: TirFile) -> None:
    again = parse_tir(format_tir(tno))
    assert_same_content_except_units(tno, again)
    assert again.units == SI_UNITS


@requires_shared_data
def test_tno_round_trips_through_write_and_read(tno: TirFile, tmp_path: Path) -> None:
    target = tmp_path / "tno_again.tir"
    write_tir(tno, target)
    again = read_tir(target)
    assert_same_content_except_units(tno, again)
    assert again.source == str(target)


# ---------------------------------------------------------------------------------------------
# hand-written fixtures


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda path: path.name)
def test_every_fixture_round_trips_through_format_and_parse(path: Path) -> None:
    original = read_tir(path)
    again = parse_tir(format_tir(original))
    assert_same_content_except_units(original, again)
    assert again.units == SI_UNITS


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda path: path.name)
def test_formatting_a_parsed_formatted_file_gives_the_same_text(path: Path) -> None:
    text = format_tir(read_tir(path))
    assert format_tir(parse_tir(text)) == text


def test_fixture_set_holds_the_five_hand_written_files() -> None:
    assert {path.name for path in FIXTURE_FILES} >= {
        "mf52_mm_kn_deg.tir",
        "mf61_inch_lbf_pound_psi.tir",
        "every_quantity_metric_prefixes.tir",
        "crlf_line_endings.tir",
        "shape_table.tir",
    }


def test_mf52_file_in_mm_kn_degree_converts_to_si() -> None:
    tir = read_tir(FIXTURES / "mf52_mm_kn_deg.tir")
    assert tir.fittyp == 6
    assert tir.mf_version == "5.2"
    assert tir.units == {
        "LENGTH": "mm",
        "FORCE": "kN",
        "ANGLE": "degree",
        "MASS": "kg",
        "TIME": "second",
    }
    approx = pytest.approx
    assert tir.value("DIMENSION", "UNLOADED_RADIUS") == approx(0.3165, rel=1e-14)
    assert tir.value("DIMENSION", "WIDTH") == approx(0.195, rel=1e-14)
    assert tir.value("DIMENSION", "RIM_WIDTH") == approx(0.1524, rel=1e-14)
    assert tir.value("DIMENSION", "ASPECT_RATIO") == 0.65
    assert tir.value("MODEL", "LONGVL") == approx(16.7, rel=1e-14)
    assert tir.value("MODEL", "VXLOW") == approx(1.0, rel=1e-14)
    assert tir.value("VERTICAL", "FNOMIN") == approx(4200.0, rel=1e-14)
    assert tir.value("VERTICAL", "VERTICAL_STIFFNESS") == approx(210000.0, rel=1e-14)
    assert tir.value("VERTICAL", "VERTICAL_DAMPING") == approx(50.0, rel=1e-14)
    assert tir.value("VERTICAL_FORCE_RANGE", "FZMIN") == approx(100.0, rel=1e-14)
    assert tir.value("SLIP_ANGLE_RANGE", "ALPMAX") == approx(math.pi / 2, rel=1e-14)
    assert tir.value("INCLINATION_ANGLE_RANGE", "CAMMIN") == approx(-10 * DEGREE, rel=1e-14)
    # Magic Formula coefficients are dimensionless and are never converted
    assert tir.value("LONGITUDINAL_COEFFICIENTS", "PKX1") == 22.5
    assert tir.value("LONG_SLIP_RANGE", "KPUMAX") == 1.5
    assert tir["SCALING_COEFFICIENTS"]["LFZO"] == 1


def test_mf52_file_shape_table_is_read_and_keeps_its_section_position() -> None:
    tir = read_tir(FIXTURES / "mf52_mm_kn_deg.tir")
    assert tir.shape == TirShape(
        header=("radial", "width"),
        rows=((1.0, 0.0), (1.0, 0.4), (0.98, 0.7), (0.93, 0.9), (0.85, 1.0)),
    )
    names = list(tir.sections)
    assert names.index("SHAPE") == names.index("DIMENSION") + 1
    assert tir.sections["SHAPE"] == {}


def test_mf61_file_in_inch_lbf_pound_psi_converts_to_si() -> None:
    tir = read_tir(FIXTURES / "mf61_inch_lbf_pound_psi.tir")
    assert tir.fittyp == 61
    assert tir.mf_version == "6.1"
    approx = pytest.approx
    expected = {
        ("MODEL", "LONGVL"): 600 * INCH,
        ("MODEL", "ROAD_INCREMENT"): 0.5 * INCH,
        ("DIMENSION", "UNLOADED_RADIUS"): 12.5 * INCH,
        ("DIMENSION", "WIDTH"): 8.0 * INCH,
        ("OPERATING_CONDITIONS", "INFLPRES"): 32 * PSI,
        ("OPERATING_CONDITIONS", "NOMPRES"): 30 * PSI,
        ("INERTIA", "MASS"): 20.5 * POUND,
        ("INERTIA", "IXX"): 1200 * POUND * INCH**2,
        ("INERTIA", "BELT_IYY"): 1800 * POUND * INCH**2,
        ("INERTIA", "GRAVITY"): -386.08858 * INCH,
        ("VERTICAL", "FNOMIN"): 900 * LBF,
        ("VERTICAL", "VERTICAL_STIFFNESS"): 1200 * LBF / INCH,
        ("VERTICAL", "VERTICAL_DAMPING"): 0.3 * LBF / INCH,
        ("VERTICAL", "BOTTOM_OFFST"): 0.4 * INCH,
        ("STRUCTURAL", "LONGITUDINAL_STIFFNESS"): 2200 * LBF / INCH,
        ("STRUCTURAL", "YAW_STIFFNESS"): 44000 * LBF * INCH,
        ("STRUCTURAL", "FREQ_LONG"): 80,
        ("STRUCTURAL", "DAMP_LONG"): 0.04,
        ("INFLATION_PRESSURE_RANGE", "PRESMAX"): 60 * PSI,
        ("VERTICAL_FORCE_RANGE", "FZMAX"): 2200 * LBF,
        ("LONGITUDINAL_COEFFICIENTS", "PKX1"): 21.0,
    }
    for (section, key), value in expected.items():
        assert tir.value(section, key) == approx(value, rel=1e-12), (section, key)
    assert tir.value("OPERATING_CONDITIONS", "INFLPRES") == approx(220632.233, rel=1e-8)
    assert tir.value("INERTIA", "GRAVITY") == approx(-9.80665, rel=1e-7)


def test_every_quantity_in_metric_prefixed_units_gives_the_expected_si_numbers() -> None:
    tir = read_tir(FIXTURES / "every_quantity_metric_prefixes.tir")
    assert tir.units == {
        "LENGTH": "mm",
        "FORCE": "kN",
        "ANGLE": "deg",
        "MASS": "gram",
        "TIME": "ms",
        "PRESSURE": "kPa",
    }
    approx = pytest.approx
    expected = {
        ("MODEL", "LONGVL"): 16.7,  # mm/ms = m/s
        ("MODEL", "VXLOW"): 1.0,
        ("MODEL", "ROAD_INCREMENT"): 0.01,
        ("MODEL", "HMAX_LOCAL"): 2.5e-4,
        ("DIMENSION", "UNLOADED_RADIUS"): 0.3135,
        ("DIMENSION", "WIDTH"): 0.205,
        ("OPERATING_CONDITIONS", "INFLPRES"): 220000.0,
        ("INERTIA", "MASS"): 9.3,
        ("INERTIA", "IXX"): 0.391,  # g mm^2 -> kg m^2 is 1e-9
        ("INERTIA", "BELT_MASS"): 7.698,
        ("INERTIA", "BELT_IXX"): 0.3519,
        ("INERTIA", "BELT_IYY"): 0.4889,
        ("INERTIA", "GRAVITY"): -9.81,  # mm/ms^2 -> m/s^2 is 1e3
        ("VERTICAL", "FNOMIN"): 4000.0,
        ("VERTICAL", "VERTICAL_STIFFNESS"): 209651.5,  # kN/mm -> N/m is 1e6
        ("VERTICAL", "VERTICAL_DAMPING"): 50.0,  # kN ms/mm -> N s/m is 1e3
        ("VERTICAL", "BOTTOM_OFFST"): 0.01,
        ("VERTICAL", "BOTTOM_STIFF"): 2.0e6,
        ("VERTICAL", "Q_RE0"): 0.9974,
        ("STRUCTURAL", "LONGITUDINAL_STIFFNESS"): 381913.4,
        ("STRUCTURAL", "LATERAL_STIFFNESS"): 157632.5,
        ("STRUCTURAL", "YAW_STIFFNESS"): 5.0,  # 0.0872... kN mm/deg = 5 N m/rad
        ("STRUCTURAL", "FREQ_LONG"): 76.63,  # 1/ms -> Hz is 1e3
        ("STRUCTURAL", "FREQ_WINDUP"): 67.73,
        ("STRUCTURAL", "DAMP_LONG"): 0.04881,
        ("STRUCTURAL", "DAMP_RESIDUAL"): 0.002,
        ("STRUCTURAL", "DAMP_VLOW"): 0.001,
        ("CONTACT_PATCH", "ELLIPS_MAX_STEP"): 0.025,
        ("CONTACT_PATCH", "ELLIPS_SHIFT"): 0.8328,
        ("INFLATION_PRESSURE_RANGE", "PRESMIN"): 10000.0,
        ("INFLATION_PRESSURE_RANGE", "PRESMAX"): 1.0e6,
        ("VERTICAL_FORCE_RANGE", "FZMIN"): 100.0,
        ("VERTICAL_FORCE_RANGE", "FZMAX"): 10000.0,
        ("SLIP_ANGLE_RANGE", "ALPMIN"): -math.pi / 4,
        ("INCLINATION_ANGLE_RANGE", "CAMMAX"): math.pi / 18,
        ("LONGITUDINAL_COEFFICIENTS", "PKX1"): 21.69,
    }
    for (section, key), value in expected.items():
        assert tir.value(section, key) == approx(value, rel=1e-12), (section, key)
    assert tir["CONTACT_PATCH"]["ELLIPS_NWIDTH"] == 10
    assert isinstance(tir["CONTACT_PATCH"]["ELLIPS_NWIDTH"], int)


def test_crlf_fixture_really_has_crlf_line_ends_and_reads_all_value_syntaxes() -> None:
    path = FIXTURES / "crlf_line_endings.tir"
    assert b"\r\n" in path.read_bytes()
    tir = read_tir(path)
    assert tir.fittyp == 62
    assert list(tir.sections) == ["MDI_HEADER", "UNITS", "MODEL", "DIMENSION", "CONTACT_PATCH"]
    assert tir["MODEL"]["TYRESIDE"] == "Left"
    assert tir["MODEL"]["FUNCTION_NAME"] == "lib::func $not a comment"
    assert tir["MODEL"]["TITLE"] == "it's double quoted"
    assert tir.comments[("MODEL", "TITLE")] == "bang comment"
    assert tir.comments[("MODEL", "FITTYP")] == "lower-case key and section"
    assert tir["DIMENSION"] == {
        "UNLOADED_RADIUS": 0.3135,
        "WIDTH": 0.205,
        "RIM_RADIUS": 0.1905,
        "RIM_WIDTH": 0.152,
        "ASPECT_RATIO": 0.6,
    }
    assert tir["CONTACT_PATCH"]["ELLIPS_SHIFT"] == 1.0
    assert isinstance(tir["CONTACT_PATCH"]["ELLIPS_SHIFT"], float)
    assert tir["CONTACT_PATCH"]["ENV_C1"] == -0.5


def test_shape_table_with_comments_tabs_and_spacing_is_read() -> None:
    tir = read_tir(FIXTURES / "shape_table.tir")
    assert tir.shape is not None
    assert tir.shape.header == ("radial", "width")
    assert tir.shape.rows == ((1.0, 0.0), (1.0, 0.25), (0.995, 0.5), (0.97, 0.75), (0.9, 1.0))
    assert tir.mf_version == "5.2"
    assert tir.value("DIMENSION", "WIDTH") == 0.2


def test_shape_table_is_written_back_after_its_header() -> None:
    text = format_tir(read_tir(FIXTURES / "shape_table.tir"))
    lines = text.splitlines()
    at = lines.index("[SHAPE]")
    assert lines[at + 1] == "{radial width}"
    assert lines[at + 2].split() == ["1.0", "0.0"]


# ---------------------------------------------------------------------------------------------
# values and syntax


def test_numbers_keep_int_when_written_without_point_or_exponent() -> None:
    tir = parse_tir("[A]\nI = 7\nJ = -12\nF = 7.\nE = 7E0\nD = 1.0D-3\nG = -.5\nH = 1.e3\n")
    values = tir["A"]
    assert values == {"I": 7, "J": -12, "F": 7.0, "E": 7.0, "D": 1e-3, "G": -0.5, "H": 1000.0}
    assert [type(values[k]) for k in "IJFEDGH"] == [int, int, float, float, float, float, float]


def test_dollar_and_bang_inside_quoted_strings_are_part_of_the_string() -> None:
    tir = parse_tir("[A]\nS = 'a $ b ! c'   $ real comment\nT = \"x$y\"\n")
    assert tir["A"]["S"] == "a $ b ! c"
    assert tir.comments[("A", "S")] == "real comment"
    assert tir["A"]["T"] == "x$y"


def test_section_and_key_names_are_upper_cased() -> None:
    tir = parse_tir("[dimension]\n  unloaded_radius = 0.3\n")
    assert tir.sections == {"DIMENSION": {"UNLOADED_RADIUS": 0.3}}
    assert tir.value("Dimension", "Unloaded_Radius") == 0.3


def test_comment_lines_blank_lines_and_separators_are_skipped() -> None:
    text = "! header\n\n$------x\n[A]\n   ! indented comment\n\t$ tab comment\nK = 1\n\n"
    assert parse_tir(text).sections == {"A": {"K": 1}}


def test_missing_units_section_means_si() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 0.2\n[VERTICAL]\nFNOMIN = 4000\n")
    assert tir.units == {}
    assert tir.value("DIMENSION", "WIDTH") == 0.2
    assert tir.value("VERTICAL", "FNOMIN") == 4000


def test_units_section_after_the_values_still_applies() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 200\n[UNITS]\nLENGTH = 'mm'\n")
    assert tir.value("DIMENSION", "WIDTH") == pytest.approx(0.2, rel=1e-14)


def test_pressure_without_a_pressure_unit_is_force_per_length_squared() -> None:
    text = "[UNITS]\nLENGTH = 'mm'\nFORCE = 'newton'\n[OPERATING_CONDITIONS]\nINFLPRES = 0.22\n"
    assert parse_tir(text).value("OPERATING_CONDITIONS", "INFLPRES") == pytest.approx(220000.0)


def test_mass_in_units_is_never_converted_but_mass_in_inertia_is() -> None:
    tir = parse_tir("[UNITS]\nMASS = 'gram'\n[INERTIA]\nMASS = 9300\n")
    assert tir["UNITS"]["MASS"] == "gram"
    assert tir.value("INERTIA", "MASS") == pytest.approx(9.3)
    assert dimension_of("UNITS", "MASS") == {}
    assert dimension_of("INERTIA", "mass") == {"mass": 1}


def test_key_dimensions_use_only_the_six_base_quantities() -> None:
    allowed = {"length", "force", "angle", "mass", "time", "pressure"}
    for key, exponents in KEY_DIMENSIONS.items():
        assert key == key.upper()
        assert set(exponents) <= allowed, key
        assert all(isinstance(e, int) and e != 0 for e in exponents.values()), key


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("UNLOADED_RADIUS", {"length": 1}),
        ("FNOMIN", {"force": 1}),
        ("VERTICAL_STIFFNESS", {"force": 1, "length": -1}),
        ("VERTICAL_DAMPING", {"force": 1, "time": 1, "length": -1}),
        ("YAW_STIFFNESS", {"force": 1, "length": 1, "angle": -1}),
        ("BELT_IXX", {"mass": 1, "length": 2}),
        ("LONGVL", {"length": 1, "time": -1}),
        ("GRAVITY", {"length": 1, "time": -2}),
        ("FREQ_LONG", {"time": -1}),
        ("DAMP_RESIDUAL", {"time": 1}),
        ("INFLPRES", {"pressure": 1}),
        ("ALPMAX", {"angle": 1}),
        ("PKX1", {}),
        ("DAMP_LONG", {}),
        ("Q_RA1", {}),
        ("ELLIPS_LENGTH", {}),
    ],
)
def test_key_dimension_table_entries(key: str, expected: dict[str, int]) -> None:
    assert dict(dimension_of("STRUCTURAL", key)) == expected


@pytest.mark.parametrize(
    ("fittyp", "version"), [(6, "5.2"), (21, "5.2"), (61, "6.1"), (62, "6.2"), (5, None)]
)
def test_mf_version_follows_fittyp(fittyp: int, version: str | None) -> None:
    tir = parse_tir(f"[MODEL]\nFITTYP = {fittyp}\n")
    assert tir.fittyp == fittyp
    assert tir.mf_version == version


def test_fittyp_and_mf_version_are_none_without_model_section() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 0.2\n")
    assert tir.fittyp is None
    assert tir.mf_version is None


def test_value_raises_missing_key_naming_source_section_and_key() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 0.2\n", source="car.tir")
    with pytest.raises(TirFormatError) as caught:
        tir.value("DIMENSION", "RIM_RADIUS")
    error = caught.value
    assert (error.reason, error.path, error.section, error.key) == (
        "missing key",
        "car.tir",
        "DIMENSION",
        "RIM_RADIUS",
    )
    assert str(error) == "car.tir: [DIMENSION] RIM_RADIUS: missing key"
    with pytest.raises(TirFormatError, match="missing key"):
        tir.value("VERTICAL", "FNOMIN")


def test_value_raises_not_a_number_for_a_string() -> None:
    tir = parse_tir("[MODEL]\nTYRESIDE = 'Left'\n")
    with pytest.raises(TirFormatError) as caught:
        tir.value("MODEL", "TYRESIDE")
    assert caught.value.reason == "not a number"
    assert caught.value.key == "TYRESIDE"


def test_getitem_of_missing_section_lists_the_sections_present() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 0.2\n[MODEL]\nFITTYP = 62\n")
    with pytest.raises(KeyError, match=r"DIMENSION, MODEL"):
        tir["VERTICAL"]


def test_get_returns_default_for_missing_section_or_key() -> None:
    tir = parse_tir("[DIMENSION]\nWIDTH = 0.2\n")
    assert tir.get("DIMENSION", "WIDTH") == 0.2
    assert tir.get("DIMENSION", "RIM_RADIUS") is None
    assert tir.get("VERTICAL", "FNOMIN", 4000) == 4000


def test_latin1_file_is_read_with_fallback(tmp_path: Path) -> None:
    path = tmp_path / "latin.tir"
    path.write_bytes("[A]\nK = 1   $ Reifen f\u00fcr Stra\u00dfe\n".encode("latin-1"))
    tir = read_tir(path)
    assert tir.comments[("A", "K")] == "Reifen f\u00fcr Stra\u00dfe"


# ---------------------------------------------------------------------------------------------
# errors


@pytest.mark.parametrize(
    ("text", "line", "section", "key", "reason_part"),
    [
        ("[A]\nK = 1\nK = 2\n", 3, "A", "K", "duplicate key"),
        ("[A]\nK = 1\nk = 2\n", 3, "A", "K", "duplicate key"),
        ("K = 1\n[A]\n", 1, None, None, "before the first"),
        ("[A]\nJUST TEXT\n", 2, "A", None, "expected 'KEY = value'"),
        ("[A]\nK = 'open\n", 2, "A", "K", "unterminated"),
        ("[A]\n = 1\n", 2, "A", None, "empty key"),
        ("[A]\nMY KEY = 1\n", 2, "A", "MY KEY", "key contains spaces"),
        ("[A]\nK-1 = 1\n", 2, "A", "K-1", "invalid key"),
        ("[UNITS]\nLENGTH = 'furlong'\n", 2, "UNITS", "LENGTH", "furlong"),
        ("[UNITS]\nLENGTH = 1\n", 2, "UNITS", "LENGTH", "unit must be a name"),
        ("[SHAPE]\n{radial width}\n1.0 x\n", 3, "SHAPE", None, "malformed number"),
        ("[SHAPE]\n{radial width}\n1.0 0.5 0.2\n", 3, "SHAPE", None, "3 values"),
        ("[SHAPE]\n1.0 0.5\n", 2, "SHAPE", None, "header"),
        ("[A]\nK =\n", 2, "A", "K", "missing value"),
        ("[A]\nK =   $ only a comment\n", 2, "A", "K", "missing value"),
        ("[A]\nK = 1.2.3\n", 2, "A", "K", "malformed number"),
        ("[A]\nK = 12 13\n", 2, "A", "K", "malformed number"),
        ("[A]\nK = 'a' b\n", 2, "A", "K", "unexpected text"),
        ("[A]\n[A]\n", 2, "A", None, "duplicate section"),
        ("[A\nK = 1\n", 1, None, None, "malformed section header"),
        ("[A] junk\n", 1, None, None, "malformed section header"),
        ("[A]\nK = 1e999\n", 2, "A", "K", "out of range"),
        ("[A]\nK = " + "9" * 5000 + "\n", 2, "A", "K", "out of range"),
        ("[UNITS]\nLENGTH='km'\n[DIMENSION]\nWIDTH = 1e306\n", 4, "DIMENSION", "WIDTH", "range"),
    ],
)
def test_malformed_text_raises_tir_format_error_with_location(
    text: str, line: int, section: str | None, key: str | None, reason_part: str
) -> None:
    with pytest.raises(TirFormatError) as caught:
        parse_tir(text, source="bad.tir")
    error = caught.value
    assert error.path == "bad.tir"
    assert error.line == line
    assert error.section == section
    assert error.key == key
    assert reason_part in error.reason


def test_error_message_has_path_line_section_key_and_reason() -> None:
    with pytest.raises(TirFormatError) as caught:
        parse_tir("[DIMENSION]\nWIDTH = 1\nWIDTH = 2\n")
    assert str(caught.value).startswith("<string>:3: [DIMENSION] WIDTH: duplicate key")


def test_error_message_omits_parts_that_are_none() -> None:
    assert str(TirFormatError("broken")) == "<string>: broken"
    assert str(TirFormatError("broken", path="f.tir", line=4)) == "f.tir:4: broken"
    assert str(TirFormatError("x", line=2, section="A")) == "<string>:2: [A] x"


def test_tir_format_error_is_a_value_error_and_survives_pickling() -> None:
    error = TirFormatError("bad", path="f.tir", line=3, section="A", key="K")
    assert isinstance(error, ValueError)
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.reason, copy.path, copy.line, copy.section, copy.key) == (
        "bad",
        "f.tir",
        3,
        "A",
        "K",
    )
    assert str(copy) == str(error)


def test_read_tir_error_names_the_file_path(tmp_path: Path) -> None:
    path = tmp_path / "broken.tir"
    path.write_text("[A]\nK = 'x\n", encoding="utf-8")
    with pytest.raises(TirFormatError) as caught:
        read_tir(path)
    assert caught.value.path == str(path)
    assert str(caught.value).startswith(f"{path}:2: [A] K:")


# ---------------------------------------------------------------------------------------------
# writing


def test_format_writes_si_units_section_after_mdi_header() -> None:
    tir = parse_tir("[MDI_HEADER]\nFILE_TYPE = 'tir'\n[UNITS]\nLENGTH = 'mm'\n[D]\nWIDTH = 200\n")
    again = parse_tir(format_tir(tir))
    assert list(again.sections) == ["MDI_HEADER", "UNITS", "D"]
    assert again.units == SI_UNITS
    assert again.value("D", "WIDTH") == tir.value("D", "WIDTH")


def test_format_adds_units_section_when_absent() -> None:
    tir = TirFile(sections={"DIMENSION": {"WIDTH": 0.2}})
    text = format_tir(tir)
    assert text.startswith("[UNITS]\n")
    assert parse_tir(text).sections["DIMENSION"] == {"WIDTH": 0.2}


def test_format_writes_floats_exactly() -> None:
    values: dict[str, float | int | str] = {
        "A": 0.1 + 0.2,
        "B": 1e-300,
        "C": -123456789.123456789,
        "D": 5e-324,
        "E": 2**60,
    }
    tir = TirFile(sections={"X": values})
    assert parse_tir(format_tir(tir))["X"] == values


def test_format_writes_a_shape_given_without_a_shape_section() -> None:
    tir = TirFile(sections={"A": {"K": 1}}, shape=TirShape(("radial", "width"), ((1.0, 0.0),)))
    again = parse_tir(format_tir(tir))
    assert again.shape == tir.shape
    assert list(again.sections) == ["UNITS", "A", "SHAPE"]


@pytest.mark.parametrize("value", [math.inf, math.nan, "both ' and \" quotes", "line\nbreak", True])
def test_format_refuses_values_it_cannot_write_faithfully(value: float | str) -> None:
    with pytest.raises(TirFormatError):
        format_tir(TirFile(sections={"A": {"K": value}}))


def test_format_refuses_invalid_key_names() -> None:
    with pytest.raises(TirFormatError, match="key name"):
        format_tir(TirFile(sections={"A": {"BAD KEY": 1}}))


def test_format_chooses_double_quotes_for_strings_with_an_apostrophe() -> None:
    tir = TirFile(sections={"A": {"S": "it's"}})
    assert 'S                        = "it\'s"' in format_tir(tir)
    assert parse_tir(format_tir(tir))["A"]["S"] == "it's"


def test_write_tir_replaces_the_file_and_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "out.tir"
    target.write_text("old content\n", encoding="utf-8")
    tir = read_tir(FIXTURES / "mf52_mm_kn_deg.tir")
    write_tir(tir, target)
    assert [p.name for p in tmp_path.iterdir()] == ["out.tir"]
    assert_same_content_except_units(tir, read_tir(target))


def test_write_tir_that_fails_keeps_the_old_file_and_leaves_no_temporary_file(
    tmp_path: Path,
) -> None:
    target = tmp_path / "out.tir"
    target.write_text("old content\n", encoding="utf-8")
    with pytest.raises(TirFormatError):
        write_tir(TirFile(sections={"A": {"K": math.nan}}), target)
    assert target.read_text(encoding="utf-8") == "old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.tir"]


def test_write_tir_into_a_missing_folder_raises_os_error(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        write_tir(TirFile(sections={"A": {"K": 1}}), tmp_path / "missing" / "out.tir")
