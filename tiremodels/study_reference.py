"""Another model as the reference of a correlation study (``[reference]`` in a DOE study file).

The paper's enveloping experiment (``seeds/001``, Experiment 1) correlates the contact normal
force of each run with a reference: a commercial model of the same tire. Without a reference
table, a correlation study correlates with the base model at the tire's own property-file values
(the self-reference). A ``[reference]`` table names another fidelity instead, typically the FE
tire:

.. code-block:: toml

    [reference]
    fidelity = "fe"                                # a registered model built from a tire file
    options = { mesh = "coarse", cavity = false }  # its from_tir options
    signal = "Fz"                                  # its column set against [response] signal
    self_reference = true                          # also the correlation with the base model

Every noise condition (tire, road, load) at every speed is one reference task of the resumable
runner, before the DOE runs: it runs the reference model and the base model (file values) on the
study's rig and writes both time series into ``OUT/references/results/<key>/`` (atomically)
before its record (``OUT/references/runs/``), so a rerun reuses them: on a Dask cluster, OUT
must be on a file system the workers share (``docs/dask.md``). Each DOE run then receives the
two signals with its payload (they are small), so the DOE runs themselves need no shared folder.
The report shows the reference signals beside the base model's and sets the factor ranking
against the reference beside the ranking against the self-reference and the paper.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from hashlib import sha256
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from scipy import stats

from tiremodels.doe.runner import RunStore, Task, canonical_json, run_tasks
from tiremodels.report import atomic_folder

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from tiremodels.mor.training import TrainingSpec
    from tiremodels.study import Evaluation, StudySpec

logger = logging.getLogger(__name__)

__all__ = [
    "ReferenceSignals",
    "ReferenceSpec",
    "parse_reference",
    "ranking_table",
    "reference_figure",
    "run_references",
]

#: Columns a reference signal may name: the forces every road-running model records (the
#: effective road, axle height and spin are model-specific or constant on a fixed axle).
SIGNALS = ("Fz", "Fx", "My", "contact_normal_force")


@dataclass(frozen=True)
class ReferenceSpec:
    """The reference model of a correlation study (a parsed ``[reference]`` table).

    Attributes
    ----------
    fidelity : str
        A registered model that is built from a tire file (``from_tir``), e.g. ``"fe"``.
    options : Mapping[str, Any]
        Its ``from_tir`` options.
    signal : str
        The reference run's column the study's ``[response] signal`` is correlated with.
    self_reference : bool
        Also correlate every run with the base model at its file values (a second response).
    training : TrainingSpec or None
        How the reduction of an ``"fe-mem"`` reference is trained (``[reference.reduction]``).
    """

    fidelity: str
    options: Mapping[str, Any] = field(default_factory=dict)
    signal: str = "Fz"
    self_reference: bool = True
    training: TrainingSpec | None = None

    def response_names(self, signal: str) -> list[str]:
        """The responses of a run: against the reference, then (optionally) against itself."""
        names = [f"{signal}_correlation_vs_{self.fidelity}"]
        if self.self_reference:
            names.append(f"{signal}_correlation_vs_self")
        return names

    def run_suffix(self, signal: str) -> str:
        """The part of a DOE run's key that says what the run is correlated with."""
        names = ",".join(self.response_names(signal))
        return f"-ref{self.digest}{sha256(names.encode()).hexdigest()[:4]}"

    @property
    def digest(self) -> str:
        """Eight hex digits of what the reference is: part of every run's key."""
        text = canonical_json(
            {
                "fidelity": self.fidelity,
                "options": dict(self.options),
                "signal": self.signal,
                "training": None if self.training is None else repr(self.training),
            }
        )
        return sha256(text.encode()).hexdigest()[:8]


