"""Rig studies: a TOML file -> models x rigs -> result tables, overlaid figures, published numbers.

A rig study (``[study] kind = "rigs"``) runs named virtual tests (``[[rigs]]``: any rig of
:mod:`tiremodels.rigs` with its fields) on named models (``[[models]]``: a registered fidelity
with its options and parameters) and writes a report: one figure per rig with every model
overlaid (with one model, one figure per kind of rig), a summary of every (model, rig), every
result table, and a table that sets our numbers beside published
ones (``[[published]]``: a column of a result, read at a row or interpolated at a value of
another column, or a metric derived from a slip sweep), each with the difference or a verdict.
Nothing here branches on model classes: a model answers the rigs it supports, and a rig it does
not support is recorded as failed with the model's typed error.

Every (model, rig) is one task of the resumable runner (:mod:`tiremodels.doe.runner`): its
tables are written into ``OUT/results/<key>/`` (atomically) before its record, so a rerun into
the same folder computes only what is missing, and local processes or a Dask cluster can share
the work. ``docs/studies.md`` describes the format; ``tiremodels/studies/
npt_footprint_and_rolling.toml`` is the bundled example.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from hashlib import sha256
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

from tiremodels.data import resolve_tire
from tiremodels.doe.runner import ExecutorKind, RunStore, Task, canonical_json, run_tasks
from tiremodels.model import TireModel, registered_models
from tiremodels.mor.training import TrainingSpec, ensure_reduction, parse_training
from tiremodels.report import Report, atomic_folder
from tiremodels.rigs import ALL_RIGS, Rig
from tiremodels.road import parse_road_spec
from tiremodels.study import StudyError

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "DERIVED_METRICS",
    "ModelSpec",
    "PublishedValue",
    "RigSpec",
    "RigStudyResult",
    "RigStudySpec",
    "parse_rig_study",
    "published_table",
    "run_rig_study",
    "summarise",
    "summary_table",
]

_RIGS: dict[str, type[Rig]] = {rig.__name__: rig for rig in ALL_RIGS}


def _fail(source: str, key: str, rule: str) -> StudyError:
    return StudyError(f"{source}: {key}: {rule}")


# ------------------------------------------------------------------------------ specification


@dataclass(frozen=True)
class ModelSpec:
    """One model of a rig study: ``fidelity`` built with ``options``, then ``parameters``."""

    name: str
    fidelity: str
    options: Mapping[str, Any] = field(default_factory=dict)
    parameters: Mapping[str, float] = field(default_factory=dict)
    tire: str = ""
    #: How to train the reduction of a reduced model (``fe-mem``); trained into
    #: ``OUT/reduction/`` before the runs (:func:`tiremodels.mor.training.ensure_reduction`).
    reduction: TrainingSpec | None = None
    #: Names of the rigs this model runs (empty: every rig of the study).
    rigs: tuple[str, ...] = ()

    def build(self) -> TireModel:
        """The model, with the parameters, built as the other studies build it
        (:func:`tiremodels.comparison.build_model`)."""
        from tiremodels.comparison import build_model

        tire = resolve_tire(self.tire) if self.tire else ""
        model = build_model(self.fidelity, tire, self.options)
        return model.with_parameters(**self.parameters) if self.parameters else model


@dataclass(frozen=True)
class RigSpec:
    """One named rig of a rig study: the rig class's name and its fields (SI; ``speed_kph``)."""

    name: str
    rig: str
    fields: Mapping[str, Any]

    def build(self) -> Rig:
        """The rig, with ``speed_kph`` turned into ``speed`` [m/s], lists into tuples and a
        ``road`` spec string (``"trapezoid:height=0.01,..."``, see
        :func:`~tiremodels.road.parse_road_spec`) into its road."""
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in self.fields.items()}
        if isinstance(values.get("road"), str):
            values["road"] = parse_road_spec(str(values["road"]))
        if "speed_kph" in values:
            values["speed"] = float(self.fields["speed_kph"]) / 3.6
            del values["speed_kph"]
        return _RIGS[self.rig](**values)


