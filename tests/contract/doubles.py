"""A minimal test double of a TireModel: a point-contact linear spring on a rolling disc.

It lives only in the tests. It exists so that the contract suite runs before any fidelity is
registered, and so that the suite itself is tested (a model that breaks the contract fails it).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar, Self

import numpy as np
import pandas as pd

from tiremodels.model import TireModel, check_parameter_values
from tiremodels.properties import Inertia, TireProperties, Vertical
from tiremodels.rigs import Modal, ModalResult, Rig, RigResult, StaticLoad, StaticLoadResult


class LinearSpringTire(TireModel):
    """Fz = k * deflection, a single vertical mode sqrt(k/m)/(2 pi); nothing else."""

    fidelity: ClassVar[str] = "test-linear-spring"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad, Modal)

    def __init__(self, properties: TireProperties, parameters: Mapping[str, float]) -> None:
        self.properties = properties
        self._parameters = MappingProxyType(dict(parameters))

    @classmethod
    def example(cls) -> Self:
        properties = TireProperties.from_size("205/55R16").replace(
            VERTICAL_STIFFNESS=2.0e5, BELT_MASS=7.0
        )
        return cls(properties, {"VERTICAL_STIFFNESS": 2.0e5, "BELT_MASS": 7.0})

    @property
    def parameters(self) -> Mapping[str, float]:
        return self._parameters

    def with_parameters(self, **values: float) -> Self:
        merged = check_parameter_values(type(self).__name__, self._parameters, values)
        return type(self)(self.properties.replace(**merged), merged)

    def _run(self, rig: Rig) -> RigResult:
        stiffness = self._parameters["VERTICAL_STIFFNESS"]
        if isinstance(rig, StaticLoad):
            if rig.loads is not None:
                deflection = np.asarray(rig.loads) / stiffness
            else:
                deflection = np.asarray(rig.targets)
            curve = pd.DataFrame(
                {
                    "deflection": deflection,
                    "Fz": stiffness * deflection,
                    "radial_stiffness": np.full(deflection.shape, stiffness),
                    "contact_length": 2.0
                    * np.sqrt(2.0 * self.properties.dimensions.unloaded_radius * deflection),
                }
            )
            return StaticLoadResult(rig=rig, model=self.describe(), curve=curve)
        if isinstance(rig, Modal):
            frequency = np.sqrt(stiffness / self._parameters["BELT_MASS"]) / (2.0 * np.pi)
            modes = pd.DataFrame(
                {
                    "mode": [1],
                    "frequency": [frequency],
                    "damping_ratio": [np.nan],
                    "label": ["vertical"],
                }
            )
            return ModalResult(rig=rig, model=self.describe(), modes=modes)
        raise AssertionError("supports() guards this")


__all__ = ["Inertia", "LinearSpringTire", "Vertical"]