def parse_reference(
    data: Mapping[str, Any], response_kind: str, source: str, folder: Path
) -> ReferenceSpec | None:
    """The ``[reference]`` table of a study file, checked; None when there is none.

    Raises
    ------
    StudyError
        For a reference in a study whose response is not a correlation, an unknown fidelity or
        one that is not built from a tire file, unknown options or keys, or a signal that is not
        a road-run column (the message names the file and the key).
    """
    from tiremodels.comparison import _check_model_options, parse_reduction_table
    from tiremodels.model import registered_models
    from tiremodels.study import StudyError

    table = data.get("reference")
    if table is None:
        return None

    def fail(key: str, rule: str) -> StudyError:
        return StudyError(f"{source}: reference.{key}: {rule}")

    if not isinstance(table, dict):
        raise StudyError(f"{source}: reference: = {table!r} must be a table")
    if response_kind != "correlation":
        raise StudyError(
            f"{source}: reference: a reference model is for response.kind = 'correlation', "
            f"not {response_kind!r}"
        )
    unknown = sorted(set(table) - {"fidelity", "options", "signal", "self_reference", "reduction"})
    if unknown:
        raise fail(
            unknown[0],
            "unknown key; allowed: fidelity, options, signal, self_reference, reduction",
        )
    models = registered_models()
    fidelity = table.get("fidelity")
    if fidelity not in models:
        raise fail("fidelity", f"= {fidelity!r} must be one of {sorted(models)}")
    if not hasattr(models[fidelity], "from_tir"):
        raise fail(
            "fidelity",
            f"= {fidelity!r} is not built from a tire file; the reference runs on the "
            "study's tires",
        )
    options = table.get("options", {})
    if not isinstance(options, dict):
        raise fail("options", f"= {options!r} must be a table")
    options = dict(options)
    _check_model_options(models[fidelity], fidelity, options, f"{source} [reference]")
    if fidelity == "fe-mem" and "reduction" not in options and "reduction" not in table:
        raise fail(
            "fidelity",
            "'fe-mem' needs options.reduction = path of a reduction.npz, or a "
            "[reference.reduction] table to train one",
        )
    training = parse_reduction_table(table, fidelity, options, f"{source} [reference]", folder)
    signal = table.get("signal", "Fz")
    if signal not in SIGNALS:
        raise fail("signal", f"= {signal!r} must be one of {list(SIGNALS)}")
    self_reference = table.get("self_reference", True)
    if not isinstance(self_reference, bool):
        raise fail("self_reference", f"= {self_reference!r} must be true or false")
    return ReferenceSpec(
        fidelity=str(fidelity),
        options=options,
        signal=str(signal),
        self_reference=self_reference,
        training=training,
    )


# ------------------------------------------------------------------------------ running


@dataclass(frozen=True)
class ReferenceJob:
    """One reference task: the reference and the base model on one condition's rig (picklable)."""

    reference_fidelity: str
    reference_options: Mapping[str, Any]
    reference_signal: str
    base: Evaluation  # the study's run of this condition (its settings are not used)
    folder: str


@dataclass(frozen=True)
class ReferenceSignals:
    """The two signals of one condition over road position, carried by every DOE run's payload.

    Attributes
    ----------
    x : tuple of float
        Road positions of the reference run [m].
    values : tuple of float
        The reference signal (``ReferenceSpec.signal``) at ``x``.
    base_x, base_values : tuple of float
        The base model's run at its file values: road positions [m] and the study's signal.
    """

    x: tuple[float, ...]
    values: tuple[float, ...]
    base_x: tuple[float, ...]
    base_values: tuple[float, ...]


def evaluate_reference(job: ReferenceJob) -> dict[str, float]:
    """Run the reference model and the base model on one condition; write both time series."""
    from tiremodels.study import _base_model, _rig

    base = job.base
    rig = _rig(base)
    reference_model = _base_model(
        job.reference_fidelity, base.tire, base.integrator, canonical_json(job.reference_options)
    )
    clock = time.perf_counter()
    reference = reference_model.run(rig)
    reference_time = time.perf_counter() - clock
    base_model = _base_model(
        base.fidelity, base.tire, base.integrator, canonical_json(dict(base.model_options))
    )
    clock = time.perf_counter()
    own = base_model.run(rig)
    base_time = time.perf_counter() - clock
    signal = str(base.response_options.get("signal", "contact_normal_force"))
    reference_table = getattr(reference, "timeseries")  # noqa: B009 - a RoadRunResult
    own_table = getattr(own, "timeseries")  # noqa: B009
    for table, column, model in ((reference_table, job.reference_signal, reference_model),
                                 (own_table, signal, base_model)):  # fmt: skip
        if column not in table.columns:
            raise KeyError(
                f"{model.describe()} records no {column!r}; its road run has {list(table.columns)}"
            )
    with atomic_folder(Path(job.folder)) as staging:
        reference_table.to_csv(staging / "reference.csv", index=False)
        own_table.to_csv(staging / "base.csv", index=False)
        info = {"reference_time": reference_time, "base_time": base_time}
        (staging / "info.json").write_text(json.dumps(info, indent=1))
    values = reference_table[job.reference_signal].to_numpy(dtype=float)
    return {
        "reference_time": reference_time,
        "base_time": base_time,
        "reference_peak": float(values.max()),
        "base_peak": float(own_table[signal].to_numpy(dtype=float).max()),
    }


