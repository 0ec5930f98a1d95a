"""Tests of the road profiles in ``tiremodels.road``."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy import signal

from tiremodels.road import (
    ISO8608_CLASSES,
    THIRD_OCTAVE_BANDWIDTH,
    CRGRoad,
    FlatRoad,
    ISO8608Road,
    RectangularCleat,
    Road,
    SampledRoad,
    StepRoad,
    TextureRoad,
    TrapezoidCleat,
    TriangleCleat,
    parse_road_spec,
    plot_road,
    psd_to_texture_level,
    texture_level_to_psd,
)

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
CRG_FIXTURES = Path(__file__).resolve().parent / "io" / "fixtures" / "crg"
LDFI = CRG_FIXTURES / "minimal_ldfi.crg"
LRFI = CRG_FIXTURES / "minimal_lrfi.crg"

needs_shared_data = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason="../shared/data not present: real-data tests need the shared data folder",
)


def every_kind_of_road() -> list[Road]:
    return [
        FlatRoad(0.002),
        TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0),
        TriangleCleat(height=0.01, base_length=0.04, start=0.5),
        RectangularCleat(height=0.01, length=0.02, start=0.3),
        StepRoad(height=-0.005, position=0.2),
        SampledRoad(np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.01, 0.0])),
        ISO8608Road("B", length=20.0, seed=3),
        TextureRoad(length=5.0, seed=2),
        CRGRoad(LDFI),
    ]


# --------------------------------------------------------------------------- the protocol


@pytest.mark.parametrize("road", every_kind_of_road(), ids=lambda road: type(road).__name__)
def test_every_road_satisfies_protocol_and_is_hashable_and_frozen(road: Road) -> None:
    assert isinstance(road, Road)
    assert isinstance(road.describe(), str) and "\n" not in road.describe()
    start, end = road.x_range
    assert start < end
    assert hash(road) == hash(road)
    field_name = dataclasses.fields(road)[0].name  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(road, field_name, 1.0)


@pytest.mark.parametrize("road", every_kind_of_road(), ids=lambda road: type(road).__name__)
def test_height_is_vectorised_over_scalars_and_arrays_of_any_shape(road: Road) -> None:
    grid = np.linspace(0.0, 1.5, 12).reshape(3, 4)
    heights = road.height(grid)
    assert heights.shape == (3, 4)
    assert heights.dtype == np.float64
    np.testing.assert_array_equal(road.height(grid.ravel()), heights.ravel())
    scalar = road.height(0.75)
    assert np.shape(scalar) == ()
    assert float(scalar) == pytest.approx(float(road.height(np.array([0.75]))[0]))
    assert road.height([0.1, 0.2]).shape == (2,)


# --------------------------------------------------------------------------- shapes


def test_flat_road_is_level_everywhere() -> None:
    np.testing.assert_array_equal(FlatRoad(0.01).height([-1e6, 0.0, 3.0]), 0.01)
    assert FlatRoad().x_range == (-math.inf, math.inf)


def test_trapezoid_height_is_zero_before_start_and_h_on_top() -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
    x = [0.0, 1.0, 1.005, 1.01, 1.035, 1.06, 1.065, 1.07, 2.0]
    expected = [0.0, 0.0, 0.005, 0.01, 0.01, 0.01, 0.005, 0.0, 0.0]
    np.testing.assert_allclose(cleat.height(x), expected, atol=1e-15)
    assert cleat.end == pytest.approx(1.07)
    assert cleat.cleat_height == 0.01


def test_trapezoid_area_is_height_times_top_plus_ramp() -> None:
    cleat = TrapezoidCleat(height=0.02, top_length=0.03, ramp_length=0.015, start=-0.01)
    x = np.linspace(-0.1, 0.2, 300_001)
    area = np.trapezoid(cleat.height(x), x)
    assert area == pytest.approx(0.02 * (0.03 + 0.015), rel=1e-6)


def test_trapezoid_with_zero_top_is_a_triangle() -> None:
    trapezoid = TrapezoidCleat(height=0.01, top_length=0.0, ramp_length=0.02)
    triangle = TriangleCleat(height=0.01, base_length=0.04)
    x = np.linspace(-0.01, 0.05, 61)
    np.testing.assert_allclose(trapezoid.height(x), triangle.height(x), atol=1e-15)


def test_triangle_peaks_at_its_centre_and_has_half_base_times_height_area() -> None:
    cleat = TriangleCleat(height=0.01, base_length=0.04, start=0.5)
    np.testing.assert_allclose(
        cleat.height([0.5, 0.51, 0.52, 0.53, 0.54, 0.6]),
        [0.0, 0.005, 0.01, 0.005, 0.0, 0.0],
        atol=1e-15,
    )
    x = np.linspace(0.4, 0.7, 300_001)
    assert np.trapezoid(cleat.height(x), x) == pytest.approx(0.5 * 0.01 * 0.04, rel=1e-6)


def test_rectangle_is_height_from_start_up_to_start_plus_length() -> None:
    cleat = RectangularCleat(height=0.01, length=0.02, start=0.3)
    np.testing.assert_array_equal(
        cleat.height([0.29, 0.3, 0.31, 0.3199, 0.32, 0.4]), [0, 0.01, 0.01, 0.01, 0, 0]
    )
    x = np.linspace(0.0, 1.0, 1_000_001)
    assert np.trapezoid(cleat.height(x), x) == pytest.approx(0.01 * 0.02, rel=1e-4)


@pytest.mark.parametrize("height", [0.01, -0.01])
def test_step_is_zero_before_position_and_height_from_position_on(height: float) -> None:
    step = StepRoad(height=height, position=2.0)
    np.testing.assert_array_equal(step.height([-5.0, 1.999, 2.0, 10.0]), [0, 0, height, height])
    assert ("down" in step.describe()) == (height < 0)


def test_describe_gives_shape_dimensions_in_mm_and_position_in_m() -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
    assert cleat.describe() == "trapezoid cleat h=10 mm, top 50 mm, ramps 10 mm at x=1.000 m"


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: TrapezoidCleat(-0.01, 0.05, 0.01), r"height = -0\.01 m must be > 0"),
        (lambda: TrapezoidCleat(0.01, -0.05, 0.01), r"top_length = -0\.05 m must be >= 0"),
        (lambda: TrapezoidCleat(0.01, 0.05, 0.0), r"ramp_length = 0 m must be > 0"),
        (lambda: TrapezoidCleat(0.01, 0.05, 0.01, math.nan), r"start = nan m must be finite"),
        (lambda: TriangleCleat(0.0, 0.04), r"height = 0 m must be > 0"),
        (lambda: TriangleCleat(0.01, -1.0), r"base_length = -1 m must be > 0"),
        (lambda: RectangularCleat(0.01, 0.0), r"length = 0 m must be > 0"),
        (lambda: StepRoad(math.inf), r"height = inf m must be finite"),
        (lambda: FlatRoad(math.nan), r"level = nan m must be finite"),
        (lambda: ISO8608Road("Z"), r"road_class = 'Z' must be one of A, B, C"),
        (lambda: ISO8608Road("C", gd_n0=1e-4), r"exactly one of road_class"),
        (lambda: ISO8608Road(None), r"exactly one of road_class"),
        (lambda: ISO8608Road(length=-1.0), r"length = -1 m must be > 0"),
        (lambda: ISO8608Road(n_max=80.0), r"n_max = 80\.0 cycles/m must be <= 1/\(2 dx\)"),
        (lambda: ISO8608Road(n_min=60.0), r"n_min = 60\.0 cycles/m must be < n_max"),
        (lambda: TextureRoad(dx=0.01), r"dx = 0\.01 m is too coarse"),
        (lambda: TextureRoad({1.0: 40.0}, psd=lambda n: n), r"band_levels or psd, not both"),
        (lambda: CRGRoad(LDFI, lateral_offset=0.1, band=(0, 1)), r"give one"),
        (lambda: CRGRoad(LDFI, lateral_offset=2.0), r"v = 2\.0 m must lie within"),
    ],
)
def test_invalid_parameters_raise_value_error_naming_field_value_and_rule(
    build: object, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        build()  # type: ignore[operator]


def test_equal_parameters_give_equal_hashes() -> None:
    first = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01)
    second = TrapezoidCleat(0.01, 0.05, 0.01, 0.0)
    assert first == second and hash(first) == hash(second)
    assert first != TrapezoidCleat(0.011, 0.05, 0.01)
    assert len({ISO8608Road(seed=1), ISO8608Road(seed=1), ISO8608Road(seed=2)}) == 2
    assert TextureRoad(length=5.0) == TextureRoad.default_coarse(length=5.0)
    assert CRGRoad(str(LDFI)) == CRGRoad(LDFI)
    assert hash(CRGRoad(str(LDFI))) == hash(CRGRoad(LDFI))
    assert CRGRoad(LDFI) != CRGRoad(LDFI, lateral_offset=0.25)


# --------------------------------------------------------------------------- sampled


def test_sampled_road_interpolates_linearly_and_holds_end_values() -> None:
    road = SampledRoad(np.array([0.0, 1.0, 3.0]), np.array([0.0, 0.01, -0.01]), name="bump")
    np.testing.assert_allclose(
        road.height([-1.0, 0.5, 1.0, 2.0, 3.0, 9.0]), [0.0, 0.005, 0.01, 0.0, -0.01, -0.01]
    )
    assert road.x_range == (0.0, 3.0)
    assert "'bump'" in road.describe()


def test_sampled_road_requires_strictly_increasing_x() -> None:
    with pytest.raises(ValueError, match=r"strictly increasing: x\[2\] = 1\.0 m <= x\[1\]"):
        SampledRoad(np.array([0.0, 1.0, 1.0]), np.array([0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="must match x"):
        SampledRoad(np.array([0.0, 1.0]), np.array([0.0]))
    with pytest.raises(ValueError, match="at least 2"):
        SampledRoad(np.array([0.0]), np.array([0.0]))
    with pytest.raises(ValueError, match="z must be finite"):
        SampledRoad(np.array([0.0, 1.0]), np.array([0.0, math.nan]))


def test_sampled_road_equality_and_hash_use_the_sample_bytes() -> None:
    first = SampledRoad(np.array([0.0, 1.0]), np.array([0.0, 0.01]))
    second = SampledRoad([0.0, 1.0], [0.0, 0.01])  # type: ignore[arg-type]
    assert first == second and hash(first) == hash(second)
    assert first != SampledRoad(np.array([0.0, 1.0]), np.array([0.0, 0.02]))
    assert not first.x.flags.writeable


@pytest.mark.parametrize(
    ("text", "columns"),
    [
        ("0.0,0.0\n0.5,0.002\n1.0,0.001\n", {}),
        ("x [m];z [m]\n0.0;0.0\n0.5;0.002\n1.0;0.001\n", {}),
        (
            "# measured\nt distance height\n9 0.0 0.0\n9 0.5 0.002\n9 1.0 0.001\n",
            {"x_column": "distance", "z_column": "height"},
        ),
        ("9,0.0,0.0\n9,0.5,0.002\n9,1.0,0.001\n", {"x_column": 1, "z_column": 2}),
    ],
)
def test_sampled_road_from_csv_with_or_without_header(
    tmp_path: Path, text: str, columns: dict[str, int | str]
) -> None:
    path = tmp_path / "profile.csv"
    path.write_text(text, encoding="utf-8")
    road = SampledRoad.from_csv(path, **columns)
    np.testing.assert_allclose(road.x, [0.0, 0.5, 1.0])
    np.testing.assert_allclose(road.z, [0.0, 0.002, 0.001])
    assert road.name == "profile"


def test_sampled_road_from_csv_with_unknown_column_names_the_column(tmp_path: Path) -> None:
    path = tmp_path / "profile.csv"
    path.write_text("x,z\n0,0\n1,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="x_column = 'distance' is not a column name"):
        SampledRoad.from_csv(path, x_column="distance")


# --------------------------------------------------------------------------- ISO 8608


def test_iso8608_classes_are_16e_6_times_powers_of_four() -> None:
    assert ISO8608_CLASSES["A"] == pytest.approx(16e-6)
    assert ISO8608_CLASSES["C"] == pytest.approx(256e-6)
    assert ISO8608_CLASSES["D"] == pytest.approx(1024e-6)
    assert list(ISO8608_CLASSES) == list("ABCDEFGH")


def test_iso8608_welch_psd_matches_target_in_the_middle_of_the_band() -> None:
    road = ISO8608Road("C", length=400.0, seed=7, dx=0.01)
    x = np.arange(0.0, 400.0, 0.01)
    frequencies, psd = signal.welch(road.height(x), fs=100.0, nperseg=4096)
    middle = (frequencies >= 0.3) & (frequencies <= 5.0)
    ratio = psd[middle] / road.psd(frequencies[middle])
    assert np.exp(np.mean(np.log(ratio))) == pytest.approx(1.0, abs=0.1)
    slope = np.polyfit(np.log(frequencies[middle]), np.log(psd[middle]), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.1)


def test_iso8608_variance_equals_the_sum_of_the_line_powers() -> None:
    road = ISO8608Road("B", length=50.0, seed=1, dx=0.02, n_min=0.1, n_max=10.0)
    lines = np.arange(1, 1250) / 50.0
    expected = np.sum(road.psd(lines) / 50.0)
    heights = road.height(np.arange(2500) * 0.02)
    assert np.var(heights) == pytest.approx(expected, rel=1e-9)


def test_iso8608_classes_scale_heights_by_two_per_class() -> None:
    x = np.linspace(0.0, 100.0, 5001)
    class_c = ISO8608Road("C", seed=4).height(x)
    class_d = ISO8608Road("D", seed=4).height(x)
    np.testing.assert_allclose(class_d, 2.0 * class_c, rtol=1e-12, atol=1e-15)
    by_value = ISO8608Road(None, gd_n0=256e-6, seed=4).height(x)
    np.testing.assert_allclose(by_value, class_c, rtol=1e-12, atol=1e-15)


def test_iso8608_same_seed_gives_same_heights_and_other_seed_differs() -> None:
    x = np.linspace(0.0, 100.0, 1001)
    np.testing.assert_array_equal(ISO8608Road(seed=11).height(x), ISO8608Road(seed=11).height(x))
    assert not np.allclose(ISO8608Road(seed=11).height(x), ISO8608Road(seed=12).height(x))


def test_iso8608_profile_is_periodic_with_its_length() -> None:
    road = ISO8608Road(length=30.0, seed=2)
    x = np.linspace(0.0, 30.0, 301)
    np.testing.assert_allclose(road.height(x + 30.0), road.height(x), atol=1e-12)
    assert road.x_range == (0.0, 30.0)


# --------------------------------------------------------------------------- texture


def test_texture_level_and_psd_conversions_are_inverse() -> None:
    centres = np.array([2.0, 20.0, 200.0])
    psd = texture_level_to_psd([40.0, 45.0, 50.0], centres)
    assert psd[0] == pytest.approx((1e-6 * 100.0) ** 2 / (THIRD_OCTAVE_BANDWIDTH * 2.0))
    np.testing.assert_allclose(psd_to_texture_level(psd, centres), [40.0, 45.0, 50.0])
    assert abs(THIRD_OCTAVE_BANDWIDTH - 0.2316) < 1e-4


def _third_octave_levels(heights: np.ndarray, dx: float, centres: list[float]) -> np.ndarray:
    frequencies, psd = signal.periodogram(heights, fs=1.0 / dx, window="boxcar")
    spacing = frequencies[1] - frequencies[0]
    levels = []
    for centre in centres:
        band = (frequencies >= centre * 2 ** (-1 / 6)) & (frequencies < centre * 2 ** (1 / 6))
        levels.append(10 * np.log10(np.sum(psd[band]) * spacing / 1e-12))
    return np.array(levels)


def test_texture_third_octave_levels_recover_the_input_levels_within_1_db() -> None:
    road = TextureRoad.default_coarse(length=50.0, seed=5)
    assert road.band_levels is not None
    centres = list(road.band_levels)
    heights = road.height(np.arange(25_000) * 0.002)
    levels = _third_octave_levels(heights, 0.002, centres)
    np.testing.assert_allclose(levels, list(road.band_levels.values()), atol=1.0)


def test_texture_from_custom_band_levels_and_from_psd_callable() -> None:
    bands = {10.0: 45.0, 12.5: 47.0, 16.0: 44.0}
    road = TextureRoad(band_levels=bands, length=20.0, seed=1)
    levels = _third_octave_levels(road.height(np.arange(10_000) * 0.002), 0.002, list(bands))
    np.testing.assert_allclose(levels, list(bands.values()), atol=1.0)

    def white(n: np.ndarray) -> np.ndarray:
        return np.where((n > 5.0) & (n < 50.0), 1e-8, 0.0)

    white_road = TextureRoad(psd=white, length=20.0, seed=1)
    variance = np.var(white_road.height(np.arange(10_000) * 0.002))
    assert variance == pytest.approx(1e-8 * 45.0, rel=0.01)
    assert "PSD callable" in white_road.describe()


def test_texture_is_deterministic_and_default_levels_are_documented_assumption() -> None:
    x = np.linspace(0.0, 5.0, 501)
    np.testing.assert_array_equal(TextureRoad(seed=3).height(x), TextureRoad(seed=3).height(x))
    levels = TextureRoad.default_coarse().band_levels
    assert levels is not None
    assert levels[2.0] == pytest.approx(52.0) and levels[200.0] == pytest.approx(40.0)


# --------------------------------------------------------------------------- CRG


def test_crg_road_x_is_measured_from_first_row_and_starts_at_zero_when_relative() -> None:
    road = CRGRoad(LDFI)  # v = 0: heights 0.002, 0.012, 0.022 at u = 0, 0.2, 0.4
    np.testing.assert_allclose(road.height([0.0, 0.1, 0.4]), [0.0, 0.005, 0.02])
    np.testing.assert_allclose(road.height([-1.0, 9.0]), [0.0, 0.02])  # end values held
    absolute = CRGRoad(LDFI, relative=False)
    assert float(absolute.height(0.0)) == pytest.approx(0.002)
    assert road.x_range[0] == 0.0
    assert road.x_range[1] == pytest.approx(0.4)

    shifted = CRGRoad(LRFI, lateral_offset=0.05, relative=False, include_reference_line=False)
    assert shifted.u_start == pytest.approx(10.0)
    assert float(shifted.height(0.5)) == pytest.approx(0.0024)


def test_crg_road_fills_nan_gaps_along_x_and_logs_it(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="tiremodels.road"):
        road = CRGRoad(LDFI, lateral_offset=0.5, relative=False)
    np.testing.assert_allclose(road.height([0.0, 0.2, 0.4]), [0.004, 0.014, 0.024])
    assert "1 of 3 heights" in caplog.text


def test_crg_road_band_averages_sections_ignoring_nan() -> None:
    road = CRGRoad(LDFI, band=(0.25, 0.5), relative=False)
    np.testing.assert_allclose(road.height([0.0, 0.2, 0.4]), [0.0035, 0.013, 0.0235])
    assert "band v=0.250..0.500 m" in road.describe()


def test_crg_road_height_of_x_and_y_is_bilinear_with_nan_where_no_data() -> None:
    road = CRGRoad(LDFI, relative=False)
    assert float(road.height(0.1, 0.125)) == pytest.approx(0.0075)
    assert math.isnan(float(road.height(0.2, 0.5)))
    assert float(road.height(0.2, 0.25)) == pytest.approx(0.013)  # on a node next to NaN
    relative = CRGRoad(LDFI)
    assert float(relative.height(0.1, 0.125)) == pytest.approx(0.0075 - 0.002)
    assert relative.height(np.zeros((2, 3)), 0.0).shape == (2, 3)


def test_crg_road_adds_reference_line_elevation_and_banking() -> None:
    road = CRGRoad(LRFI, lateral_offset=0.05, relative=False)
    # row 1: z_ref 0.26, banking 0.01 * v, section v=0.05 is 0.0024
    assert float(road.height(0.5)) == pytest.approx(0.26 + 0.01 * 0.05 + 0.0024)
    assert float(road.height(0.5, 0.35)) == pytest.approx(0.26 + 0.01 * 0.35 + 0.0027)


@needs_shared_data
def test_crg_road_on_belgian_block_is_ten_metres_starting_at_zero() -> None:
    road = CRGRoad(SHARED_DATA / "crg" / "belgian_block.crg")
    assert road.x_range[0] == 0.0
    assert road.x_range[1] == pytest.approx(10.0)
    heights = road.height(np.linspace(0.0, 10.0, 1001))
    assert heights[0] == 0.0
    assert 0.02 < np.ptp(heights) < 0.15
    absolute = CRGRoad(SHARED_DATA / "crg" / "belgian_block.crg", relative=False)
    assert 2.03 < float(absolute.height(0.0)) < 2.19


# --------------------------------------------------------------------------- specs


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("flat", FlatRoad()),
        ("flat:level=0.01", FlatRoad(0.01)),
        (
            "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01",
            TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01),
        ),
        ("triangle:height=0.01,base_length=0.1,start=2", TriangleCleat(0.01, 0.1, 2.0)),
        ("step:height=-0.02", StepRoad(height=-0.02)),
        ("step: height = 0.02 , position = 1", StepRoad(0.02, 1.0)),
        ("rectangle:height=0.01,length=0.05", RectangularCleat(0.01, 0.05)),
        ("iso8608:class=C,length=100,seed=1", ISO8608Road("C", length=100.0, seed=1)),
        ("iso8608:class=b", ISO8608Road("b")),
        ("iso8608:gd_n0=1e-4,length=20", ISO8608Road(None, gd_n0=1e-4, length=20.0)),
        ("texture:length=20,seed=3", TextureRoad(length=20.0, seed=3)),
        (f"crg:{LDFI}", CRGRoad(LDFI)),
        (f"crg:{LDFI},v=0.25", CRGRoad(LDFI, lateral_offset=0.25)),
        (
            f"crg:{LDFI},band=-0.25:0.25,relative=false",
            CRGRoad(LDFI, band=(-0.25, 0.25), relative=False),
        ),
    ],
)
def test_parse_road_spec_builds_every_kind(spec: str, expected: Road) -> None:
    assert parse_road_spec(spec) == expected


def test_parse_road_spec_reads_csv_paths_with_options(tmp_path: Path) -> None:
    path = tmp_path / "profile,with,commas.csv"
    path.write_text("x,z,zz\n0,0,1\n1,0.01,2\n", encoding="utf-8")
    road = parse_road_spec(f"csv:{path}")
    assert isinstance(road, SampledRoad)
    np.testing.assert_allclose(road.z, [0.0, 0.01])
    other = parse_road_spec(f"csv:{path},z=zz")
    assert isinstance(other, SampledRoad)
    np.testing.assert_allclose(other.z, [1.0, 2.0])


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("bogus:height=1", r"'bogus' is not a road kind\. Valid kinds and keys: flat:level"),
        ("step:hieght=0.01", r"'hieght=0.01' has a key that 'step' does not take"),
        ("step:0.01", r"'0.01' is not of the form key=value"),
        ("step:height=abc", r"'height=abc' has a value that cannot be read"),
        ("trapezoid:height=0.01", r"is incomplete.*top_length"),
        ("iso8608:class=Q", r"road spec 'iso8608:class=Q': road_class = 'Q' must be one of"),
        ("rectangle:height=-1,length=1", r"height = -1 m must be > 0"),
        ("crg:", r"needs a file path"),
        ("iso8608:seed=1.5", r"'seed=1.5' has a value that cannot be read"),
    ],
)
def test_parse_road_spec_rejects_bad_specs_naming_the_bad_part(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_road_spec(spec)


def test_parse_road_spec_error_lists_every_kind_and_its_keys() -> None:
    with pytest.raises(ValueError) as caught:
        parse_road_spec("nope")
    for kind in ("flat", "trapezoid", "triangle", "step", "rectangle", "iso8608", "texture"):
        assert f"{kind}:" in str(caught.value)
    assert "crg:PATH,v,band" in str(caught.value) and "csv:PATH,x,z" in str(caught.value)


# --------------------------------------------------------------------------- plotting


@pytest.mark.parametrize("road", every_kind_of_road(), ids=lambda road: type(road).__name__)
def test_plot_saves_a_figure_with_labelled_axes_and_describe_title(
    tmp_path: Path, road: Road
) -> None:
    figure = road.plot()  # type: ignore[attr-defined]
    assert isinstance(figure, Figure)
    axes = figure.axes[0]
    assert axes.get_xlabel() == "distance along road x [m]"
    assert axes.get_ylabel() == "height z [mm]"
    assert axes.get_title() == road.describe()
    figure.savefig(tmp_path / "road.png")
    assert (tmp_path / "road.png").stat().st_size > 1000


def test_plot_road_draws_on_given_axes_in_millimetres() -> None:
    figure = Figure()
    axes = figure.add_subplot()
    cleat = RectangularCleat(height=0.01, length=0.1)
    returned = plot_road(cleat, x=[0.0, 0.05, 0.2], ax=axes)
    assert returned is figure
    np.testing.assert_allclose(np.asarray(axes.lines[0].get_ydata(), dtype=float), [10, 10, 0])


def test_averaged_road_keeps_linear_profiles_and_attenuates_short_waves() -> None:
    from tiremodels.road import AveragedRoad, SampledRoad

    x = np.linspace(0.0, 2.0, 2001)
    ramp = SampledRoad(x, 0.01 * x)
    averaged = AveragedRoad(ramp, 0.02)
    inside = np.linspace(0.1, 1.9, 50)
    assert np.allclose(averaged.height(inside), 0.01 * inside, atol=1e-12)
    wavelength, width = 0.05, 0.02
    wave = SampledRoad(
        np.linspace(0.0, 2.0, 20001), np.sin(2 * np.pi * np.linspace(0, 2, 20001) / wavelength)
    )
    amplitude = np.max(np.abs(AveragedRoad(wave, width).height(np.linspace(0.5, 1.5, 2001))))
    expected = abs(np.sinc(width / wavelength))  # box average: sin(pi w / l) / (pi w / l)
    assert amplitude == pytest.approx(expected, abs=2e-3)


def test_averaged_cleat_has_a_continuous_slope() -> None:
    from tiremodels.road import AveragedRoad, TrapezoidCleat

    cleat = AveragedRoad(
        TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0), 0.01
    )
    x = np.linspace(0.98, 1.09, 11001)
    slope = np.gradient(cleat.height(x), x)
    # the raw cleat's slope jumps by 1 at its kinks; the 24-point average by <= 6.4 % of that
    assert np.max(np.abs(np.diff(slope))) < 0.07
    assert "averaged over 10 mm" in cleat.describe()


def _box_mean(road: Road, x: float, width: float, kinks: np.ndarray) -> float:
    """Mean height over [x - w/2, x + w/2] by adaptive quadrature split at the kinks."""
    from scipy.integrate import quad

    low, high = x - 0.5 * width, x + 0.5 * width
    inside = [float(k) for k in kinks if low < k < high]
    total = quad(lambda s: float(road.height(s)), low, high, points=inside or None, limit=200)
    return float(total[0]) / width


@pytest.mark.parametrize(
    "road",
    [
        TextureRoad(length=2.0, seed=4),
        ISO8608Road(road_class="C", length=3.0, seed=1, dx=0.01),
        SampledRoad(np.array([0.0, 0.1, 0.25, 0.3]), np.array([0.0, 0.01, -0.005, 0.002])),
        CRGRoad(LDFI),
    ],
    ids=["texture", "iso8608", "sampled", "crg"],
)
def test_roads_linear_between_samples_are_averaged_exactly(road: Road) -> None:
    from tiremodels.road import AveragedRoad, ExactlyAveraged

    assert isinstance(road, ExactlyAveraged)
    if isinstance(road, SampledRoad):
        kinks, x = road.x, np.array([-0.2, -0.01, 0.0, 0.05, 0.2, 0.29, 0.31, 0.5])
    elif isinstance(road, CRGRoad):
        kinks = road._data.u - road.u_start
        x = np.linspace(-0.5, road.x_range[1] + 0.5, 9)
    else:  # periodic: before the start, inside, across the period and beyond
        assert isinstance(road, TextureRoad | ISO8608Road)
        length, samples = float(road.length), road._heights.size
        kinks = length / (samples - 1) * np.arange(-200, 3 * samples)
        x = np.array([-0.31, 0.0, 0.4567, length - 0.005, length, 2.3 * length])
    width = 0.0222
    averaged = AveragedRoad(road, width)
    expected = [_box_mean(road, float(value), width, kinks) for value in x]
    low, high = (min(max(end, -1.0), 10.0) for end in road.x_range)
    scale = float(np.max(np.abs(road.height(np.linspace(low, high, 999)))))
    np.testing.assert_allclose(averaged.height(x), expected, rtol=0, atol=1e-12 * scale)
    assert averaged.height(0.1).shape == () and averaged.height(np.ones((2, 3))).shape == (2, 3)


def test_the_exact_average_has_no_slope_jumps_where_the_gauss_rule_has() -> None:
    from tiremodels.road import AveragedRoad

    # a run's texture (2 mm samples) averaged over twice the travel of a 2000 Hz step at
    # 80 km/h: ten samples in the width
    texture = TextureRoad(length=40.0, seed=3)
    width, x = 0.0222, np.linspace(2.0, 2.5, 20001)  # 25 um apart
    step = 1e-6

    def slope_changes(height: Callable[[np.ndarray], np.ndarray]) -> float:
        slope = (height(x + step) - height(x - step)) / (2 * step)
        return float(np.max(np.abs(np.diff(slope))))

    class Kinked:  # the same profile without its exact average: the 24-point Gauss rule
        height = texture.height
        x_range = texture.x_range
        describe = texture.describe

    exact = AveragedRoad(texture, width)
    gauss = AveragedRoad(Kinked(), width)
    # measured: 0.0010 (exact; the curvature is bounded) against 0.058 (Gauss) for a slope
    # of 0.05 rms
    assert slope_changes(exact.height) < 0.003
    assert slope_changes(gauss.height) > 0.02
    np.testing.assert_allclose(gauss.height(x), exact.height(x), atol=2e-5)


def test_high_pass_removes_long_waves_and_keeps_short_ones() -> None:
    from tiremodels.road import SampledRoad, high_pass

    x = np.linspace(0.0, 20.0, 20001)
    long_wave = 0.04 * np.sin(2 * np.pi * x / 5.0)  # 5 m undulation, 40 mm
    short_wave = 0.002 * np.sin(2 * np.pi * x / 0.1)  # 0.1 m roughness, 2 mm
    road = SampledRoad(x, long_wave + short_wave)
    filtered = high_pass(road, 0.5)
    inside = np.linspace(2.0, 18.0, 4001)
    residual = filtered.height(inside) - 0.002 * np.sin(2 * np.pi * inside / 0.1)
    # the 5 m wave keeps 1 - sinc(0.1) = 1.6 % of its amplitude; the 0.1 m wave is averaged
    # over whole periods and kept exactly
    assert np.max(np.abs(residual)) < 0.02 * 0.04 + 1e-5


def test_high_pass_needs_a_finite_road() -> None:
    from tiremodels.road import FlatRoad, high_pass

    with pytest.raises(ValueError, match="finite x_range"):
        high_pass(FlatRoad(), 0.5)


@needs_shared_data
def test_the_belgian_block_high_passed_keeps_its_cobbles() -> None:
    path = SHARED_DATA / "crg" / "belgian_block.crg"
    raw = parse_road_spec(f"crg:{path},v=0.0")
    filtered = parse_road_spec(f"crg:{path},v=0.0,highpass=0.5")
    x = np.linspace(1.0, 9.0, 8001)
    assert filtered.height(x).std() < 0.5 * raw.height(x).std()  # the metre-scale waves go
    assert filtered.height(x).std() > 0.004  # the cobbles (cm scale) stay
