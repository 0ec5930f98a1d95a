"""The reference model's virtual tests: any ``TireModel`` that answers the plan's rigs."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from tqdm import tqdm

from tiremodels.calibrate.plan import CalibrationPlan
from tiremodels.model import TireModel
from tiremodels.rigs import ModalResult, RigResult, RoadRunResult, StaticLoadResult

logger = logging.getLogger(__name__)

__all__ = ["ReferenceTests", "run_reference_tests"]


@dataclass(frozen=True, eq=False)
class ReferenceTests:
    """The results of the reference model on the plan's rigs.

    Attributes
    ----------
    model : str
        The reference model's one-line description.
    static, modes_unloaded, modes_loaded, quasi_static, dynamic, validation
        The rig results (see :class:`~tiremodels.calibrate.plan.CalibrationPlan`).
    wall_times : dict
        Seconds per rig, by the names above.
    """

    model: str
    static: StaticLoadResult
    modes_unloaded: ModalResult
    modes_loaded: ModalResult
    quasi_static: RoadRunResult
    dynamic: RoadRunResult
    validation: RoadRunResult
    wall_times: dict[str, float] = field(default_factory=dict)


_RIGS: tuple[tuple[str, type[RigResult]], ...] = (
    ("static", StaticLoadResult),
    ("modes_unloaded", ModalResult),
    ("modes_loaded", ModalResult),
    ("quasi_static", RoadRunResult),
    ("dynamic", RoadRunResult),
    ("validation", RoadRunResult),
)


def run_reference_tests(
    model: TireModel, plan: CalibrationPlan, *, progress: bool = True
) -> ReferenceTests:
    """Run every virtual test of ``plan`` on ``model``.

    Raises
    ------
    UnsupportedRigError
        If the model does not answer one of the rigs (its own typed error, unchanged).
    """
    results: dict[str, RigResult] = {}
    wall_times: dict[str, float] = {}
    bar = tqdm(_RIGS, desc="reference tests", unit="rig", disable=not progress, leave=False)
    for name, expected in bar:
        rig = getattr(plan, name)
        bar.set_postfix_str(name)
        start = time.perf_counter()
        result = model.run(rig)
        wall_times[name] = time.perf_counter() - start
        if not isinstance(result, expected):  # pragma: no cover - the contract guarantees it
            raise TypeError(f"{model.describe()} answered {rig.describe()} with {result!r}")
        logger.info("reference %s: %s in %.1f s", name, rig.describe(), wall_times[name])
        results[name] = result
    return ReferenceTests(model=model.describe(), wall_times=wall_times, **results)  # type: ignore[arg-type]
