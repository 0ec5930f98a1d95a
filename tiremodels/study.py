"""Declarative studies: a TOML file -> a design of runs -> responses -> analysis -> report.

A study file names the fidelity and tire(s), the control factors and their levels, the noise
factors, the rig and the response (``docs/studies.md`` describes the format, with the bundled
paper studies as examples). ``run_study`` builds the inner x outer design, runs every (inner row,
outer row, speed) as ``model.with_parameters(...).run(rig)`` followed by the response function,
through the resumable runner (serial, local processes or a Dask cluster), analyses the responses
Taguchi's way and writes ``report.html``, ``figures/`` and ``tables/`` into the output folder,
next to the run store (``runs/``) that makes a rerun skip every finished run.

A file with ``[study] kind = "comparison"`` is a side-by-side comparison of cases instead of a
DOE (:mod:`tiremodels.comparison`); :func:`load_study` and :func:`run_study` dispatch on the kind.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import os
import time
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from hashlib import sha256
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pandas as pd
from statsmodels.tools.sm_exceptions import SingularMatrixWarning

from tiremodels.data import resolve_tire
from tiremodels.doe.analysis import (
    AnalysisError,
    anova,
    optimal_levels,
    predict,
    response_table,
    sensitivity_matrix,
    sn_ratios,
)
from tiremodels.doe.design import Design, Factor, NoiseFactor, make_design
from tiremodels.doe.plots import main_effects_plot, sensitivity_heatmap
from tiremodels.doe.responses import (
    FOOTPRINT_RESPONSES,
    correlation_response,
    footprint_responses,
    response_names,
    spectrum_responses,
)
from tiremodels.doe.runner import RunStore, Task, canonical_json, run_tasks
from tiremodels.model import TireModel, registered_models
from tiremodels.mor.snapshots import SnapshotPlan
from tiremodels.mor.training import TrainingSpec, ensure_reduction
from tiremodels.report import Report
from tiremodels.rigs import RoadRun, RoadRunResult
from tiremodels.road import Road, parse_road_spec
from tiremodels.study_reference import (
    ReferenceRuns,
    ReferenceSignals,
    ReferenceSpec,
    condition_of,
    correlations,
    parse_reference,
    ranking_table,
    reference_figure,
    run_references,
)

if TYPE_CHECKING:
    from tiremodels.comparison import ComparisonResult, ComparisonSpec
    from tiremodels.rigstudy import RigStudyResult, RigStudySpec

logger = logging.getLogger(__name__)

__all__ = [
    "PaperFinding",
    "StudyError",
    "StudyResult",
    "StudySpec",
    "bundled_studies",
    "load_study",
    "run_study",
]

SNKind = Literal["larger", "smaller", "nominal", "nominal_i", "nominal_adjusted"]
_SN_KINDS = ("larger", "smaller", "nominal", "nominal_i", "nominal_adjusted")


class StudyError(ValueError):
    """A study file that cannot be run; the message names the file, the key and the rule."""


# ------------------------------------------------------------------------------ specification


@dataclass(frozen=True)
class PaperFinding:
    """A published finding the report sets its own ranking beside.

    Attributes
    ----------
    text : str
        The finding as published.
    responses : tuple of str
        Response columns it concerns (``"<response>@<speed>"`` for multi-speed studies); empty:
        every response.
    top : tuple of str
        Factors that should be the most sensitive (within the first ``len(top)`` ranks).
    bottom : tuple of str
        Factors that should be the least sensitive.
    better : Mapping[str, int]
        Factor -> the level (1-based) that should be optimal for the SN ratio.
    """

    text: str
    responses: tuple[str, ...] = ()
    top: tuple[str, ...] = ()
    bottom: tuple[str, ...] = ()
    better: Mapping[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class StudySpec:
    """A parsed, validated study file (see :func:`load_study`)."""

    name: str
    title: str
    description: str
    fidelity: str
    integrator: str
    array: str | None
    sn: SNKind
    sensitivity: Literal["means", "sn"]
    factors: tuple[Factor, ...]
    noise: tuple[NoiseFactor, ...]
    speeds_kph: tuple[float, ...]
    start: float
    after: float
    sample_rate: float
    axle: Literal["fixed", "free"]
    response: str
    response_options: Mapping[str, Any]
    findings: tuple[PaperFinding, ...]
    source: str
    #: ``from_tir`` options of the base model (``[model]``).
    model_options: Mapping[str, Any] = field(default_factory=dict)
    #: How the reduction of a reduced model is trained (``[reduction]``, fidelity ``fe-mem``).
    training: TrainingSpec | None = None
    #: Held deflection [m] of a footprint study (``[rig] deflection``; None: the load noise).
    deflection: float | None = None
    #: Another model as the reference of a correlation study (``[reference]``; None: the
    #: base model at the tire's file values).
    reference: ReferenceSpec | None = None

    def design(self) -> Design:
        """The inner x outer design of this study."""
        return make_design(self.factors, array=self.array, noise=self.noise)

    @property
    def response_names(self) -> list[str]:
        """The response columns each run produces."""
        if self.reference is not None:
            signal = str(self.response_options.get("signal", "contact_normal_force"))
            return self.reference.response_names(signal)
        return response_names(self.response, self.response_options)


def _fail(source: str, key: str, rule: str) -> StudyError:
    return StudyError(f"{source}: {key}: {rule}")


def _get(table: Mapping[str, Any], key: str, source: str, kind: type | tuple[type, ...]) -> Any:
    if key not in table:
        raise _fail(source, key, "is required")
    value = table[key]
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise _fail(source, key, f"= {value!r} must be {names}")
    return value


def load_study(path: str | os.PathLike[str]) -> StudySpec | ComparisonSpec | RigStudySpec:
    """Read and validate a study file (TOML); a bundled study may be named without a path.

    ``[study] kind`` chooses the kind: absent or ``"doe"``, a Taguchi DOE study
    (:class:`StudySpec`); ``"comparison"``, a comparison of cases
    (:class:`tiremodels.comparison.ComparisonSpec`); ``"rigs"``, named rigs on named models
    (:class:`tiremodels.rigstudy.RigStudySpec`).

    Raises
    ------
    StudyError
        For a missing or invalid key (the message names the file and the key).
    """
    file = Path(path)
    if not file.is_file():
        bundled = bundled_studies()
        if str(path) in bundled:
            file = bundled[str(path)]
        else:
            raise StudyError(
                f"{path}: no such study file or bundled study (bundled: {', '.join(bundled)})"
            )
    source = str(file)
    try:
        data = tomllib.loads(file.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{source}: not valid TOML: {error}") from error

    study = _get(data, "study", source, dict)
    kind = study.get("kind", "doe")
    if kind == "comparison":
        from tiremodels.comparison import parse_comparison

        return parse_comparison(data, file)
    if kind == "rigs":
        from tiremodels.rigstudy import parse_rig_study

        return parse_rig_study(data, file)
    if kind != "doe":
        raise _fail(
            source, "study.kind", f"= {kind!r} must be 'doe' (the default), 'comparison' or 'rigs'"
        )
    return _doe_study(data, study, file)


def _doe_study(data: Mapping[str, Any], study: Mapping[str, Any], file: Path) -> StudySpec:
    """The DOE study of a parsed file."""
    source = str(file)
    fidelity = _get(study, "fidelity", f"{source} [study]", str)
    models = registered_models()
    if fidelity not in models:
        raise _fail(source, "study.fidelity", f"= {fidelity!r} must be one of {sorted(models)}")
    sn = study.get("sn", "larger")
    if sn not in _SN_KINDS:
        raise _fail(source, "study.sn", f"= {sn!r} must be one of {_SN_KINDS}")
    sensitivity = study.get("sensitivity", "sn")
    if sensitivity not in ("means", "sn"):
        raise _fail(source, "study.sensitivity", f"= {sensitivity!r} must be 'means' or 'sn'")

    factors = []
    for index, entry in enumerate(_get(data, "factors", source, list)):
        where = f"{source} factors[{index}]"
        name = _get(entry, "name", where, str)
        levels = _get(entry, "levels", where, list)
        parameters = tuple(entry.get("parameters", (name,)))
        try:
            factors.append(
                Factor(
                    name=name,
                    levels=tuple(tuple(v) if isinstance(v, list) else v for v in levels),
                    parameters=parameters,
                )
            )
        except ValueError as error:
            raise StudyError(f"{where}: {error}") from error

    folder = file.parent
    noise = []
    for name, values in data.get("noise", {}).items():
        if not isinstance(values, list) or len(values) < 1:
            raise _fail(source, f"noise.{name}", "must be a list of levels")
        if name == "tire":
            try:
                values = [str(resolve_tire(str(v), folder)) for v in values]
            except FileNotFoundError as error:
                raise _fail(source, "noise.tire", str(error)) from error
        if name == "road":
            for value in values:
                try:
                    parse_road_spec(str(value))
                except ValueError as error:
                    raise _fail(source, "noise.road", str(error)) from error
        labels = tuple(Path(v).stem if name == "tire" else str(v) for v in values)
        noise.append(NoiseFactor(name=name, levels=tuple(values), labels=labels))
    response = _get(data, "response", source, dict)
    kind = _get(response, "kind", f"{source} [response]", str)
    if kind not in ("correlation", "spectrum", "footprint"):
        raise _fail(
            source, "response.kind", f"= {kind!r} must be 'correlation', 'spectrum' or 'footprint'"
        )
    names = {factor.name for factor in noise}
    buildable = hasattr(models[fidelity], "from_tir")
    if kind == "footprint":
        # a press and a free roll on a flat road: the road is implied; a model that is not
        # built from a tire file (the NPT) takes no tire
        if "road" in names:
            raise _fail(source, "noise.road", "a footprint study runs on a flat road: drop it")
        noise.append(NoiseFactor(name="road", levels=("flat",), labels=("flat",)))
        if not buildable:
            if "tire" in names:
                raise _fail(
                    source, "noise.tire", f"fidelity {fidelity!r} is not built from a tire file"
                )
            noise.append(NoiseFactor(name="tire", levels=("",), labels=("default",)))
        names = {factor.name for factor in noise}
    if not {"tire", "road", "load"} <= names:
        raise _fail(source, "noise", "must give tire, road and load (lists of one or more)")

    rig = _get(data, "rig", source, dict)
    speeds = rig.get("speed_kph")
    if isinstance(speeds, int | float):
        speeds = [speeds]
    if (
        not isinstance(speeds, list)
        or not speeds
        or any(not isinstance(s, int | float) or s <= 0 for s in speeds)
    ):
        raise _fail(source, "rig.speed_kph", f"= {speeds!r} must be a positive number or list")
    axle = rig.get("axle", "fixed")
    if axle not in ("fixed", "free"):
        raise _fail(source, "rig.axle", f"= {axle!r} must be 'fixed' or 'free'")

    options = {k: v for k, v in response.items() if k != "kind"}
    deflection = rig.get("deflection")
    if kind == "footprint":
        wanted = options.get("responses", ["radial_stiffness", "contact_area"])
        if (
            not isinstance(wanted, list)
            or not wanted
            or any(name not in FOOTPRINT_RESPONSES for name in wanted)
        ):
            raise _fail(
                source, "response.responses",
                f"= {wanted!r} must be a list of {list(FOOTPRINT_RESPONSES)}",
            )  # fmt: skip
        if deflection is not None and not (
            isinstance(deflection, int | float) and 0.0 < deflection < 0.2
        ):
            raise _fail(source, "rig.deflection", f"= {deflection!r} must be in (0, 0.2) m")
    elif deflection is not None:
        raise _fail(source, "rig.deflection", "is for footprint studies only")

    findings = tuple(
        PaperFinding(
            text=_get(entry, "text", f"{source} findings[{i}]", str),
            responses=tuple(entry.get("responses", ())),
            top=tuple(entry.get("top", ())),
            bottom=tuple(entry.get("bottom", ())),
            better=dict(entry.get("better", {})),
        )
        for i, entry in enumerate(data.get("findings", []))
    )
    known = {factor.name for factor in factors}
    for finding in findings:
        unknown = (set(finding.top) | set(finding.bottom) | set(finding.better)) - known
        if unknown:
            raise _fail(source, "findings", f"name unknown factors {sorted(unknown)}")

    model_options = data.get("model", {})
    if not isinstance(model_options, dict):
        raise _fail(source, "model", f"= {model_options!r} must be a table")
    from tiremodels.comparison import _check_model_options, parse_reduction_table

    _check_model_options(models[fidelity], fidelity, model_options, source)
    training = parse_reduction_table(data, fidelity, model_options, source, folder)
    reference = parse_reference(data, kind, source, folder)
    return StudySpec(
        name=str(study.get("name", file.stem)),
        title=str(study.get("title", file.stem)),
        description=str(study.get("description", "")),
        fidelity=fidelity,
        integrator=str(study.get("integrator", "rk4")),
        array=study.get("array"),
        sn=sn,
        sensitivity=sensitivity,
        factors=tuple(factors),
        noise=tuple(noise),
        speeds_kph=tuple(float(s) for s in speeds),
        start=float(rig.get("start", 0.6)),
        after=float(rig.get("after", 0.5)),
        sample_rate=float(rig.get("sample_rate", 1000.0)),
        axle=axle,
        response=kind,
        response_options=options,
        findings=findings,
        source=source,
        model_options=dict(model_options),
        training=training,
        deflection=None if deflection is None else float(deflection),
        reference=reference,
    )


def bundled_studies() -> dict[str, Path]:
    """The studies shipped with the package, by name."""
    folder = files("tiremodels").joinpath("studies")
    return {
        entry.name.removesuffix(".toml"): Path(str(entry))
        for entry in sorted(folder.iterdir(), key=lambda e: e.name)
        if entry.name.endswith(".toml")
    }


# ------------------------------------------------------------------------------ evaluation


@dataclass(frozen=True)
class Evaluation:
    """Everything one run needs (picklable: sent to worker processes and Dask workers)."""

    fidelity: str
    tire: str
    integrator: str
    settings: Mapping[str, float]
    road: str
    load: float
    speed_kph: float
    start: float
    after: float
    sample_rate: float
    axle: str
    response: str
    response_options: Mapping[str, Any]
    #: ``from_tir`` options of the base model (with the reduction's path for ``fe-mem``).
    model_options: Mapping[str, Any] = field(default_factory=dict)
    #: Held deflection [m] of a footprint run (None: press to ``load``).
    deflection: float | None = None
    #: The reference model of a correlation study (None: the self-reference).
    reference: ReferenceSpec | None = None
    #: Its signal and the base model's for this run's condition (filled in by :func:`run_study`).
    reference_signals: ReferenceSignals | None = None


@functools.lru_cache(maxsize=16)
def _base_model(fidelity: str, tire: str, integrator: str, options: str = "{}") -> TireModel:
    cls = registered_models()[fidelity]
    from_tir = getattr(cls, "from_tir", None)
    model_options = json.loads(options)
    if from_tir is None:  # the NPT: built from its own defaults
        from tiremodels.comparison import build_model

        return build_model(fidelity, tire, model_options)
    if fidelity == "rigid-ring":
        from tiremodels.rigidring import SolverOptions

        integrator = model_options.pop("integrator", integrator)
        solver = SolverOptions(
            integrator="rk4" if integrator == "rk4" else "cvodes", **model_options
        )
        return from_tir(tire, solver=solver)  # type: ignore[no-any-return]
    return from_tir(tire, **model_options)  # type: ignore[no-any-return]


@functools.lru_cache(maxsize=32)
def _road(spec: str) -> Road:
    return parse_road_spec(spec)


def _rig(job: Evaluation) -> RoadRun:
    return RoadRun.past_feature(
        _road(job.road), job.speed_kph / 3.6, after=job.after, start=job.start,
        load=job.load, axle=job.axle, sample_rate=job.sample_rate,
    )  # fmt: skip


@functools.lru_cache(maxsize=64)
def _reference(
    fidelity: str, tire: str, integrator: str, rig: RoadRun, options: str = "{}"
) -> RoadRunResult:
    result = _base_model(fidelity, tire, integrator, options).run(rig)
    assert isinstance(result, RoadRunResult)
    return result


def evaluate(job: Evaluation) -> dict[str, float]:
    """Run one (inner row, outer row, speed): ``model.with_parameters(...).run(rig)`` + response."""
    model_key = canonical_json(dict(job.model_options))
    base = _base_model(job.fidelity, job.tire, job.integrator, model_key)
    model = base.with_parameters(**job.settings)
    if job.response == "footprint":
        return footprint_responses(
            model,
            response_names("footprint", job.response_options),
            load=None if job.deflection is not None else job.load,
            deflection=job.deflection,
            speed=job.speed_kph / 3.6,
        )
    rig = _rig(job)
    result = model.run(rig)
    assert isinstance(result, RoadRunResult)
    if job.response == "correlation" and job.reference is not None:
        if job.reference_signals is None:
            raise ValueError("the run has no reference signals; run_study computes them first")
        signal = str(job.response_options.get("signal", "contact_normal_force"))
        x = result.timeseries["x"].to_numpy(dtype=float)
        values = result.timeseries[signal].to_numpy(dtype=float)
        return correlations(job.reference_signals, x, values, job.reference, signal)
    if job.response == "correlation":
        reference = _reference(job.fidelity, job.tire, job.integrator, rig, model_key)
        signal = str(job.response_options.get("signal", "contact_normal_force"))
        return correlation_response(result, reference, signal)
    options = job.response_options
    return spectrum_responses(
        result,
        signals=tuple(options.get("signals", ("Fx", "Fz"))),
        f_min=float(options.get("f_min", 20.0)),
        f_max=float(options.get("f_max", 200.0)),
    )


def study_tasks(
    spec: StudySpec,
    design: Design,
    model_options: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[Task]:
    """One task per (run of the design, speed).

    ``model_options`` maps a tire file to its model options when they differ per tire (the
    trained reduction of each tire); by default every run has :attr:`StudySpec.model_options`.
    A run's key covers the model options (and so the reduction it uses) when there are any.
    """
    tasks = []
    for run in design.runs():
        tire = str(run.noise["tire"])
        options = dict(spec.model_options)
        if model_options is not None and tire in model_options:
            options = dict(model_options[tire])
        suffix = ""
        if options:
            suffix = "-m" + sha256(canonical_json(options).encode()).hexdigest()[:8]
        if spec.reference is not None:
            signal = str(spec.response_options.get("signal", "contact_normal_force"))
            suffix += spec.reference.run_suffix(signal)
        for speed in spec.speeds_kph:
            job = Evaluation(
                fidelity=spec.fidelity,
                tire=str(run.noise["tire"]),
                integrator=spec.integrator,
                settings=dict(run.settings),
                road=str(run.noise["road"]),
                load=float(run.noise["load"]),
                speed_kph=speed,
                start=spec.start,
                after=spec.after,
                sample_rate=spec.sample_rate,
                axle=spec.axle,
                response=spec.response,
                response_options=dict(spec.response_options),
                model_options=options,
                deflection=spec.deflection,
                reference=spec.reference,
            )
            labels = {
                "run": run.index + 1,
                "inner_row": run.inner_row + 1,
                "outer_row": run.outer_row + 1,
                "speed_kph": speed,
                "tire": Path(str(run.noise["tire"])).stem or "default",
                "road": str(run.noise["road"]).split(":")[0],
                "load": float(run.noise["load"]),
            }
            # the row numbers keep keys unique when an array's unused columns repeat a row
            key = f"{run.key[:24]}-r{run.inner_row + 1}c{run.outer_row + 1}-{speed:g}kph{suffix}"
            tasks.append(Task(key=key, payload=job, labels=labels))
    return tasks


# ------------------------------------------------------------------------------ analysis


@dataclass
class ResponseAnalysis:
    """Taguchi analysis of one response (at one speed)."""

    column: str
    replicates: pd.DataFrame  # inner run x noise condition
    means: pd.DataFrame  # response table of the run means
    sn: pd.DataFrame  # response table of the SN ratios
    anova: pd.DataFrame | None
    pooled: tuple[str, ...]
    optimal: dict[str, int]
    prediction: dict[str, float] | None
    note: str = ""


@dataclass
class StudyResult:
    """What :func:`run_study` returns: the runs, the analyses and the report path."""

    spec: StudySpec
    runs: pd.DataFrame
    analyses: dict[str, ResponseAnalysis]
    sensitivity: pd.DataFrame
    comparison: pd.DataFrame
    report: Path
    wall_time: float
    reused: int = 0


def _column_name(response: str, speed: float, speeds: Sequence[float]) -> str:
    return response if len(speeds) == 1 else f"{response}@{speed:g}"


def analyse(spec: StudySpec, design: Design, runs: pd.DataFrame) -> dict[str, ResponseAnalysis]:
    """Response tables, ANOVA, optimal levels and prediction for every response (and speed)."""
    factor_levels = design.inner.copy()
    factor_levels.index = pd.RangeIndex(1, len(factor_levels) + 1)
    ok = runs[runs["status"] == "ok"]
    analyses: dict[str, ResponseAnalysis] = {}
    with warnings.catch_warnings():
        # rows left out after failed runs make the design rank-deficient; the note says so
        warnings.simplefilter("ignore", SingularMatrixWarning)
        for speed in spec.speeds_kph:
            _analyse_speed(spec, factor_levels, ok, speed, analyses)
    return analyses


def _analyse_speed(
    spec: StudySpec,
    factor_levels: pd.DataFrame,
    ok: pd.DataFrame,
    speed: float,
    analyses: dict[str, ResponseAnalysis],
) -> None:
    """Analyse every response at one speed into ``analyses``."""
    at_speed = ok[ok["speed_kph"] == speed]
    absent = [name for name in spec.response_names if name not in ok.columns]
    if absent and not ok.empty:
        raise StudyError(
            f"{spec.name}: the stored runs have no response {absent[0]!r} (recorded for "
            "another response definition); run the study into a new folder"
        )
    for response in spec.response_names:
        column = _column_name(response, speed, spec.speeds_kph)
        replicates = at_speed.pivot_table(
            index="inner_row", columns="outer_row", values=response, aggfunc="first"
        ).reindex(index=factor_levels.index)
        missing = int(replicates.isna().to_numpy().sum())
        complete = replicates.dropna(axis=0, how="any")
        levels = factor_levels.loc[complete.index]
        means = complete.mean(axis=1)
        analysis = ResponseAnalysis(column, replicates, pd.DataFrame(), pd.DataFrame(), None,
                                    (), {}, None)  # fmt: skip
        if missing:
            dropped = len(replicates) - len(complete)
            analysis.note = (
                f"{missing} runs failed; the {dropped} inner rows they belong to are left "
                "out, so the array is no longer balanced for this response. "
            )
            logger.info("%s: %s", column, analysis.note)
        try:
            sn = sn_ratios(complete, spec.sn)
            analysis.means = response_table(levels, means)
            analysis.sn = response_table(levels, sn)
            result = anova(levels, sn, auto_pool=0.05)
            analysis.anova = result.table
            analysis.pooled = result.pooled
            analysis.optimal = optimal_levels(analysis.sn, goal="max")
            try:
                estimate = predict(levels, sn, analysis.optimal, anova_result=result)
                analysis.prediction = {
                    "predicted_sn": estimate.mean,
                    "ci_mean": estimate.ci_mean,
                    "ci_confirmation": estimate.ci_confirmation,
                    "n_eff": estimate.n_eff,
                }
            except AnalysisError as error:
                analysis.note += f"No prediction: {error}"
        except (AnalysisError, ValueError, np.linalg.LinAlgError) as error:
            analysis.note += f"Analysis not possible: {error}"
            logger.warning("%s: %s", column, error)
        analyses[column] = analysis


def _ranks(table: pd.DataFrame) -> pd.Series:
    deltas = pd.Series(table.loc["Delta"], dtype=float)
    return deltas.rank(ascending=False, method="min")


def compare_with_paper(spec: StudySpec, analyses: Mapping[str, ResponseAnalysis]) -> pd.DataFrame:
    """One row per published finding: what the paper says, what this study found, agreement."""
    rows = []
    usable = {k: a for k, a in analyses.items() if not a.means.empty}
    for finding in spec.findings:
        columns = [c for c in (finding.responses or tuple(usable)) if c in usable]
        if not columns:
            rows.append({"paper": finding.text, "this study": "no usable response",
                         "agreement": "not evaluated"})  # fmt: skip
            continue
        checks: list[bool] = []
        details = []
        for column in columns:
            analysis = usable[column]
            table = analysis.sn if spec.sensitivity == "sn" else analysis.means
            ranks = _ranks(table)
            count = len(ranks)
            notes = []
            for factor in finding.top:
                checks.append(bool(ranks[factor] <= len(finding.top)))
                notes.append(f"{factor} rank {ranks[factor]:.0f}/{count}")
            for factor in finding.bottom:
                checks.append(bool(ranks[factor] >= count - len(finding.bottom) + 1))
                notes.append(f"{factor} rank {ranks[factor]:.0f}/{count}")
            for factor, level in finding.better.items():
                best = analysis.optimal.get(factor, -1) + 1
                checks.append(best == level)
                notes.append(f"{factor} best at level {best} (paper: {level})")
            leaders = ", ".join(str(f) for f in ranks.sort_values().index[:3])
            details.append(f"{column}: {'; '.join(notes)} (most sensitive: {leaders})")
        if not checks:
            agreement = "not evaluated"
        elif all(checks):
            agreement = "agrees"
        elif any(checks):
            agreement = f"partly ({sum(checks)} of {len(checks)} checks)"
        else:
            agreement = "disagrees"
        rows.append({"paper": finding.text, "this study": " | ".join(details),
                     "agreement": agreement})  # fmt: skip
    return pd.DataFrame(rows, columns=["paper", "this study", "agreement"])


def _sensitivity(spec: StudySpec, analyses: Mapping[str, ResponseAnalysis]) -> pd.DataFrame:
    tables = {
        column: (analysis.sn if spec.sensitivity == "sn" else analysis.means)
        for column, analysis in analyses.items()
        if not analysis.means.empty
    }
    return sensitivity_matrix(tables) if tables else pd.DataFrame()


# ------------------------------------------------------------------------------ report


def _write_report(
    spec: StudySpec,
    design: Design,
    runs: pd.DataFrame,
    analyses: Mapping[str, ResponseAnalysis],
    sensitivity: pd.DataFrame,
    comparison: pd.DataFrame,
    folder: Path,
    wall_time: float,
    reused: int,
    references: ReferenceRuns | None = None,
) -> Path:
    failed = int((runs["status"] != "ok").sum())
    report = Report(
        spec.title,
        summary=(
            f"{spec.description} Design {design.array_name}: {len(design.inner)} inner runs x "
            f"{len(design.outer)} noise conditions x {len(spec.speeds_kph)} speed(s) = "
            f"{len(runs)} runs ({failed} failed), fidelity {spec.fidelity}, SN {spec.sn}; "
            f"{len(runs) - reused} runs computed in {wall_time:.1f} s, {reused} reused from the "
            f"run store. Study file: {Path(spec.source).name}."
        ),
    )
    report.add_section(
        "Comparison with the paper",
        "The published findings beside this study's ranking, stated plainly.",
    )
    report.add_table("paper_comparison", comparison)
    if references is not None and spec.reference is not None:
        _reference_sections(report, spec, spec.reference, references, analyses, sensitivity)
    if not sensitivity.empty:
        report.add_section(
            "Sensitivity index",
            f"Delta of each factor over the sum of Deltas, per response ({spec.sensitivity}).",
        )
        signals = spec.response_options.get("signals") if spec.response == "spectrum" else None
        if signals:  # one matrix per force over metrics and speeds, as in the paper
            for signal in signals:
                columns = [c for c in sensitivity.columns if str(c).startswith(f"{signal}_")]
                report.add_figure(
                    f"sensitivity_{signal}",
                    sensitivity_heatmap(sensitivity[columns], title=f"{signal}: {spec.title}"),
                    f"Sensitivity index of the {signal} responses (each column sums to 1).",
                )
        else:
            report.add_figure("sensitivity", sensitivity_heatmap(sensitivity, title=spec.title),
                              "Sensitivity index (each column sums to 1).")  # fmt: skip
        report.add_table("sensitivity_index", sensitivity.rename_axis("factor").reset_index())
    report.add_section("Design", f"Inner array {design.array_name}; noise conditions (outer).")
    inner = design.inner.copy()
    for factor in design.factors:
        inner[factor.name] = inner[factor.name] + 1
    inner.index = pd.RangeIndex(1, len(inner) + 1, name="run")
    report.add_table("design_inner", inner.reset_index())
    outer = design.outer.copy() + 1
    outer.index = pd.RangeIndex(1, len(outer) + 1, name="condition")
    for noise in design.noise:  # show the noise levels by name, not by number
        labels = noise.level_labels
        outer[noise.name] = [labels[level - 1] for level in outer[noise.name]]
    report.add_table("design_outer", outer.reset_index())
    for column, analysis in analyses.items():
        safe = column.replace("@", "_at_").replace(".", "_")
        report.add_section(f"Response {column}", analysis.note)
        if analysis.means.empty:
            continue
        report.add_figure(
            f"main_effects_{safe}",
            main_effects_plot(analysis.means, analysis.sn, title=column),
            f"Main effects of {column}: means (top) and SN ratios ({spec.sn}, bottom).",
        )
        report.add_table(f"response_means_{safe}", analysis.means.reset_index(names="row"))
        report.add_table(f"response_sn_{safe}", analysis.sn.reset_index(names="row"))
        if analysis.anova is not None:
            caption = "ANOVA of the SN ratios" + (
                f" (pooled into error: {', '.join(analysis.pooled)})" if analysis.pooled else ""
            )
            report.add_table(f"anova_{safe}", analysis.anova.reset_index(names="source"), caption)
        optimal = {factor: level + 1 for factor, level in analysis.optimal.items()}
        summary = pd.DataFrame([{"factor": k, "optimal level": v} for k, v in optimal.items()])
        if analysis.prediction is not None:
            summary = pd.concat(
                [
                    summary,
                    pd.DataFrame(
                        [{"factor": k, "optimal level": v} for k, v in analysis.prediction.items()]
                    ),
                ],
                ignore_index=True,
            )
        report.add_table(f"optimal_{safe}", summary,
                         "Optimal levels (SN, 1-based) and the predicted SN with its 95 % "
                         "half-widths (mean, one confirmation run).")  # fmt: skip
    report.add_section("Runs", "Every run with its labels, status and responses.")
    report.add_table("runs", runs)
    return report.write_into(folder)


def _reference_sections(
    report: Report,
    spec: StudySpec,
    reference: ReferenceSpec,
    references: ReferenceRuns,
    analyses: Mapping[str, ResponseAnalysis],
    sensitivity: pd.DataFrame,
) -> None:
    """The report's sections on the reference model: its runs, and the rankings side by side."""
    signal = str(spec.response_options.get("signal", "contact_normal_force"))
    names = reference.response_names(signal)
    for speed in spec.speeds_kph if reference.self_reference else ():
        pair = [_column_name(name, speed, spec.speeds_kph) for name in names]
        if not all(column in sensitivity.columns for column in pair):
            continue  # a response without an analysis (its notes say why)
        short = {column: column.removeprefix(f"{signal}_correlation_") for column in pair}
        table, sentence = ranking_table(sensitivity.rename(columns=short), list(short.values()))
        at = f" at {speed:g} km/h" if len(spec.speeds_kph) > 1 else ""
        report.add_section(
            f"Ranking against {reference.fidelity} and against the self-reference{at}",
            f"The sensitivity index ({spec.sensitivity}) and rank of every factor when each run "
            f"is correlated with the {reference.fidelity} model's {reference.signal} and with "
            f"the {spec.fidelity} model at the tire's own file values. {sentence}",
        )
        suffix = f"_at_{speed:g}".replace(".", "_") if at else ""
        report.add_table(f"ranking_reference_vs_self{suffix}", table)
    options = ", ".join(f"{k} = {v}" for k, v in reference.options.items()) or "defaults"
    records = references.records
    report.add_section(
        f"Reference model: {reference.fidelity}",
        f"Each noise condition's reference is a run of the {reference.fidelity} model "
        f"({options}) on the study's rig; every run's {signal} is correlated with its "
        f"{reference.signal} over road position. {len(records)} reference runs, "
        f"{float(records['wall_time'].sum()):.1f} s of runs in all (reused ones included).",
    )
    report.add_figure(
        "reference_signals",
        reference_figure(references, reference, signal, spec.fidelity),
        f"The reference signal ({reference.fidelity} {reference.signal}) and the "
        f"{spec.fidelity} model's {signal} at the tire's file values, per noise condition.",
    )
    shown = ["tire", "road", "load", "speed_kph", "reference_time", "base_time",
             "reference_peak", "base_peak"]  # fmt: skip
    report.add_table(
        "reference_runs",
        records[[c for c in shown if c in records.columns]],
        "Wall times [s] of the reference and base runs, and the largest value of each one's "
        "signal.",
    )


