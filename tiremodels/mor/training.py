"""Reductions trained for a study: the ``[reduction]`` table and a cache of trained reductions.

A study over the reduced FE tire (fidelity ``"fe-mem"``) needs a trained
:class:`~tiremodels.mor.reduced.Reduction`. Either the study's ``[model]`` table names a saved
one (``reduction = "path/reduction.npz"``), or its ``[reduction]`` table says how to train one;
then the study trains it into its output folder before the first run, through the same
executor as the runs, and a rerun into the same folder reuses it. Everything the reduction
depends on (the tire file's content, the ``[model]`` options, the training plan and the
tolerances) names its folder, so changing any of them trains a new one and never mixes
snapshots of two plans.

Fields of ``[reduction]`` (all optional; the plan defaults to the study's own road run):

``road``, ``speed_kph``, ``load`` [N], ``start`` [m], ``distance`` [m]
    Where the static contact configurations are: by default the study's first road, its speed
    and load, over the road feature (a cleat) with :data:`FEATURE_MARGIN` either side, or from
    the rig's start over the distance the run covers on a road without one.
``count``, ``modes``, ``cavity_modes``
    Configurations and modes per configuration (:class:`~tiremodels.mor.snapshots.SnapshotPlan`).
``basis_tolerance``, ``cavity_tolerance``, ``sampling_tolerance``, ``method``, ``form``
    :class:`~tiremodels.mor.reductor.ReductionSettings`; ``form = "increment"`` samples the
    whole force increments as before decision 0024 (default ``"remainder"``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from hashlib import sha256
from pathlib import Path
from typing import Any, Literal

from tiremodels._validation import require_count
from tiremodels.doe.runner import canonical_json
from tiremodels.mor.reduced import SamplingForm
from tiremodels.mor.reductor import ReductionSettings, train_reduction
from tiremodels.mor.snapshots import SnapshotPlan
from tiremodels.road import FlatRoad, parse_road_spec

__all__ = [
    "FEATURE_MARGIN",
    "TRAINING_KEYS",
    "TrainingSpec",
    "ensure_reduction",
    "parse_training",
]

#: Road length [m] trained before and after a road feature (about a contact patch).
FEATURE_MARGIN = 0.15

#: Keys of a study's ``[reduction]`` table.
TRAINING_KEYS = (
    "road",
    "speed_kph",
    "load",
    "start",
    "distance",
    "count",
    "modes",
    "cavity_modes",
    "basis_tolerance",
    "cavity_tolerance",
    "sampling_tolerance",
    "method",
    "form",
)


@dataclass(frozen=True)
class TrainingSpec:
    """How a study trains its reduction (``[reduction]``; ``None``: from the study's rig).

    Speeds in km/h, loads in N, lengths in m.
    """

    road: str | None = None
    speed_kph: float | None = None
    load: float | None = None
    start: float | None = None
    distance: float | None = None
    count: int = 16
    modes: int = 20
    cavity_modes: int = 8
    basis_tolerance: float = 1e-3
    cavity_tolerance: float = 1e-4
    sampling_tolerance: float = 1e-2
    method: Literal["nnls", "lp"] = "nnls"
    form: SamplingForm = "remainder"

    def settings(self) -> ReductionSettings:
        """The tolerances and the sampling form as :class:`ReductionSettings`."""
        return ReductionSettings(
            basis_tolerance=self.basis_tolerance,
            cavity_tolerance=self.cavity_tolerance,
            sampling_tolerance=self.sampling_tolerance,
            method=self.method,
            form=self.form,
        )

    def plan(
        self,
        *,
        road: str,
        speed_kph: float,
        load: float,
        start: float,
        distance: float,
        sample_rate: float,
    ) -> SnapshotPlan:
        """The snapshot plan, each field not set here taken from the study's run.

        ``start`` and ``distance`` [m] are the run's; on a road with a feature (a cleat) the
        default range is the feature with :data:`FEATURE_MARGIN` either side instead, where
        the tire envelops it.
        """
        road = self.road if self.road is not None else road
        seen = parse_road_spec(road)
        extent = None if isinstance(seen, FlatRoad) else getattr(seen, "feature_extent", None)
        if extent is not None:  # (a flat road's extent is only a plotting window)
            start = float(extent[0]) - FEATURE_MARGIN
            distance = float(extent[1]) - float(extent[0]) + 2.0 * FEATURE_MARGIN
        return SnapshotPlan(
            road=road,
            speed=(self.speed_kph if self.speed_kph is not None else speed_kph) / 3.6,
            load=self.load if self.load is not None else load,
            start=self.start if self.start is not None else start,
            distance=self.distance if self.distance is not None else distance,
            count=self.count,
            modes=self.modes,
            cavity_modes=self.cavity_modes,
            sample_rate=sample_rate,
        )


def parse_training(table: Mapping[str, Any], source: str) -> TrainingSpec:
    """A :class:`TrainingSpec` from a study's ``[reduction]`` table.

    Raises
    ------
    ValueError
        For an unknown key or a value of the wrong type or range; the message names the file,
        the key, the value and what was expected.
    """
    for key in table:
        if key not in TRAINING_KEYS:
            raise ValueError(
                f"{source}: reduction.{key}: unknown key; allowed: {', '.join(TRAINING_KEYS)}"
            )
    values: dict[str, Any] = {}
    for field in dataclasses.fields(TrainingSpec):
        if field.name not in table:
            continue
        value = table[field.name]
        where = f"{source}: reduction.{field.name} = {value!r}"
        if field.name in ("road", "method", "form"):
            if not isinstance(value, str):
                raise ValueError(f"{where} must be a string")
            if field.name == "road":
                try:
                    parse_road_spec(value)
                except ValueError as error:
                    raise ValueError(f"{where}: {error}") from error
        elif field.name in ("count", "modes", "cavity_modes"):
            require_count(f"{source}: reduction.{field.name}", value)
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{where} must be a number")
            if field.name != "start" and not value > 0:
                raise ValueError(f"{where} must be > 0")
            value = float(value)
        values[field.name] = value
    spec = TrainingSpec(**values)
    try:
        spec.settings()
    except ValueError as error:
        raise ValueError(f"{source}: reduction: {error}") from error
    return spec


def ensure_reduction(
    tire: str | os.PathLike[str],
    model_options: Mapping[str, Any],
    plan: SnapshotPlan,
    settings: ReductionSettings,
    folder: str | os.PathLike[str],
    *,
    executor: Literal["serial", "processes", "dask"] = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> Path:
    """The path of a reduction of ``tire`` for ``plan``, trained into ``folder`` when missing.

    The reduction lives in ``folder / "<tire>-<digest>" / "reduction.npz"``, the digest taken
    over the tire file's content, the model options, the plan and the settings; its snapshots
    beside it resume an interrupted training.

    Parameters
    ----------
    tire : path
        The ``.tir`` file.
    model_options : mapping
        Options of the full model (:meth:`~tiremodels.fetire.model.FETire.from_tir`); a
        ``reduction`` key is ignored.
    plan, settings
        What to train (:func:`~tiremodels.mor.reductor.train_reduction`).
    folder : path
        Where the reductions of a study are kept (e.g. ``OUT/reduction``).
    executor, workers, scheduler, progress
        How the configurations are computed (:func:`~tiremodels.doe.runner.run_tasks`).
    """
    from tiremodels.fetire.model import FETire

    options = {key: value for key, value in model_options.items() if key != "reduction"}
    identity = {
        "tire": sha256(Path(tire).read_bytes()).hexdigest(),
        "options": options,
        "plan": dataclasses.asdict(plan),
        "settings": dataclasses.asdict(settings),
    }
    digest = sha256(canonical_json(identity).encode()).hexdigest()[:12]
    target = Path(folder) / f"{Path(tire).stem}-{digest}"
    saved = target / "reduction.npz"
    if saved.is_file():
        return saved
    full = FETire.from_tir(tire, **options)
    train_reduction(
        full, plan, target, settings, executor=executor, workers=workers, scheduler=scheduler,
        progress=progress,
    )  # fmt: skip
    return saved
