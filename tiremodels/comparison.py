"""Comparison studies: a TOML file -> cases x roads of road runs -> overlaid hub-force spectra.

A comparison study (``[study] kind = "comparison"``) is not a design of experiments: it names a
few *cases* of one tire at one fidelity (parameter values and model options), runs each over a
few *roads* on the same road-run rig, reduces every run to the power spectral density of its
signals in ``[f_min, f_max]`` (plus mean and RMS) and writes a report that overlays the cases
per comparison and road: PSD figures, the dominant peak frequencies in a band, the band RMS
levels, and a plain verdict on each stated expectation ("the peak moves up": holds / does not
hold). ``docs/studies.md`` describes the format; ``tiremodels/studies/
rigid_ring_speed_comparison.toml`` is the bundled example.

Runs go through the resumable runner (:mod:`tiremodels.doe.runner`), one record per finished
run in ``OUT/runs/``, so a rerun into the same folder computes only what is missing. The record
of a run holds its spectrum as numbered scalar responses (``frequency_0000`` [Hz],
``Fz_psd_0000`` [N^2/Hz], ...), since the store keeps named floats; :func:`run_spectra` turns
them back into :class:`~tiremodels.signals.PowerSpectrum` objects.

The model is built as ``cls.from_tir(tire, **model_options)`` for any registered fidelity (for
``"rigid-ring"`` the ``[model]`` options are :class:`~tiremodels.rigidring.SolverOptions`
fields, rk4 by default), then ``with_parameters(**parameters)`` and ``with_options(**options)``
per case.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import itertools
import json
import logging
import math
import os
import re
import textwrap
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from hashlib import sha256
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
import scipy.signal
from matplotlib.figure import Figure

from tiremodels.data import resolve_tire
from tiremodels.doe.runner import ExecutorKind, RunStore, Task, canonical_json, run_tasks
from tiremodels.model import TireModel, registered_models
from tiremodels.mor.snapshots import SnapshotPlan
from tiremodels.mor.training import TrainingSpec, ensure_reduction, parse_training
from tiremodels.report import Report
from tiremodels.rigs import ROAD_RUN_TABLE, RoadRun, RoadRunResult
from tiremodels.road import Road, parse_road_spec
from tiremodels.signals import (
    MIN_SAMPLES,
    PowerSpectrum,
    SignalError,
    find_peak,
    power_spectral_density,
)
from tiremodels.study import StudyError, load_study

logger = logging.getLogger(__name__)

__all__ = [
    "CaseSpec",
    "ComparisonResult",
    "ComparisonRun",
    "ComparisonSpec",
    "Overlay",
    "ResponseSettings",
    "RigSettings",
    "RoadSpec",
    "SpectralPeak",
    "band_rms",
    "build_model",
    "comparison_tasks",
    "dominant_peaks",
    "evaluate_run",
    "load_comparison",
    "parse_comparison",
    "plot_psd_overlay",
    "road_run_response",
    "run_comparison",
    "run_spectra",
]

#: Least prominence of a spectral peak [dB] for the peak tables and the ``shift`` expectation.
MIN_PROMINENCE_DB = 3.0
#: Peaks listed per case in the peak tables.
PEAK_COUNT = 3

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_UNITS = {column.name: column.unit for column in ROAD_RUN_TABLE}
_SIGNALS = tuple(name for name in _UNITS if name not in ("t", "x"))
_TOP_KEYS = ("study", "model", "reduction", "rig", "roads", "cases", "response", "comparisons")
_STUDY_KEYS = ("kind", "name", "title", "description", "fidelity", "tire")
_RIG_KEYS = ("load", "speed_kph", "duration", "settle", "sample_rate", "axle", "start")
_CASE_RIG_KEYS = ("load", "speed_kph")
_ROAD_KEYS = ("name", "spec", "note", "optional", "duration", "start")
_CASE_KEYS = ("name", "parameters", "options", "rig")
_RESPONSE_KEYS = ("signals", "f_min", "f_max", "segment", "resolution", "overlap", "window")
_COMPARISON_KEYS = ("name", "title", "cases", "signal", "roads", "band", "expect")
_EXPECT_KEYS = ("shift", "level")
_DIRECTIONS = ("up", "down")
_FREQUENCY = "frequency_"
_PSD = "_psd_"


# ------------------------------------------------------------------------------ specification


@dataclass(frozen=True)
class RigSettings:
    """The road-run rig shared by every run (a case may override load and speed).

    Attributes
    ----------
    load : float
        Vertical load [N].
    speed_kph : float
        Forward speed [km/h].
    duration : float
        Length of the recorded window [s] (after ``settle``).
    settle : float
        Simulated lead-in discarded before the window [s], >= 0.
    sample_rate : float
        Output sample rate [Hz].
    axle : {"fixed", "free"}
        ``"fixed"``: the axle height is locked after the static set-up; ``"free"``: the axle
        carries the load and moves vertically.
    start : float
        Road position under the wheel centre at t = 0 [m].
    """

    load: float
    speed_kph: float
    duration: float
    settle: float
    sample_rate: float
    axle: Literal["fixed", "free"]
    start: float


@dataclass(frozen=True)
class RoadSpec:
    """One road: a short name, a road spec (:func:`tiremodels.road.parse_road_spec`), a note,
    and optionally its own recorded ``duration`` [s] and ``start`` [m] (a short road such as a
    10 m CRG patch cannot carry the study's full duration)."""

    name: str
    spec: str
    note: str = ""
    duration: float | None = None
    start: float | None = None


@dataclass(frozen=True)
class CaseSpec:
    """One case: what differs from the base model (and optionally from the rig).

    Attributes
    ----------
    name : str
        Shown in legends and tables.
    parameters : Mapping[str, float]
        ``model.with_parameters(**parameters)`` (SI units, names as in ``model.parameters``).
    options : Mapping[str, Any]
        ``model.with_options(**options)`` (fidelity-specific switches).
    load : float or None
        Vertical load [N] instead of the rig's.
    speed_kph : float or None
        Forward speed [km/h] instead of the rig's.
    """

    name: str
    parameters: Mapping[str, float] = field(default_factory=dict)
    options: Mapping[str, Any] = field(default_factory=dict)
    load: float | None = None
    speed_kph: float | None = None


@dataclass(frozen=True)
class ResponseSettings:
    """How each run is reduced to spectra.

    Attributes
    ----------
    signals : tuple of str
        Road-run columns analysed (``Fz``, ``Fx``, ... of :data:`tiremodels.rigs.ROAD_RUN_TABLE`).
    f_min, f_max : float
        Frequency range kept [Hz].
    segment : float or None
        Welch segment length [s] (resolution ``1 / segment`` Hz); ``None``: the default of
        :func:`tiremodels.signals.power_spectral_density` (about seven segments).
    overlap : float
        Welch overlap fraction [-].
    window : str
        Welch window (a ``scipy.signal.get_window`` name).
    """

    signals: tuple[str, ...] = ("Fz", "Fx")
    f_min: float = 0.0
    f_max: float = 400.0
    segment: float | None = None
    overlap: float = 0.5
    window: str = "hann"


@dataclass(frozen=True)
class Overlay:
    """One ``[[comparisons]]`` entry: cases overlaid on one signal, per road.

    Attributes
    ----------
    name : str
        File-name stem of its figures and tables.
    title : str
        Section heading.
    cases : tuple of str
        Case names, in the order an expectation reads them (earlier -> later).
    signal : str
        The signal compared.
    roads : tuple of str
        Road names (default: every road).
    band : tuple of float or None
        ``(low, high)`` [Hz] of the peak table and the band level; ``None``: the response range.
    expect : Mapping[str, str]
        ``shift`` (dominant peak frequency) and/or ``level`` (band RMS) -> ``"up"``/``"down"``
        from each case to the next.
    """

    name: str
    title: str
    cases: tuple[str, ...]
    signal: str
    roads: tuple[str, ...]
    band: tuple[float, float] | None = None
    expect: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class ComparisonSpec:
    """A parsed, validated comparison study file (see :func:`load_comparison`)."""

    name: str
    title: str
    description: str
    fidelity: str
    tire: str
    model_options: Mapping[str, Any]
    rig: RigSettings
    roads: tuple[RoadSpec, ...]
    cases: tuple[CaseSpec, ...]
    response: ResponseSettings
    comparisons: tuple[Overlay, ...]
    source: str
    kind: Literal["comparison"] = "comparison"
    #: Optional roads left out because their file is missing: ``(name, reason)``.
    skipped_roads: tuple[tuple[str, str], ...] = ()
    #: How a reduced model's reduction is trained (``[reduction]``; fidelity ``"fe-mem"``).
    training: TrainingSpec | None = None

    def training_plan(self) -> SnapshotPlan:
        """The snapshot plan of :attr:`training`, by default over the first road's run
        (:meth:`~tiremodels.mor.training.TrainingSpec.plan`)."""
        if self.training is None:
            raise StudyError(f"{self.source}: the study has no [reduction] table")
        road = self.roads[0]
        duration = self.rig.duration if road.duration is None else road.duration
        return self.training.plan(
            road=road.spec,
            speed_kph=self.rig.speed_kph,
            load=self.rig.load,
            start=self.rig.start if road.start is None else road.start,
            distance=self.rig.speed_kph / 3.6 * (self.rig.settle + duration),
            sample_rate=self.rig.sample_rate,
        )

    @property
    def run_count(self) -> int:
        """Number of runs: cases x roads."""
        return len(self.cases) * len(self.roads)

    def case(self, name: str) -> CaseSpec:
        """The case called ``name``."""
        return next(case for case in self.cases if case.name == name)

    def road(self, name: str) -> RoadSpec:
        """The road called ``name``."""
        return next(road for road in self.roads if road.name == name)


def _fail(source: str, key: str, rule: str) -> StudyError:
    return StudyError(f"{source}: {key}: {rule}")


def _check_keys(table: Mapping[str, Any], allowed: Sequence[str], where: str, source: str) -> None:
    for key in table:
        if key not in allowed:
            path = f"{where}.{key}" if where else key
            raise _fail(source, path, f"unknown key; allowed: {', '.join(allowed)}")


def _table(data: Mapping[str, Any], key: str, where: str, source: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise _fail(source, where, f"= {value!r} must be a table")
    return value


def _tables(data: Mapping[str, Any], key: str, source: str) -> list[dict[str, Any]]:
    value = data.get(key, [])
    if not isinstance(value, list) or any(not isinstance(entry, dict) for entry in value):
        raise _fail(source, key, f"must be an array of tables ([[{key}]])")
    return value


def _text(table: Mapping[str, Any], key: str, where: str, source: str, default: str | None) -> str:
    if key not in table:
        if default is None:
            raise _fail(source, where, "is required")
        return default
    value = table[key]
    if not isinstance(value, str) or not value.strip():
        raise _fail(source, where, f"= {value!r} must be a non-empty string")
    return value


def _number(
    table: Mapping[str, Any],
    key: str,
    where: str,
    source: str,
    default: float | None,
    *,
    unit: str,
    rule: Literal["finite", "positive", "non-negative"] = "finite",
) -> float:
    if key not in table:
        if default is None:
            raise _fail(source, where, f"is required (a number in {unit})")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(source, where, f"= {value!r} must be a finite number in {unit}")
    number = float(value)
    if rule == "positive" and number <= 0.0:
        raise _fail(source, where, f"= {number:g} {unit} must be > 0")
    if rule == "non-negative" and number < 0.0:
        raise _fail(source, where, f"= {number:g} {unit} must be >= 0")
    return number


def _name(table: Mapping[str, Any], where: str, source: str, default: str | None) -> str:
    name = _text(table, "name", f"{where}.name", source, default)
    if not _NAME.match(name):
        raise _fail(
            source,
            f"{where}.name",
            f"= {name!r} must be letters, digits, '_', '.' or '-' (it names files of the report)",
        )
    return name


def _keyword_names(function: Callable[..., Any], skip: int) -> set[str] | None:
    """Keyword names ``function`` takes after its first ``skip`` parameters; None: any."""
    try:
        parameters = list(inspect.signature(function).parameters.values())[skip:]
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {p.name for p in parameters if p.kind in kinds}


def _check_model_options(
    cls: type[TireModel], fidelity: str, options: Mapping[str, Any], source: str
) -> None:
    if fidelity == "rigid-ring":
        from tiremodels.rigidring import SolverOptions

        allowed = [f.name for f in dataclasses.fields(SolverOptions)]
        for key in options:
            if key not in allowed:
                raise _fail(
                    source,
                    f"model.{key}",
                    "unknown option of the rigid ring (its "
                    f"SolverOptions); allowed: {', '.join(allowed)}",
                )
        try:
            SolverOptions(**{"integrator": "rk4", **options})
        except (TypeError, ValueError) as error:
            raise _fail(source, "model", str(error)) from error
        return
    from_tir = getattr(cls, "from_tir", None)
    # a model built from a tire file takes from_tir's options; one that is not (the NPT), the
    # keyword options of its constructor after the parameters
    builder, label = (from_tir, "from_tir") if from_tir is not None else (cls, "")
    allowed_names = _keyword_names(builder, skip=1)
    if from_tir is None and allowed_names is not None:
        allowed_names -= {"parameters"}
    if allowed_names is not None:
        for key in options:
            if key not in allowed_names:
                raise _fail(
                    source,
                    f"model.{key}",
                    f"unknown option of {cls.__name__}{'.' + label if label else ''}; "
                    f"allowed: {', '.join(sorted(allowed_names)) or 'none'}",
                )


def _parse_rig(data: Mapping[str, Any], source: str) -> RigSettings:
    rig = _table(data, "rig", "rig", source)
    if "rig" not in data:
        raise _fail(source, "rig", "is required (load, speed_kph, duration...)")
    _check_keys(rig, _RIG_KEYS, "rig", source)
    axle = rig.get("axle", "fixed")
    if axle not in ("fixed", "free"):
        raise _fail(source, "rig.axle", f"= {axle!r} must be 'fixed' or 'free'")
    return RigSettings(
        load=_number(rig, "load", "rig.load", source, None, unit="N", rule="positive"),
        speed_kph=_number(
            rig, "speed_kph", "rig.speed_kph", source, None, unit="km/h", rule="positive"
        ),
        duration=_number(rig, "duration", "rig.duration", source, None, unit="s", rule="positive"),
        settle=_number(rig, "settle", "rig.settle", source, 0.0, unit="s", rule="non-negative"),
        sample_rate=_number(
            rig, "sample_rate", "rig.sample_rate", source, 2000.0, unit="Hz", rule="positive"
        ),
        axle=axle,
        start=_number(rig, "start", "rig.start", source, 0.0, unit="m"),
    )


def _road_spec_near(spec: str, folder: Path) -> str:
    """A CRG or CSV road spec with its file made absolute when it lies next to the study."""
    kind, colon, rest = spec.partition(":")
    if kind.strip().lower() not in ("crg", "csv") or not colon:
        return spec
    path, comma, options = rest.partition(",")
    candidate = folder / path.strip()
    if not Path(path.strip()).is_absolute() and candidate.is_file():
        return f"{kind}:{candidate.resolve()}{comma}{options}"
    return spec


def _parse_roads(
    data: Mapping[str, Any], source: str, folder: Path
) -> tuple[tuple[RoadSpec, ...], tuple[tuple[str, str], ...]]:
    """The roads, and the optional roads skipped because their file is missing (name, why)."""
    roads: list[RoadSpec] = []
    skipped: list[tuple[str, str]] = []
    entries = _tables(data, "roads", source)
    if not entries:
        raise _fail(source, "roads", "needs at least one [[roads]] entry (name, spec)")
    for index, entry in enumerate(entries):
        where = f"roads[{index}]"
        _check_keys(entry, _ROAD_KEYS, where, source)
        name = _name(entry, where, source, None)
        spec = _road_spec_near(_text(entry, "spec", f"{where}.spec", source, None), folder)
        optional = entry.get("optional", False)
        if not isinstance(optional, bool):
            raise _fail(source, f"{where}.optional", f"= {optional!r} must be true or false")
        try:
            parse_road_spec(spec)
        except OSError as error:
            if not optional:
                raise _fail(source, f"{where}.spec", str(error)) from error
            logger.warning("%s: optional road %r skipped: %s", source, name, error)
            skipped.append((name, str(error)))
            continue
        except ValueError as error:
            raise _fail(source, f"{where}.spec", str(error)) from error
        note = entry.get("note", "")
        if not isinstance(note, str):
            raise _fail(source, f"{where}.note", f"= {note!r} must be a string")
        if any(road.name == name for road in roads):
            raise _fail(source, f"{where}.name", f"= {name!r} is used by another road")
        duration = _number(
            entry, "duration", f"{where}.duration", source, math.nan, unit="s", rule="positive"
        ) if "duration" in entry else None  # fmt: skip
        begin = (
            _number(entry, "start", f"{where}.start", source, 0.0, unit="m")
            if "start" in entry
            else None
        )
        roads.append(RoadSpec(name=name, spec=spec, note=note, duration=duration, start=begin))
    if not roads:
        raise _fail(source, "roads", "every road is optional and missing: nothing to run")
    return tuple(roads), tuple(skipped)


def _parse_cases(
    data: Mapping[str, Any], source: str, cls: type[TireModel], fidelity: str
) -> tuple[CaseSpec, ...]:
    cases: list[CaseSpec] = []
    entries = _tables(data, "cases", source)
    if not entries:
        raise _fail(source, "cases", "needs at least one [[cases]] entry (name, parameters...)")
    for index, entry in enumerate(entries):
        where = f"cases[{index}]"
        _check_keys(entry, _CASE_KEYS, where, source)
        name = _text(entry, "name", f"{where}.name", source, None)
        if any(case.name == name for case in cases):
            raise _fail(source, f"{where}.name", f"= {name!r} is used by another case")
        raw = _table(entry, "parameters", f"{where}.parameters", source)
        parameters = {
            key: _number(raw, key, f"{where}.parameters.{key}", source, None, unit="SI units")
            for key in raw
        }
        options = _table(entry, "options", f"{where}.options", source)
        if options:
            with_options = getattr(cls, "with_options", None)
            if with_options is None:
                raise _fail(
                    source,
                    f"{where}.options",
                    f"{cls.__name__} ({fidelity!r}) has no "
                    "with_options(**options); it takes only parameters"
                    + (" (solver settings go in [model])" if fidelity == "rigid-ring" else ""),
                )
            allowed = _keyword_names(with_options, skip=1)
            for key in options:
                if allowed is not None and key not in allowed:
                    raise _fail(
                        source,
                        f"{where}.options.{key}",
                        f"unknown option of "
                        f"{cls.__name__}.with_options; allowed: "
                        f"{', '.join(sorted(allowed)) or 'none'}",
                    )
        rig = _table(entry, "rig", f"{where}.rig", source)
        _check_keys(rig, _CASE_RIG_KEYS, f"{where}.rig", source)
        load = (
            _number(rig, "load", f"{where}.rig.load", source, None, unit="N", rule="positive")
            if "load" in rig
            else None
        )
        speed = (
            _number(
                rig,
                "speed_kph",
                f"{where}.rig.speed_kph",
                source,
                None,
                unit="km/h",
                rule="positive",
            )
            if "speed_kph" in rig
            else None
        )
        cases.append(CaseSpec(name, parameters, dict(options), load, speed))
    return tuple(cases)


def _parse_response(data: Mapping[str, Any], source: str, rig: RigSettings) -> ResponseSettings:
    response = _table(data, "response", "response", source)
    _check_keys(response, _RESPONSE_KEYS, "response", source)
    signals = response.get("signals", ["Fz", "Fx"])
    if not isinstance(signals, list) or not signals:
        raise _fail(source, "response.signals", f"= {signals!r} must be a non-empty list")
    for signal in signals:
        if signal not in _SIGNALS:
            raise _fail(
                source,
                "response.signals",
                f"{signal!r} is not a road-run signal; use some of {', '.join(_SIGNALS)}",
            )
    if len(set(signals)) != len(signals):
        raise _fail(source, "response.signals", f"= {signals!r} names a signal twice")
    f_min = _number(
        response, "f_min", "response.f_min", source, 0.0, unit="Hz", rule="non-negative"
    )
    f_max = _number(response, "f_max", "response.f_max", source, 400.0, unit="Hz", rule="positive")
    if f_max <= f_min:
        raise _fail(source, "response.f_max", f"= {f_max:g} Hz must be > f_min = {f_min:g} Hz")
    nyquist = 0.5 * rig.sample_rate
    if f_max > nyquist:
        raise _fail(
            source,
            "response.f_max",
            f"= {f_max:g} Hz must be <= half of rig."
            f"sample_rate ({rig.sample_rate:g} Hz), i.e. <= {nyquist:g} Hz",
        )
    if "segment" in response and "resolution" in response:
        raise _fail(source, "response.segment", "give segment [s] or resolution [Hz], not both")
    segment: float | None = None
    if "segment" in response:
        segment = _number(
            response, "segment", "response.segment", source, None, unit="s", rule="positive"
        )
        key = "response.segment"
    elif "resolution" in response:
        resolution = _number(
            response, "resolution", "response.resolution", source, None, unit="Hz", rule="positive"
        )
        segment = 1.0 / resolution
        key = "response.resolution"
    if segment is not None:
        if segment > rig.duration:
            raise _fail(
                source,
                key,
                f"gives Welch segments of {segment:g} s, longer than "
                f"rig.duration = {rig.duration:g} s",
            )
        if round(segment * rig.sample_rate) < MIN_SAMPLES:
            raise _fail(
                source,
                key,
                f"gives Welch segments of {segment:g} s, fewer than "
                f"{MIN_SAMPLES} samples at {rig.sample_rate:g} Hz",
            )
    overlap = _number(
        response, "overlap", "response.overlap", source, 0.5, unit="-", rule="non-negative"
    )
    if overlap >= 1.0:
        raise _fail(source, "response.overlap", f"= {overlap:g} must be in [0, 1)")
    window = _text(response, "window", "response.window", source, "hann")
    try:
        scipy.signal.get_window(window, 16)
    except ValueError as error:
        raise _fail(source, "response.window", f"= {window!r}: {error}") from error
    return ResponseSettings(tuple(signals), f_min, f_max, segment, overlap, window)


def _parse_comparisons(
    data: Mapping[str, Any],
    source: str,
    cases: Sequence[CaseSpec],
    roads: Sequence[RoadSpec],
    response: ResponseSettings,
    skipped: Sequence[str] = (),
) -> tuple[Overlay, ...]:
    entries = _tables(data, "comparisons", source)
    all_cases = tuple(case.name for case in cases)
    all_roads = tuple(road.name for road in roads)
    if not entries:  # one overlay of every case per signal
        return tuple(
            Overlay(
                name=f"all_{signal}",
                title=f"{signal}: every case",
                cases=all_cases,
                signal=signal,
                roads=all_roads,
            )
            for signal in response.signals
        )
    overlays: list[Overlay] = []
    for index, entry in enumerate(entries):
        where = f"comparisons[{index}]"
        _check_keys(entry, _COMPARISON_KEYS, where, source)
        name = _name(entry, where, source, f"comparison{index + 1}")
        if any(overlay.name == name for overlay in overlays):
            raise _fail(source, f"{where}.name", f"= {name!r} is used by another comparison")
        title = _text(entry, "title", f"{where}.title", source, None)
        chosen = entry.get("cases")
        if not isinstance(chosen, list) or not chosen:
            raise _fail(
                source, f"{where}.cases", f"= {chosen!r} must be a non-empty list of case names"
            )
        for case in chosen:
            if case not in all_cases:
                raise _fail(
                    source,
                    f"{where}.cases",
                    f"{case!r} is not a case; the cases are {', '.join(map(repr, all_cases))}",
                )
        if len(set(chosen)) != len(chosen):
            raise _fail(source, f"{where}.cases", f"= {chosen!r} names a case twice")
        signal = _text(entry, "signal", f"{where}.signal", source, response.signals[0])
        if signal not in response.signals:
            raise _fail(
                source,
                f"{where}.signal",
                f"= {signal!r} is not one of response.signals {list(response.signals)}",
            )
        chosen_roads = entry.get("roads", list(all_roads))
        if not isinstance(chosen_roads, list) or not chosen_roads:
            raise _fail(source, f"{where}.roads", f"= {chosen_roads!r} must be a non-empty list")
        chosen_roads = [road for road in chosen_roads if road not in skipped]
        if not chosen_roads:
            continue  # every road of this comparison is an optional road that is missing
        for road in chosen_roads:
            if road not in all_roads:
                raise _fail(
                    source,
                    f"{where}.roads",
                    f"{road!r} is not a road; the roads are {', '.join(map(repr, all_roads))}",
                )
        band = _parse_band(entry, f"{where}.band", source, response)
        expect = _table(entry, "expect", f"{where}.expect", source)
        _check_keys(expect, _EXPECT_KEYS, f"{where}.expect", source)
        for key, direction in expect.items():
            if direction not in _DIRECTIONS:
                raise _fail(
                    source, f"{where}.expect.{key}", f"= {direction!r} must be 'up' or 'down'"
                )
        if expect and len(chosen) < 2:
            raise _fail(source, f"{where}.expect", "needs at least two cases to compare")
        overlays.append(
            Overlay(name, title, tuple(chosen), signal, tuple(chosen_roads), band, dict(expect))
        )
    return tuple(overlays)


def _parse_band(
    entry: Mapping[str, Any], where: str, source: str, response: ResponseSettings
) -> tuple[float, float] | None:
    if "band" not in entry:
        return None
    band = entry["band"]
    if (
        not isinstance(band, list)
        or len(band) != 2
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in band)
    ):
        raise _fail(source, where, f"= {band!r} must be [low, high] in Hz")
    low, high = float(band[0]), float(band[1])
    if not response.f_min <= low < high <= response.f_max:
        raise _fail(
            source,
            where,
            f"= {band!r} must satisfy f_min ({response.f_min:g}) <= "
            f"low < high <= f_max ({response.f_max:g}) Hz",
        )
    return (low, high)


def parse_comparison(data: Mapping[str, Any], file: Path) -> ComparisonSpec:
    """Validate the TOML tables of a comparison study (``[study] kind = "comparison"``).

    Parameters
    ----------
    data : Mapping
        The parsed TOML document.
    file : Path
        The study file (names errors; relative tire and road paths are taken from its folder).

    Returns
    -------
    ComparisonSpec
        The validated study.

    Raises
    ------
    StudyError
        For a missing, unknown or invalid key; the message names the file, the key, the value
        and what was expected.
    """
    source = str(file)
    _check_keys(data, _TOP_KEYS, "", source)
    study = _table(data, "study", "study", source)
    _check_keys(study, _STUDY_KEYS, "study", source)
    fidelity = _text(study, "fidelity", "study.fidelity", source, None)
    models = registered_models()
    if fidelity not in models:
        raise _fail(source, "study.fidelity", f"= {fidelity!r} must be one of {sorted(models)}")
    cls = models[fidelity]
    tire_name = _text(study, "tire", "study.tire", source, None)
    try:
        tire = resolve_tire(tire_name, file.parent)
    except FileNotFoundError as error:
        raise _fail(source, "study.tire", str(error)) from error
    model_options = _table(data, "model", "model", source)
    _check_model_options(cls, fidelity, model_options, source)
    training = parse_reduction_table(data, fidelity, model_options, source, file.parent)
    rig = _parse_rig(data, source)
    roads, skipped = _parse_roads(data, source, file.parent)
    cases = _parse_cases(data, source, cls, fidelity)
    if fidelity == "fe-mem":
        from tiremodels.mor.model import STRUCTURAL_OPTIONS

        for index, case in enumerate(cases):
            for key in set(case.options) & set(STRUCTURAL_OPTIONS):
                raise _fail(
                    source,
                    f"cases[{index}].options.{key}",
                    "changes the mesh the reduction is trained on; a reduced model keeps "
                    f"{', '.join(STRUCTURAL_OPTIONS)} of its reduction (set them in [model])",
                )
    response = _parse_response(data, source, rig)
    comparisons = _parse_comparisons(
        data, source, cases, roads, response, tuple(name for name, _ in skipped)
    )
    return ComparisonSpec(
        name=_text(study, "name", "study.name", source, file.stem),
        title=_text(study, "title", "study.title", source, file.stem),
        description=str(study.get("description", "")),
        fidelity=fidelity,
        tire=str(tire),
        model_options=dict(model_options),
        rig=rig,
        roads=roads,
        cases=cases,
        response=response,
        comparisons=comparisons,
        source=source,
        skipped_roads=skipped,
        training=training,
    )


def parse_reduction_table(
    data: Mapping[str, Any],
    fidelity: str,
    model_options: dict[str, Any],
    source: str,
    folder: Path,
) -> TrainingSpec | None:
    """The ``[reduction]`` table of a study over the reduced FE tire, checked against ``[model]``.

    A relative ``[model] reduction`` path is resolved from the study's folder (in place).

    Raises
    ------
    StudyError
        When ``"fe-mem"`` has neither a saved reduction nor a ``[reduction]`` table, when both
        are given, or when another fidelity has a ``[reduction]`` table.
    """
    table = data.get("reduction")
    if table is not None and not isinstance(table, dict):
        raise _fail(source, "reduction", f"= {table!r} must be a table")
    saved = model_options.get("reduction")
    if fidelity != "fe-mem":
        if table is not None:
            raise _fail(source, "reduction", f"is for fidelity 'fe-mem', not {fidelity!r}")
        return None
    if saved is not None:
        if table is not None:
            raise _fail(
                source, "reduction", "give [model] reduction = path or [reduction], not both"
            )
        path = Path(str(saved))
        path = path if path.is_absolute() else folder / path
        if not path.is_file():
            raise _fail(source, "model.reduction", f"= {str(saved)!r}: no such file ({path})")
        model_options["reduction"] = str(path.resolve())
        return None
    if table is None:
        raise _fail(
            source,
            "reduction",
            "fidelity 'fe-mem' needs [model] reduction = path of a reduction.npz, or a "
            "[reduction] table to train one",
        )
    try:
        return parse_training(table, source)
    except ValueError as error:
        raise StudyError(str(error)) from error


def load_comparison(path: str | os.PathLike[str]) -> ComparisonSpec:
    """Read and validate a comparison study file; a bundled study may be named without a path.

    Raises
    ------
    StudyError
        For an invalid file, or a file of another kind (a DOE study).
    """
    spec = load_study(path)
    if not isinstance(spec, ComparisonSpec):
        raise StudyError(f"{spec.source}: study.kind: is not kind = 'comparison'")
    return spec


# ------------------------------------------------------------------------------ evaluation


@dataclass(frozen=True)
class ComparisonRun:
    """Everything one run needs (picklable: sent to worker processes and Dask workers).

    Speeds in km/h, loads in N, times in s, rates and frequencies in Hz.
    """

    fidelity: str
    tire: str
    model_options: Mapping[str, Any]
    parameters: Mapping[str, float]
    options: Mapping[str, Any]
    road: str
    load: float
    speed_kph: float
    duration: float
    settle: float
    sample_rate: float
    axle: Literal["fixed", "free"]
    start: float
    response: ResponseSettings

    def rig(self) -> RoadRun:
        """The road run: ``settle + duration`` seconds from ``start``."""
        return RoadRun(
            road=_road(self.road),
            speed=self.speed_kph / 3.6,
            load=self.load,
            duration=self.settle + self.duration,
            axle=self.axle,
            sample_rate=self.sample_rate,
            start=self.start,
        )


def build_model(
    fidelity: str, tire: str | os.PathLike[str], options: Mapping[str, Any]
) -> TireModel:
    """The base model of a study: ``cls.from_tir(tire, **options)`` of a registered fidelity.

    For ``"rigid-ring"`` the options are :class:`~tiremodels.rigidring.SolverOptions` fields
    (``integrator`` defaults to ``"rk4"``), passed as ``from_tir(tire, solver=...)``. Without a
    tire (``""``), a model that is not built from a tire file (the NPT) is ``cls(**options)``.

    Raises
    ------
    StudyError
        When the fidelity has no ``from_tir`` and a tire is given, or needs a tire and none is.
    """
    cls = registered_models()[fidelity]
    from_tir = getattr(cls, "from_tir", None)
    if not str(tire):
        if from_tir is not None:
            raise StudyError(f"fidelity {fidelity!r} is built from a tire file: give one")
        return cls(**options)
    if from_tir is None:
        raise StudyError(f"fidelity {fidelity!r} is not built from a tire file ({tire})")
    if fidelity == "rigid-ring":
        from tiremodels.rigidring import SolverOptions

        model = from_tir(tire, solver=SolverOptions(**{"integrator": "rk4", **options}))
    else:
        model = from_tir(tire, **options)
    if not isinstance(model, TireModel):
        raise TypeError(f"{cls.__name__}.from_tir returned {type(model).__name__}, not a model")
    return model


@functools.lru_cache(maxsize=8)
def _base_model(fidelity: str, tire: str, options: str) -> TireModel:
    return build_model(fidelity, tire, json.loads(options))


@functools.lru_cache(maxsize=32)
def _road(spec: str) -> Road:
    return parse_road_spec(spec)


def _case_model(job: ComparisonRun) -> TireModel:
    model = _base_model(job.fidelity, job.tire, canonical_json(job.model_options))
    if job.parameters:
        model = model.with_parameters(**job.parameters)
    if job.options:
        with_options = getattr(model, "with_options", None)
        if with_options is None:
            raise StudyError(f"{type(model).__name__} has no with_options(**options)")
        model = with_options(**job.options)
        if not isinstance(model, TireModel):
            raise TypeError(f"with_options returned {type(model).__name__}, not a TireModel")
    return model


def road_run_response(
    result: RoadRunResult, settle: float, response: ResponseSettings
) -> dict[str, float]:
    """Reduce a road run to named floats: spectra in ``[f_min, f_max]``, mean and RMS.

    The first ``settle`` seconds are dropped; on the rest each signal gives its Welch PSD
    (``Fz_psd_0000``, ... [signal unit^2/Hz], at ``frequency_0000``, ... [Hz], mean removed
    per segment), ``Fz_mean``, ``Fz_rms`` (of the signal) and ``Fz_std`` (RMS about the mean)
    [signal unit]; ``model_wall_time`` is the model's run time [s].

    Raises
    ------
    KeyError
        When the result lacks a signal.
    SignalError
        When fewer than ``MIN_SAMPLES`` samples remain after ``settle``.
    """
    table = result.timeseries
    rate = result.sample_rate
    window = table.iloc[round(settle * rate) :]
    if len(window) < MIN_SAMPLES:
        raise SignalError(f"only {len(window)} samples after settle = {settle:g} s")
    segment = None if response.segment is None else round(response.segment * rate)
    if segment is not None:
        segment = min(segment, len(window))
    responses: dict[str, float] = {}
    for signal in response.signals:
        if signal not in table.columns:
            raise KeyError(f"signal {signal!r} is not in the run; it has {list(table.columns)}")
        values = window[signal].to_numpy(dtype=float)
        psd = power_spectral_density(
            values, rate, segment_length=segment, overlap=response.overlap, window=response.window
        )
        tolerance = 1e-9 * rate
        keep = np.flatnonzero(
            (psd.frequency >= response.f_min - tolerance)
            & (psd.frequency <= response.f_max + tolerance)
        )
        for number, index in enumerate(keep):
            responses[f"{_FREQUENCY}{number:04d}"] = float(psd.frequency[index])
            responses[f"{signal}{_PSD}{number:04d}"] = float(psd.density[index])
        responses[f"{signal}_mean"] = float(np.mean(values))
        responses[f"{signal}_rms"] = float(np.sqrt(np.mean(values**2)))
        responses[f"{signal}_std"] = float(np.std(values))
    responses["model_wall_time"] = float(result.wall_time)
    return responses


def evaluate_run(job: ComparisonRun) -> dict[str, float]:
    """Run one (case, road): build, apply parameters and options, road run, reduce."""
    result = _case_model(job).run(job.rig())
    if not isinstance(result, RoadRunResult):
        raise TypeError(f"a road run returned {type(result).__name__}")
    return road_run_response(result, job.settle, job.response)


def comparison_tasks(spec: ComparisonSpec) -> list[Task]:
    """One task per (case, road), keyed by names and a hash of everything the run depends on.

    The hash covers the tire file's content, the model options, the case, the road spec, the
    rig and the response settings: a rerun after any of them changed runs again.
    """
    tire_digest = sha256(Path(spec.tire).read_bytes()).hexdigest()
    tasks = []
    for case in spec.cases:
        for road in spec.roads:
            job = ComparisonRun(
                fidelity=spec.fidelity,
                tire=spec.tire,
                model_options=dict(spec.model_options),
                parameters=dict(case.parameters),
                options=dict(case.options),
                road=road.spec,
                load=case.load if case.load is not None else spec.rig.load,
                speed_kph=case.speed_kph if case.speed_kph is not None else spec.rig.speed_kph,
                duration=spec.rig.duration if road.duration is None else road.duration,
                settle=spec.rig.settle,
                sample_rate=spec.rig.sample_rate,
                axle=spec.rig.axle,
                start=spec.rig.start if road.start is None else road.start,
                response=spec.response,
            )
            identity = dataclasses.asdict(job) | {"tire": tire_digest}
            digest = sha256(canonical_json(identity).encode()).hexdigest()[:12]
            labels = {
                "case": case.name,
                "road": road.name,
                "speed_kph": job.speed_kph,
                "load": job.load,
            }
            tasks.append(Task(key=f"{case.name}@{road.name}-{digest}", payload=job, labels=labels))
    return tasks


def _preflight(spec: ComparisonSpec) -> None:
    """Build the base model here and check every case's parameter names, before any run."""
    try:
        model = _base_model(spec.fidelity, spec.tire, canonical_json(spec.model_options))
    except Exception as error:
        raise StudyError(
            f"{spec.source}: model: building {spec.fidelity!r} from "
            f"{Path(spec.tire).name} failed: {error}"
        ) from error
    valid = set(model.parameters)
    for index, case in enumerate(spec.cases):
        for name in case.parameters:
            if name not in valid:
                raise _fail(
                    spec.source,
                    f"cases[{index}].parameters.{name}",
                    f"is not a "
                    f"parameter of {type(model).__name__}; it has "
                    f"{', '.join(sorted(valid))}",
                )


# ------------------------------------------------------------------------------ analysis


@dataclass(frozen=True)
class SpectralPeak:
    """A local maximum of a PSD.

    Attributes
    ----------
    frequency : float
        Peak frequency [Hz], parabolically interpolated between bins.
    density : float
        PSD at the peak [signal unit^2/Hz].
    prominence : float
        Height above the higher of its two surrounding minima in the band [dB].
    """

    frequency: float
    density: float
    prominence: float


def dominant_peaks(
    psd: PowerSpectrum,
    band: tuple[float, float],
    *,
    count: int = PEAK_COUNT,
    min_prominence: float = MIN_PROMINENCE_DB,
) -> list[SpectralPeak]:
    """The highest local maxima of a PSD in a band that stand out, highest first.

    A local maximum counts when its prominence on the level ``10 log10(PSD)`` is at least
    ``min_prominence`` [dB], so a resonance stands out from a sloping background (a road input
    falling as f^-2) and a band edge is never a peak; of those, the one with the largest
    density is the dominant peak (a small ripple beside a deep notch can be prominent, but the
    resonance that carries the force is the highest).

    Parameters
    ----------
    psd : PowerSpectrum
        The density [unit^2/Hz].
    band : (float, float)
        ``(low, high)`` [Hz].
    count : int
        Most peaks returned.
    min_prominence : float
        Least prominence [dB].

    Returns
    -------
    list of SpectralPeak
        Empty when the band holds no peak of that prominence.
    """
    frequency, density = psd.frequency, psd.density
    inside = np.flatnonzero((frequency >= band[0]) & (frequency <= band[1]))
    if inside.size < 3:
        return []
    positive = density[inside][density[inside] > 0.0]
    floor = float(positive.min()) if positive.size else 1e-300
    level = 10.0 * np.log10(np.maximum(density[inside], floor))
    indices, properties = scipy.signal.find_peaks(level, prominence=min_prominence)
    order = np.argsort(-density[inside][indices], kind="stable")[:count]
    peaks = []
    for j in order:
        k = int(inside[indices[j]])
        refined = find_peak(psd, f_min=float(frequency[k - 1]), f_max=float(frequency[k + 1]))
        peaks.append(
            SpectralPeak(refined.frequency, refined.amplitude, float(properties["prominences"][j]))
        )
    return peaks


def band_rms(psd: PowerSpectrum, low: float, high: float) -> float:
    """RMS in a band: the square root of the PSD integrated over ``[low, high]`` [signal unit].

    The density is taken as linear between bins (trapezoid rule, interpolated at the band
    edges); the band is clipped to the frequencies the PSD covers.
    """
    frequency, density = psd.frequency, psd.density
    low, high = max(low, float(frequency[0])), min(high, float(frequency[-1]))
    if high <= low:
        return math.nan
    inner = (frequency > low) & (frequency < high)
    grid = np.concatenate(([low], frequency[inner], [high]))
    return float(np.sqrt(np.trapezoid(np.interp(grid, frequency, density), grid)))


def run_spectra(
    runs: pd.DataFrame, signals: Sequence[str]
) -> dict[tuple[str, str, str], PowerSpectrum]:
    """The spectra of finished runs, from the record table of :func:`run_tasks`.

    Returns
    -------
    dict
        ``(case, road, signal)`` -> PowerSpectrum [Hz, signal unit^2/Hz], for the ``"ok"`` runs.
    """
    suffixes = sorted(
        (
            c.removeprefix(_FREQUENCY)
            for c in runs.columns
            if c.startswith(_FREQUENCY) and c.removeprefix(_FREQUENCY).isdigit()
        ),
        key=int,
    )
    spectra: dict[tuple[str, str, str], PowerSpectrum] = {}
    for _, row in runs[runs["status"] == "ok"].iterrows():
        frequency = row[[f"{_FREQUENCY}{s}" for s in suffixes]].to_numpy(dtype=float)
        valid = np.isfinite(frequency)
        for signal in signals:
            columns = [f"{signal}{_PSD}{s}" for s in suffixes]
            if not set(columns) <= set(runs.columns):
                continue
            density = row[columns].to_numpy(dtype=float)
            spectra[(str(row["case"]), str(row["road"]), signal)] = PowerSpectrum(
                frequency=frequency[valid], density=density[valid]
            )
    return spectra


def _unit(signal: str) -> str:
    return _UNITS.get(signal, "-")


def _squared(unit: str) -> str:
    return f"({unit})^2" if " " in unit else f"{unit}^2"


def _format_values(values: Mapping[str, Any]) -> str:
    return ", ".join(
        f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items()
    )


def _verdict(
    kind: str,
    direction: str,
    values: Sequence[tuple[str, float | None, str]],
    unit: str,
    resolution: float,
) -> tuple[str, str]:
    """``("holds" | "does not hold" | "not evaluated", detail)`` for one expectation.

    ``shift``: each case's dominant peak must lie more than one frequency bin (``resolution``
    [Hz]) beyond the previous case's, in the expected direction; ``level``: each case's band
    RMS must be above (``up``) or below (``down``) the previous case's.
    """
    missing = [f"{case}: {why}" for case, value, why in values if value is None]
    if missing:
        return "not evaluated", "; ".join(missing)
    numbers = [(case, float(value)) for case, value, _ in values if value is not None]
    sign = 1.0 if direction == "up" else -1.0
    steps, checks = [], []
    for (before, a), (after, b) in itertools.pairwise(numbers):
        if kind == "shift":
            checks.append(sign * (b - a) > resolution)
            steps.append(f"{before} {a:.4g} Hz -> {after} {b:.4g} Hz ({b - a:+.3g} Hz)")
        else:
            checks.append(sign * (b - a) > 0.0)
            change = 20.0 * math.log10(b / a) if a > 0 and b > 0 else math.nan
            steps.append(f"{before} {a:.4g} {unit} -> {after} {b:.4g} {unit} ({change:+.2f} dB)")
    verdict = "holds" if all(checks) else "does not hold"
    note = (
        f" (a shift counts when it exceeds the {resolution:.3g} Hz frequency resolution)"
        if kind == "shift"
        else ""
    )
    return verdict, "; ".join(steps) + note


@dataclass
class _OverlayResult:
    overlay: Overlay
    road: RoadSpec
    spectra: dict[str, PowerSpectrum]
    peaks: pd.DataFrame
    levels: pd.DataFrame
    verdicts: list[dict[str, str]]
    peak_lists: dict[str, list[SpectralPeak]]
    missing: list[str]


def _analyse_overlay(
    spec: ComparisonSpec,
    overlay: Overlay,
    road: RoadSpec,
    spectra: Mapping[tuple[str, str, str], PowerSpectrum],
    status: Mapping[tuple[str, str], str],
) -> _OverlayResult:
    response = spec.response
    band = overlay.band or (response.f_min, response.f_max)
    unit = _unit(overlay.signal)
    found = {
        case: spectra[(case, road.name, overlay.signal)]
        for case in overlay.cases
        if (case, road.name, overlay.signal) in spectra
    }
    missing = [case for case in overlay.cases if case not in found]
    peak_lists = {case: dominant_peaks(psd, band) for case, psd in found.items()}
    peak_rows: list[dict[str, Any]] = []
    level_rows: list[dict[str, Any]] = []
    first_peak: float | None = None
    first_rms: float | None = None
    band_text = f"{band[0]:g}-{band[1]:g} Hz"
    for case in overlay.cases:
        if case not in found:
            why = status.get((case, road.name), "not run")
            peak_rows.append({"case": case, "status": why})
            level_rows.append({"case": case, "status": why})
            continue
        peaks = peak_lists[case]
        top = peaks[0] if peaks else None
        if top is not None and case == overlay.cases[0]:
            first_peak = top.frequency
        peak_rows.append(
            {
                "case": case,
                "status": "ok",
                "dominant peak [Hz]": top.frequency if top else math.nan,
                f"PSD at peak [{_squared(unit)}/Hz]": top.density if top else math.nan,
                "prominence [dB]": top.prominence if top else math.nan,
                "other peaks [Hz]": ", ".join(f"{p.frequency:.4g}" for p in peaks[1:]) or "-",
                "shift vs first case [Hz]": (
                    top.frequency - first_peak if top and first_peak is not None else math.nan
                ),
            }
        )
        psd = found[case]
        rms = band_rms(psd, *band)
        if case == overlay.cases[0]:
            first_rms = rms
        level_rows.append(
            {
                "case": case,
                "status": "ok",
                f"RMS in response range [{unit}]": band_rms(psd, response.f_min, response.f_max),
                f"RMS in band [{unit}]": rms,
                "band level vs first case [dB]": (
                    20.0 * math.log10(rms / first_rms) if first_rms and rms > 0 else math.nan
                ),
            }
        )
    resolution = _resolution(found.values())
    verdicts = []
    for kind, direction in overlay.expect.items():
        values: list[tuple[str, float | None, str]] = []
        for case in overlay.cases:
            if case not in found:
                values.append((case, None, f"run {status.get((case, road.name), 'missing')}"))
            elif kind == "shift":
                peaks = peak_lists[case]
                values.append(
                    (
                        case,
                        peaks[0].frequency if peaks else None,
                        f"no peak of {MIN_PROMINENCE_DB:g} dB prominence in {band_text}",
                    )
                )
            else:
                rms = band_rms(found[case], *band)
                values.append((case, rms if math.isfinite(rms) else None, "no bins in the band"))
        verdict, detail = _verdict(kind, direction, values, unit, resolution)
        what = (
            f"dominant {overlay.signal} peak in {band_text} moves {direction}"
            if kind == "shift"
            else f"{overlay.signal} RMS in {band_text} goes {direction}"
        )
        verdicts.append(
            {
                "comparison": overlay.title,
                "road": road.name,
                "expectation": f"{what} from case to case",
                "verdict": verdict,
                "detail": detail,
            }
        )
    return _OverlayResult(
        overlay,
        road,
        found,
        pd.DataFrame(peak_rows),
        pd.DataFrame(level_rows),
        verdicts,
        peak_lists,
        missing,
    )


def _resolution(spectra: Any) -> float:
    for psd in spectra:
        if psd.frequency.size > 1:
            return float(psd.frequency[1] - psd.frequency[0])
    return math.nan


# ------------------------------------------------------------------------------ figures


def _draw_psds(
    ax: Any,
    spectra: Mapping[str, PowerSpectrum],
    peaks: Mapping[str, Sequence[SpectralPeak]],
    window: tuple[float, float],
    *,
    labels: bool,
) -> None:
    """Draw every case's PSD over ``window`` [Hz] on log y, with its peaks; set the y range."""
    styles = ("-", "--", "-.", ":")
    highest, lowest = 0.0, math.inf
    for number, (case, psd) in enumerate(spectra.items()):
        # the 0 Hz bin of a PSD with the mean removed is ~0 and would stretch the log axis
        shown = (psd.frequency > 0.0) & (psd.frequency >= window[0]) & (psd.frequency <= window[1])
        frequency, density = psd.frequency[shown], psd.density[shown]
        positive = density[density > 0.0]
        if positive.size:
            highest = max(highest, float(positive.max()))
            lowest = min(lowest, float(positive.min()))
        case_peaks = list(peaks.get(case, ()))
        label = case + (f"  (peak {case_peaks[0].frequency:.1f} Hz)" if case_peaks else "")
        color = f"C{number % 10}"
        ax.semilogy(
            frequency,
            np.where(density > 0.0, density, np.nan),
            color=color,
            ls=styles[(number // 10) % len(styles)],
            lw=1.3,
            label=label if labels else None,
        )
        inside = [p for p in case_peaks if window[0] <= p.frequency <= window[1]]
        if inside:
            ax.plot(
                [p.frequency for p in inside],
                [p.density * 1.6 for p in inside],
                "v",
                color=color,
                ms=6,
                mec="white",
                mew=0.5,
            )
    if highest > 0.0:
        lowest = max(lowest, highest * 1e-8)
        ax.set_ylim(lowest / 2.0, highest * 4.0)
    ax.set_xlim(*window)
    ax.grid(True, which="major", alpha=0.35)
    ax.grid(True, which="minor", axis="y", alpha=0.12)


def plot_psd_overlay(
    spectra: Mapping[str, PowerSpectrum],
    *,
    signal: str,
    unit: str,
    f_range: tuple[float, float],
    band: tuple[float, float] | None = None,
    peaks: Mapping[str, Sequence[SpectralPeak]] | None = None,
    title: str = "",
    subtitle: str = "",
) -> Figure:
    """PSDs of one signal for several cases on a log axis, the band shaded, peaks marked.

    A band narrower than 80 % of ``f_range`` gets a second panel below that zooms into it.

    Parameters
    ----------
    spectra : Mapping[str, PowerSpectrum]
        Case name -> PSD [unit^2/Hz] (legend in this order).
    signal, unit : str
        Signal name and its unit (for the y label ``unit^2/Hz``).
    f_range : (float, float)
        Frequency axis [Hz].
    band : (float, float), optional
        Band shaded [Hz].
    peaks : Mapping[str, sequence of SpectralPeak], optional
        Marked with a triangle; the first (dominant) one is named in the legend.
    title, subtitle : str
        Figure title and a smaller, wrapped line under it.
    """
    zoom = band is not None and (band[1] - band[0]) < 0.8 * (f_range[1] - f_range[0])
    figure = Figure(figsize=(9.0, 7.2 if zoom else 4.8), layout="constrained")
    axes = figure.subplots(2, 1, height_ratios=(3, 2)) if zoom else [figure.add_subplot()]
    squared = f"({unit})$^2$" if " " in unit else f"{unit}$^2$"
    _draw_psds(axes[0], spectra, peaks or {}, f_range, labels=True)
    if band is not None:
        axes[0].axvspan(
            *band, color="0.5", alpha=0.12, lw=0, label=f"band {band[0]:g}-{band[1]:g} Hz"
        )
    axes[0].legend(loc="upper right", fontsize=8, framealpha=0.9)
    if zoom and band is not None:
        margin = 0.1 * (band[1] - band[0])
        window = (max(f_range[0], band[0] - margin), min(f_range[1], band[1] + margin))
        _draw_psds(axes[1], spectra, peaks or {}, window, labels=False)
        axes[1].axvspan(*band, color="0.5", alpha=0.12, lw=0)
        axes[1].set_title(f"the band {band[0]:g}-{band[1]:g} Hz", fontsize=8, color="0.3")
    for ax in axes:
        ax.set_ylabel(f"PSD of {signal} [{squared}/Hz]")
    axes[-1].set_xlabel("frequency [Hz]")
    if title:
        figure.suptitle(title, fontsize=10)
    if subtitle:
        axes[0].set_title(textwrap.fill(subtitle, 120), fontsize=8, color="0.3")
    return figure


# ------------------------------------------------------------------------------ report


@dataclass
class ComparisonResult:
    """What :func:`run_comparison` returns.

    Attributes
    ----------
    spec : ComparisonSpec
        The study.
    runs : pandas.DataFrame
        One row per run (the run store's records without the spectrum columns): key, status,
        case, road, speed_kph [km/h], load [N], mean / rms / std of each signal [signal unit],
        model_wall_time [s], error, wall_time [s], started, worker.
    spectra : dict
        ``(case, road, signal)`` -> PowerSpectrum of every finished run.
    peaks, levels : pandas.DataFrame
        The peak and band-level tables of every comparison and road (columns ``comparison``,
        ``road``, then as in the report).
    expectations : pandas.DataFrame
        ``comparison, road, expectation, verdict, detail``; verdict is ``"holds"``,
        ``"does not hold"`` or ``"not evaluated"``.
    report : Path
        ``report.html``.
    wall_time : float
        Wall time of the runs computed in this call [s].
    reused : int
        Runs taken from the run store.
    """

    spec: ComparisonSpec
    runs: pd.DataFrame
    spectra: dict[tuple[str, str, str], PowerSpectrum]
    peaks: pd.DataFrame
    levels: pd.DataFrame
    expectations: pd.DataFrame
    report: Path
    wall_time: float
    reused: int = 0


def _scalar_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The run table without the numbered spectrum columns."""
    return runs[[c for c in runs.columns if not (c.startswith(_FREQUENCY) or _PSD in c)]]


def _cases_table(spec: ComparisonSpec, runs: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for case in spec.cases:
        row: dict[str, Any] = {
            "case": case.name,
            "parameters": _format_values(case.parameters) or "(file values)",
            "options": _format_values(case.options) or "-",
            "speed [km/h]": case.speed_kph if case.speed_kph is not None else spec.rig.speed_kph,
            "load [N]": case.load if case.load is not None else spec.rig.load,
        }
        for road in spec.roads:
            match = runs[(runs["case"] == case.name) & (runs["road"] == road.name)]
            ok = not match.empty and match["status"].iloc[0] == "ok"
            time_column = "model_wall_time" if "model_wall_time" in runs else "wall_time"
            row[f"run time {road.name} [s]"] = (
                float(match[time_column].iloc[0]) if ok else "failed" if not match.empty else "-"
            )
        rows.append(row)
    return pd.DataFrame(rows)


def _rig_text(
    spec: ComparisonSpec, cases: Sequence[str] | None = None, road: RoadSpec | None = None
) -> str:
    """The rig in words; with ``cases``, the speeds and loads those cases run at; with
    ``road``, its own start and duration when it sets them."""
    rig = spec.rig
    start = rig.start if road is None or road.start is None else road.start
    duration = rig.duration if road is None or road.duration is None else road.duration
    chosen = [spec.case(name) for name in cases] if cases is not None else list(spec.cases)
    speeds = dict.fromkeys(
        c.speed_kph if c.speed_kph is not None else rig.speed_kph for c in chosen
    )
    loads = dict.fromkeys(c.load if c.load is not None else rig.load for c in chosen)
    return (
        f"road runs at {'/'.join(f'{v:g}' for v in speeds)} km/h, Fz = "
        f"{'/'.join(f'{v:g}' for v in loads)} N, {rig.axle} axle, from x = {start:g} m; "
        f"{duration:g} s recorded after {rig.settle:g} s of settling, at "
        f"{rig.sample_rate:g} Hz"
    )


def _psd_text(spec: ComparisonSpec, resolution: float) -> str:
    response = spec.response
    segment = (
        f"segments of {response.segment:g} s"
        if response.segment is not None
        else "default segments"
    )
    return (
        f"Welch PSD ({response.window} window, {segment}, resolution {resolution:.3g} Hz, "
        f"{100 * response.overlap:g} % overlap, mean removed per segment) over "
        f"{response.f_min:g}-{response.f_max:g} Hz"
    )


def _write_spectra_csv(spectra: Mapping[tuple[str, str, str], PowerSpectrum], folder: Path) -> None:
    frames = [
        pd.DataFrame(
            {
                "case": case,
                "road": road,
                "signal": signal,
                "frequency_Hz": psd.frequency,
                "psd": psd.density,
            }
        )
        for (case, road, signal), psd in spectra.items()
    ]
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    temporary = folder / ".spectra.csv.tmp"
    table.to_csv(temporary, index=False)
    os.replace(temporary, folder / "spectra.csv")


def _write_report(
    spec: ComparisonSpec,
    runs: pd.DataFrame,
    analyses: Sequence[_OverlayResult],
    expectations: pd.DataFrame,
    folder: Path,
    wall_time: float,
    reused: int,
    resolution: float,
) -> Path:
    failed = int((runs["status"] != "ok").sum())
    report = Report(
        spec.title,
        summary=(
            f"{spec.description} {len(spec.cases)} cases x {len(spec.roads)} roads = "
            f"{len(runs)} runs ({failed} failed), fidelity {spec.fidelity}, tire "
            f"{Path(spec.tire).name}; {_rig_text(spec)}. {_psd_text(spec, resolution)}. "
            f"{len(runs) - reused} runs computed in {wall_time:.1f} s, {reused} reused from the "
            f"run store. Study file: {Path(spec.source).name}."
            + "".join(
                f" Optional road {name!r} skipped: {reason}." for name, reason in spec.skipped_roads
            )
        ),
    )
    if not expectations.empty:
        report.add_section(
            "Expectations",
            "What the study file expects, and whether this run shows it (case to case in the "
            f"listed order; peaks are local maxima of at least {MIN_PROMINENCE_DB:g} dB "
            "prominence, the dominant one the highest of them).",
        )
        report.add_table("expectations", expectations)
    report.add_section("Cases", "What each case changes, and the model's run time per road.")
    report.add_table("cases", _cases_table(spec, runs))
    report.add_section("Roads")
    roads = pd.DataFrame(
        [
            {
                "road": road.name,
                "spec": road.spec,
                "road model": _road(road.spec).describe(),
                "note": road.note,
            }
            for road in spec.roads
        ]
    )
    report.add_table("roads", roads)
    for analysis in analyses:
        overlay, road = analysis.overlay, analysis.road
        band = overlay.band or (spec.response.f_min, spec.response.f_max)
        stem = f"{overlay.name}_{road.name}"
        report.add_section(
            f"{overlay.title}: {overlay.signal} on {road.name}",
            f"Cases {', '.join(overlay.cases)}; road {road.spec}. {road.note}",
        )
        if analysis.missing:
            report.add_text(f"Not shown (failed or missing runs): {', '.join(analysis.missing)}.")
        if analysis.spectra:
            figure = plot_psd_overlay(
                analysis.spectra,
                signal=overlay.signal,
                unit=_unit(overlay.signal),
                f_range=(spec.response.f_min, spec.response.f_max),
                band=overlay.band,
                peaks=analysis.peak_lists,
                title=f"{overlay.title}: {overlay.signal} on {road.name}",
                subtitle=f"{_road(road.spec).describe()}; {_rig_text(spec, overlay.cases, road)}",
            )
            report.add_figure(
                f"psd_{stem}",
                figure,
                f"PSD of {overlay.signal} per case (log scale); triangles: peaks in the band.",
            )
        first = overlay.cases[0]
        report.add_table(
            f"peaks_{stem}",
            analysis.peaks,
            f"Peaks of {overlay.signal} in the band "
            f"{band[0]:g}-{band[1]:g} Hz (dominant: the highest; others: up "
            f"to {PEAK_COUNT - 1} more of at least {MIN_PROMINENCE_DB:g} dB); "
            f"shift of the dominant peak from {first}.",
        )
        report.add_table(
            f"levels_{stem}",
            analysis.levels,
            f"RMS of {overlay.signal} from its "
            f"PSD over the response range {spec.response.f_min:g}-"
            f"{spec.response.f_max:g} Hz and over the band {band[0]:g}-{band[1]:g} "
            f"Hz; band level relative to {first}.",
        )
        for verdict in analysis.verdicts:
            report.add_text(
                f"Expected: {verdict['expectation']}: {verdict['verdict']}. {verdict['detail']}"
            )
    report.add_section(
        "Runs",
        "Every run with its status, signal means and RMS, and times; "
        "the spectra of all finished runs are in spectra.csv next to the report.",
    )
    report.add_table("runs", _scalar_columns(runs))
    return report.write_into(folder)


# ------------------------------------------------------------------------------ entry point


def run_comparison(
    study: ComparisonSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    executor: ExecutorKind = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> ComparisonResult:
    """Run a comparison study and write its report into ``out``.

    Every (case, road) runs through the resumable runner; ``out/runs/`` keeps each finished
    run, so a rerun into the same folder computes only what is missing. Writes
    ``out/report.html``, ``out/figures/*.png``, ``out/tables/*.csv`` and ``out/spectra.csv``
    (case, road, signal, frequency [Hz], psd [signal unit^2/Hz]).

    Parameters
    ----------
    study : ComparisonSpec or path
        A parsed study, a study file or the name of a bundled study.
    out : path
        Output folder (created when absent).
    executor, workers, scheduler, retry_failed, progress
        As for :func:`tiremodels.doe.runner.run_tasks`.

    Raises
    ------
    StudyError
        For an invalid study, or when the base model cannot be built or a case names a
        parameter the model does not have (checked before any run).
    """
    spec = study if isinstance(study, ComparisonSpec) else load_comparison(study)
    folder = Path(out)
    if spec.training is not None:
        folder.mkdir(parents=True, exist_ok=True)
        path = ensure_reduction(
            spec.tire, spec.model_options, spec.training_plan(), spec.training.settings(),
            folder / "reduction", executor=executor, workers=workers, scheduler=scheduler,
            progress=progress,
        )  # fmt: skip
        spec = dataclasses.replace(
            spec, model_options={**spec.model_options, "reduction": str(path)}
        )
    _preflight(spec)
    folder.mkdir(parents=True, exist_ok=True)
    store = RunStore(folder)
    tasks = comparison_tasks(spec)
    reused = len(store.done() & {task.key for task in tasks})
    started = time.perf_counter()
    runs = run_tasks(
        tasks,
        evaluate_run,
        store,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        retry_failed=retry_failed,
        progress=progress,
        description=spec.name,
    )
    wall_time = time.perf_counter() - started
    spectra = run_spectra(runs, spec.response.signals)
    status = {(str(r["case"]), str(r["road"])): str(r["status"]) for _, r in runs.iterrows()}
    analyses = [
        _analyse_overlay(spec, overlay, spec.road(road), spectra, status)
        for overlay in spec.comparisons
        for road in overlay.roads
    ]
    columns = ["comparison", "road", "expectation", "verdict", "detail"]
    expectations = pd.DataFrame([v for a in analyses for v in a.verdicts], columns=columns)
    peaks = _stack(analyses, "peaks")
    levels = _stack(analyses, "levels")
    for _, row in expectations.iterrows():
        logger.info(
            "%s [%s]: %s: %s", row["comparison"], row["road"], row["expectation"], row["verdict"]
        )
    _write_spectra_csv(spectra, folder)
    page = _write_report(
        spec, runs, analyses, expectations, folder, wall_time, reused, _resolution(spectra.values())
    )
    return ComparisonResult(
        spec, _scalar_columns(runs), spectra, peaks, levels, expectations, page, wall_time, reused
    )


def _stack(
    analyses: Sequence[_OverlayResult], attribute: Literal["peaks", "levels"]
) -> pd.DataFrame:
    frames = []
    for analysis in analyses:
        table = getattr(analysis, attribute).copy()
        table.insert(0, "road", analysis.road.name)
        table.insert(0, "comparison", analysis.overlay.name)
        frames.append(table)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
