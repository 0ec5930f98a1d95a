"""Quasi-static rolling of the NPT: the friction cap, the kinematics and the free-rolling search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiremodels.npt.model import NPTTire
from tiremodels.npt.rolling import RollingSettings, _saturate
from tiremodels.rigs import FreeRolling


def test_friction_cap_sticks_below_and_slides_at_the_coulomb_limit() -> None:
    limit = np.full(3, 10.0)
    force, _, _, used = _saturate(np.array([1.0, 100.0, -1000.0]), limit, -np.ones(3), np.ones(3))
    assert force[0] == pytest.approx(1.0, rel=1e-5)  # |t| = L / 10: the trial force
    assert force[1] == pytest.approx(10.0, rel=1e-5)
    assert force[2] == pytest.approx(-10.0, rel=1e-6)
    assert np.all(used <= 1.0)
    off, d_x, d_z, share = _saturate(np.array([5.0]), np.array([0.0]), -np.ones(1), np.ones(1))
    assert off[0] == d_x[0] == d_z[0] == share[0] == 0.0  # off the road: no friction


@pytest.mark.parametrize("trial", [-25.0, -3.0, 0.5, 8.0, 40.0])
def test_friction_cap_derivatives_match_finite_differences(trial: float) -> None:
    limit, h = 10.0, 1e-6

    def force(t: float, lim: float) -> float:
        return float(_saturate(np.array([t]), np.array([lim]), -np.ones(1), np.ones(1))[0][0])

    _, d_trial, d_limit, _ = _saturate(np.array([trial]), np.array([limit]), np.ones(1), np.ones(1))
    assert d_trial[0] == pytest.approx(
        (force(trial + h, limit) - force(trial - h, limit)) / (2 * h), rel=1e-5, abs=1e-9
    )
    assert d_limit[0] == pytest.approx(
        (force(trial, limit + h) - force(trial, limit - h)) / (2 * h), rel=1e-5, abs=1e-9
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("steps_per_pitch", 3),
        ("window", 0.0),
        ("drift_tolerance", -1.0),
        ("contraction", 1.0),
        ("progress", "yes"),
    ],
)
def test_rolling_settings_name_the_bad_field(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        RollingSettings(**{field: value})


@pytest.fixture(scope="module")
def tire() -> NPTTire:
    return NPTTire.example()


def test_frictionless_rolling_carries_no_longitudinal_force_and_keeps_the_load(
    tire: NPTTire,
) -> None:
    frictionless = tire.with_parameters(friction=0.0)
    pressed = frictionless.press(0.02)
    problem = frictionless.system.rolling_problem(0.02, frictionless.rolling)
    state, rows = problem.roll(problem.start(pressed.u), 0.32, 3)
    static = float(np.sum(pressed.contact.normal_forces))
    assert state.theta == pytest.approx(3 * problem.step)
    for row in rows:
        assert row["Fx"] == 0.0
        assert float(row["Fz"]) == pytest.approx(static, rel=5e-3)  # spoke passage: +-0.1 %


@pytest.mark.parametrize(("rolling_radius", "sign"), [(0.30, 1.0), (0.34, -1.0)])
def test_spinning_faster_than_the_road_drives_and_slower_brakes(
    tire: NPTTire, rolling_radius: float, sign: float
) -> None:
    pressed = tire.press(0.02)
    problem = tire.system.rolling_problem(0.02, tire.rolling)
    # rho = V / Omega below the ~320 mm free-rolling radius: the wheel spins faster (driving)
    _, rows = problem.roll(problem.start(pressed.u), rolling_radius, 4)
    forces = np.array([float(row["Fx"]) for row in rows])
    assert np.all(sign * forces > 0.0)
    assert np.all(sign * np.diff(forces) > 0.0)  # the patch winds up as the wheel rolls on


def test_wind_up_against_a_held_road_pushes_the_tire_forward(tire: NPTTire) -> None:
    pressed = tire.press(0.02)
    problem = tire.system.rolling_problem(0.02, tire.rolling)
    assert problem.wind_stiffness(problem.start(pressed.u)) > 0.0


@pytest.mark.slow
def test_free_rolling_finds_zero_force_at_a_radius_between_the_loaded_and_the_free(
    tire: NPTTire,
) -> None:
    speed = 10.0 / 3.6
    result = tire.run(FreeRolling(speed=speed, deflection=0.02))
    row = result.table.iloc[0]
    radius = tire.geometry.outer_radius
    assert abs(row["Fx_residual"]) <= 2.0 * tire.rolling.drift_tolerance * row["Fz"]
    assert radius - 0.02 < row["effective_rolling_radius"] < radius
    assert row["omega_free"] == pytest.approx(speed / row["effective_rolling_radius"])
    assert math.isfinite(row["Fz"]) and row["Fz"] > 0.0
