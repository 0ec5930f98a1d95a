"""Size designations give nominal geometry in SI units."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tiremodels.size import INCH, parse_size


@pytest.mark.parametrize(
    ("designation", "width", "rim_radius", "unloaded_radius"),
    [
        ("205/55R16", 0.205, 8 * INCH, 8 * INCH + 0.205 * 0.55),
        ("265/45 R21", 0.265, 10.5 * INCH, 10.5 * INCH + 0.265 * 0.45),
        ("205/60R15", 0.205, 7.5 * INCH, 7.5 * INCH + 0.205 * 0.60),
        ("P205/60R15 91V", 0.205, 7.5 * INCH, 7.5 * INCH + 0.205 * 0.60),
        ("225/40ZR18", 0.225, 9 * INCH, 9 * INCH + 0.225 * 0.40),
    ],
)
def test_metric_sizes_give_width_rim_and_unloaded_radius(
    designation: str, width: float, rim_radius: float, unloaded_radius: float
) -> None:
    size = parse_size(designation)
    assert size.width == pytest.approx(width)
    assert size.rim_radius == pytest.approx(rim_radius)
    assert size.unloaded_radius == pytest.approx(unloaded_radius)
    assert size.construction == "radial"


def test_tno_tire_radius_matches_its_size() -> None:
    # TNO_car205_60R15.tir: UNLOADED_RADIUS 0.3135, RIM_RADIUS 0.1905 (REFERENCE.md section 1)
    size = parse_size("205/60R15")
    assert size.unloaded_radius == pytest.approx(0.3135, abs=1e-4)
    assert size.rim_radius == pytest.approx(0.1905)


def test_npt_flotation_size_gives_the_x_tweel_geometry() -> None:
    # 26x9N14: outer diameter 660.4 mm, width 228.6 mm (REFERENCE.md section 5)
    size = parse_size("26x9N14")
    assert size.construction == "non-pneumatic"
    assert size.outer_diameter == pytest.approx(0.6604)
    assert size.width == pytest.approx(0.2286)
    assert size.rim_radius == pytest.approx(7 * INCH)


@pytest.mark.parametrize("bad", ["205-55R16", "R16", "", "26x9N30", "205/05R16"])
def test_bad_designations_say_what_is_expected(bad: str) -> None:
    with pytest.raises(ValueError, match=r"205/55R16|must"):
        parse_size(bad)


@given(st.text(max_size=30))
def test_any_text_parses_or_raises_value_error(text: str) -> None:
    try:
        size = parse_size(text)
    except ValueError:
        return
    assert 0 < size.rim_radius < size.unloaded_radius
