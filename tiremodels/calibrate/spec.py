"""The command line's model specification: ``FIDELITY:TIRE[:key=value,...]``."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tiremodels.calibrate.plan import CalibrationPlan
from tiremodels.model import TireModel, registered_models

logger = logging.getLogger(__name__)

__all__ = ["ModelSpec", "build_reference", "parse_model_spec"]

#: How the reference reduction of a ``fe-mem`` spec is trained (the cross-fidelity study's).
REDUCTION_TRAINING: dict[str, Any] = {
    "count": 12,
    "modes": 20,
    "basis_tolerance": 1e-4,
    "sampling_tolerance": 2e-3,
}


@dataclass(frozen=True)
class ModelSpec:
    """A registered fidelity, a tire (file or bundled size) and its options."""

    fidelity: str
    tire: str
    options: dict[str, Any] = field(default_factory=dict)


def _value(text: str) -> Any:
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def parse_model_spec(spec: str) -> ModelSpec:
    """``"fe:205/55R16:mesh=coarse,cavity=false"`` -> ModelSpec.

    Raises
    ------
    ValueError
        Naming the part that is wrong and what was expected.
    """
    parts = spec.split(":", 2)
    if len(parts) < 2 or not parts[0] or not parts[1]:
        raise ValueError(
            f"model spec {spec!r}: expected FIDELITY:TIRE[:key=value,...], "
            "e.g. fe:205/55R16:mesh=coarse"
        )
    fidelity, tire = parts[0], parts[1]
    known = registered_models()
    if fidelity not in known:
        raise ValueError(
            f"model spec {spec!r}: fidelity {fidelity!r} is not registered; "
            f"the fidelities are {sorted(known)}"
        )
    options: dict[str, Any] = {}
    if len(parts) == 3 and parts[2]:
        for item in parts[2].split(","):
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise ValueError(f"model spec {spec!r}: option {item!r} must be key=value")
            options[key.strip()] = _value(value.strip())
    return ModelSpec(fidelity=fidelity, tire=tire, options=options)


def build_reference(
    spec: ModelSpec, plan: CalibrationPlan, training_folder: Path, *, progress: bool = True
) -> TireModel:
    """The reference model of a spec; a ``fe-mem`` model is trained on the plan's dynamic cleat
    (kept in ``training_folder`` and reused by a rerun)."""
    from tiremodels.comparison import build_model
    from tiremodels.data import resolve_tire

    tire = resolve_tire(spec.tire)
    options = dict(spec.options)
    if spec.fidelity == "fe-mem" and "reduction" not in options:
        from tiremodels.mor.training import ensure_reduction, parse_training

        rig = plan.dynamic
        training = parse_training(
            {**REDUCTION_TRAINING, "road": plan.cleat, "speed_kph": plan.fit_speed_kph,
             "load": plan.load},
            "calibrate --from-model",
        )  # fmt: skip
        snapshot_plan = training.plan(
            road=plan.cleat, speed_kph=plan.fit_speed_kph, load=plan.load, start=rig.start,
            distance=float(rig.distance or 1.0), sample_rate=rig.sample_rate,
        )  # fmt: skip
        path = ensure_reduction(
            tire, options, snapshot_plan, training.settings(), training_folder, progress=progress
        )
        options["reduction"] = str(path)
    return build_model(spec.fidelity, tire, options)
