"""Tests of the tandem elliptical cam enveloping in ``tiremodels.rigidring.envelope``."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import ArrayLike, NDArray

from tiremodels.rigidring.envelope import (
    CamShape,
    EffectiveRoad,
    TandemCams,
    _second_derivative,
)
from tiremodels.road import (
    FlatRoad,
    RectangularCleat,
    Road,
    SampledRoad,
    StepRoad,
    TrapezoidCleat,
    TriangleCleat,
)

# TNO 205/60 R15 MF-Swift 6.2 example (REFERENCE.md section 1).
UNLOADED_RADIUS = 0.3135
ELLIPS_SHIFT = 0.8328
ELLIPS_LENGTH = 1.4634
ELLIPS_HEIGHT = 0.9551
ELLIPS_ORDER = 1.5257
ELLIPS_MAX_STEP = 0.025
HALF_LENGTH = 0.066  # contact half length a at about 4000 N [m]
TANDEM_BASE = 2.0 * ELLIPS_SHIFT * HALF_LENGTH

TNO_CAM = CamShape.from_tir(UNLOADED_RADIUS, ELLIPS_LENGTH, ELLIPS_HEIGHT, ELLIPS_ORDER)


def tno_cams(cam_count: int = 2) -> TandemCams:
    return TandemCams(TNO_CAM, ELLIPS_SHIFT, ELLIPS_MAX_STEP, cam_count)


@dataclass(frozen=True)
class GradeRoad:
    """A constant grade z = grade * x, defined everywhere."""

    grade: float

    def height(self, x: ArrayLike) -> NDArray[np.float64]:
        return self.grade * np.asarray(x, dtype=np.float64)

    @property
    def x_range(self) -> tuple[float, float]:
        return (-math.inf, math.inf)

    def describe(self) -> str:
        return f"grade {self.grade}"


# --------------------------------------------------------------------------- cam shape


def test_tno_cam_semi_axes_are_tir_values_times_unloaded_radius() -> None:
    assert TNO_CAM.semi_length == pytest.approx(ELLIPS_LENGTH * UNLOADED_RADIUS, rel=1e-12)
    assert TNO_CAM.semi_height == pytest.approx(ELLIPS_HEIGHT * UNLOADED_RADIUS, rel=1e-12)
    assert TNO_CAM.order == ELLIPS_ORDER


def test_tno_search_window_is_117_mm() -> None:
    assert TNO_CAM.window(ELLIPS_MAX_STEP) == pytest.approx(0.117, abs=5e-4)


def test_tno_cam_lifts_10_mm_at_65_mm_offset() -> None:
    assert TNO_CAM.lift(0.065) == pytest.approx(0.010, abs=2e-4)
    assert TNO_CAM.lift(-0.065) == TNO_CAM.lift(0.065)


def test_window_is_where_the_lift_reaches_the_max_step() -> None:
    for step in (0.005, 0.025, 0.2):
        assert TNO_CAM.lift(TNO_CAM.window(step)) == pytest.approx(step, rel=1e-10)


def test_window_is_the_whole_cam_when_max_step_exceeds_the_cam_height() -> None:
    assert TNO_CAM.window(1.0) == TNO_CAM.semi_length


def test_lift_is_zero_at_centre_semi_height_at_the_tip_and_infinite_beyond() -> None:
    lift = TNO_CAM.lift([0.0, TNO_CAM.semi_length, -1.01 * TNO_CAM.semi_length])
    assert lift[0] == 0.0
    assert lift[1] == pytest.approx(TNO_CAM.semi_height, rel=1e-12)
    assert lift[2] == math.inf


def test_lift_of_order_two_cam_is_an_ellipse() -> None:
    ellipse = CamShape(semi_length=0.4, semi_height=0.3, order=2.0)
    offsets = np.linspace(-0.4, 0.4, 41)
    expected = 0.3 * (1.0 - np.sqrt(1.0 - (offsets / 0.4) ** 2))
    np.testing.assert_allclose(ellipse.lift(offsets), expected, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- cam layout


def test_two_cams_sit_at_plus_minus_shift_times_half_length() -> None:
    offsets = tno_cams().cam_offsets([0.05, HALF_LENGTH])
    assert offsets.shape == (2, 2)
    np.testing.assert_array_equal(
        offsets[:, 1], [-ELLIPS_SHIFT * HALF_LENGTH, ELLIPS_SHIFT * HALF_LENGTH]
    )


def test_three_cams_are_equally_spaced_rear_to_front() -> None:
    offsets = tno_cams(3).cam_offsets(HALF_LENGTH)
    np.testing.assert_allclose(offsets[:, 0], [-TANDEM_BASE / 2, 0.0, TANDEM_BASE / 2], atol=1e-15)


def test_window_offsets_are_symmetric_contain_zero_and_end_at_the_window() -> None:
    window = tno_cams().window_offsets(1e-3)
    s_max = TNO_CAM.window(ELLIPS_MAX_STEP)
    np.testing.assert_array_equal(window, -window[::-1])
    assert 0.0 in window
    assert window[0] == -s_max and window[-1] == s_max
    assert np.all(np.diff(window) > 0) and np.max(np.diff(window)) <= 1e-3 + 1e-15


# --------------------------------------------------------------------------- flat and grade


@pytest.mark.parametrize("cam_count", [2, 3, 5])
def test_effective_road_is_zero_on_flat_road(cam_count: int) -> None:
    x = np.linspace(-1.0, 1.0, 201)
    effective = tno_cams(cam_count).effective_road(FlatRoad(), x, HALF_LENGTH)
    assert np.all(effective.height == 0.0)
    assert np.all(effective.slope == 0.0)
    assert np.all(effective.curvature == 0.0)
    assert np.all(effective.cam_heights == 0.0)


@pytest.mark.parametrize("cam_count", [2, 3])
@pytest.mark.parametrize("grade", [0.05, -0.12])
def test_slope_on_constant_grade_is_arctan_of_grade(cam_count: int, grade: float) -> None:
    x = np.linspace(-2.0, 2.0, 401)
    effective = tno_cams(cam_count).effective_road(GradeRoad(grade), x, HALF_LENGTH)
    np.testing.assert_allclose(effective.slope, math.atan(grade), rtol=0, atol=1e-9)
    offset = effective.height - grade * x
    assert np.ptp(offset) < 1e-12
    np.testing.assert_allclose(effective.curvature, 0.0, atol=1e-8)


def test_slope_on_sampled_grade_is_arctan_of_grade() -> None:
    grade = 0.08
    road = SampledRoad(np.array([-10.0, 10.0]), np.array([-10.0 * grade, 10.0 * grade]))
    x = np.linspace(-1.0, 1.0, 101)
    for cam_count in (2, 3):
        effective = tno_cams(cam_count).effective_road(road, x, HALF_LENGTH)
        np.testing.assert_allclose(effective.slope, math.atan(grade), rtol=0, atol=1e-9)
        assert np.ptp(effective.height - grade * x) < 1e-12


def test_two_cam_slope_is_exactly_front_minus_rear_over_tandem_base() -> None:
    road = TriangleCleat(0.02, 0.1, start=0.0)
    x = np.linspace(-0.3, 0.4, 351)
    half_length = np.linspace(0.04, 0.08, x.size)
    effective = tno_cams().effective_road(road, x, half_length)
    base = 2.0 * ELLIPS_SHIFT * half_length
    expected = np.arctan((effective.cam_heights[1] - effective.cam_heights[0]) / base)
    np.testing.assert_array_equal(effective.slope, expected)
    np.testing.assert_array_equal(effective.height, effective.cam_heights.mean(axis=0))
    assert np.any(effective.slope != 0.0)


def test_zero_half_length_gives_zero_slope_and_single_point_height() -> None:
    road = TriangleCleat(0.02, 0.1, start=0.0)
    x = np.linspace(-0.2, 0.3, 51)
    effective = tno_cams(3).effective_road(road, x, 0.0)
    assert np.all(effective.slope == 0.0)
    np.testing.assert_array_equal(effective.cam_heights[0], effective.cam_heights[2])


def test_vanishing_half_length_gives_zero_slope_without_warnings() -> None:
    x = np.linspace(-0.2, 0.3, 51)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        effective = tno_cams(3).effective_road(StepRoad(0.01, 0.0), x, 1e-300)
    assert np.all(np.isfinite(effective.slope))


# --------------------------------------------------------------------------- obstacles


def test_far_past_a_step_height_is_step_and_slope_is_zero() -> None:
    step = 0.015
    s_max = TNO_CAM.window(ELLIPS_MAX_STEP)
    x = np.linspace(TANDEM_BASE / 2 + s_max + 1e-3, 2.0, 200)
    for cam_count in (2, 3):
        effective = tno_cams(cam_count).effective_road(StepRoad(step, 0.0), x, HALF_LENGTH)
        np.testing.assert_array_equal(effective.height, step)
        np.testing.assert_array_equal(effective.slope, 0.0)


def test_far_before_an_obstacle_the_effective_road_is_untouched() -> None:
    s_max = TNO_CAM.window(ELLIPS_MAX_STEP)
    x = np.linspace(-2.0, -TANDEM_BASE / 2 - s_max - 1e-3, 200)
    effective = tno_cams().effective_road(StepRoad(0.015, 0.0), x, HALF_LENGTH)
    assert np.all(effective.height == 0.0) and np.all(effective.slope == 0.0)


def test_step_up_gives_positive_slope_while_the_front_cam_climbs() -> None:
    x = np.linspace(-0.3, 0.3, 601)
    effective = tno_cams().effective_road(StepRoad(0.01, 0.0), x, HALF_LENGTH)
    assert effective.slope.min() >= 0.0
    assert effective.slope.max() > 0.01
    assert np.all(np.diff(effective.height) >= -1e-15)


def test_ten_mm_cleat_lifts_the_front_cam_about_half_base_plus_65_mm_ahead() -> None:
    cleat_start = 0.5
    x = np.arange(0.2, 0.6, 1e-4)
    heights = tno_cams().cam_heights(RectangularCleat(0.01, 0.05, cleat_start), x, HALF_LENGTH)
    first_lift = x[np.argmax(heights[1] > 0.0)]
    assert np.all(heights[0, x < first_lift] == 0.0)
    expected = cleat_start - TANDEM_BASE / 2 - TNO_CAM.window(0.01)
    assert first_lift == pytest.approx(expected, abs=1.5e-3)
    assert cleat_start - first_lift == pytest.approx(TANDEM_BASE / 2 + 0.065, abs=3e-3)


def test_larger_cleats_give_larger_maximum_effective_height() -> None:
    x = np.linspace(-0.3, 0.4, 351)
    maxima = [
        tno_cams().effective_road(TrapezoidCleat(h, 0.05, 0.01), x, HALF_LENGTH).height.max()
        for h in (0.002, 0.005, 0.01, 0.02, 0.04)
    ]
    assert np.all(np.diff(maxima) > 0.0)


@pytest.mark.parametrize("cam_count", [2, 3])
def test_symmetric_cleat_gives_symmetric_height_and_antisymmetric_slope(cam_count: int) -> None:
    cleat = TrapezoidCleat(0.01, 0.05, 0.01, start=0.0)
    centre = 0.5 * (cleat.start + cleat.end)
    distance = np.arange(-300, 301) * 1e-3
    effective = tno_cams(cam_count).effective_road(cleat, centre + distance, HALF_LENGTH)
    np.testing.assert_allclose(effective.height, effective.height[::-1], atol=1e-12)
    np.testing.assert_allclose(effective.slope, -effective.slope[::-1], atol=1e-10)
    assert effective.height.max() > 0.005


def test_effective_road_converges_as_resolution_is_refined() -> None:
    cleat = TrapezoidCleat(0.01, 0.05, 0.0037, start=0.00123)
    x = np.linspace(-0.2, 0.25, 451)
    cams = tno_cams()

    def run(resolution: float) -> EffectiveRoad:
        return cams.effective_road(cleat, x, HALF_LENGTH, resolution=resolution)

    reference = run(1.25e-4)
    height_errors = []
    slope_errors = []
    for resolution in (2e-3, 1e-3, 5e-4):
        effective = run(resolution)
        height_errors.append(np.max(np.abs(effective.height - reference.height)))
        slope_errors.append(np.max(np.abs(effective.slope - reference.slope)))
    assert height_errors[0] > height_errors[1] > height_errors[2]
    assert slope_errors[0] > slope_errors[1] > slope_errors[2]
    assert height_errors[2] < 1e-4


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    heights=st.lists(
        st.floats(min_value=-0.05, max_value=0.05, allow_nan=False), min_size=3, max_size=40
    ),
    spacing=st.floats(min_value=0.005, max_value=0.1),
    half_length=st.floats(min_value=0.0, max_value=0.12),
    cam_count=st.integers(min_value=2, max_value=4),
)
def test_height_never_exceeds_the_highest_road_point_under_the_cams(
    heights: list[float], spacing: float, half_length: float, cam_count: int
) -> None:
    road_x = np.arange(len(heights), dtype=np.float64) * spacing
    road = SampledRoad(road_x, np.array(heights))
    x = np.linspace(road_x[0] - 0.2, road_x[-1] + 0.2, 97)
    effective = tno_cams(cam_count).effective_road(road, x, half_length)
    reach = ELLIPS_SHIFT * half_length + TNO_CAM.window(ELLIPS_MAX_STEP)
    for position, height in zip(x, effective.height, strict=True):
        low, high = position - reach, position + reach
        inside = road.z[(road.x > low) & (road.x < high)]
        highest = max(float(np.max(road.height([low, high]))), *inside.tolist(), -math.inf)
        assert height <= highest + 1e-12
    assert np.all(effective.cam_heights.max(axis=0) >= effective.height - 1e-12)


# --------------------------------------------------------------------------- numerics and output


def test_curvature_is_exact_for_a_quadratic_on_a_non_uniform_grid() -> None:
    x = np.cumsum(np.linspace(0.001, 0.003, 50))
    values = 3.0 * x**2 - x + 0.2
    np.testing.assert_allclose(_second_derivative(x, values), 6.0, rtol=1e-6)


def test_curvature_is_zero_for_fewer_than_three_points() -> None:
    effective = tno_cams().effective_road(TriangleCleat(0.01, 0.1), [0.0, 0.01], HALF_LENGTH)
    np.testing.assert_array_equal(effective.curvature, 0.0)


def test_long_inputs_are_chunked_with_identical_results(monkeypatch: pytest.MonkeyPatch) -> None:
    import tiremodels.rigidring.envelope as envelope

    road = TrapezoidCleat(0.01, 0.05, 0.01, start=0.0)
    x = np.linspace(-0.3, 0.4, 701)
    whole = tno_cams().cam_heights(road, x, HALF_LENGTH)
    monkeypatch.setattr(envelope, "_CHUNK_BYTES", 8 * 239 * 3 * 7)
    np.testing.assert_array_equal(tno_cams().cam_heights(road, x, HALF_LENGTH), whole)


def test_to_frame_has_documented_columns_and_values() -> None:
    x = np.linspace(-0.3, 0.4, 71)
    effective = tno_cams(3).effective_road(TriangleCleat(0.01, 0.1), x, HALF_LENGTH)
    frame = effective.to_frame()
    assert list(frame.columns) == ["x", "w", "beta_y", "curvature", "cam_1", "cam_2", "cam_3"]
    np.testing.assert_array_equal(frame["w"].to_numpy(), effective.height)
    np.testing.assert_array_equal(frame["cam_3"].to_numpy(), effective.cam_heights[2])
    assert effective.cam_count == 3


def test_effective_road_arrays_are_read_only() -> None:
    effective = tno_cams().effective_road(FlatRoad(), np.linspace(0, 1, 11), HALF_LENGTH)
    with pytest.raises(ValueError, match="read-only"):
        effective.height[0] = 1.0


def test_effective_road_is_deterministic_and_accepts_any_road() -> None:
    road: Road = TriangleCleat(0.01, 0.1)
    x = np.linspace(-0.3, 0.4, 71)
    first = tno_cams().effective_road(road, x, HALF_LENGTH)
    second = tno_cams().effective_road(road, x, HALF_LENGTH)
    np.testing.assert_array_equal(first.height, second.height)
    np.testing.assert_array_equal(first.half_length, HALF_LENGTH)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("arguments", "field"),
    [
        ({"semi_length": 0.0, "semi_height": 0.3, "order": 2.0}, "semi_length"),
        ({"semi_length": 0.4, "semi_height": -0.3, "order": 2.0}, "semi_height"),
        ({"semi_length": 0.4, "semi_height": 0.3, "order": 0.0}, "order"),
        ({"semi_length": 0.4, "semi_height": math.nan, "order": 2.0}, "semi_height"),
    ],
)
def test_invalid_cam_shape_raises_naming_the_field(arguments: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        CamShape(**arguments)


def test_invalid_tir_values_raise_naming_the_tir_key() -> None:
    with pytest.raises(ValueError, match="ELLIPS_ORDER = -1 must be > 0"):
        CamShape.from_tir(UNLOADED_RADIUS, ELLIPS_LENGTH, ELLIPS_HEIGHT, -1.0)
    with pytest.raises(ValueError, match="UNLOADED_RADIUS"):
        CamShape.from_tir(0.0, ELLIPS_LENGTH, ELLIPS_HEIGHT, ELLIPS_ORDER)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"shift": 0.0}, "shift = 0 must be > 0"),
        ({"max_step": -0.01}, "max_step = -0.01 m must be > 0"),
        ({"cam_count": 1}, "cam_count = 1 must be >= 2"),
        ({"cam_count": 2.5}, "cam_count = 2.5 must be an integer"),
        ({"cam_count": True}, "cam_count = True must be an integer"),
    ],
)
def test_invalid_tandem_raises_naming_field_value_and_rule(
    arguments: dict[str, object], message: str
) -> None:
    values: dict[str, object] = {
        "cam": TNO_CAM,
        "shift": ELLIPS_SHIFT,
        "max_step": ELLIPS_MAX_STEP,
        **arguments,
    }
    with pytest.raises(ValueError, match=message):
        TandemCams(**values)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("x", "half_length", "resolution", "message"),
    [
        ([0.0, math.nan], HALF_LENGTH, 1e-3, r"x\[1\] = nan m must be finite"),
        ([[0.0, 1.0]], HALF_LENGTH, 1e-3, r"x has shape \(1, 2\); it must be 1-D"),
        ([0.0, 0.0], HALF_LENGTH, 1e-3, "x must be strictly increasing"),
        ([0.0, 1.0], -0.01, 1e-3, "half_length = -0.01 m must be >= 0"),
        ([0.0, 1.0], [0.05, math.inf], 1e-3, r"half_length\[1\] = inf m must be finite"),
        ([0.0, 1.0], [0.05, -0.05], 1e-3, r"half_length\[1\] = -0.05 m must be >= 0"),
        ([0.0, 1.0, 2.0], [0.05, 0.05], 1e-3, "half_length has shape"),
        ([0.0, 1.0], HALF_LENGTH, 0.0, "resolution = 0 m must be > 0"),
        ([0.0, 1.0], HALF_LENGTH, -1e-3, "resolution = -0.001 m must be > 0"),
    ],
)
def test_invalid_effective_road_inputs_raise_naming_field(
    x: ArrayLike, half_length: ArrayLike, resolution: float, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        tno_cams().effective_road(FlatRoad(), x, half_length, resolution)