# ------------------------------------------------------------------------------ entry point


def _training_plan(spec: StudySpec, training: TrainingSpec) -> SnapshotPlan:
    """Where a study's reductions are trained: its first road and load, its lowest speed."""
    noise = {factor.name: factor for factor in spec.noise}
    road = str(noise["road"].levels[0])
    load = float(noise["load"].levels[0])
    speed = min(spec.speeds_kph)
    rig = RoadRun.past_feature(
        _road(road), speed / 3.6, after=spec.after, start=spec.start, load=load,
        axle=spec.axle, sample_rate=spec.sample_rate,
    )  # fmt: skip
    return training.plan(
        road=road, speed_kph=speed, load=load, start=rig.start,
        distance=rig.speed * rig.run_duration, sample_rate=spec.sample_rate,
    )  # fmt: skip


def _train_reductions(
    spec: StudySpec,
    folder: Path,
    **runner: Any,
) -> dict[str, dict[str, Any]] | None:
    """The model options of every tire with its trained reduction (``[reduction]``), or None.

    Each tire of the noise factor gets a reduction trained for the study's first road and
    load and its lowest speed (the range: :meth:`~tiremodels.mor.training.TrainingSpec.plan`;
    ``[reduction]`` may set it). The reductions live in ``OUT/reduction/`` and a rerun reuses them.
    """
    if spec.training is None:
        return None
    plan = _training_plan(spec, spec.training)
    noise = {factor.name: factor for factor in spec.noise}
    options: dict[str, dict[str, Any]] = {}
    for tire in noise["tire"].levels:
        path = ensure_reduction(
            str(tire), spec.model_options, plan, spec.training.settings(),
            folder / "reduction", **runner,
        )  # fmt: skip
        options[str(tire)] = {**spec.model_options, "reduction": str(path)}
    return options


