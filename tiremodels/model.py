"""The contract every fidelity implements: :class:`TireModel`.

A study is ``model x rig x response``: the DOE layer, the cross-fidelity scripts and the notebooks
only ever call the members defined here, never branch on a model class. A model

* carries validated :class:`~tiremodels.properties.TireProperties` (SI units);
* exposes the named knobs a study may turn (``parameters``; ``.tir`` keys where they exist);
* is immutable: :meth:`TireModel.with_parameters` returns a new model;
* says which rigs it can run (:meth:`TireModel.supports`) *before* running, and raises
  :class:`UnsupportedRigError` naming the rigs it does support otherwise.

Fidelities join the contract test suite (``tests/contract``) by decorating their class with
:func:`register_model` and providing :meth:`TireModel.example`.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import TYPE_CHECKING, ClassVar, TypeVar

from tiremodels.rigs import ALL_RIGS, FieldsUnavailableError, Rig, RigResult, result_type_for

if TYPE_CHECKING:
    from typing import Self

    from tiremodels.properties import TireProperties

logger = logging.getLogger(__name__)

__all__ = [
    "TireModel",
    "UnknownParameterError",
    "UnsupportedRigError",
    "check_parameter_values",
    "register_model",
    "registered_models",
]


class UnsupportedRigError(TypeError):
    """A model was asked to run a rig it does not implement.

    Attributes
    ----------
    model : str
        Class name of the model.
    rig : str
        Class name of the rig asked for.
    supported : tuple of str
        Class names of the rigs the model does run.
    """

    def __init__(self, model: str, rig: str, supported: tuple[str, ...]) -> None:
        self.model = model
        self.rig = rig
        self.supported = supported
        listed = ", ".join(supported) if supported else "none"
        super().__init__(f"{model} cannot run the {rig} rig; it supports: {listed}")


class UnknownParameterError(KeyError):
    """A parameter name that the model does not have; the message lists the valid names."""

    def __init__(self, model: str, unknown: list[str], valid: list[str]) -> None:
        self.model = model
        self.unknown = unknown
        self.valid = valid
        self.message = (
            f"{model} has no parameter(s) {', '.join(map(repr, unknown))}; "
            f"valid names are: {', '.join(valid)}"
        )
        super().__init__(self.message)

    def __str__(self) -> str:
        return self.message


def check_parameter_values(
    model: str, current: Mapping[str, float], values: Mapping[str, object]
) -> dict[str, float]:
    """Validate a parameter update and return the merged parameter set.

    Parameters
    ----------
    model : str
        Model name used in error messages.
    current : Mapping[str, float]
        The model's current parameters.
    values : Mapping[str, object]
        The requested changes.

    Returns
    -------
    dict of str to float
        ``current`` updated with ``values``.

    Raises
    ------
    UnknownParameterError
        If a name is not in ``current``.
    ValueError
        If a value is not a finite real number.
    """
    unknown = sorted(name for name in values if name not in current)
    if unknown:
        raise UnknownParameterError(model, unknown, sorted(current))
    merged = dict(current)
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{model}: {name} = {value!r} must be a real number")
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"{model}: {name} = {value!r} must be finite")
        merged[name] = number
    return merged


class TireModel(ABC):
    """A tire at one fidelity, driven through virtual test rigs.

    Subclasses set ``fidelity`` and ``supported_rigs``, implement ``parameters``,
    ``with_parameters``, ``_run`` and ``example``.

    Attributes
    ----------
    fidelity : str
        Short fidelity name: ``"rigid-ring"``, ``"fe"``, ``"fe-mem"``, ``"npt"``.
    supported_rigs : tuple of type
        The rig classes this model runs.
    field_rigs : tuple of type
        The rig classes for which it returns the field history (``fields=True``); empty for a
        model without a mesh.
    properties : TireProperties
        Geometry, inertia, stiffness...: SI, validated.
    """

    fidelity: ClassVar[str]
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = ()
    field_rigs: ClassVar[tuple[type[Rig], ...]] = ()
    properties: TireProperties

    @property
    @abstractmethod
    def parameters(self) -> Mapping[str, float]:
        """The named knobs a study may turn, in SI units (read-only mapping)."""

    @abstractmethod
    def with_parameters(self, **values: float) -> Self:
        """Return a new model with some parameters changed; this model is unchanged.

        Raises
        ------
        UnknownParameterError
            If a name is not in :attr:`parameters`; the message lists the valid names.
        ValueError
            If a value is not finite or breaks a rule of the model.
        """

    @classmethod
    @abstractmethod
    def example(cls) -> Self:
        """A small, fast instance on bundled data, for the contract suite, docs and notebooks."""

    @abstractmethod
    def _run(self, rig: Rig) -> RigResult:
        """Run a rig this model supports (dispatch on the rig type)."""

    def describe(self) -> str:
        """One-line description of the model, used in results and reports."""
        source = getattr(getattr(self, "properties", None), "source", "")
        return f"{type(self).__name__} ({self.fidelity}){f' from {source}' if source else ''}"

    def supports(self, rig: Rig | type[Rig]) -> bool:
        """Whether this model can run a rig (an instance or a rig class)."""
        rig_type = rig if isinstance(rig, type) else type(rig)
        return any(issubclass(rig_type, supported) for supported in self.supported_rigs)

    def run(self, rig: Rig) -> RigResult:
        """Run a virtual test rig and return its result.

        Parameters
        ----------
        rig : Rig
            One of :class:`~tiremodels.rigs.StaticLoad`, :class:`~tiremodels.rigs.FreeRolling`,
            :class:`~tiremodels.rigs.SlipSweep`, :class:`~tiremodels.rigs.RoadRun`,
            :class:`~tiremodels.rigs.Modal`.

        Returns
        -------
        RigResult
            The rig's result type (for example ``StaticLoadResult``), with ``wall_time`` set.

        Raises
        ------
        UnsupportedRigError
            If the model does not run this rig (``supports(rig)`` is False).
        FieldsUnavailableError
            If the rig asks for fields (``fields=True``) and the model does not write them for
            this rig (:attr:`field_rigs`); raised before anything runs.
        """
        candidate: object = rig  # callers without type checking may pass anything
        if not isinstance(candidate, Rig):
            known = ", ".join(r.__name__ for r in ALL_RIGS)
            raise TypeError(f"run() takes a rig ({known}), got {type(candidate).__name__}")
        if not self.supports(rig):
            raise UnsupportedRigError(
                type(self).__name__,
                type(rig).__name__,
                tuple(r.__name__ for r in self.supported_rigs),
            )
        if getattr(rig, "fields", False) and not isinstance(rig, self.field_rigs):
            shown = ", ".join(r.__name__ for r in self.field_rigs) or "none"
            raise FieldsUnavailableError(
                f"{type(self).__name__} does not write fields for {type(rig).__name__} "
                f"(the rigs it writes them for: {shown}); run the rig with fields=False"
            )
        expected = result_type_for(rig)
        logger.debug("%s: running %s", self.describe(), rig.describe())
        started = time.perf_counter()
        result = self._run(rig)
        elapsed = time.perf_counter() - started
        if not isinstance(result, expected):
            raise TypeError(
                f"{type(self).__name__}._run returned {type(result).__name__} "
                f"for {type(rig).__name__}; the contract asks for {expected.__name__}"
            )
        object.__setattr__(result, "wall_time", elapsed)
        logger.info("%s: %s done in %.3f s", type(self).__name__, rig.label, elapsed)
        return result


ModelT = TypeVar("ModelT", bound=type[TireModel])

_REGISTRY: dict[str, type[TireModel]] = {}


def register_model(cls: ModelT) -> ModelT:
    """Class decorator: add a fidelity to the registry (and so to the contract test suite).

    Raises
    ------
    ValueError
        If another class already registered the same ``fidelity`` name.
    """
    name = getattr(cls, "fidelity", None)
    if not isinstance(name, str) or not name:
        raise ValueError(f"{cls.__name__} must set a non-empty class attribute 'fidelity'")
    existing = _REGISTRY.get(name)
    if existing is not None and existing is not cls:
        raise ValueError(
            f"fidelity {name!r} is already registered by {existing.__module__}.{existing.__name__}"
        )
    _REGISTRY[name] = cls
    return cls


def registered_models() -> dict[str, type[TireModel]]:
    """Return the registered fidelities, name -> model class (importing the fidelity packages)."""
    for module in _FIDELITY_MODULES:
        _import_optional(module)
    return dict(_REGISTRY)


# Packages that register a fidelity when imported. A package that does not exist yet is skipped,
# so the registry grows as fidelities land without this list changing shape.
_FIDELITY_MODULES: tuple[str, ...] = (
    "tiremodels.rigidring",
    "tiremodels.fetire",
    "tiremodels.mor",
    "tiremodels.npt",
)


def _import_optional(module: str) -> None:
    if importlib.util.find_spec(module) is not None:
        importlib.import_module(module)
