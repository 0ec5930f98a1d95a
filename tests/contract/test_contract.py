"""The TireModel contract, run over every registered fidelity and the test double.

A fidelity joins this suite by decorating its class with ``tiremodels.model.register_model`` and
providing ``example()``. Each check below is a sentence of the contract in ``docs/architecture.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd
import pytest

from tiremodels.model import (
    TireModel,
    UnknownParameterError,
    UnsupportedRigError,
    registered_models,
)
from tiremodels.properties import TireProperties
from tiremodels.rigs import (
    ALL_RIGS,
    FreeRolling,
    Modal,
    Rig,
    RigResult,
    RoadRun,
    SlipSweep,
    StaticLoad,
    result_type_for,
)
from tiremodels.road import TrapezoidCleat

from .doubles import LinearSpringTire

MODEL_CLASSES: dict[str, type[TireModel]] = {
    **registered_models(),
    LinearSpringTire.fidelity: LinearSpringTire,
}

# One small, quick instance of every rig: the contract is about shape, not accuracy.
CONTRACT_RIGS: dict[type[Rig], Rig] = {
    StaticLoad: StaticLoad(loads=(1000.0, 3000.0)),
    FreeRolling: FreeRolling(speed=10.0, load=3000.0),
    SlipSweep: SlipSweep(speed=10.0, load=3000.0, slip_ratios=(-0.05, 0.0, 0.05)),
    RoadRun: RoadRun(
        road=TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=0.5),
        speed=10.0,
        load=3000.0,
        distance=1.0,
        sample_rate=1000.0,
    ),
    Modal: Modal(max_frequency=150.0),
}


@pytest.fixture(scope="module", params=sorted(MODEL_CLASSES))
def model(request: pytest.FixtureRequest) -> TireModel:
    return MODEL_CLASSES[request.param].example()


def test_every_rig_has_a_contract_instance() -> None:
    assert set(CONTRACT_RIGS) == set(ALL_RIGS)


def test_model_declares_its_fidelity_and_properties(model: TireModel) -> None:
    assert isinstance(type(model).fidelity, str) and type(model).fidelity
    assert isinstance(model.properties, TireProperties)
    assert model.describe()


def test_parameters_are_named_finite_numbers(model: TireModel) -> None:
    parameters = model.parameters
    assert isinstance(parameters, Mapping)
    assert len(parameters) > 0
    for name, value in parameters.items():
        assert isinstance(name, str) and name
        assert isinstance(value, float) and math.isfinite(value), name


def test_parameters_cannot_be_changed_in_place(model: TireModel) -> None:
    name = next(iter(model.parameters))
    with pytest.raises(TypeError):
        model.parameters[name] = 1.0  # type: ignore[index]


def test_with_parameters_returns_a_new_model_and_leaves_the_old_one(model: TireModel) -> None:
    name, old = next(iter(model.parameters.items()))
    new_value = old * 1.1 if old != 0.0 else 0.1
    changed = model.with_parameters(**{name: new_value})
    assert changed is not model
    assert type(changed) is type(model)
    assert changed.parameters[name] == pytest.approx(new_value)
    assert model.parameters[name] == old


def test_with_no_parameters_gives_an_equal_model(model: TireModel) -> None:
    assert dict(model.with_parameters().parameters) == dict(model.parameters)


def test_unknown_parameter_error_lists_the_valid_names(model: TireModel) -> None:
    with pytest.raises(UnknownParameterError) as caught:
        model.with_parameters(NOT_A_PARAMETER=1.0)
    message = str(caught.value)
    assert "NOT_A_PARAMETER" in message
    for name in model.parameters:
        assert name in message


def test_non_finite_parameter_value_is_refused(model: TireModel) -> None:
    name = next(iter(model.parameters))
    with pytest.raises(ValueError, match=name):
        model.with_parameters(**{name: float("nan")})


def test_supports_is_consistent_for_classes_and_instances(model: TireModel) -> None:
    for rig_type, rig in CONTRACT_RIGS.items():
        assert model.supports(rig_type) == model.supports(rig)
    assert any(model.supports(rig) for rig in CONTRACT_RIGS.values())


def _declares(cls: type[TireModel], rig_type: type[Rig]) -> bool:
    return any(issubclass(rig_type, supported) for supported in cls.supported_rigs)


SUPPORTED_PAIRS = [
    (name, rig_type)
    for name, cls in sorted(MODEL_CLASSES.items())
    for rig_type in ALL_RIGS
    if _declares(cls, rig_type)
]
UNSUPPORTED_PAIRS = [
    (name, rig_type)
    for name, cls in sorted(MODEL_CLASSES.items())
    for rig_type in ALL_RIGS
    if not _declares(cls, rig_type)
]
_EXAMPLES: dict[str, TireModel] = {}


def _example(name: str) -> TireModel:
    if name not in _EXAMPLES:
        _EXAMPLES[name] = MODEL_CLASSES[name].example()
    return _EXAMPLES[name]


def _pair_id(pair: tuple[str, type[Rig]]) -> str:
    return f"{pair[0]}-{pair[1].__name__}"


def test_supports_agrees_with_the_declared_rigs(model: TireModel) -> None:
    for rig_type in ALL_RIGS:
        assert model.supports(rig_type) == _declares(type(model), rig_type)


@pytest.mark.parametrize("pair", UNSUPPORTED_PAIRS, ids=_pair_id)
def test_unsupported_rig_raises_a_typed_error_naming_the_supported_ones(
    pair: tuple[str, type[Rig]],
) -> None:
    name, rig_type = pair
    model = _example(name)
    with pytest.raises(UnsupportedRigError) as caught:
        model.run(CONTRACT_RIGS[rig_type])
    for supported in model.supported_rigs:
        assert supported.__name__ in str(caught.value)


@pytest.mark.parametrize("pair", SUPPORTED_PAIRS, ids=_pair_id)
def test_supported_rig_returns_its_result_type_with_schema_and_finite_si_values(
    pair: tuple[str, type[Rig]],
) -> None:
    name, rig_type = pair
    model = _example(name)
    rig = CONTRACT_RIGS[rig_type]
    result = model.run(rig)
    assert isinstance(result, result_type_for(rig))
    assert isinstance(result, RigResult)
    assert result.rig is rig
    assert result.wall_time >= 0.0
    for table_name in type(result).tables:
        table = getattr(result, table_name)
        if table is None:
            continue
        assert isinstance(table, pd.DataFrame)
        assert len(table) > 0, table_name
        numeric = table.select_dtypes("number")
        assert np.isfinite(numeric.drop(columns=["damping_ratio"], errors="ignore")).all().all()


def test_run_refuses_something_that_is_not_a_rig(model: TireModel) -> None:
    with pytest.raises(TypeError, match="rig"):
        model.run("static")  # type: ignore[arg-type]
