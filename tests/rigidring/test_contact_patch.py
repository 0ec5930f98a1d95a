"""Specification of the contact patch half length and half width (REFERENCE 2.1)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from tiremodels.data import tire_file
from tiremodels.properties import TireProperties
from tiremodels.rigidring.backend import CASADI
from tiremodels.rigidring.contact_patch import contact_half_length, contact_half_width

# TNO 205/60R15, typed in from the file.
R0 = 0.3135
WIDTH = 0.205
Q_RA1, Q_RA2 = 0.6715, 0.7308
Q_RB1, Q_RB2 = 1.0588, -1.1863
NOMINAL_DEFLECTION = 4000.0 / 209651.5  # 19.08 mm at FNOMIN


def test_the_bundled_tire_has_the_typed_in_contact_patch_coefficients() -> None:
    properties = TireProperties.from_tir(tire_file("205/60R15"))
    assert properties.require("Q_RA1", "Q_RA2", "Q_RB1", "Q_RB2", "UNLOADED_RADIUS", "WIDTH") == {
        "Q_RA1": Q_RA1,
        "Q_RA2": Q_RA2,
        "Q_RB1": Q_RB1,
        "Q_RB2": Q_RB2,
        "UNLOADED_RADIUS": R0,
        "WIDTH": WIDTH,
    }


def test_contact_length_of_the_tno_tire_at_4000_n_is_131_8_mm() -> None:
    half_length = float(contact_half_length(NOMINAL_DEFLECTION, R0, Q_RA1, Q_RA2))
    assert half_length == pytest.approx(0.0659, abs=5e-5)
    assert 2 * half_length == pytest.approx(2 * 0.0659, abs=1e-4)


def test_contact_half_width_of_the_tno_tire_at_4000_n_is_70_6_mm() -> None:
    half_width = float(contact_half_width(NOMINAL_DEFLECTION, R0, WIDTH, Q_RB1, Q_RB2))
    assert half_width == pytest.approx(0.0706, abs=5e-5)


@pytest.mark.parametrize("deflection", [0.001, 0.01, 0.03])
def test_contact_patch_follows_the_besselink_formulas(deflection: float) -> None:
    relative = deflection / R0
    length = R0 * (Q_RA2 * relative + Q_RA1 * math.sqrt(relative))
    width = WIDTH * (Q_RB2 * relative + Q_RB1 * relative ** (1.0 / 3.0))
    assert float(contact_half_length(deflection, R0, Q_RA1, Q_RA2)) == pytest.approx(
        length, rel=1e-14
    )
    assert float(contact_half_width(deflection, R0, WIDTH, Q_RB1, Q_RB2)) == pytest.approx(
        width, rel=1e-14
    )


def test_no_deflection_or_a_lifted_tire_has_no_contact_patch() -> None:
    deflection = np.array([-0.01, -1e-9, 0.0])
    np.testing.assert_array_equal(contact_half_length(deflection, R0, Q_RA1, Q_RA2), 0.0)
    np.testing.assert_array_equal(contact_half_width(deflection, R0, WIDTH, Q_RB1, Q_RB2), 0.0)


def test_contact_patch_grows_with_deflection_and_keeps_the_array_shape() -> None:
    deflection = np.linspace(0.001, 0.04, 40).reshape(4, 10)
    length = contact_half_length(deflection, R0, Q_RA1, Q_RA2)
    width = contact_half_width(deflection, R0, WIDTH, Q_RB1, Q_RB2)
    assert length.shape == width.shape == (4, 10)
    assert np.all(np.diff(length.ravel()) > 0.0)
    assert np.all(np.diff(width.ravel()) > 0.0)
    assert np.ndim(contact_half_length(0.01, R0, Q_RA1, Q_RA2)) == 0


def test_contact_patch_on_casadi_symbols_equals_the_numpy_path() -> None:
    rho = ca.SX.sym("rho")
    function = ca.Function(
        "patch",
        [rho],
        [
            contact_half_length(rho, R0, Q_RA1, Q_RA2, CASADI),
            contact_half_width(rho, R0, WIDTH, Q_RB1, Q_RB2, CASADI),
        ],
    )
    for deflection in (-0.005, 0.0, 0.002, NOMINAL_DEFLECTION, 0.035):
        length, width = (float(value) for value in function(deflection))
        assert length == pytest.approx(
            float(contact_half_length(deflection, R0, Q_RA1, Q_RA2)), rel=1e-12, abs=1e-15
        )
        assert width == pytest.approx(
            float(contact_half_width(deflection, R0, WIDTH, Q_RB1, Q_RB2)), rel=1e-12, abs=1e-15
        )
