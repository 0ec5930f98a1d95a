"""Rig specifications validate themselves and are hashable; results keep to their schema."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tiremodels.rigs import (
    FreeRolling,
    Modal,
    ModalResult,
    ResultSchemaError,
    RoadRun,
    RoadRunResult,
    SlipSweep,
    StaticLoad,
    StaticLoadResult,
    result_type_for,
)
from tiremodels.road import FlatRoad, TrapezoidCleat


def test_static_load_takes_loads_or_deflections_but_not_both() -> None:
    assert StaticLoad(loads=(1000.0, 2000.0)).controlled == "load"
    assert StaticLoad(deflections=[0.01, 0.02]).targets == (0.01, 0.02)
    with pytest.raises(ValueError, match="exactly one of loads or deflections"):
        StaticLoad(loads=(1.0,), deflections=(0.01,))
    with pytest.raises(ValueError, match="exactly one"):
        StaticLoad()


def test_static_load_error_names_the_field_the_value_and_the_rule() -> None:
    with pytest.raises(ValueError, match=r"loads\[1\] = -5 N must be > 0"):
        StaticLoad(loads=(1000.0, -5.0))
    with pytest.raises(ValueError, match=r"deflections\[0\] = nan"):
        StaticLoad(deflections=(float("nan"),))
    with pytest.raises(ValueError, match="at least one value"):
        StaticLoad(loads=())


def test_a_single_number_is_accepted_as_a_one_point_sweep() -> None:
    assert StaticLoad(loads=4000.0).loads == (4000.0,)  # type: ignore[arg-type]


def test_rigs_are_hashable_and_equal_by_value() -> None:
    assert hash(StaticLoad(loads=(1.0, 2.0))) == hash(StaticLoad(loads=[1.0, 2.0]))  # type: ignore[arg-type]
    assert FreeRolling(speed=10.0, load=3000.0) == FreeRolling(speed=10, load=3000)
    cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01)
    run = RoadRun(road=cleat, speed=10.0, load=4000.0, duration=0.5)
    assert {run: 1}[RoadRun(road=cleat, speed=10.0, load=4000.0, duration=0.5)] == 1


def test_rigs_are_frozen() -> None:
    rig = FreeRolling(speed=10.0, load=3000.0)
    with pytest.raises(AttributeError):
        rig.speed = 20.0  # type: ignore[misc]


def test_free_rolling_needs_a_positive_speed() -> None:
    with pytest.raises(ValueError, match="speed = -5 m/s must be > 0"):
        FreeRolling(speed=-5.0, load=3000.0)
    with pytest.raises(ValueError, match="exactly one of load or deflection"):
        FreeRolling(speed=5.0)


def test_slip_sweep_ratios_must_lie_in_minus_one_to_one() -> None:
    SlipSweep(speed=10.0, load=3000.0, slip_ratios=(-0.2, 0.0, 0.2))
    with pytest.raises(ValueError, match=r"slip_ratios\[0\] = -1 - must be > -1"):
        SlipSweep(speed=10.0, load=3000.0, slip_ratios=(-1.0,))
    with pytest.raises(ValueError, match=r"slip_ratios\[1\] = 1.5 must be <= 1"):
        SlipSweep(speed=10.0, load=3000.0, slip_ratios=(0.0, 1.5))


def test_road_run_duration_from_distance_and_output_times() -> None:
    run = RoadRun(road=FlatRoad(), speed=20.0, load=4000.0, distance=10.0, sample_rate=100.0)
    assert run.run_duration == pytest.approx(0.5)
    np.testing.assert_allclose(run.times, np.arange(51) / 100.0)


def test_road_run_validates_road_axle_and_set_up() -> None:
    with pytest.raises(ValueError, match=r"must be a tiremodels\.road\.Road"):
        RoadRun(road="bumpy", speed=10.0, load=1.0, duration=1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="axle = 'floating' must be one of"):
        RoadRun(road=FlatRoad(), speed=10.0, load=1.0, duration=1.0, axle="floating")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"needs a load"):
        RoadRun(road=FlatRoad(), speed=10.0, axle_height=0.3, duration=1.0, axle="free")
    with pytest.raises(ValueError, match="exactly one of duration or distance"):
        RoadRun(road=FlatRoad(), speed=10.0, load=1.0)


def test_modal_defaults_to_an_unloaded_standing_tire() -> None:
    rig = Modal()
    assert rig.speed == 0.0 and rig.load is None
    assert "unloaded" in rig.describe()
    with pytest.raises(ValueError, match="max_frequency = 0 Hz must be > 0"):
        Modal(max_frequency=0.0)


def test_every_rig_describes_itself_on_one_line() -> None:
    rigs = [
        StaticLoad(loads=(1000.0,)),
        FreeRolling(speed=10.0, deflection=0.02),
        SlipSweep(speed=10.0, load=3000.0, slip_ratios=(0.0, 0.1)),
        RoadRun(road=FlatRoad(), speed=10.0, load=3000.0, duration=1.0),
        Modal(load=3000.0),
    ]
    for rig in rigs:
        text = rig.describe()
        assert text and "\n" not in text


def test_result_type_for_each_rig() -> None:
    assert result_type_for(StaticLoad) is StaticLoadResult
    assert result_type_for(Modal(load=1.0)) is ModalResult
    with pytest.raises(TypeError, match="is not a rig"):
        result_type_for(int)  # type: ignore[arg-type]


def test_result_schema_is_documented_with_units() -> None:
    schema = StaticLoadResult.schema()
    assert {"deflection", "Fz", "radial_stiffness", "contact_length"} <= set(schema["name"])
    assert (schema["unit"] != "").all() and (schema["meaning"] != "").all()
    assert "pressure" in set(StaticLoadResult.schema("pressure")["name"])


def test_static_result_interpolates_stiffness_at_a_load() -> None:
    curve = pd.DataFrame(
        {
            "deflection": [0.01, 0.02],
            "Fz": [2000.0, 4000.0],
            "radial_stiffness": [2.0e5, 2.2e5],
            "contact_length": [0.1, 0.14],
        }
    )
    result = StaticLoadResult(rig=StaticLoad(loads=(2000.0, 4000.0)), model="m", curve=curve)
    assert result.stiffness_at(3000.0) == pytest.approx(2.1e5)


def test_road_run_result_gives_spectra_of_its_columns() -> None:
    t = np.arange(0, 2.0, 1e-3)
    table = pd.DataFrame(
        {
            "t": t,
            "x": 10.0 * t,
            "Fx": np.zeros_like(t),
            "Fz": 4000.0 + 100.0 * np.sin(2 * np.pi * 50.0 * t),
            "contact_normal_force": 4000.0 + 0 * t,
        }
    )
    rig = RoadRun(road=FlatRoad(), speed=10.0, load=4000.0, duration=2.0, sample_rate=1000.0)
    result = RoadRunResult(rig=rig, model="m", timeseries=table)
    assert result.sample_rate == pytest.approx(1000.0)
    spectrum = result.spectrum("Fz")
    assert spectrum.frequency[np.argmax(spectrum.amplitude)] == pytest.approx(50.0, abs=0.5)
    assert result.psd("Fz").density.max() > 0
    with pytest.raises(KeyError, match="not in this result"):
        result.spectrum("Fy")


def test_results_refuse_tables_that_break_their_schema() -> None:
    with pytest.raises(ResultSchemaError, match="must be a pandas DataFrame"):
        ModalResult(rig=Modal(), model="m", modes=[1, 2])  # type: ignore[arg-type]


def test_past_feature_starts_before_a_cleat_and_ends_past_it() -> None:
    cleat = TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=1.0)
    rig = RoadRun.past_feature(cleat, 10.0, after=0.5, load=4000.0)
    assert rig.start == pytest.approx(0.5)  # 0.5 m before by default
    assert rig.start + rig.speed * rig.run_duration == pytest.approx(1.07 + 0.5)
    long = RoadRun.past_feature(cleat, 10.0, after=0.5, min_duration=1.0, load=4000.0)
    assert long.run_duration == pytest.approx(1.0)
    with pytest.raises(ValueError, match="ends the run before it starts"):
        RoadRun.past_feature(cleat, 10.0, after=-2.0, load=4000.0)
