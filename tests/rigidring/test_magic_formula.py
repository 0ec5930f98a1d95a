"""Specification of the MF 6.1/6.2 pieces of the rigid ring: Fx0, Kxk, My and Re.

Reference values are worked out here step by step in plain floats, with the coefficient numbers
typed in from the TNO 205/60R15 file (``tiremodels/data/tires/205_60R15.tir``), not via the module.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from tiremodels.data import tire_file
from tiremodels.properties import MissingPropertyError, TireProperties
from tiremodels.rigidring.backend import CASADI
from tiremodels.rigidring.magic_formula import (
    LongitudinalCoefficients,
    RollingCoefficients,
    RollingRadiusCoefficients,
    effective_rolling_radius,
    longitudinal_force,
    longitudinal_slip_stiffness,
    rolling_resistance_moment,
)

SLIP_RATIOS = (-0.2, -0.05, -0.01, 0.0, 0.01, 0.05, 0.2)

# TNO 205/60R15 (MF-Swift 6.2 example), typed in from the file.
R0 = 0.3135
FZ0 = 4000.0
CZ = 209651.5
NOMPRES = 220000.0
V0 = 16.7


@pytest.fixture(scope="module")
def properties() -> TireProperties:
    return TireProperties.from_tir(tire_file("205/60R15"))


@pytest.fixture(scope="module")
def longitudinal(properties: TireProperties) -> LongitudinalCoefficients:
    return LongitudinalCoefficients.from_properties(properties)


@pytest.fixture(scope="module")
def rolling(properties: TireProperties) -> RollingCoefficients:
    return RollingCoefficients.from_properties(properties)


@pytest.fixture(scope="module")
def radius(properties: TireProperties) -> RollingRadiusCoefficients:
    return RollingRadiusCoefficients.from_properties(properties)


def hand_fx(kappa: float, fz: float) -> float:
    """The MF 6.1 pure longitudinal chain, by hand, TNO numbers, nominal pressure, no camber."""
    pcx1, pdx1, pdx2 = 1.579, 1.0422, -0.0827
    pex1, pex2, pex3, pex4 = 0.11185, 0.3127, 0.0, 0.001603
    pkx1, pkx2, pkx3 = 21.69, 13.774, -0.4119
    phx1, phx2 = 0.00021585, 0.0011538
    pvx1, pvx2 = 1.5973e-05, 0.0001043
    dfz = (fz - 4000.0) / 4000.0
    shx = phx1 + phx2 * dfz
    kx = kappa + shx
    cx = pcx1
    mux = pdx1 + pdx2 * dfz
    dx = mux * fz
    sign_kx = (kx > 0) - (kx < 0)
    ex = min((pex1 + pex2 * dfz + pex3 * dfz**2) * (1.0 - pex4 * sign_kx), 1.0)
    kxk = fz * (pkx1 + pkx2 * dfz) * math.exp(pkx3 * dfz)
    bx = kxk / (cx * dx)
    svx = fz * (pvx1 + pvx2 * dfz)
    bk = bx * kx
    return dx * math.sin(cx * math.atan(bk - ex * (bk - math.atan(bk)))) + svx


def without_asymmetry(coefficients: LongitudinalCoefficients) -> LongitudinalCoefficients:
    return dataclasses.replace(coefficients, phx1=0.0, phx2=0.0, pvx1=0.0, pvx2=0.0, pex4=0.0)


# ------------------------------------------------------------------------------------------------
# coefficients from a parameter set


def test_longitudinal_coefficients_are_read_from_the_tir_keys(
    longitudinal: LongitudinalCoefficients,
) -> None:
    assert longitudinal.pkx1 == 21.69
    assert longitudinal.pex4 == 0.001603
    assert longitudinal.ppx4 == 0.06447
    assert longitudinal.lmux == 1.0
    assert longitudinal.fnomin == FZ0
    assert longitudinal.nompres == NOMPRES


def test_missing_pressure_terms_default_to_zero_and_missing_scalings_to_one(
    properties: TireProperties,
) -> None:
    table = {k: v for k, v in properties.longitudinal.items() if not k.startswith("PPX")}
    reduced = dataclasses.replace(properties, longitudinal=table, scaling={})
    coefficients = LongitudinalCoefficients.from_properties(reduced)
    assert (coefficients.ppx1, coefficients.ppx2, coefficients.ppx3, coefficients.ppx4) == (
        0.0,
    ) * 4
    assert coefficients.lkx == 1.0
    assert coefficients.lfzo == 1.0


def test_missing_required_coefficients_raise_the_properties_missing_error(
    properties: TireProperties,
) -> None:
    table = {k: v for k, v in properties.longitudinal.items() if k != "PKX1"}
    with pytest.raises(MissingPropertyError, match="PKX1"):
        LongitudinalCoefficients.from_properties(
            dataclasses.replace(properties, longitudinal=table)
        )
    with pytest.raises(MissingPropertyError, match="QSY1"):
        RollingCoefficients.from_properties(TireProperties.from_size("205/60R15"))
    with pytest.raises(MissingPropertyError, match="BREFF"):
        RollingRadiusCoefficients.from_properties(TireProperties.from_size("205/60R15"))


def test_rolling_and_radius_coefficients_are_read_from_the_tir_keys(
    rolling: RollingCoefficients, radius: RollingRadiusCoefficients
) -> None:
    assert (rolling.qsy1, rolling.qsy7, rolling.qsy8, rolling.longvl) == (
        0.00702,
        0.9008,
        -0.4089,
        V0,
    )
    assert (radius.q_re0, radius.q_v1, radius.breff, radius.dreff, radius.freff) == (
        0.9974,
        0.0007724,
        8.39,
        0.2587,
        0.07355,
    )
    assert (radius.vertical_stiffness, radius.pfz1) == (CZ, 0.7097)


# ------------------------------------------------------------------------------------------------
# pure longitudinal force


@pytest.mark.parametrize("fz", [4000.0, 2000.0])
@pytest.mark.parametrize("kappa", SLIP_RATIOS)
def test_fx_matches_the_hand_worked_magic_formula_chain(
    longitudinal: LongitudinalCoefficients, kappa: float, fz: float
) -> None:
    assert float(longitudinal_force(kappa, fz, longitudinal)) == pytest.approx(
        hand_fx(kappa, fz), rel=1e-9, abs=1e-9
    )


def test_fx_of_the_tno_tire_at_nominal_load_has_the_published_shape(
    longitudinal: LongitudinalCoefficients,
) -> None:
    fx = longitudinal_force(np.array(SLIP_RATIOS), FZ0, longitudinal)
    assert fx == pytest.approx(
        [-3979.009, -3284.965, -837.888, 18.791, 873.980, 3300.764, 3977.580], abs=1e-3
    )


def test_fx_keeps_the_shape_of_numpy_inputs(longitudinal: LongitudinalCoefficients) -> None:
    assert np.ndim(longitudinal_force(0.05, FZ0, longitudinal)) == 0
    kappa = np.linspace(-0.3, 0.3, 12).reshape(3, 4)
    load = np.full((3, 4), 3000.0)
    fx = longitudinal_force(kappa, load, longitudinal)
    assert fx.shape == (3, 4)
    assert fx[1, 2] == pytest.approx(float(longitudinal_force(kappa[1, 2], 3000.0, longitudinal)))


def test_fx_on_casadi_symbols_equals_the_numpy_path(longitudinal: LongitudinalCoefficients) -> None:
    kappa, fz, p, gamma = (ca.SX.sym(name) for name in ("kappa", "fz", "p", "gamma"))
    function = ca.Function(
        "fx", [kappa, fz, p, gamma], [longitudinal_force(kappa, fz, longitudinal, p, gamma, CASADI)]
    )
    for k, load, pressure, camber in [
        (-0.2, 4000.0, 220000.0, 0.0),
        (0.0, 2000.0, 250000.0, 0.02),
        (0.03, 6000.0, 180000.0, -0.05),
        (0.5, 0.0, 220000.0, 0.0),
    ]:
        symbolic = float(function(k, load, pressure, camber))
        numeric = float(longitudinal_force(k, load, longitudinal, pressure, camber))
        assert symbolic == pytest.approx(numeric, rel=1e-12, abs=1e-12)


def test_fx_is_odd_in_slip_when_shifts_and_pex4_are_zero(
    longitudinal: LongitudinalCoefficients,
) -> None:
    symmetric = without_asymmetry(longitudinal)
    kappa = np.array([0.01, 0.05, 0.2, 0.6])
    for fz in (2000.0, 4000.0, 6000.0):
        forward = longitudinal_force(kappa, fz, symmetric)
        backward = longitudinal_force(-kappa, fz, symmetric)
        np.testing.assert_allclose(backward, -forward, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    "asymmetry", [{"phx1": 0.01}, {"phx2": 0.01}, {"pvx1": 0.01}, {"pvx2": 0.01}, {"pex4": 0.3}]
)
def test_each_shift_and_pex4_breaks_the_odd_symmetry(
    longitudinal: LongitudinalCoefficients, asymmetry: dict[str, float]
) -> None:
    coefficients = dataclasses.replace(without_asymmetry(longitudinal), **asymmetry)
    fz = 5000.0  # dfz != 0 so that the PHX2 and PVX2 terms act
    sums = longitudinal_force(np.array([0.02, 0.1]), fz, coefficients) + longitudinal_force(
        np.array([-0.02, -0.1]), fz, coefficients
    )
    assert np.max(np.abs(sums)) > 1.0


def test_fx_saturates_at_the_peak_friction_times_load(
    longitudinal: LongitudinalCoefficients,
) -> None:
    kappa = np.linspace(0.0, 1.0, 200001)
    for fz in (2000.0, 4000.0):
        dfz = (fz - FZ0) / FZ0
        peak = (1.0422 - 0.0827 * dfz) * fz  # Dx = mux Fz
        vertical_shift = fz * (1.5973e-05 + 0.0001043 * dfz)
        fx = longitudinal_force(kappa, fz, longitudinal)
        assert fx.max() == pytest.approx(peak + vertical_shift, rel=1e-8)
        assert fx[-1] < 0.99 * peak  # falls beyond the peak (Cx > 1)


def test_zero_or_negative_load_gives_zero_force(longitudinal: LongitudinalCoefficients) -> None:
    fx = longitudinal_force(np.array(SLIP_RATIOS), 0.0, longitudinal)
    assert np.all(fx == 0.0)
    assert float(longitudinal_force(0.1, -500.0, longitudinal)) == 0.0
    kappa, fz = ca.SX.sym("kappa"), ca.SX.sym("fz")
    function = ca.Function(
        "fx", [kappa, fz], [longitudinal_force(kappa, fz, longitudinal, ops=CASADI)]
    )
    assert float(function(0.1, 0.0)) == 0.0


def test_camber_lowers_the_friction_through_pdx3(longitudinal: LongitudinalCoefficients) -> None:
    cambered = dataclasses.replace(longitudinal, pdx3=10.0)
    kappa = np.linspace(0.0, 1.0, 20001)
    ratio = (
        longitudinal_force(kappa, FZ0, cambered, camber=0.1).max()
        / longitudinal_force(kappa, FZ0, cambered).max()
    )
    assert ratio == pytest.approx(1.0 - 10.0 * 0.1**2, rel=1e-5)


# ------------------------------------------------------------------------------------------------
# slip stiffness and inflation pressure


def test_slip_stiffness_at_nominal_load_is_pkx1_times_nominal_load(
    longitudinal: LongitudinalCoefficients,
) -> None:
    assert float(longitudinal_slip_stiffness(FZ0, longitudinal)) == pytest.approx(
        21.69 * 4000.0, rel=1e-9
    )


def test_slip_stiffness_is_the_slope_of_fx_at_zero_slip_without_shifts(
    longitudinal: LongitudinalCoefficients,
) -> None:
    symmetric = without_asymmetry(longitudinal)
    step = 1e-7
    for fz in (2000.0, 4000.0, 6000.0):
        slope = (
            longitudinal_force(step, fz, symmetric) - longitudinal_force(-step, fz, symmetric)
        ) / (2 * step)
        assert slope == pytest.approx(float(longitudinal_slip_stiffness(fz, symmetric)), rel=1e-6)


def test_slip_stiffness_on_casadi_symbols_equals_the_numpy_path(
    longitudinal: LongitudinalCoefficients,
) -> None:
    fz, p = ca.SX.sym("fz"), ca.SX.sym("p")
    function = ca.Function(
        "kxk", [fz, p], [longitudinal_slip_stiffness(fz, longitudinal, p, CASADI)]
    )
    for load, pressure in [(4000.0, 220000.0), (1500.0, 260000.0), (7000.0, 190000.0)]:
        assert float(function(load, pressure)) == pytest.approx(
            float(longitudinal_slip_stiffness(load, longitudinal, pressure)), rel=1e-12
        )


def test_nominal_pressure_gives_the_same_force_as_no_pressure(
    longitudinal: LongitudinalCoefficients,
) -> None:
    kappa = np.array(SLIP_RATIOS)
    np.testing.assert_array_equal(
        longitudinal_force(kappa, 3000.0, longitudinal, NOMPRES),
        longitudinal_force(kappa, 3000.0, longitudinal),
    )


def test_a_changed_pressure_scales_the_slip_stiffness_by_the_ppx_polynomial(
    longitudinal: LongitudinalCoefficients,
) -> None:
    pressure = 260000.0
    dpi = (pressure - 220000.0) / 220000.0
    expected = 1.0 + (-0.3489) * dpi + 0.382 * dpi**2
    for fz in (2000.0, 4000.0):
        ratio = longitudinal_slip_stiffness(
            fz, longitudinal, pressure
        ) / longitudinal_slip_stiffness(fz, longitudinal)
        assert ratio == pytest.approx(expected, rel=1e-12)


def test_a_changed_pressure_scales_the_peak_friction_by_the_ppx_polynomial(
    longitudinal: LongitudinalCoefficients,
) -> None:
    pressure = 180000.0
    dpi = (pressure - 220000.0) / 220000.0
    expected = 1.0 + (-0.09634) * dpi + 0.06447 * dpi**2
    symmetric = without_asymmetry(longitudinal)
    kappa = np.linspace(0.0, 1.0, 200001)
    ratio = (
        longitudinal_force(kappa, FZ0, symmetric, pressure).max()
        / longitudinal_force(kappa, FZ0, symmetric).max()
    )
    assert ratio == pytest.approx(expected, rel=1e-8)


def test_a_pressure_without_a_nominal_pressure_is_an_error(
    longitudinal: LongitudinalCoefficients,
) -> None:
    coefficients = dataclasses.replace(longitudinal, nompres=None)
    with pytest.raises(ValueError, match="NOMPRES"):
        longitudinal_force(0.1, FZ0, coefficients, 200000.0)


# ------------------------------------------------------------------------------------------------
# rolling resistance moment


def hand_my(fz: float, vx: float, fx: float = 0.0, pressure: float = NOMPRES) -> float:
    """MF 6.1 My by hand (TNO numbers), sign(Vx) for a speed well away from 0."""
    qsy1, qsy2, qsy3, qsy4, qsy7, qsy8 = 0.00702, 0.0, 0.001515, 8.514e-05, 0.9008, -0.4089
    resistance = qsy1 + qsy2 * fx / FZ0 + qsy3 * abs(vx / V0) + qsy4 * (vx / V0) ** 4
    return (
        -R0
        * FZ0
        * resistance
        * (fz / FZ0) ** qsy7
        * (pressure / NOMPRES) ** qsy8
        * math.copysign(1.0, vx)
    )


def test_rolling_resistance_moment_matches_the_hand_computation(
    rolling: RollingCoefficients,
) -> None:
    for fz, vx, pressure in [
        (4000.0, 10.0, NOMPRES),
        (2500.0, 30.0, 250000.0),
        (6000.0, 1.0, NOMPRES),
    ]:
        assert float(
            rolling_resistance_moment(fz, vx, 0.0, R0, rolling, pressure)
        ) == pytest.approx(hand_my(fz, vx, pressure=pressure), rel=1e-12)
    assert float(rolling_resistance_moment(FZ0, 10.0, 0.0, R0, rolling)) == pytest.approx(
        -9.95442, abs=1e-5
    )


def test_rolling_resistance_moment_is_negative_rolling_forward_and_positive_backward(
    rolling: RollingCoefficients,
) -> None:
    speeds = np.array([0.5, 5.0, 20.0, 40.0])
    forward = rolling_resistance_moment(FZ0, speeds, 0.0, R0, rolling)
    backward = rolling_resistance_moment(FZ0, -speeds, 0.0, R0, rolling)
    assert forward.shape == (4,)
    assert np.all(forward < 0.0)
    np.testing.assert_allclose(backward, -forward, rtol=1e-12)
    assert float(rolling_resistance_moment(FZ0, 0.0, 0.0, R0, rolling)) == 0.0


def test_rolling_resistance_moment_scales_with_the_load_exponent_qsy7(
    rolling: RollingCoefficients,
) -> None:
    ratio = rolling_resistance_moment(2 * FZ0, 10.0, 0.0, R0, rolling) / rolling_resistance_moment(
        FZ0, 10.0, 0.0, R0, rolling
    )
    assert ratio == pytest.approx(2.0**0.9008, rel=1e-12)
    assert float(rolling_resistance_moment(0.0, 10.0, 0.0, R0, rolling)) == 0.0


def test_rolling_resistance_moment_depends_on_fx_through_qsy2(rolling: RollingCoefficients) -> None:
    with_qsy2 = dataclasses.replace(rolling, qsy2=0.01)
    change = rolling_resistance_moment(
        FZ0, 10.0, 2000.0, R0, with_qsy2
    ) - rolling_resistance_moment(FZ0, 10.0, 0.0, R0, with_qsy2)
    assert change == pytest.approx(-R0 * FZ0 * 0.01 * 2000.0 / FZ0, rel=1e-12)


def test_rolling_resistance_moment_on_casadi_symbols_equals_the_numpy_path(
    rolling: RollingCoefficients,
) -> None:
    fz, vx, fx, p = (ca.SX.sym(name) for name in ("fz", "vx", "fx", "p"))
    function = ca.Function(
        "my", [fz, vx, fx, p], [rolling_resistance_moment(fz, vx, fx, R0, rolling, p, CASADI)]
    )
    for args in [
        (4000.0, 10.0, 0.0, 220000.0),
        (2000.0, -3.0, 500.0, 250000.0),
        (5000.0, 0.004, -800.0, 2e5),
    ]:
        assert float(function(*args)) == pytest.approx(
            float(rolling_resistance_moment(args[0], args[1], args[2], R0, rolling, args[3])),
            rel=1e-12,
        )


# ------------------------------------------------------------------------------------------------
# effective rolling radius


def hand_re(deflection: float, spin: float) -> float:
    q_re0, q_v1, breff, dreff, freff = 0.9974, 7.724e-4, 8.39, 0.2587, 0.07355
    free_radius = R0 * (q_re0 + q_v1 * (R0 * spin / V0) ** 2)
    rho_fz0 = FZ0 / CZ
    rho_d = deflection / rho_fz0
    return free_radius - rho_fz0 * (dreff * math.atan(breff * rho_d) + freff * rho_d)


def test_effective_rolling_radius_at_nominal_load_matches_the_hand_computation(
    radius: RollingRadiusCoefficients,
) -> None:
    nominal_deflection = FZ0 / CZ
    re = float(effective_rolling_radius(nominal_deflection, 1.0, R0, radius))
    assert re == pytest.approx(hand_re(nominal_deflection, 1.0), rel=1e-12)
    assert re == pytest.approx(0.3041, abs=1e-4)
    assert float(effective_rolling_radius(0.01, 60.0, R0, radius)) == pytest.approx(
        hand_re(0.01, 60.0), rel=1e-12
    )


def test_effective_rolling_radius_decreases_with_deflection(
    radius: RollingRadiusCoefficients,
) -> None:
    re = effective_rolling_radius(np.linspace(0.0, 0.04, 41), 30.0, R0, radius)
    assert re.shape == (41,)
    assert np.all(np.diff(re) < 0.0)


def test_effective_rolling_radius_increases_with_speed(radius: RollingRadiusCoefficients) -> None:
    re = effective_rolling_radius(FZ0 / CZ, np.array([0.0, 30.0, 60.0, 120.0]), R0, radius)
    assert np.all(np.diff(re) > 0.0)
    backward = effective_rolling_radius(FZ0 / CZ, -60.0, R0, radius)
    assert float(backward) == pytest.approx(float(re[2]), rel=1e-15)


def test_inflation_pressure_changes_re_through_the_vertical_stiffness(
    radius: RollingRadiusCoefficients,
) -> None:
    pressure = 260000.0
    stiffer = CZ * (1.0 + 0.7097 * (pressure - NOMPRES) / NOMPRES)
    rho_fz0 = FZ0 / stiffer
    rho_d = 0.015 / rho_fz0
    expected = R0 * 0.9974 - rho_fz0 * (0.2587 * math.atan(8.39 * rho_d) + 0.07355 * rho_d)
    re = effective_rolling_radius(0.015, 0.0, R0, radius, inflation_pressure=pressure)
    assert float(re) == pytest.approx(expected, rel=1e-12)
    nominal = effective_rolling_radius(0.015, 0.0, R0, radius, inflation_pressure=NOMPRES)
    assert float(nominal) == float(effective_rolling_radius(0.015, 0.0, R0, radius))


def test_effective_rolling_radius_on_casadi_symbols_equals_the_numpy_path(
    radius: RollingRadiusCoefficients,
) -> None:
    rho, omega, p = ca.SX.sym("rho"), ca.SX.sym("omega"), ca.SX.sym("p")
    function = ca.Function(
        "re",
        [rho, omega, p],
        [effective_rolling_radius(rho, omega, R0, radius, CASADI, inflation_pressure=p)],
    )
    for deflection, spin, pressure in [(0.019, 10.0, 220000.0), (0.005, -80.0, 250000.0)]:
        assert float(function(deflection, spin, pressure)) == pytest.approx(
            float(
                effective_rolling_radius(deflection, spin, R0, radius, inflation_pressure=pressure)
            ),
            rel=1e-12,
        )


def test_curvature_factor_is_limited_to_one(longitudinal: LongitudinalCoefficients) -> None:
    kappa = np.array([-0.3, -0.02, 0.02, 0.3])
    limited = dataclasses.replace(longitudinal, pex1=1.0, pex2=0.0, pex3=0.0, pex4=0.0)
    beyond = dataclasses.replace(limited, pex1=3.0)
    np.testing.assert_array_equal(
        longitudinal_force(kappa, 3000.0, beyond), longitudinal_force(kappa, 3000.0, limited)
    )