#: Metrics derived from a ``SlipSweep`` table (``[[published]] metric = ...``).
DERIVED_METRICS: dict[str, str] = {
    "linear_limit": "largest |slip| [-] up to which Fx stays within 10 % of the line through "
    "the smallest nonzero slip, on each side (driving / braking)",
    "asymmetry": "Fx at the driving slip over |Fx| at the braking slip of the same size [-] "
    "(``at = {slip_ratio = k}``; default the largest of each side)",
    "Fz_free_vs_static": "Fz at zero slip minus the static Fz at the same deflection [N] "
    "(the static curve of `static_rig`)",
    "Fz_rise": "Fz at the braking / driving slip minus Fz at zero slip [N] (``at`` as for "
    "asymmetry)",
}


@dataclass(frozen=True)
class PublishedValue:
    """A published number or statement and where to read ours.

    Attributes
    ----------
    quantity : str
        What is compared.
    model, rig : str
        The (model, rig) whose result holds ours.
    column : str
        Result column (or ``""`` with a ``metric``).
    table : str
        Result table (default: the result's first table).
    row : int or None
        Row to read; or ``at`` a value of another column, interpolated.
    at : Mapping[str, float]
        ``{column: value}`` to interpolate at.
    metric : str
        A :data:`DERIVED_METRICS` name instead of a column.
    value : float or None
        The published number (in ``unit``); None for a statement.
    statement : str
        The published statement (for metrics, or beside the number).
    uncertainty : float or None
        Published scatter (same unit).
    unit, scale : str, float
        Unit shown and the factor from SI to it (e.g. ``1e3`` for mm).
    source : str
        Where the published value is from.
    static_rig : str
        For ``Fz_free_vs_static``: the static rig of the same model.
    """

    quantity: str
    model: str
    rig: str
    column: str = ""
    table: str = ""
    row: int | None = None
    at: Mapping[str, float] = field(default_factory=dict)
    metric: str = ""
    value: float | None = None
    statement: str = ""
    uncertainty: float | None = None
    unit: str = ""
    scale: float = 1.0
    source: str = ""
    static_rig: str = ""


@dataclass(frozen=True)
class MarkerTable:
    """Published marker displacements to set beside a result's ``info["markers"]`` (mm)."""

    model: str
    rig: str
    spoke: int
    paper_dY: tuple[float, ...]
    paper_dX: tuple[float, ...]
    source: str = ""


@dataclass(frozen=True)
class RigStudySpec:
    """A parsed, validated rig study (see :func:`parse_rig_study`)."""

    name: str
    title: str
    description: str
    models: tuple[ModelSpec, ...]
    rigs: tuple[RigSpec, ...]
    published: tuple[PublishedValue, ...]
    markers: MarkerTable | None
    source: str

    @property
    def kind(self) -> str:
        """``"rigs"``."""
        return "rigs"

    @property
    def run_count(self) -> int:
        """Number of (model, rig) runs."""
        return sum(len(m.rigs) if m.rigs else len(self.rigs) for m in self.models)

    def tasks(self) -> list[Task]:
        """One task per (model, rig); the key covers both specifications."""
        tasks = []
        for model in self.models:
            for rig in self.rigs:
                if model.rigs and rig.name not in model.rigs:
                    continue
                # what decides the result, nothing else: renaming or regrouping keeps the runs
                content = canonical_json(
                    {
                        "fidelity": model.fidelity, "tire": model.tire,
                        "options": dict(model.options), "parameters": dict(model.parameters),
                        "rig": rig.rig, "fields": dict(rig.fields),
                    }
                )  # fmt: skip
                digest = sha256(content.encode()).hexdigest()[:10]
                key = f"{_slug(model.name)}-{_slug(rig.name)}-{digest}"
                tasks.append(
                    Task(
                        key=key,
                        payload=(model, rig),
                        labels={"model": model.name, "rig": rig.name, "rig_type": rig.rig},
                    )
                )
        return tasks


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in text).strip("_")[:40] or "x"