def condition_key(job: Evaluation, digest: str) -> str:
    """The key of one condition's reference task (tire, road, load, speed, reference)."""
    text = canonical_json(
        {
            "tire": job.tire,
            "road": job.road,
            "load": job.load,
            "speed_kph": job.speed_kph,
            "rig": [job.start, job.after, job.sample_rate, job.axle],
            "base": [job.fidelity, job.integrator, dict(job.model_options)],
        }
    )
    tire = Path(job.tire).stem or "default"
    road = job.road.split(":")[0]
    condition = sha256(text.encode()).hexdigest()[:10]
    return f"{tire}-{road}-{job.load:g}N-{job.speed_kph:g}kph-{condition}-{digest}"


def condition_of(job: Evaluation) -> tuple[str, str, float, float]:
    """What a DOE run shares with its reference: (tire, road, load, speed)."""
    return (job.tire, job.road, job.load, job.speed_kph)


@dataclass
class ReferenceRuns:
    """What :func:`run_references` returns: the signals per condition and the records."""

    signals: dict[tuple[str, str, float, float], ReferenceSignals]
    records: pd.DataFrame
    folder: Path
    keys: dict[tuple[str, str, float, float], str]
    _tables: dict[tuple[str, str, float, float], dict[str, pd.DataFrame]] = field(
        default_factory=dict, repr=False
    )

    def tables(self, condition: tuple[str, str, float, float]) -> dict[str, pd.DataFrame]:
        """The reference and base time series of one condition (read once from the results)."""
        if condition not in self._tables:
            place = self.folder / "results" / self.keys[condition]
            self._tables[condition] = {
                name: pd.read_csv(place / f"{name}.csv") for name in ("reference", "base")
            }
        return self._tables[condition]


def run_references(
    spec: StudySpec,
    reference: ReferenceSpec,
    jobs: Sequence[Evaluation],
    folder: Path,
    reference_options: Mapping[str, Mapping[str, Any]] | None = None,
    **runner: Any,
) -> ReferenceRuns:
    """Run (or reuse) the reference of every condition the DOE runs ``jobs`` need.

    Parameters
    ----------
    spec : StudySpec
        The study (its name labels the progress bar and the messages).
    reference : ReferenceSpec
        The reference model.
    jobs : sequence of Evaluation
        The DOE runs; one reference task per distinct (tire, road, load, speed).
    folder : Path
        Where the records (``folder/runs/``) and time series (``folder/results/<key>/``) go.
    reference_options : mapping, optional
        Tire -> the reference model's options when they differ per tire (a trained reduction).
    **runner
        ``executor``, ``workers``, ``scheduler``, ``retry_failed``, ``progress`` of
        :func:`~tiremodels.doe.runner.run_tasks`.

    Returns
    -------
    ReferenceRuns
        The signals of every condition, the task records and where the time series are.

    Raises
    ------
    StudyError
        When a reference run failed (the message names the condition and the error; the next
        call with ``retry_failed`` runs it again).
    """
    from tiremodels.study import StudyError

    store = RunStore(folder)
    tasks: list[Task] = []
    keys: dict[tuple[str, str, float, float], str] = {}
    for job in jobs:
        condition = condition_of(job)
        if condition in keys:
            continue
        options = dict(reference.options)
        if reference_options is not None and job.tire in reference_options:
            options = dict(reference_options[job.tire])
        digest = reference.digest
        if options != dict(reference.options):  # a trained reduction: its path is in the key
            digest += "-" + sha256(canonical_json(options).encode()).hexdigest()[:6]
        key = condition_key(job, digest)
        keys[condition] = key
        payload = ReferenceJob(
            reference_fidelity=reference.fidelity,
            reference_options=options,
            reference_signal=reference.signal,
            base=job,
            folder=str((folder / "results" / key).resolve()),
        )
        labels = {
            "tire": Path(job.tire).stem or "default",
            "road": job.road.split(":")[0],
            "load": job.load,
            "speed_kph": job.speed_kph,
        }
        tasks.append(Task(key=key, payload=payload, labels=labels))
    done = store.done()
    for task in tasks:  # a record without its time series (removed by hand) is run again
        if task.key in done and not (folder / "results" / task.key / "info.json").is_file():
            logger.warning("%s: the reference time series of %s are missing", spec.name, task.key)
            store.path(task.key).unlink()
    records = run_tasks(
        tasks, evaluate_reference, store, description=f"{spec.name} references", **runner
    )
    failed = records[records["status"] != "ok"]
    if not failed.empty:
        first = failed.iloc[0]
        error = str(first["error"]).splitlines()[0]
        raise StudyError(
            f"{spec.name}: {len(failed)} of {len(records)} reference runs ({reference.fidelity}) "
            f"failed, first {first['key']}: {error}. Their records are in {folder / 'runs'}; "
            "rerun with --retry-failed to run them again"
        )
    runs = ReferenceRuns({}, records, folder, keys)
    signal = str(spec.response_options.get("signal", "contact_normal_force"))
    for condition in keys:
        tables = runs.tables(condition)
        runs.signals[condition] = ReferenceSignals(
            x=tuple(tables["reference"]["x"].astype(float)),
            values=tuple(tables["reference"][reference.signal].astype(float)),
            base_x=tuple(tables["base"]["x"].astype(float)),
            base_values=tuple(tables["base"][signal].astype(float)),
        )
    return runs