def _run_references(
    spec: StudySpec,
    reference: ReferenceSpec,
    tasks: Sequence[Task],
    folder: Path,
    retry_failed: bool,
    runner: Mapping[str, Any],
) -> ReferenceRuns:
    """The reference runs of a study with a ``[reference]`` model, in ``OUT/references/``.

    An ``fe-mem`` reference first gets one reduction per tire, trained for the study's first road
    and load (``OUT/references/reduction/``; a rerun reuses it).
    """
    place = folder / "references"
    per_tire: dict[str, dict[str, Any]] | None = None
    if reference.training is not None:
        plan = _training_plan(spec, reference.training)
        per_tire = {}
        for tire in {str(task.payload.tire) for task in tasks}:
            path = ensure_reduction(
                tire, reference.options, plan, reference.training.settings(),
                place / "reduction", **runner,
            )  # fmt: skip
            per_tire[tire] = {**reference.options, "reduction": str(path)}
    return run_references(
        spec, reference, [task.payload for task in tasks], place, per_tire,
        retry_failed=retry_failed, **runner,
    )  # fmt: skip


def run_study(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    executor: Literal["serial", "processes", "dask"] = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> StudyResult | ComparisonResult | RigStudyResult:
    """Run a study file (or a bundled study by name) and write its report into ``out``.

    The run store ``out/runs/`` keeps every finished run: a rerun into the same folder computes
    only what is missing. A comparison study runs through
    :func:`tiremodels.comparison.run_comparison` and returns its result.
    """
    spec = load_study(path)
    from tiremodels.rigstudy import RigStudySpec, run_rig_study

    if isinstance(spec, RigStudySpec):
        return run_rig_study(
            spec, out, executor=executor, workers=workers, scheduler=scheduler,
            retry_failed=retry_failed, progress=progress,
        )  # fmt: skip
    if not isinstance(spec, StudySpec):
        from tiremodels.comparison import run_comparison

        return run_comparison(
            spec, out, executor=executor, workers=workers, scheduler=scheduler,
            retry_failed=retry_failed, progress=progress,
        )  # fmt: skip
    design = spec.design()
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    options = _train_reductions(
        spec, folder, executor=executor, workers=workers, scheduler=scheduler, progress=progress
    )
    store = RunStore(folder)  # records in OUT/runs/
    tasks = study_tasks(spec, design, options)
    references = None
    if spec.reference is not None:
        runner = {"executor": executor, "workers": workers, "scheduler": scheduler,
                  "progress": progress}  # fmt: skip
        references = _run_references(spec, spec.reference, tasks, folder, retry_failed, runner)
        tasks = [
            Task(
                key=task.key,
                payload=dataclasses.replace(
                    task.payload, reference_signals=references.signals[condition_of(task.payload)]
                ),
                labels=task.labels,
            )
            for task in tasks
        ]
    reused = len(store.done() & {task.key for task in tasks})
    started = time.perf_counter()
    runs = run_tasks(
        tasks, evaluate, store, executor=executor, workers=workers, scheduler=scheduler,
        retry_failed=retry_failed, progress=progress, description=spec.name,
    )  # fmt: skip
    wall_time = time.perf_counter() - started
    analyses = analyse(spec, design, runs)
    sensitivity = _sensitivity(spec, analyses)
    comparison = compare_with_paper(spec, analyses)
    page = _write_report(
        spec, design, runs, analyses, sensitivity, comparison, folder, wall_time, reused,
        references,
    )  # fmt: skip
    return StudyResult(spec, runs, analyses, sensitivity, comparison, page, wall_time, reused)
