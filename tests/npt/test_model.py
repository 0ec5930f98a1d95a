"""The NPT's static press: force, stiffness and footprint against deflection (coarse mesh)."""

from __future__ import annotations

import numpy as np
import pytest

from tiremodels.model import UnsupportedRigError
from tiremodels.npt import NPTTire
from tiremodels.rigs import Modal, StaticLoad, StaticLoadResult


@pytest.fixture(scope="module")
def tire() -> NPTTire:
    return NPTTire.example()


@pytest.fixture(scope="module")
def curve(tire: NPTTire) -> StaticLoadResult:
    result = tire.run(StaticLoad(deflections=(0.005, 0.010, 0.020)))
    assert isinstance(result, StaticLoadResult)
    return result


def test_force_grows_and_the_radial_stiffness_softens_with_deflection(
    curve: StaticLoadResult,
) -> None:
    table = curve.curve
    assert np.all(np.diff(table["Fz"]) > 0)
    # the paper (seeds/002, section 4.1): "the radial stiffness of the tire decreases with an
    # increasing displacement" (a softening spring)
    assert np.all(np.diff(table["radial_stiffness"]) < 0)
    assert np.all(np.diff(table["contact_length"]) > 0)
    # the default spoke thickness is calibrated on the paper's largest test force, 3563.5 N
    # (seeds/002 section 2.2), read at the 20 mm of its rolling study (section 4)
    assert table["Fz"].iloc[2] == pytest.approx(3563.5, rel=0.02)
    geometry = NPTTire.example().geometry
    np.testing.assert_allclose(
        table["contact_area"],
        table["contact_length"] * geometry.width * geometry.tread_coverage,
        rtol=1e-12,
    )
    pressure = curve.pressure
    assert pressure is not None and (pressure["pressure"] >= 0).all()
    assert set(pressure["point"]) == {0, 1, 2}


def test_markers_move_with_the_hub_at_one_end_and_the_road_at_the_other(tire: NPTTire) -> None:
    state = tire.press(0.010)
    left, right = (tire.marker_displacements(state, spoke) for spoke in (0, 1))
    assert list(left["marker"]) == ["I", "II", "III", "IV", "V"]
    assert left["dY"].iloc[0] == pytest.approx(0.010, abs=1e-4)  # bonded to the held hub
    assert abs(left["dY"].iloc[-1]) < 1e-3  # on the shear band pressed onto the road
    np.testing.assert_allclose(left["dX"], -right["dX"], atol=1e-9)  # the pair is symmetric
    assert left["dX"].iloc[2] < 0  # the left spoke of the "()" pair bows further out
    with pytest.raises(ValueError, match=r"spoke = 99 must be in \[0, 47\]"):
        tire.marker_displacements(state, 99)


def test_the_linearised_stiffness_is_the_derivative_of_the_force(tire: NPTTire) -> None:
    state = tire.press(0.010)
    step = 1e-5
    above, below = tire.press(0.010 + step, state), tire.press(0.010 - step, state)
    rise = np.sum(above.contact.normal_forces) - np.sum(below.contact.normal_forces)
    difference = rise / (2 * step)
    assert tire.system.radial_stiffness(state) == pytest.approx(difference, rel=5e-3)


def test_a_load_controlled_press_finds_its_load_and_thinner_spokes_are_softer(
    tire: NPTTire,
) -> None:
    nominal = tire.run(StaticLoad(loads=(3563.5,))).curve  # type: ignore[attr-defined]
    assert nominal["Fz"].iloc[0] == pytest.approx(3563.5, rel=1e-4)
    thinner = tire.with_parameters(spoke_thickness=0.0014)
    assert thinner.geometry.spoke_thickness == 0.0014 and tire.geometry.spoke_thickness == 0.0017
    softer = thinner.run(StaticLoad(loads=(3563.5,))).curve  # type: ignore[attr-defined]
    assert softer["deflection"].iloc[0] > nominal["deflection"].iloc[0]


def test_road_runs_and_modes_are_not_supported(tire: NPTTire) -> None:
    with pytest.raises(UnsupportedRigError, match="SlipSweep"):
        tire.run(Modal(max_frequency=100.0))
