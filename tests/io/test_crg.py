"""Tests of the OpenCRG reader ``tiremodels.io.crg``."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from tiremodels.io.crg import CRGData, CRGFormatError, read_crg

REPO_ROOT = Path(__file__).resolve().parents[2]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
SHARED_CRG = SHARED_DATA / "crg"
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "crg"

needs_shared_data = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason="../shared/data not present: real-data tests need the shared data folder",
)

SHARED_FILES = (
    [pytest.param(path, id=path.name) for path in sorted(SHARED_CRG.glob("*.crg"))]
    if SHARED_CRG.is_dir()
    else [pytest.param(None, id="shared-data-absent", marks=needs_shared_data)]
)


# --------------------------------------------------------------------------- helpers


def write_crg(
    path: Path,
    data_format: str,
    matrix: NDArray[np.float64],
    channels: list[str],
    road_crg: dict[str, float] | None = None,
) -> Path:
    """Write a CRG file with our own minimal header and the given data matrix."""
    road_crg = {"REFERENCE_LINE_INCREMENT": 0.1} if road_crg is None else road_crg
    lines = ["$CT", "written by the tiremodels tests", "$", "$ROAD_CRG"]
    lines += [f"{key} = {value!r}" for key, value in road_crg.items()]
    lines += ["$", "$KD_Definition", f"#:{data_format}"]
    lines += [f"D:{channel}" for channel in channels]
    lines += ["$", "$" * 80]
    header = ("\n".join(lines) + "\n").encode("latin-1")
    if data_format in ("KRBI", "KDBI"):
        size = 4 if data_format == "KRBI" else 8
        per_record = 80 // size
        padding = np.full((-matrix.size) % per_record, np.nan)  # last record NaN-padded
        values = np.concatenate([matrix.ravel(), padding]).astype(f">f{size}")
        path.write_bytes(header + values.tobytes())
        return path
    width, decimals = (10, 5) if data_format == "LRFI" else (20, 12)
    per_record = 80 // width
    records = []
    for row in matrix:
        fields = [
            ("*nan*".ljust(width, "*") if math.isnan(value) else f"{value:{width}.{decimals}f}")
            for value in row
        ]
        for start in range(0, len(fields), per_record):
            records.append("".join(fields[start : start + per_record]))
    path.write_bytes(header + ("\n".join(records) + "\n").encode("latin-1"))
    return path


def sections(count: int, v_start: float = -0.2, v_step: float = 0.1) -> list[str]:
    return [f"long section at v = {v_start + k * v_step:.3f},m" for k in range(count)]


# --------------------------------------------------------------------------- real files


@needs_shared_data
@pytest.mark.parametrize("path", SHARED_FILES)
def test_every_shared_crg_file_loads_with_consistent_grid(path: Path) -> None:
    data = read_crg(path)
    assert data.format in {"LRFI", "LDFI", "KRBI", "KDBI"}
    assert data.z.shape == (data.u.size, data.v.size)
    assert np.all(np.diff(data.u) > 0)
    assert np.all(np.diff(data.v) > 0)
    assert np.isfinite(data.z).any()


@needs_shared_data
def test_belgian_block_is_1001_rows_by_341_sections_at_one_centimetre() -> None:
    data = read_crg(SHARED_CRG / "belgian_block.crg")
    assert data.format == "KRBI"
    assert data.z.shape == (1001, 341)
    assert data.u[0] == pytest.approx(730.0)
    assert data.u[-1] == pytest.approx(740.0)
    assert data.u_increment == pytest.approx(0.01)
    np.testing.assert_allclose(np.diff(data.v), 0.01, atol=1e-9)
    assert (data.v[0], data.v[-1]) == pytest.approx((-1.7, 1.7))
    assert np.nanmin(data.z) == pytest.approx(2.0355, abs=5e-4)
    assert np.nanmax(data.z) == pytest.approx(2.1830, abs=5e-4)


@needs_shared_data
def test_belgian_block_phi_channel_is_reference_heading_not_a_long_section() -> None:
    data = read_crg(SHARED_CRG / "belgian_block.crg")
    assert data.channels[0] == "reference line phi"
    assert data.heading is not None and data.phi is data.heading
    assert data.heading.shape == (1001,)
    assert math.isnan(data.heading[0])  # first entry unused
    assert data.heading[1] == pytest.approx(2.6528, abs=1e-4)
    assert data.heading[-1] == pytest.approx(2.3053, abs=1e-4)
    assert data.slope is None and data.banking is None


@needs_shared_data
def test_belgian_block_nan_borders_are_ignored_by_band_average() -> None:
    data = read_crg(SHARED_CRG / "belgian_block.crg")
    assert np.all(np.isnan(data.z[:, 0]))  # right border has no data
    assert not np.isnan(data.long_section(0.0)).any()
    border = data.band_average(-1.7, -1.5)
    assert np.isfinite(border).sum() > 300
    rows = np.isfinite(border)
    expected = np.array([np.mean(r[np.isfinite(r)]) for r in data.z[rows][:, :21]])
    np.testing.assert_allclose(border[rows], expected)


@needs_shared_data
@pytest.mark.parametrize(
    ("name", "v_expected"),
    [
        ("handmade_straight.crg", [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]),
        ("handmade_straight_double.crg", [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]),
        ("handmade_straight_minimalist.crg", [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]),
        ("handmade_platform.crg", [-1.5, -1.25, -1.0, 0.0, 1.0, 1.25, 1.5]),
        ("handmade_sloped.crg", [-1.5, -1.25, -1.0, 0.0, 1.0, 1.25, 1.5]),
    ],
)
def test_handmade_files_have_23_rows_at_one_metre_and_their_v_grid(
    name: str, v_expected: list[float]
) -> None:
    data = read_crg(SHARED_CRG / name)
    np.testing.assert_allclose(data.u, np.arange(23.0))
    np.testing.assert_allclose(data.v, v_expected)
    assert data.z.shape == (23, 7)


@needs_shared_data
def test_handmade_straight_nan_fields_and_text_formats_agree() -> None:
    straight = read_crg(SHARED_CRG / "handmade_straight.crg")
    nan_positions = set(zip(*np.nonzero(np.isnan(straight.z)), strict=True))
    assert nan_positions == {(7, 0), (7, 6), (8, 0)}
    assert straight.z[15, 6] == pytest.approx(-0.0333333)
    for other in ("handmade_straight_double.crg", "handmade_straight_minimalist.crg"):
        np.testing.assert_allclose(read_crg(SHARED_CRG / other).z, straight.z, atol=1e-6)


@needs_shared_data
def test_handmade_sloped_slope_channel_gives_reference_line_elevation() -> None:
    data = read_crg(SHARED_CRG / "handmade_sloped.crg")
    assert data.slope is not None
    assert math.isnan(data.slope[0])
    assert data.slope[2] == pytest.approx(0.011)
    z_ref = data.reference_line_z
    assert z_ref[0] == 0.0
    assert z_ref[-1] == pytest.approx(np.nansum(data.slope) * 1.0)
    np.testing.assert_allclose(data.surface() - data.z, np.repeat(z_ref[:, None], 7, axis=1))


@needs_shared_data
def test_handmade_platform_alternates_between_one_and_one_and_a_half_metres() -> None:
    data = read_crg(SHARED_CRG / "handmade_platform.crg")
    np.testing.assert_allclose(data.z[0::2], 0.9999999)
    np.testing.assert_allclose(data.z[1::2], 1.5)
    assert "ROAD_CRG_MODS" in data.header


# --------------------------------------------------------------------------- own fixtures


def test_lrfi_fixture_rows_wrap_over_two_records_and_star_fields_are_nan() -> None:
    data = read_crg(FIXTURES / "minimal_lrfi.crg")
    assert data.format == "LRFI"
    np.testing.assert_allclose(data.u, [10.0, 10.5, 11.0, 11.5])
    np.testing.assert_allclose(data.v, np.arange(8) * 0.1 - 0.35)
    assert data.z.shape == (4, 8)
    assert math.isnan(data.z[2, 0])
    assert np.isfinite(np.delete(data.z.ravel(), 2 * 8)).all()
    np.testing.assert_allclose(data.z[3], 0.004 + 0.0001 * np.arange(8), atol=1e-9)
    assert data.slope is not None and data.banking is not None
    assert math.isnan(data.slope[0])
    np.testing.assert_allclose(data.banking, [0.0, 0.01, 0.01, 0.0])


def test_lrfi_fixture_reference_line_starts_at_start_z_and_integrates_slope() -> None:
    data = read_crg(FIXTURES / "minimal_lrfi.crg")
    np.testing.assert_allclose(data.reference_line_z, [0.25, 0.26, 0.25, 0.27])
    surface = data.surface()
    assert surface[1, 7] == pytest.approx(0.0027 + 0.26 + 0.01 * 0.35)
    assert data.surface(include_reference_line=False) is data.z


def test_lrfi_fixture_header_blocks_keywords_and_comments() -> None:
    data = read_crg(FIXTURES / "minimal_lrfi.crg")
    assert data.header["ROAD_CRG"]["REFERENCE_LINE_END_U"] == "11.5"  # inline comment removed
    assert data.header["KD_DEFINITION"]["#"] == "LRFI"
    assert data.header["KD_DEFINITION"]["D:1"] == "reference line slope,m/m"
    assert "percent lines are comment text" in data.header["CT"]["text"]
    assert data.source.endswith("minimal_lrfi.crg")


def test_ldfi_fixture_uses_header_v_grid_and_twenty_character_fields() -> None:
    data = read_crg(FIXTURES / "minimal_ldfi.crg")
    assert data.format == "LDFI"
    np.testing.assert_allclose(data.u, [0.0, 0.2, 0.4])
    np.testing.assert_allclose(data.v, [-0.5, -0.25, 0.0, 0.25, 0.5])
    assert math.isnan(data.z[1, 4])
    np.testing.assert_allclose(data.z[2], [0.02, 0.021, 0.022, 0.023, 0.024])


def test_long_section_interpolates_between_neighbouring_sections() -> None:
    data = read_crg(FIXTURES / "minimal_ldfi.crg")
    np.testing.assert_allclose(data.long_section(0.125), [0.0025, 0.0125, 0.0225])
    np.testing.assert_allclose(data.long_section(0.25), data.z[:, 3])
    middle = data.long_section(0.375)
    assert math.isnan(middle[1])  # a NaN neighbour with weight gives NaN
    assert data.long_section(0.25)[1] == pytest.approx(0.013)  # weight 0 on the NaN side
    with pytest.raises(ValueError, match=r"v = 0\.6 m must lie within"):
        data.long_section(0.6)


def test_band_average_ignores_nan_and_rejects_empty_band() -> None:
    data = read_crg(FIXTURES / "minimal_ldfi.crg")
    np.testing.assert_allclose(data.band_average(0.25, 0.5), [0.0035, 0.013, 0.0235])
    with pytest.raises(ValueError, match="no long section"):
        data.band_average(0.3, 0.4)
    with pytest.raises(ValueError, match="must be <="):
        data.band_average(0.5, 0.0)


@pytest.mark.parametrize("data_format", ["KRBI", "KDBI"])
def test_binary_file_written_with_numpy_round_trips(tmp_path: Path, data_format: str) -> None:
    rng = np.random.default_rng(1)
    matrix = rng.uniform(-0.02, 0.02, size=(7, 6))
    matrix[0, 0] = np.nan  # a real NaN in the data, not padding
    channels = ["reference line banking,m/m", *sections(5)]
    road = {
        "REFERENCE_LINE_START_U": 5.0,
        "REFERENCE_LINE_END_U": 5.6,
        "REFERENCE_LINE_INCREMENT": 0.1,
    }
    path = write_crg(tmp_path / "road.crg", data_format, matrix, channels, road)
    data = read_crg(path)
    assert data.format == data_format
    tolerance = 1e-7 if data_format == "KRBI" else 0.0
    np.testing.assert_allclose(data.z, matrix[:, 1:], atol=tolerance)
    assert data.banking is not None and math.isnan(data.banking[0])
    np.testing.assert_allclose(data.u, 5.0 + 0.1 * np.arange(7))
    np.testing.assert_allclose(data.v, [-0.2, -0.1, 0.0, 0.1, 0.2], atol=1e-12)


def test_binary_without_end_u_drops_whole_nan_padding_rows(tmp_path: Path) -> None:
    matrix = np.arange(15.0).reshape(5, 3) * 1e-3  # 15 values, padded with 5 NaN
    path = write_crg(tmp_path / "short.crg", "KRBI", matrix, sections(3))
    data = read_crg(path)
    assert data.z.shape == (5, 3)
    np.testing.assert_allclose(data.z, matrix, atol=1e-9)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    rows=st.integers(2, 12),
    columns=st.integers(1, 11),
    data_format=st.sampled_from(["LRFI", "LDFI", "KRBI", "KDBI"]),
    seed=st.integers(0, 2**16),
)
def test_any_grid_written_in_any_format_reads_back(
    tmp_path: Path, rows: int, columns: int, data_format: str, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    matrix = np.round(rng.uniform(-9.0, 9.0, size=(rows, columns)), 5)
    matrix[rng.uniform(size=matrix.shape) < 0.1] = np.nan
    road = {"REFERENCE_LINE_INCREMENT": 0.5, "REFERENCE_LINE_END_U": 0.5 * (rows - 1)}
    path = write_crg(
        tmp_path / f"any_{data_format}.crg", data_format, matrix, sections(columns), road
    )
    data = read_crg(path)
    np.testing.assert_allclose(data.z, matrix, atol=1e-5, equal_nan=True)
    assert data.u.size == rows


# --------------------------------------------------------------------------- malformed files


def _lrfi_text() -> str:
    return (FIXTURES / "minimal_lrfi.crg").read_text(encoding="latin-1")


def test_missing_reference_line_increment_is_a_format_error(tmp_path: Path) -> None:
    text = _lrfi_text().replace("REFERENCE_LINE_INCREMENT = 0.5\n", "")
    path = tmp_path / "no_increment.crg"
    path.write_text(text, encoding="latin-1")
    with pytest.raises(CRGFormatError, match="REFERENCE_LINE_INCREMENT") as caught:
        read_crg(path)
    assert "no_increment.crg" in str(caught.value)
    assert "mandatory" in caught.value.reason


def test_unknown_data_format_is_a_format_error_listing_supported_ones(tmp_path: Path) -> None:
    path = tmp_path / "unknown.crg"
    path.write_text(_lrfi_text().replace("#:LRFI", "#:XRBI"), encoding="latin-1")
    with pytest.raises(CRGFormatError, match=r"unknown format 'XRBI'.*LRFI, LDFI, KRBI, KDBI"):
        read_crg(path)


def test_truncated_text_data_is_a_format_error(tmp_path: Path) -> None:
    lines = _lrfi_text().splitlines()
    path = tmp_path / "truncated.crg"
    path.write_text("\n".join(lines[:-1]) + "\n", encoding="latin-1")  # half a row missing
    with pytest.raises(CRGFormatError, match="truncated data"):
        read_crg(path)
    path.write_text("\n".join(lines[:-2]) + "\n", encoding="latin-1")  # whole row missing
    with pytest.raises(CRGFormatError, match=r"truncated data: 3 rows.*give 4"):
        read_crg(path)


def test_truncated_binary_data_is_a_format_error(tmp_path: Path) -> None:
    matrix = np.zeros((10, 4))
    road = {"REFERENCE_LINE_INCREMENT": 0.1, "REFERENCE_LINE_END_U": 0.9}
    path = write_crg(tmp_path / "binary.crg", "KDBI", matrix, sections(4), road)
    path.write_bytes(path.read_bytes()[:-160])
    with pytest.raises(CRGFormatError, match="truncated data"):
        read_crg(path)


def test_unparseable_field_is_a_format_error_naming_row_and_channel(tmp_path: Path) -> None:
    path = tmp_path / "garbage.crg"
    path.write_text(_lrfi_text().replace(" 0.0031000", " 0.00x1000"), encoding="latin-1")
    with pytest.raises(CRGFormatError, match=r"row 3, channel 4: '0.00x1000'"):
        read_crg(path)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("$$$$$$$$10", "**********"), r"no '\$\$\$\$' line"),
        (lambda t: t.replace("#:LRFI\n", ""), "no format line"),
        (lambda t: t.replace("$KD_Definition", "$KD_SOMETHING"), r"\$KD_Definition: block missing"),
        (lambda t: t.replace("INCREMENT = 0.5", "INCREMENT = -1"), "must be > 0"),
        (lambda t: t.replace("START_Z   = 0.25", "START_Z   = abc"), "is not a number"),
    ],
)
def test_broken_headers_are_format_errors(
    tmp_path: Path, edit: Callable[[str], str], message: str
) -> None:
    path = tmp_path / "broken.crg"
    path.write_text(edit(_lrfi_text()), encoding="latin-1")
    with pytest.raises(CRGFormatError, match=message):
        data = read_crg(path)
        data.reference_line_z  # noqa: B018  (START_Z is read lazily)


def test_inconsistent_v_grid_is_a_format_error(tmp_path: Path) -> None:
    road = {
        "REFERENCE_LINE_INCREMENT": 0.1,
        "LONG_SECTION_V_RIGHT": -1.0,
        "LONG_SECTION_V_LEFT": 1.0,
        "LONG_SECTION_V_INCREMENT": 0.5,
    }
    path = write_crg(tmp_path / "v.crg", "LRFI", np.zeros((3, 4)), ["long section 1,m"] * 4, road)
    with pytest.raises(CRGFormatError, match="give 5 long sections, but the data have 4"):
        read_crg(path)


def test_format_error_is_a_value_error_naming_file_and_block() -> None:
    error = CRGFormatError("road.crg", "$ROAD_CRG REFERENCE_LINE_INCREMENT", "missing")
    assert isinstance(error, ValueError)
    assert str(error) == "road.crg: $ROAD_CRG REFERENCE_LINE_INCREMENT: missing"


def test_crg_data_is_frozen() -> None:
    data = read_crg(FIXTURES / "minimal_ldfi.crg")
    assert isinstance(data, CRGData)
    with pytest.raises(AttributeError):
        data.format = "KRBI"  # type: ignore[misc]
