"""RigidRingTire: the checks of issue #3, each able to fail.

Reference numbers: REFERENCE.md section 2.3 (derived from the TNO MF-Swift 6.2 example values,
which the bundled 205_60R15.tir carries), and hand evaluations of the MF formula.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.signal import find_peaks

from tiremodels.model import UnknownParameterError, registered_models
from tiremodels.rigidring import RigidRingTire
from tiremodels.rigs import FreeRolling, Modal, RoadRun, SlipSweep, StaticLoad
from tiremodels.road import FlatRoad, TrapezoidCleat
from tiremodels.signals import amplitude_spectrum, find_peak

CLEAT = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)


@pytest.fixture(scope="module")
def tire() -> RigidRingTire:
    return RigidRingTire.example()


def test_rigid_ring_is_registered_for_the_contract_suite() -> None:
    assert registered_models()["rigid-ring"] is RigidRingTire


def test_parameters_expose_the_tir_keys_the_ring_uses(tire: RigidRingTire) -> None:
    names = set(tire.parameters)
    for key in ("ELLIPS_SHIFT", "ELLIPS_LENGTH", "ELLIPS_HEIGHT", "ELLIPS_ORDER",
                "ELLIPS_MAX_STEP", "Q_RA1", "Q_RA2", "FREQ_LONG", "FREQ_WINDUP", "DAMP_LONG",
                "DAMP_WINDUP", "DAMP_RESIDUAL", "DAMP_VLOW", "Q_BVX", "Q_BVT", "BELT_MASS",
                "BELT_IYY", "VERTICAL_STIFFNESS", "PKX1", "cam_count"):  # fmt: skip
        assert key in names, key
    assert tire.parameters["FREQ_LONG"] == pytest.approx(76.63)


def test_sidewall_constants_follow_the_documented_mapping(tire: RigidRingTire) -> None:
    # REFERENCE 2.3 [derived]: c_b = 1.785e6 N/m, k_b = 362 N s/m, c_btheta = 8.85e4 N m/rad,
    # c_rz = 2.38e5 N/m for the TNO tire
    constants = tire.constants()
    assert constants.c_bz == pytest.approx(1.785e6, rel=1e-3)
    assert constants.k_bz == pytest.approx(362.0, rel=2e-3)
    assert constants.c_bt == pytest.approx(8.85e4, rel=1e-3)
    assert constants.c_rz == pytest.approx(2.38e5, rel=2e-3)


def test_static_stiffness_equals_vertical_stiffness(tire: RigidRingTire) -> None:
    result = tire.run(StaticLoad(loads=(2000.0, 4000.0, 6000.0)))
    curve = result.curve
    np.testing.assert_allclose(curve["radial_stiffness"], 209651.5, rtol=0.01)
    np.testing.assert_allclose(curve["Fz"] / curve["deflection"], 209651.5, rtol=0.01)


def test_static_contact_length_is_twice_the_mf_half_length(tire: RigidRingTire) -> None:
    # REFERENCE 2.1 [derived]: TNO tire at 4000 N, a = 65.9 mm
    curve = tire.run(StaticLoad(loads=(4000.0,))).curve
    assert curve["contact_length"].iloc[0] == pytest.approx(2 * 0.0659, rel=2e-3)


def test_deflection_controlled_press_gives_the_same_curve(tire: RigidRingTire) -> None:
    by_load = tire.run(StaticLoad(loads=(4000.0,))).curve
    by_deflection = tire.run(StaticLoad(deflections=(float(by_load["deflection"].iloc[0]),))).curve
    assert by_deflection["Fz"].iloc[0] == pytest.approx(4000.0, rel=1e-6)


def test_loaded_rim_fixed_vertical_mode_is_sqrt_cbz_plus_crz_over_mb(tire: RigidRingTire) -> None:
    constants = tire.constants(load=4000.0)
    expected = math.sqrt((constants.c_bz + constants.c_rz) / constants.belt_mass) / (2 * math.pi)
    assert expected == pytest.approx(82.0, abs=0.6)  # REFERENCE 2.3: about 82 Hz
    modes = tire.run(Modal(load=4000.0)).modes
    vertical = modes[modes["label"] == "vertical"]
    assert len(vertical) == 1
    assert vertical["frequency"].iloc[0] == pytest.approx(expected, rel=0.01)


def test_unloaded_belt_modes_are_the_tir_frequencies(tire: RigidRingTire) -> None:
    modes = tire.run(Modal()).modes.set_index("label")
    assert modes.loc["fore-aft", "frequency"] == pytest.approx(76.63, rel=1e-6)
    assert modes.loc["vertical", "frequency"] == pytest.approx(76.63, rel=1e-6)
    assert modes.loc["fore-aft", "damping_ratio"] == pytest.approx(0.04881, rel=1e-6)


def test_loaded_modes_with_a_free_rim_include_both_rotations(tire: RigidRingTire) -> None:
    for speed in (0.0, 60 / 3.6):
        labels = list(tire.run(Modal(load=4000.0, speed=speed, rim="free")).modes["label"])
        assert sorted(labels) == ["fore-aft", "in-phase rotation", "vertical", "wind-up"]


def test_a_fixed_rim_leaves_one_rotation_the_tir_wind_up_frequency(tire: RigidRingTire) -> None:
    loaded = tire.run(Modal(load=4000.0)).modes
    assert len(loaded) == 3 and "in-phase rotation" not in set(loaded["label"])
    assert "vertical" in set(loaded["label"])  # fore-aft and rotation mix through the tread
    # unloaded, rim clamped: sqrt(c_bt / I_b) is FREQ_WINDUP (TNO 205/60R15: 67.73 Hz)
    unloaded = tire.run(Modal()).modes.set_index("label")
    assert unloaded.loc["wind-up", "frequency"] == pytest.approx(67.73, rel=1e-6)
    assert unloaded.loc["wind-up", "damping_ratio"] == pytest.approx(0.05157, rel=1e-6)
    free = tire.run(Modal(rim="free")).modes.set_index("label")
    assert free.loc["wind-up", "frequency"] > 67.73 * 1.05  # the rim turns against the belt


def test_in_phase_rotation_frequency_falls_as_rim_inertia_rises(tire: RigidRingTire) -> None:
    # REFERENCE 2.3: in-phase rotational mode 20-33 Hz for rim inertia 2.0-0.5 kg m^2
    def in_phase(inertia: float) -> float:
        modes = tire.with_parameters(rim_inertia=inertia).run(Modal(load=4000.0, rim="free"))
        modes = modes.modes
        return float(modes.loc[modes["label"] == "in-phase rotation", "frequency"].iloc[0])

    light, heavy = in_phase(0.5), in_phase(2.0)
    assert heavy < light
    assert 15.0 < heavy < 35.0 and 15.0 < light < 40.0


def test_free_decay_reproduces_damp_long(tire: RigidRingTire) -> None:
    decay = tire.free_vibration({"dx": 1e-3}, duration=0.3, sample_rate=8000.0)
    signal = decay["dx"].to_numpy()
    peaks, _ = find_peaks(signal)
    amplitudes = signal[peaks]
    cycles = len(amplitudes) - 1
    decrement = math.log(amplitudes[0] / amplitudes[-1]) / cycles
    damping = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert damping == pytest.approx(0.04881, rel=0.05)
    period = float(np.mean(np.diff(decay["t"].to_numpy()[peaks])))
    assert 1.0 / period == pytest.approx(76.63 * math.sqrt(1 - 0.04881**2), rel=0.01)


@pytest.mark.parametrize(
    ("kappa", "expected"),
    # Fx at 4000 N from the MF 6.2 chain evaluated by hand (tests/rigidring/test_magic_formula.py)
    [
        (-0.2, -3979.009),
        (-0.05, -3284.965),
        (-0.01, -837.888),
        (0.0, 18.791),
        (0.01, 873.980),
        (0.05, 3300.764),
        (0.2, 3977.580),
    ],
)
def test_slip_sweep_gives_the_mf_longitudinal_force(
    tire: RigidRingTire, kappa: float, expected: float
) -> None:
    table = tire.run(SlipSweep(speed=16.7, load=4000.0, slip_ratios=(kappa,))).table
    assert table["Fx"].iloc[0] == pytest.approx(expected, abs=0.01)
    assert table["My"].iloc[0] < 0.0  # rolling resistance, ISO-W


def test_free_rolling_radius_is_the_mf_effective_rolling_radius(tire: RigidRingTire) -> None:
    # MF 6.2 Re at rho = Fz0/Cz, low speed: 0.3135 * 0.9974 - (4000/209651.5) *
    # (0.2587 atan(8.39) + 0.07355) = 0.30411 m (hand evaluation)
    result = tire.run(FreeRolling(speed=1.0, load=4000.0))
    assert result.info["mf_effective_rolling_radius"] == pytest.approx(0.30411, abs=2e-5)
    kappa0 = result.info["slip_at_zero_Fx"]
    assert abs(result.table["Fx_residual"].iloc[0]) < 1e-6
    assert result.effective_rolling_radius == pytest.approx(0.30411 / (1 + kappa0), abs=2e-5)


def test_free_rolling_radius_grows_with_speed(tire: RigidRingTire) -> None:
    slow = tire.run(FreeRolling(speed=1.0, load=4000.0)).effective_rolling_radius
    fast = tire.run(FreeRolling(speed=40.0, load=4000.0)).effective_rolling_radius
    assert fast > slow


def _cleat_run(
    tire: RigidRingTire, speed_kph: float, distance: float | None = None, **options: object
) -> pd.DataFrame:
    speed = speed_kph / 3.6
    if distance is None:
        distance = 0.9 if speed_kph < 5 else 1.6
    rate = 500.0 if speed_kph < 5 else 2000.0
    rig = RoadRun(road=CLEAT, speed=speed, load=4000.0, start=0.6, distance=distance,
                  sample_rate=rate, **options)  # type: ignore[arg-type]  # fmt: skip
    return tire.run(rig).timeseries  # type: ignore[attr-defined, no-any-return]


def test_low_speed_cleat_raises_fz_with_fx_negative_climbing_positive_descending(
    tire: RigidRingTire,
) -> None:
    run = _cleat_run(tire, 1.12)
    before = run[run["x"] < 0.8]
    assert before["Fz"].to_numpy() == pytest.approx(4000.0, rel=1e-3)
    assert run["Fz"].max() > 5000.0
    climbing = run[(run["effective_slope"] > 0.05)]
    descending = run[(run["effective_slope"] < -0.05)]
    assert len(climbing) > 10 and len(descending) > 10
    assert (climbing["Fx"] < 0).all()
    assert (descending["Fx"] > 0).all()
    # quasi-static: on the first shoulder the contact force is the vertical stiffness times the
    # ring's compression normal to the effective plane, R0 - (z_axle - w) cos(beta_y)
    plateau = run[(run["x"] > 0.96) & (run["x"] < 0.99)]
    radius = tire.parameters["UNLOADED_RADIUS"]
    axle = radius - 4000.0 / tire.vertical_stiffness
    compression = radius - (axle - plateau["effective_height"]) * np.cos(plateau["effective_slope"])
    expected = tire.vertical_stiffness * compression
    np.testing.assert_allclose(plateau["contact_normal_force"], expected, rtol=0.02)


def test_at_60_kph_axle_forces_ring_at_the_models_own_frequencies(tire: RigidRingTire) -> None:
    run = _cleat_run(tire, 60.0)
    after = run[run["x"] > 1.25]  # free ringing once past the cleat
    rate = 2000.0
    modes = tire.run(Modal(load=4000.0, speed=60 / 3.6, rim="free")).modes.set_index("label")
    for column, label in (("Fz", "vertical"), ("Fx", "fore-aft")):
        signal = after[column].to_numpy() - after[column].mean()
        spectrum = amplitude_spectrum(signal, rate, window="hann", pad_to=16 * len(signal))
        peak = find_peak(spectrum, f_min=40.0, f_max=200.0)
        frequency = float(modes.loc[label, "frequency"])
        damping = float(modes.loc[label, "damping_ratio"])
        damped = frequency * math.sqrt(1.0 - damping**2)
        assert peak.frequency == pytest.approx(damped, rel=0.06), column


def test_cvodes_and_fixed_step_rk4_agree(tire: RigidRingTire) -> None:
    reference = _cleat_run(tire, 60.0)
    fast = _cleat_run(tire.with_solver(integrator="rk4"), 60.0)
    for column in ("Fx", "Fz", "My", "contact_normal_force"):
        scale = float(np.ptp(reference[column]))
        error = float(np.max(np.abs(fast[column] - reference[column])))
        assert error < 0.01 * scale, column  # stated tolerance: 1 % of the signal's range


def test_free_axle_carries_the_load_on_average(tire: RigidRingTire) -> None:
    run = _cleat_run(tire, 30.0, distance=12.0, axle="free")
    assert run["Fz"].iloc[0] == pytest.approx(4000.0, rel=1e-6)
    assert run["axle_z"].abs().max() > 1e-4  # the axle moves over the cleat
    settled = run[run["x"] > 10.0]  # the wheel hop (about 13 Hz) has died out
    assert settled["Fz"].to_numpy() == pytest.approx(4000.0, rel=0.005)
    assert settled["axle_z"].abs().max() < 5e-5  # back at its static height (0.05 mm)


def test_flat_road_run_stays_in_steady_rolling(tire: RigidRingTire) -> None:
    rig = RoadRun(road=FlatRoad(), speed=20.0, load=4000.0, duration=0.2, sample_rate=1000.0)
    run = tire.run(rig).timeseries
    np.testing.assert_allclose(run["Fz"], 4000.0, rtol=1e-6)
    assert np.ptp(run["Fx"]) < 1e-3


def test_more_cams_change_the_effective_road(tire: RigidRingTire) -> None:
    two = _cleat_run(tire, 1.12)
    three = _cleat_run(tire.with_parameters(cam_count=3.0), 1.12)
    assert not np.allclose(two["effective_height"], three["effective_height"])


def test_with_parameters_moves_the_vertical_mode(tire: RigidRingTire) -> None:
    base = tire.run(Modal()).modes.set_index("label").loc["vertical", "frequency"]
    stiffer = tire.with_parameters(FREQ_LONG=90.0)
    assert stiffer.run(Modal()).modes.set_index("label").loc["vertical", "frequency"] == (
        pytest.approx(90.0)
    )
    assert base == pytest.approx(76.63)
    assert stiffer.properties.value("FREQ_LONG") == 90.0


def test_bad_parameters_are_refused_with_their_name(tire: RigidRingTire) -> None:
    with pytest.raises(ValueError, match=r"cam_count = 2.5 must be a whole number >= 2"):
        tire.with_parameters(cam_count=2.5)
    with pytest.raises(ValueError, match="VERTICAL_STIFFNESS"):
        tire.with_parameters(VERTICAL_STIFFNESS=5.0e6)
    with pytest.raises(ValueError, match=r"BELT_MASS = -1 must be > 0"):
        tire.with_parameters(BELT_MASS=-1.0)
    with pytest.raises(UnknownParameterError, match="FREQ_LONG"):
        tire.with_parameters(FREQ_LONGG=1.0)


def test_stiffening_law_is_bounded(tire: RigidRingTire) -> None:
    # the Q_BVX law (docs/theory/rigid_ring.md) at most doubles the sidewall stiffness
    base = tire.constants(load=4000.0, speed=30.0).c_bx
    stiff = tire.with_parameters(Q_BVX=10.0).constants(load=4000.0, speed=30.0).c_bx
    assert base < stiff <= 2.0 * base
    standing = tire.with_parameters(Q_BVX=10.0).constants(load=4000.0, speed=0.0).c_bx
    assert standing == pytest.approx(base)


def test_numpy_equations_under_scipy_agree_with_casadi_cvodes(tire: RigidRingTire) -> None:
    # The equations are written once for both backends; the benchmark's baseline integrates the
    # NumPy form with solve_ivp. Both must give the same run.
    from scipy.integrate import solve_ivp

    from tiremodels.rigidring.backend import NUMPY
    from tiremodels.rigidring.equations import ring_derivatives

    rig = RoadRun(road=CLEAT, speed=60 / 3.6, load=4000.0, start=0.8, duration=0.08,
                  sample_rate=1000.0)  # fmt: skip
    prepared = tire.prepare_road_run(rig)
    grid, channels = prepared.road_grid, prepared.road_channels

    def road(x: float) -> tuple[float, float, float]:
        return tuple(float(np.interp(x, grid, channel)) for channel in channels)  # type: ignore[return-value]

    def rhs(_: float, state: np.ndarray) -> list[float]:
        return [float(v) for v in ring_derivatives(state, prepared.inputs, road, NUMPY)[0]]

    solution = solve_ivp(rhs, (0.0, rig.run_duration), prepared.initial_state,
                         t_eval=prepared.times, rtol=1e-8, atol=1e-10, max_step=1e-3)  # fmt: skip
    fz = [float(ring_derivatives(x, prepared.inputs, road, NUMPY)[1]["Fz"]) for x in solution.y.T]
    reference = tire.run(rig).timeseries["Fz"].to_numpy()  # type: ignore[attr-defined]
    np.testing.assert_allclose(fz, reference, atol=0.5)  # N, on a 4000-6300 N signal


def test_a_file_without_optional_mf_keys_takes_their_defaults() -> None:
    from tiremodels.data import tire_file
    from tiremodels.io.tir import parse_tir
    from tiremodels.properties import TireProperties

    lines = tire_file("205/60R15").read_text().splitlines()
    dropped = ("LMY ", "PPX1", "PPX2", "PPX3", "PPX4", "QSY7", "Q_BVX")
    text = "\n".join(line for line in lines if not line.startswith(dropped))
    tire = RigidRingTire(TireProperties.from_tir(parse_tir(text, source="reduced.tir")))
    assert tire.parameters["LMY"] == 1.0 and tire.parameters["PPX1"] == 0.0
    assert tire.parameters["QSY7"] == 1.0 and tire.parameters["Q_BVX"] == 0.0
    assert tire.with_parameters(PPX1=-0.3).parameters["PPX1"] == -0.3
    assert tire.run(StaticLoad(loads=(4000.0,))).curve["Fz"].iloc[0] == pytest.approx(4000.0)
