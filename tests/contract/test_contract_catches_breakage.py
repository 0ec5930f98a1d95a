"""The contract machinery itself: a model that breaks the contract is caught."""

from __future__ import annotations

from typing import ClassVar

import pandas as pd
import pytest

from tiremodels.model import TireModel, register_model, registered_models
from tiremodels.rigs import Modal, ModalResult, ResultSchemaError, Rig, RigResult, StaticLoad

from .doubles import LinearSpringTire


def test_result_with_a_missing_required_column_is_refused() -> None:
    with pytest.raises(ResultSchemaError, match="frequency"):
        ModalResult(
            rig=Modal(),
            model="x",
            modes=pd.DataFrame({"mode": [1], "label": ["a"], "damping_ratio": [0.0]}),
        )


def test_result_with_an_undocumented_column_is_refused() -> None:
    with pytest.raises(ResultSchemaError, match="undocumented"):
        ModalResult(
            rig=Modal(),
            model="x",
            modes=pd.DataFrame(
                {
                    "mode": [1],
                    "frequency": [1.0],
                    "damping_ratio": [0.0],
                    "label": ["a"],
                    "colour": ["red"],
                }
            ),
        )


def test_run_refuses_a_result_of_the_wrong_type() -> None:
    class WrongResult(LinearSpringTire):
        fidelity: ClassVar[str] = "test-wrong-result"

        def _run(self, rig: Rig) -> RigResult:
            return super()._run(Modal())

    model = WrongResult.example()
    with pytest.raises(TypeError, match="StaticLoadResult"):
        model.run(StaticLoad(loads=(1000.0,)))


def test_registering_two_classes_under_one_fidelity_is_refused() -> None:
    class First(LinearSpringTire):
        fidelity: ClassVar[str] = "test-duplicate"

    class Second(LinearSpringTire):
        fidelity: ClassVar[str] = "test-duplicate"

    register_model(First)
    try:
        with pytest.raises(ValueError, match="already registered"):
            register_model(Second)
    finally:
        from tiremodels import model as model_module

        model_module._REGISTRY.pop("test-duplicate", None)


def test_a_class_without_fidelity_cannot_register() -> None:
    class Nameless(LinearSpringTire):
        fidelity: ClassVar[str] = ""

    with pytest.raises(ValueError, match="fidelity"):
        register_model(Nameless)


def test_registered_models_are_tire_models() -> None:
    for name, cls in registered_models().items():
        assert issubclass(cls, TireModel)
        assert cls.fidelity == name