# ------------------------------------------------------------------------------ report


def reference_figure(
    runs: ReferenceRuns, reference: ReferenceSpec, signal: str, base_fidelity: str
) -> Figure:
    """One panel per condition: the reference signal over the base model's at its file values."""
    import matplotlib.pyplot as plt

    conditions = list(runs.keys)
    columns = min(4, len(conditions))
    rows = int(np.ceil(len(conditions) / columns))
    fig, axes = plt.subplots(
        rows, columns, figsize=(3.4 * columns, 2.7 * rows), squeeze=False, layout="constrained"
    )
    for ax, condition in zip(axes.flat, conditions, strict=False):
        tables = runs.tables(condition)
        tire, road, load, speed = condition
        ax.plot(tables["reference"]["x"], tables["reference"][reference.signal] / 1e3,
                color="black", label=f"{reference.fidelity} {reference.signal}")  # fmt: skip
        ax.plot(tables["base"]["x"], tables["base"][signal] / 1e3, color="tab:blue",
                label=f"{base_fidelity} {signal} (file values)")  # fmt: skip
        ax.set_title(
            f"{Path(tire).stem} {road.split(':')[0]} {load:g} N {speed:g} km/h", fontsize=8
        )
        ax.set_xlabel("road position x [m]", fontsize=8)
        ax.set_ylabel("force [kN]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(conditions) :]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
    return fig


def ranking_table(sensitivity: pd.DataFrame, columns: Sequence[str]) -> tuple[pd.DataFrame, str]:
    """The factors ranked by their sensitivity index in each column, side by side.

    Parameters
    ----------
    sensitivity : pandas.DataFrame
        Sensitivity indices [-], factors as rows, responses as columns.
    columns : sequence of str
        The responses to set side by side (absent ones are left out).

    Returns
    -------
    table : pandas.DataFrame
        Factor, then index and rank (1 = most sensitive) per column, by the first column's rank.
    sentence : str
        The Spearman rank correlation of the first two columns and the overlap of their three
        most sensitive factors.
    """
    present = [column for column in columns if column in sensitivity.columns]
    table = pd.DataFrame(index=sensitivity.index)
    for column in present:
        table[f"index {column}"] = sensitivity[column]
        table[f"rank {column}"] = (
            sensitivity[column].rank(ascending=False, method="min").astype(int)
        )
    if not present:
        return table.rename_axis("factor").reset_index(), "No usable response to rank."
    table = table.sort_values(f"rank {present[0]}")
    sentence = ""
    if len(present) >= 2:
        first, second = sensitivity[present[0]], sensitivity[present[1]]
        rho = float(stats.spearmanr(first, second).statistic)
        top_first = set(first.sort_values(ascending=False).index[:3])
        top_second = set(second.sort_values(ascending=False).index[:3])
        shared = sorted(top_first & top_second)
        sentence = (
            f"Spearman rank correlation of the two rankings: {rho:.2f}; the three most "
            f"sensitive factors share {len(shared)} of 3"
            + (f" ({', '.join(shared)})." if shared else ".")
        )
    return table.rename_axis("factor").reset_index(), sentence


def correlations(
    signals: ReferenceSignals, x: np.ndarray, values: np.ndarray, reference: ReferenceSpec,
    signal: str,
) -> dict[str, float]:  # fmt: skip
    """The responses of one run: its signal against the reference (and against its base run).

    Parameters
    ----------
    signals : ReferenceSignals
        The condition's reference and base signals.
    x, values : numpy.ndarray
        The run's road positions [m] and its ``signal``.
    reference : ReferenceSpec
        Names the responses and says whether the self-reference is one.
    signal : str
        The study's ``[response] signal``.

    Returns
    -------
    dict of str to float
        Pearson correlations [-] over the common range of road positions.
    """
    from tiremodels.signals import correlation

    names = reference.response_names(signal)
    responses = {
        names[0]: float(correlation(x, values, np.asarray(signals.x), np.asarray(signals.values)))
    }
    if reference.self_reference:
        responses[names[1]] = float(
            correlation(x, values, np.asarray(signals.base_x), np.asarray(signals.base_values))
        )
    return responses