def parse_rig_study(data: Mapping[str, Any], file: Path) -> RigStudySpec:
    """Validate a parsed rig-study file (``[study] kind = "rigs"``).

    Raises
    ------
    StudyError
        For a missing or invalid key, naming the file, the key and the rule.
    """
    source = str(file)
    study = data["study"]
    fidelities = registered_models()
    models = []
    for index, entry in enumerate(data.get("models", [])):
        where = f"models[{index}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise _fail(source, f"{where}.name", "is required (a string)")
        fidelity = entry.get("fidelity")
        if fidelity not in fidelities:
            raise _fail(source, f"{where}.fidelity", f"= {fidelity!r} must be one of "
                        f"{sorted(fidelities)}")  # fmt: skip
        allowed = {"name", "fidelity", "options", "parameters", "tire", "reduction", "rigs"}
        unknown = set(entry) - allowed
        if unknown:
            raise _fail(source, where, f"unknown key(s) {sorted(unknown)}")
        training = None
        if "reduction" in entry:
            if fidelity != "fe-mem" or not entry.get("tire"):
                raise _fail(source, f"{where}.reduction", "is for fidelity 'fe-mem' with a tire")
            missing = [k for k in ("road", "speed_kph", "load") if k not in entry["reduction"]]
            if missing:
                raise _fail(source, f"{where}.reduction", f"needs {missing} (what to train on)")
            try:
                training = parse_training(entry["reduction"], f"{source} {where}")
            except ValueError as error:
                raise StudyError(str(error)) from error
        spec = ModelSpec(
            name=entry["name"],
            fidelity=fidelity,
            options=dict(entry.get("options", {})),
            parameters={k: float(v) for k, v in entry.get("parameters", {}).items()},
            tire=str(entry.get("tire", "")),
            reduction=training,
            rigs=tuple(str(name) for name in entry.get("rigs", ())),
        )
        if training is None:  # a reduced model can be built once its reduction is trained
            try:
                spec.build()
            except (TypeError, ValueError, KeyError, FileNotFoundError) as error:
                raise _fail(source, where, str(error)) from error
        models.append(spec)
    if not models:
        raise _fail(source, "models", "must list at least one [[models]] table")

    rigs = []
    for index, entry in enumerate(data.get("rigs", [])):
        where = f"rigs[{index}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise _fail(source, f"{where}.name", "is required (a string)")
        kind = entry.get("rig")
        if kind not in _RIGS:
            raise _fail(source, f"{where}.rig", f"= {kind!r} must be one of {sorted(_RIGS)}")
        spec_rig = RigSpec(
            name=entry["name"],
            rig=kind,
            fields={k: v for k, v in entry.items() if k not in ("name", "rig")},
        )
        try:
            spec_rig.build()
        except (TypeError, ValueError) as error:
            raise _fail(source, where, str(error)) from error
        rigs.append(spec_rig)
    if not rigs:
        raise _fail(source, "rigs", "must list at least one [[rigs]] table")
    names = {"model": [m.name for m in models], "rig": [r.name for r in rigs]}
    for what, listed in names.items():
        if len(set(listed)) != len(listed):
            raise _fail(source, f"{what}s", f"names must be unique: {listed}")
    for index, model in enumerate(models):
        unknown_rigs = sorted(set(model.rigs) - set(names["rig"]))
        if unknown_rigs:
            raise _fail(
                source, f"models[{index}].rigs", f"names no rig of the study: {unknown_rigs}"
            )

    published = []
    for index, entry in enumerate(data.get("published", [])):
        where = f"published[{index}]"
        try:
            value = PublishedValue(**entry)
        except TypeError as error:
            raise _fail(source, where, str(error)) from error
        if value.model not in names["model"] or value.rig not in names["rig"]:
            raise _fail(source, where, f"model {value.model!r} / rig {value.rig!r} not listed")
        if value.metric and value.metric not in DERIVED_METRICS:
            raise _fail(source, f"{where}.metric", f"= {value.metric!r} must be one of "
                        f"{sorted(DERIVED_METRICS)}")  # fmt: skip
        if not value.metric and not value.column:
            raise _fail(source, where, "needs a column or a metric")
        if value.metric == "Fz_free_vs_static" and value.static_rig not in names["rig"]:
            raise _fail(source, f"{where}.static_rig", f"= {value.static_rig!r} is not a rig")
        published.append(value)

    markers = None
    if "markers" in data:
        entry = data["markers"]
        try:
            markers = MarkerTable(
                model=entry["model"], rig=entry["rig"], spoke=int(entry["spoke"]),
                paper_dY=tuple(entry["paper_dY"]), paper_dX=tuple(entry["paper_dX"]),
                source=str(entry.get("source", "")),
            )  # fmt: skip
        except (KeyError, TypeError, ValueError) as error:
            raise _fail(
                source, "markers", f"needs model, rig, spoke, paper_dY, paper_dX: {error}"
            ) from error
        if len(markers.paper_dY) != len(markers.paper_dX):
            raise _fail(source, "markers", "paper_dY and paper_dX must be as long")
        if markers.model not in names["model"] or markers.rig not in names["rig"]:
            raise _fail(source, "markers", f"model {markers.model!r} / rig {markers.rig!r} "
                        "not listed")  # fmt: skip
    return RigStudySpec(
        name=str(study.get("name", file.stem)),
        title=str(study.get("title", file.stem)),
        description=str(study.get("description", "")),
        models=tuple(models),
        rigs=tuple(rigs),
        published=tuple(published),
        markers=markers,
        source=source,
    )


