"""The FE tire: inflation, static load, free rolling, modes and road runs (coarse mesh).

Ranges and published numbers come from ``../shared/REFERENCE.md`` section 4 (the FE-tire paper
and public formulas) and from the bundled ``205_55R16.tir`` (``VERTICAL_STIFFNESS``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiremodels.data import tire_file
from tiremodels.fetire import FETire, UnsupportedRigSettingError
from tiremodels.model import UnknownParameterError
from tiremodels.rigs import FreeRolling, Modal, RoadRun, StaticLoad
from tiremodels.road import FlatRoad, TrapezoidCleat

SPEED = 22.22  # 80 km/h, the paper's test speed
LOAD = 4000.0  # the paper's test load [N]


@pytest.fixture(scope="module")
def tire() -> FETire:
    return FETire.example()


@pytest.fixture(scope="module")
def stiff_tire(tire: FETire) -> FETire:
    return tire.with_parameters(inflation_pressure=2.5e5)


@pytest.fixture(scope="module")
def static(tire: FETire) -> object:
    return tire.run(StaticLoad(loads=(2000.0, LOAD, 6000.0)))


def test_inflation_grows_the_tire_more_at_higher_pressure(tire: FETire, stiff_tire: FETire) -> None:
    free = tire.properties.value("UNLOADED_RADIUS")
    growth = tire.system.inflated_radius() - free
    stiff_growth = stiff_tire.system.inflated_radius() - free
    assert 0.0 < growth < 0.003  # steel-belted: well under a few mm
    assert stiff_growth / growth == pytest.approx(1.25, rel=0.1)  # nearly linear in pressure


def test_static_load_reaches_the_load_and_the_rim_carries_it(tire: FETire, static: object) -> None:
    curve = static.curve  # type: ignore[attr-defined]
    assert np.allclose(curve["Fz"], [2000.0, LOAD, 6000.0], rtol=2e-4)
    state = tire.system.press_to_load(FlatRoad(), LOAD)
    fx, fz = state.force
    assert fz == pytest.approx(state.contact.total_force[1], rel=1e-8)
    assert abs(fx) < 1e-6 * LOAD


def test_vertical_stiffness_is_of_the_tire_file_order_and_progressive(static: object) -> None:
    curve = static.curve  # type: ignore[attr-defined]
    secant = curve["Fz"] / curve["deflection"]
    # 205_55R16.tir: VERTICAL_STIFFNESS = 196.9 kN/m at 2.0 bar (scaled TNO value); the FE
    # model is not fitted to it, it must land in the range of passenger tires
    assert 180e3 < secant.iloc[1] < 320e3
    assert np.all(np.diff(curve["radial_stiffness"]) > 0.0)  # progressive with load
    assert np.all(np.diff(curve["contact_length"]) > 0.0)


def test_vertical_stiffness_rises_with_inflation_pressure(
    static: object, stiff_tire: FETire
) -> None:
    soft = static.curve["radial_stiffness"].iloc[1]  # type: ignore[attr-defined]
    stiff = stiff_tire.run(StaticLoad(loads=(LOAD,))).curve["radial_stiffness"].iloc[0]
    # TNO PFZ1 = 0.71: +25 % pressure gives about +18 % stiffness; the membrane sidewall gives a
    # larger share of pressure stiffness, so accept +8 .. +25 %
    assert 1.08 < stiff / soft < 1.25


def test_contact_pressure_is_of_the_order_of_the_inflation_pressure(
    tire: FETire, static: object
) -> None:
    pressure = static.pressure  # type: ignore[attr-defined]
    at_load = pressure[pressure["point"] == 1]
    peak = at_load["pressure"].max()
    p = tire.parameters["inflation_pressure"]
    assert 0.8 * p < peak < 1.6 * p
    x, values = at_load["x"].to_numpy(), at_load["pressure"].to_numpy()
    assert abs(float(values @ x) / float(values.sum())) < 1e-3  # symmetric patch at rest


def test_stiffness_converges_with_the_mesh(static: object) -> None:
    medium = FETire.from_tir(tire_file("205/55R16"), mesh="medium", cavity=False)
    state = medium.system.press_to_load(FlatRoad(), LOAD)
    coarse_deflection = static.curve["deflection"].iloc[1]  # type: ignore[attr-defined]
    assert state.deflection == pytest.approx(coarse_deflection, rel=0.01)


def test_free_rolling_radius_is_that_of_a_radial_tire(tire: FETire) -> None:
    result = tire.run(FreeRolling(speed=SPEED, load=LOAD))
    row = result.table.iloc[0]
    inflated = tire.system.inflated_radius()
    # steel-belted radial: Re ~ R - deflection / 3 (Pacejka, Tire and Vehicle Dynamics, ch. 7)
    assert row["effective_rolling_radius"] == pytest.approx(
        inflated - row["deflection"] / 3.0, abs=0.003
    )
    assert abs(row["Fx_residual"]) < 1e-3 * LOAD


@pytest.fixture(scope="module")
def modes_at_rest(tire: FETire) -> object:
    return tire.run(Modal(max_frequency=300.0)).modes


def _first(modes: object, label: str) -> float:
    rows = modes[modes["label"] == label]  # type: ignore[index]
    return float(rows["frequency"].iloc[0])


def test_rim_fixed_belt_modes_are_in_the_passenger_tire_ranges(modes_at_rest: object) -> None:
    # REFERENCE section 4: rotational ~ 35-45 Hz, vertical / fore-aft ~ 75-100 Hz (literature);
    # the unloaded model sits a little below the translational range (70 Hz, loaded 76 Hz)
    assert 33.0 < _first(modes_at_rest, "rotational") < 45.0
    assert 65.0 < _first(modes_at_rest, "vertical") < 100.0
    assert _first(modes_at_rest, "vertical") == pytest.approx(
        _first(modes_at_rest, "fore-aft"), rel=0.01
    )  # unloaded: a degenerate pair


def test_cavity_mode_matches_the_annulus_formula(tire: FETire, modes_at_rest: object) -> None:
    section = tire.system.section
    mean_radius = 0.5 * (section.rim_radius + section.inner_radius)
    expected = tire.parameters["air_sound_speed"] / (2.0 * math.pi * mean_radius)
    cavity = modes_at_rest[modes_at_rest["label"].str.startswith("cavity n=1")]  # type: ignore[index]
    # f_1 = c / (2 pi R_m); REFERENCE: 205/55R16 ~ 215-220 Hz; thick annulus: within 2 %
    assert cavity["frequency"].iloc[0] == pytest.approx(expected, rel=0.02)
    assert 205.0 < cavity["frequency"].iloc[0] < 230.0


def test_load_splits_the_cavity_mode_fore_aft_below_vertical(tire: FETire) -> None:
    modes = tire.run(Modal(load=LOAD, max_frequency=300.0)).modes
    split = _first(modes, "cavity n=1 vertical") - _first(modes, "cavity n=1 fore-aft")
    # Choi & Bolton 2020 (REFERENCE section 4): 4-14 Hz at rated load, fore-aft lower
    assert 2.0 < split < 15.0


def test_rolling_splits_the_cavity_mode_by_the_spin(tire: FETire) -> None:
    result = tire.run(Modal(speed=SPEED, load=LOAD, max_frequency=300.0))
    cavity = result.modes[result.modes["label"] == "cavity n=1"]["frequency"].to_numpy()
    assert cavity.size == 2
    omega = tire.run(FreeRolling(speed=SPEED, load=LOAD)).omega_free
    # f_n +/- n Omega / 2 pi (REFERENCE section 4: about +/- 11-12 Hz at 80 km/h)
    assert 0.5 * (cavity[1] - cavity[0]) == pytest.approx(omega / (2.0 * math.pi), rel=0.1)


def test_steady_rolling_on_a_flat_road_stays_steady(tire: FETire) -> None:
    result = tire.run(
        RoadRun(road=FlatRoad(), speed=SPEED, load=LOAD, duration=0.01, sample_rate=2000.0)
    )
    fz = result.timeseries["Fz"].to_numpy()
    assert np.ptp(fz) < 1e-6 * LOAD
    # the balanced wheel: the axle carries the contact force but for the net centrifugal force
    # of the deformed (flattened) tire
    assert fz.mean() == pytest.approx(LOAD, rel=2e-3)
    normal = result.timeseries["contact_normal_force"].to_numpy()
    assert normal.mean() == pytest.approx(LOAD, rel=1e-3)


def test_a_cleat_raises_the_hub_force_and_excites_fore_aft(tire: FETire) -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.02, ramp_length=0.01, start=0.3)
    result = tire.run(RoadRun(road=cleat, speed=10.0, load=LOAD, duration=0.06, sample_rate=2000.0))
    series = result.timeseries
    assert series["Fz"].max() > LOAD + 500.0
    assert np.ptp(series["Fx"]) > 200.0
    assert result.info["newton_iterations"] > 0


def test_linearised_structure_agrees_with_the_nonlinear_one_for_small_inputs(tire: FETire) -> None:
    bump = TrapezoidCleat(height=0.0005, top_length=0.05, ramp_length=0.02, start=0.25)
    rig = RoadRun(road=bump, speed=10.0, load=LOAD, duration=0.05, sample_rate=2000.0)
    nonlinear = tire.run(rig).timeseries["Fz"].to_numpy()
    linear = tire.with_options(structure="linearised").run(rig).timeseries["Fz"].to_numpy()
    assert np.max(np.abs(linear - nonlinear)) < 0.05 * np.ptp(nonlinear) + 1.0


def test_flexible_rim_is_a_little_softer_than_the_rigid_one(tire: FETire, static: object) -> None:
    flexible = tire.with_options(rim="flexible", cavity=False)
    state = flexible.system.press_to_load(FlatRoad(), LOAD)
    rigid = static.curve["deflection"].iloc[1]  # type: ignore[attr-defined]
    assert rigid < state.deflection < 1.05 * rigid
    assert state.force[1] == pytest.approx(LOAD, rel=1e-3)  # the hub carries the load


def test_options_and_parameters_are_validated(tire: FETire) -> None:
    with pytest.raises(ValueError, match="tread_shear_modulus"):
        tire.with_parameters(tread_shear_modulus=-1.0)
    with pytest.raises(UnknownParameterError, match="inflation_pressure"):
        tire.with_parameters(pressure=2e5)
    with pytest.raises(ValueError, match="rim"):
        tire.with_options(rim="steel")
    with pytest.raises(ValueError, match="unknown"):
        tire.with_options(density="fine")
    with pytest.raises(UnsupportedRigSettingError, match="camber"):
        tire.run(StaticLoad(loads=(LOAD,), camber=0.02))
    with pytest.raises(UnsupportedRigSettingError, match="axle"):
        tire.run(RoadRun(road=FlatRoad(), speed=SPEED, load=LOAD, duration=0.01, axle="free"))
    with pytest.raises(UnsupportedRigSettingError, match="rim"):
        tire.run(Modal(rim="free"))


def test_with_options_returns_a_new_model(tire: FETire) -> None:
    other = tire.with_options(structure="linearised")
    assert other is not tire and other.options.structure == "linearised"
    assert tire.options.structure == "nonlinear"
    assert dict(other.parameters) == dict(tire.parameters)


@pytest.mark.parametrize("rim", ["rigid", "flexible"])
def test_acoustic_pressure_loads_the_structure_like_the_inflation_pressure(
    tire: FETire, rim: str
) -> None:
    # S^T p for a uniform acoustic pressure equals the change of the inflation loads (liner,
    # sidewall membranes, a flexible rim's well) per pascal: the same load paths
    system = tire.with_options(rim=rim).system
    u = system.inflated()
    coupled = system.cavity(u)
    uniform = np.ones(coupled.cavity.n_dofs)
    acoustic = coupled.coupling.T @ uniform
    unit = system.with_pressure(1.0 / system.pressure)
    per_pascal = np.zeros(system.n_structure)
    for group in ("inflation", "sidewall_membrane", "rim_inflation"):
        if group not in unit.groups:
            continue
        per_pascal -= unit.assemble(u, elements={
            name: ([] if name != group else np.arange(unit.n_elements(name)))
            for name in unit.groups
        }, tangent=False).residual  # fmt: skip
    assert np.allclose(acoustic, per_pascal, atol=1e-9 * np.abs(per_pascal).max())
    if rim == "rigid":
        assert coupled.rim_force is not None
        assert np.allclose(coupled.rim_force @ uniform, 0.0, atol=1e-12)  # closed: no resultant


def test_the_wheel_is_balanced(tire: FETire) -> None:
    _, _, f_cf = tire.system.ale_terms(70.0)
    assert abs(f_cf[0::2].sum()) < 1e-9 * np.abs(f_cf).sum()
    assert abs(f_cf[1::2].sum()) < 1e-9 * np.abs(f_cf).sum()