# ------------------------------------------------------------------------------ running


def evaluate_rig(payload: tuple[ModelSpec, RigSpec, str]) -> dict[str, float]:
    """Run one (model, rig) and write its tables and info into its result folder."""
    model_spec, rig_spec, folder = payload
    model = model_spec.build()
    clock = time.perf_counter()
    result = model.run(rig_spec.build())
    wall = time.perf_counter() - clock
    with atomic_folder(Path(folder)) as staging:
        for name in type(result).tables:
            table = getattr(result, name)
            if table is not None:
                table.to_csv(staging / f"{name}.csv", index=False)
        info = {"model": result.model, "wall_time": wall, **dict(result.info)}
        (staging / "info.json").write_text(json.dumps(info, default=_jsonable, indent=1))
    return {"run_time": wall}


def _jsonable(value: Any) -> Any:
    if isinstance(value, pd.DataFrame):
        return value.to_dict(orient="records")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


@dataclass
class RigStudyResult:
    """What :func:`run_rig_study` returns."""

    spec: RigStudySpec
    runs: pd.DataFrame
    results: dict[tuple[str, str], dict[str, Any]]
    published: pd.DataFrame
    report: Path
    wall_time: float
    reused: int = 0


def run_rig_study(
    spec: RigStudySpec,
    out: str | os.PathLike[str],
    *,
    executor: ExecutorKind = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> RigStudyResult:
    """Run every (model, rig) not finished yet, then write the report into ``out``."""
    folder = Path(out)
    store = RunStore(folder)  # records in OUT/runs/
    clock = time.perf_counter()
    spec = dataclasses.replace(
        spec,
        models=tuple(
            _trained(model, folder, executor, workers, scheduler, progress) for model in spec.models
        ),
    )
    tasks = spec.tasks()
    done = store.done()
    for task in tasks:  # a record without its tables (removed by hand) is run again
        if task.key in done and not (folder / "results" / task.key / "info.json").is_file():
            logger.warning("%s: the tables of %s are missing: run again", spec.name, task.key)
            store.path(task.key).unlink()
    skipped = store.done() | (set() if retry_failed else store.failed())
    jobs = [
        Task(key=t.key, payload=(*t.payload, str(folder / "results" / t.key)), labels=t.labels)
        for t in tasks
    ]
    runs = run_tasks(
        jobs, evaluate_rig, store, executor=executor, workers=workers, scheduler=scheduler,
        retry_failed=retry_failed, progress=progress, description=spec.name,
    )  # fmt: skip
    results: dict[tuple[str, str], dict[str, Any]] = {}
    for task in tasks:
        place = folder / "results" / task.key
        if not (place / "info.json").is_file():
            continue
        tables = {p.stem: pd.read_csv(p) for p in sorted(place.glob("*.csv"))}
        info = json.loads((place / "info.json").read_text())
        results[(task.labels["model"], task.labels["rig"])] = {"tables": tables, "info": info}
    published = published_table(spec, results)
    report = _report(spec, runs, results, published)
    path = report.write_into(folder)
    reused = sum(1 for t in tasks if t.key in skipped)
    return RigStudyResult(
        spec=spec, runs=runs, results=results, published=published, report=path,
        wall_time=time.perf_counter() - clock, reused=reused,
    )  # fmt: skip


def _trained(
    model: ModelSpec,
    folder: Path,
    executor: ExecutorKind,
    workers: int,
    scheduler: str | None,
    progress: bool,
) -> ModelSpec:
    """``model`` with the path of its trained reduction in its options (trained when missing)."""
    training = model.reduction
    if training is None:
        return model
    assert training.road is not None and training.speed_kph is not None
    assert training.load is not None
    plan = training.plan(
        road=training.road, speed_kph=training.speed_kph, load=training.load,
        start=training.start or 0.0, distance=training.distance or 1.0, sample_rate=2000.0,
    )  # fmt: skip
    path = ensure_reduction(
        resolve_tire(model.tire), model.options, plan, training.settings(), folder / "reduction",
        executor=executor, workers=workers, scheduler=scheduler, progress=progress,
    )  # fmt: skip
    return dataclasses.replace(
        model, options={**model.options, "reduction": str(path)}, reduction=None
    )


# ------------------------------------------------------------------------------ published values


def published_table(
    spec: RigStudySpec, results: Mapping[tuple[str, str], Mapping[str, Any]]
) -> pd.DataFrame:
    """Our value beside each published one, with the difference (or the statement)."""
    rows = []
    for item in spec.published:
        result = results.get((item.model, item.rig))
        ours: float | str = "not computed"
        note = ""
        if result is not None:
            try:
                ours, note = _our_value(item, result, results)
            except (KeyError, ValueError, IndexError) as error:
                ours, note = "n/a", str(error)
        difference = ""
        if isinstance(ours, float) and item.value is not None and math.isfinite(ours):
            delta = ours - item.value
            difference = f"{delta:+.4g} {item.unit}".strip()
            if item.value != 0.0:
                difference += f" ({100.0 * delta / item.value:+.1f} %)"
            if item.uncertainty is not None:
                inside = abs(delta) <= item.uncertainty
                difference += f"; {'within' if inside else 'outside'} +-{item.uncertainty:g}"
        published = "" if item.value is None else f"{item.value:g} {item.unit}".strip()
        if item.statement:
            published = f"{published}; {item.statement}" if published else item.statement
        rows.append(
            {
                "quantity": item.quantity,
                "model": item.model,
                "ours": ours if isinstance(ours, str) else f"{ours:.4g} {item.unit}".strip(),
                "published": published,
                "difference": difference,
                "note": note,
                "source": item.source,
            }
        )
    return pd.DataFrame(
        rows, columns=["quantity", "model", "ours", "published", "difference", "note", "source"]
    )


def _first_table(item: PublishedValue, result: Mapping[str, Any]) -> pd.DataFrame:
    tables: Mapping[str, pd.DataFrame] = result["tables"]
    name = item.table or next(iter(tables))
    return tables[name]


def _our_value(
    item: PublishedValue,
    result: Mapping[str, Any],
    results: Mapping[tuple[str, str], Mapping[str, Any]],
) -> tuple[float | str, str]:
    table = _first_table(item, result)
    if item.metric:
        static = None
        if item.static_rig:
            found = results.get((item.model, item.static_rig))
            static = None if found is None else _first_table(item, found)
        at = item.at.get("slip_ratio") if item.at else None
        return _metric(item.metric, table, static, item.scale, at)
    if item.at:
        ((column, value),) = item.at.items()
        order = np.argsort(table[column].to_numpy())
        x = table[column].to_numpy()[order]
        if not x[0] <= value <= x[-1]:
            raise ValueError(f"{column} = {value:g} outside the result's {x[0]:g}..{x[-1]:g}")
        y = table[item.column].to_numpy()[order]
        return float(np.interp(value, x, y)) * item.scale, f"at {column} = {value:g}"
    row = item.row or 0
    return float(table[item.column].iloc[row]) * item.scale, ""


def _pair(
    kappa: FloatArray, driving: IntArray, braking: IntArray, at: float | None
) -> tuple[int, int]:
    """Rows of the driving and braking slip ``+-at`` (default: the largest of each side)."""
    if at is None:
        return int(driving[np.argmax(kappa[driving])]), int(braking[np.argmin(kappa[braking])])
    up, down = np.flatnonzero(np.isclose(kappa, at)), np.flatnonzero(np.isclose(kappa, -at))
    if up.size == 0 or down.size == 0:
        raise ValueError(f"the sweep has no slip ratios +-{at:g}")
    return int(up[0]), int(down[0])


def _metric(
    name: str,
    sweep: pd.DataFrame,
    static: pd.DataFrame | None,
    scale: float,
    at: float | None = None,
) -> tuple[float | str, str]:
    kappa = sweep["slip_ratio"].to_numpy()
    fx = sweep["Fx"].to_numpy()
    fz = sweep["Fz"].to_numpy()
    zero = np.flatnonzero(kappa == 0.0)
    driving, braking = np.flatnonzero(kappa > 0.0), np.flatnonzero(kappa < 0.0)
    if name == "linear_limit":
        limits = []
        for side in (driving, braking):
            order = side[np.argsort(np.abs(kappa[side]))]
            if order.size < 2:
                raise ValueError("needs two slip ratios on each side")
            slope = fx[order[0]] / kappa[order[0]]
            limit = abs(kappa[order[0]])
            for index in order[1:]:
                if abs(fx[index] - slope * kappa[index]) > 0.1 * abs(slope * kappa[index]):
                    break
                limit = abs(kappa[index])
            limits.append(limit)
        grid = ", ".join(f"{100 * k:g}" for k in sorted(kappa))
        return f"driving {100 * limits[0]:.0f} % / braking {100 * limits[1]:.0f} %", (
            f"slip grid: {grid} %"
        )
    if name == "asymmetry":
        up, down = _pair(kappa, driving, braking, at)
        return (float(fx[up] / abs(fx[down])),
                f"Fx {fx[up]:.0f} N at {100 * kappa[up]:+g} %, {fx[down]:.0f} N at "
                f"{100 * kappa[down]:+g} %")  # fmt: skip
    if zero.size == 0:
        raise ValueError("the sweep has no zero slip")
    free = float(fz[zero[0]])
    if name == "Fz_free_vs_static":
        if static is None:
            raise ValueError("the static rig has no result")
        deflection = float(sweep["deflection"].iloc[0])
        reference = float(np.interp(deflection, static["deflection"], static["Fz"]))
        note = f"{free:.0f} N rolling, {reference:.0f} N static at {deflection * 1e3:g} mm"
        return (free - reference) * scale, note
    up, down = _pair(kappa, driving, braking, at)
    note = f"at {100 * kappa[down]:+g} / {100 * kappa[up]:+g} %, Fz {free:.0f} N free"
    return f"{fz[down] - free:+.0f} N braking / {fz[up] - free:+.0f} N driving", note


# ------------------------------------------------------------------------------ summaries

#: Modes a summary lists.
SUMMARY_MODES = 3


def summarise(rig_type: str, tables: Mapping[str, pd.DataFrame]) -> dict[str, float]:
    """The headline numbers of one result, by the kind of rig (not the kind of model).

    ``StaticLoad``: ``Fz`` [N], ``radial_stiffness`` [N/m], ``contact_length`` [m] and
    ``deflection`` [m] at the last point. ``FreeRolling``: ``effective_rolling_radius`` [m] and
    ``omega_free`` [rad/s]. ``SlipSweep``: the largest ``|Fx|`` [N] and its share of ``Fz``.
    ``Modal``: the first :data:`SUMMARY_MODES` frequencies [Hz]. ``RoadRun``: the peak-to-peak
    of ``Fz`` and ``Fx`` [N] and the frequency of the largest peak of the ``Fz`` spectrum [Hz]
    (amplitude spectrum of the record without its mean, 2 Hz up).
    """
    first = next(iter(tables.values()))
    if rig_type == "StaticLoad":
        last = first.iloc[-1]
        names = ("Fz", "deflection", "radial_stiffness", "contact_length")
        return {name: float(last[name]) for name in names if name in first}
    if rig_type == "FreeRolling":
        row = first.iloc[0]
        return {name: float(row[name]) for name in ("effective_rolling_radius", "omega_free")}
    if rig_type == "SlipSweep":
        peak = int(np.argmax(np.abs(first["Fx"].to_numpy())))
        return {
            "Fx_peak": float(first["Fx"].iloc[peak]),
            "Fx_over_Fz": float(first["Fx"].iloc[peak] / first["Fz"].iloc[peak]),
        }
    if rig_type == "Modal":
        frequencies = first["frequency"].to_numpy()[:SUMMARY_MODES]
        return {f"mode_{k + 1}": float(f) for k, f in enumerate(frequencies)}
    if rig_type == "RoadRun":
        from tiremodels.signals import amplitude_spectrum, find_peak

        values: dict[str, float] = {}
        for name in ("Fz", "Fx"):
            signal = first[name].to_numpy()
            values[f"{name}_peak_to_peak"] = float(np.ptp(signal))
        t = first["t"].to_numpy()
        if len(t) > 16:
            rate = (len(t) - 1) / (t[-1] - t[0])
            spectrum = amplitude_spectrum(first["Fz"].to_numpy() - first["Fz"].mean(), rate)
            values["Fz_peak_frequency"] = float(find_peak(spectrum, f_min=2.0).frequency)
        return values
    return {}


def summary_table(
    spec: RigStudySpec, results: Mapping[tuple[str, str], Mapping[str, Any]]
) -> pd.DataFrame:
    """One row per model: ``<rig>: <metric>`` columns from :func:`summarise`, and wall times."""
    rows = []
    for model in spec.models:
        row: dict[str, Any] = {"model": model.name}
        for rig in spec.rigs:
            result = results.get((model.name, rig.name))
            if result is None:
                continue
            for metric, value in summarise(rig.rig, result["tables"]).items():
                row[f"{rig.name}: {metric}"] = value
            row[f"{rig.name}: wall time [s]"] = float(result["info"].get("wall_time", np.nan))
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ report

#: Figures per rig type: (x column, [y columns], x label, y labels, x scale, y scales).
_PLOTS: dict[str, tuple[str, tuple[str, ...], str, tuple[str, ...], float, tuple[float, ...]]] = {
    "StaticLoad": ("deflection", ("Fz", "radial_stiffness"), "deflection [mm]",
                   ("Fz [N]", "radial stiffness [N/mm]"), 1e3, (1.0, 1e-3)),
    "SlipSweep": ("slip_ratio", ("Fx", "Fz"), "slip ratio [%]", ("Fx [N]", "Fz [N]"),
                  100.0, (1.0, 1.0)),
    "RoadRun": ("x", ("Fz", "Fx"), "road position [m]", ("Fz [N]", "Fx [N]"), 1.0, (1.0, 1.0)),
}  # fmt: skip
#: Longest table shown on the page; longer ones (time histories) are in ``OUT/results/`` only.
MAX_SHOWN_ROWS = 60


def _figure(
    rig_type: str, curves: Sequence[tuple[str, pd.DataFrame]], title: str = ""
) -> Figure | None:
    if rig_type not in _PLOTS:
        return None
    x, ys, xlabel, ylabels, xs, yss = _PLOTS[rig_type]
    figure = Figure(figsize=(9.0, 3.6), layout="constrained")
    axes = figure.subplots(1, len(ys))
    for axis, y, ylabel, ys_ in zip(np.atleast_1d(axes), ys, ylabels, yss, strict=True):
        for label, table in curves:
            if x in table and y in table and len(table) > 1:
                ordered = table.sort_values(x)
                marker = "o" if len(table) <= MAX_SHOWN_ROWS else None
                axis.plot(ordered[x] * xs, ordered[y] * ys_, marker=marker, ms=3, label=label)
        axis.set_xlabel(xlabel)
        axis.set_ylabel(ylabel)
        axis.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    if title:
        figure.suptitle(title)
    return figure


def _shape_figure(shape: pd.DataFrame) -> Figure:
    """Lines of a deformed shape (columns line, x, z, x0, z0 [m]), whole and the bottom."""
    figure = Figure(figsize=(10.0, 4.6), layout="constrained")
    whole, bottom = figure.subplots(1, 2)
    for axis in (whole, bottom):
        for _, line in shape.groupby("line", sort=False):
            axis.plot(line["x0"] * 1e3, line["z0"] * 1e3, color="0.8", lw=0.8)
            axis.plot(line["x"] * 1e3, line["z"] * 1e3, color="C0", lw=1.0)
        axis.set_aspect("equal")
        axis.set_xlabel("x [mm]")
        axis.set_ylabel("z [mm]")
    low = float(shape["z0"].min()) * 1e3
    bottom.set_xlim(-150.0, 150.0)
    bottom.set_ylim(low - 10.0, low + 160.0)
    bottom.set_title("bottom")
    return figure


def _report(
    spec: RigStudySpec,
    runs: pd.DataFrame,
    results: Mapping[tuple[str, str], Mapping[str, Any]],
    published: pd.DataFrame,
) -> Report:
    report = Report(spec.title, spec.description)
    summary = summary_table(spec, results)
    report.add_section("Summary")
    report.add_table(
        "summary", summary.set_index("model").T.reset_index(names="rig: metric"),
        "Headline numbers of every (model, rig), SI units (tiremodels.rigstudy.summarise).",
    )  # fmt: skip
    if len(published):
        report.add_section("Against the published numbers")
        report.add_table("published", published, "Ours, published, difference.")
    if spec.markers is not None:
        table = _marker_table(spec.markers, results)
        if table is not None:
            report.add_section("Spoke markers")
            report.add_table("markers", table, f"Marker displacements [mm], spoke "
                             f"{spec.markers.spoke}; paper: {spec.markers.source}")  # fmt: skip
    by_type: dict[str, list[str]] = {}
    for rig in spec.rigs:
        by_type.setdefault(rig.rig, []).append(rig.name)
    for rig_type, entries in by_type.items():
        report.add_section(rig_type)
        # one model: its rigs of a kind overlaid; several: one figure per rig, the models on it
        groups = (
            [(rig_type, entries)]
            if len(spec.models) == 1
            else [(rig_name, [rig_name]) for rig_name in entries]
        )
        for title, rig_names in groups:
            curves = []
            for model in spec.models:
                for rig_name in rig_names:
                    result = results.get((model.name, rig_name))
                    if result is None:
                        continue
                    first = next(iter(result["tables"].values()))
                    label = rig_name if len(spec.models) == 1 else model.name
                    curves.append((label, first))
            figure = _figure(rig_type, curves, title)
            if figure is not None and curves:
                what = "every rig" if len(spec.models) == 1 else "every model"
                report.add_figure(_slug(title).lower(), figure, f"{title}: {what}.")
        for model in spec.models:
            for rig_name in entries:
                result = results.get((model.name, rig_name))
                shape = None if result is None else result["info"].get("shape")
                if shape:
                    name = f"shape-{_slug(model.name)}-{_slug(rig_name)}".lower()
                    report.add_figure(name, _shape_figure(pd.DataFrame(shape)),
                                      f"{model.name}, {rig_name}: deformed shape (grey: "
                                      "unloaded), true scale.")  # fmt: skip
        for model in spec.models:
            for rig_name in entries:
                result = results.get((model.name, rig_name))
                if result is None:
                    continue
                wall = result["info"].get("wall_time", float("nan"))
                for table_name, table in result["tables"].items():
                    caption = f"{model.name}, {rig_name} ({table_name}); {wall:.1f} s"
                    if table_name == "pressure" or len(table) > MAX_SHOWN_ROWS:
                        report.add_text(f"{caption}: {len(table)} rows, in results/ "
                                        f"({table_name}.csv).")  # fmt: skip
                        continue
                    name = f"{_slug(model.name)}-{_slug(rig_name)}-{table_name}".lower()
                    report.add_table(name, table, caption)
    report.add_section("Runs")
    columns = [c for c in ("model", "rig", "rig_type", "status", "run_time", "error") if c in runs]
    report.add_table("runs", runs[columns], "Every (model, rig) with its wall time [s].")
    return report


def _marker_table(
    markers: MarkerTable, results: Mapping[tuple[str, str], Mapping[str, Any]]
) -> pd.DataFrame | None:
    result = results.get((markers.model, markers.rig))
    if result is None or "markers" not in result["info"]:
        return None
    table = pd.DataFrame(result["info"]["markers"])
    table = table[(table["spoke"] == markers.spoke) & (table["point"] == table["point"].max())]
    table = table.reset_index(drop=True).iloc[: len(markers.paper_dY)]
    n = len(table)
    dy, dx = np.asarray(markers.paper_dY[:n]), np.asarray(markers.paper_dX[:n])
    return pd.DataFrame(
        {
            "marker": table["marker"],
            "fraction": table["fraction"],
            "dY": table["dY"] * 1e3,
            "paper dY": dy,
            "dY difference": table["dY"] * 1e3 - dy,
            "dX": table["dX"] * 1e3,
            "paper dX": dx,
            "dX difference": table["dX"] * 1e3 - dx,
        }
    )
