"""The resumable study runner: run tasks serially, on local processes or on a Dask cluster.

A study is a list of :class:`Task` objects, each with a stable string key and picklable inputs. A
task function maps one task's payload to a dict of named float responses (or raises).
:func:`run_tasks` runs the tasks that are not finished yet and writes each one to a
:class:`RunStore` as soon as it finishes, so a study that is stopped at any point (``Ctrl-C``, a
killed job, a power cut) goes on from where it was on the next call, repeating at most the tasks
that were running at the stop.

The store is a folder with one JSON file per finished task (``<folder>/runs/<key>.json``), each
written to a temporary file and moved into place with :func:`os.replace`, so no reader ever sees a
half-written record. Store layout, resume semantics and the choice of executors are described in
``docs/theory/doe_runner.md``.
"""

from __future__ import annotations

import importlib
import json
import logging
import math
import multiprocessing
import os
import socket
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from hashlib import sha256
from pathlib import Path
from types import ModuleType
from typing import Any, Literal, get_args
from urllib.parse import quote

import pandas as pd
from tqdm import tqdm

logger = logging.getLogger(__name__)

__all__ = [
    "RESERVED_COLUMNS",
    "START_METHOD",
    "ExecutorKind",
    "RunRecord",
    "RunStore",
    "Task",
    "canonical_json",
    "execute_task",
    "records_frame",
    "run_tasks",
]

ExecutorKind = Literal["serial", "processes", "dask"]
Status = Literal["ok", "failed"]

#: Start method of the ``"processes"`` executor's workers. ``"spawn"`` starts each worker as a fresh
#: interpreter: nothing of the parent (CasADi's or BLAS's threads, locks held by other threads, open
#: files, logging handlers) is inherited, and it behaves the same on Linux, macOS and Windows. Its
#: cost, importing the task's modules once per worker, is paid once per pool, not once per task.
START_METHOD = "spawn"

#: Columns of :meth:`RunStore.to_frame` besides labels and responses; neither may use these names.
RESERVED_COLUMNS = ("key", "status", "error", "wall_time", "started", "worker")

_FORMAT = 1
_RUNS = "runs"
_SUFFIX = ".json"
_TEMP_SUFFIX = ".tmp"
_MAX_STEM = 200  # file names stay well below the usual 255-byte limit
_MAX_ERROR = 4000  # characters of error text kept in a record
_TRACEBACK_FRAMES = 5
_QUIET_SCHEDULER = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}


def canonical_json(value: object) -> str:
    """The text a task key or a digest is made from: JSON with sorted keys, ``str`` for the rest.

    Equal mappings give equal text whatever their key order, so a hash of it names what a run
    (or a trained reduction) depends on.
    """
    return json.dumps(value, sort_keys=True, default=str)


def _json_default(value: Any) -> Any:
    """Make NumPy scalars and arrays JSON-serialisable (``json.dumps`` calls this for others)."""
    item = getattr(value, "tolist", None)  # NumPy scalars and arrays
    if callable(item):
        return item()
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON-serialisable")


@dataclass(frozen=True)
class Task:
    """One run of a study.

    Parameters
    ----------
    key : str
        Stable identifier of the run (a design's ``Run.key``): the same run has the same key on
        every call, so a rerun recognises it as finished. Any non-empty string; the store encodes
        it into a safe file name.
    payload : Any
        Inputs of the task function. Must be picklable for the ``"processes"`` and ``"dask"``
        executors.
    labels : Mapping[str, Any]
        Values kept with the record for tables (run index, inner/outer row, factor levels...). They
        are stored as JSON: strings, numbers, booleans, ``None``, lists and dicts of these, and
        NumPy scalars (stored as Python numbers). Names must not be one of ``RESERVED_COLUMNS``.

    Raises
    ------
    ValueError
        When the key is empty or not a string, or a label has a reserved name, a non-string name,
        or a value that cannot be stored as JSON.
    """

    key: str
    payload: Any
    labels: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.key, str) or not self.key:
            raise ValueError(f"Task.key = {self.key!r} must be a non-empty string")
        for name in self.labels:
            if not isinstance(name, str):
                raise ValueError(f"task {self.key!r}: label name {name!r} must be a string")
            if name in RESERVED_COLUMNS:
                raise ValueError(
                    f"task {self.key!r}: label {name!r} uses a reserved column name; "
                    f"reserved are: {', '.join(RESERVED_COLUMNS)}"
                )
        try:
            json.dumps(dict(self.labels), default=_json_default)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"task {self.key!r}: labels cannot be stored as JSON: {exc}") from exc


@dataclass(frozen=True)
class RunRecord:
    """What the store keeps of one executed task.

    Parameters
    ----------
    key : str
        The task's key.
    status : {"ok", "failed"}
        ``"ok"`` when the task function returned responses, ``"failed"`` when it raised (or its
        result could not be used).
    responses : Mapping[str, float]
        Named responses, in the task function's units (empty when failed).
    labels : Mapping[str, Any]
        The task's labels.
    error : str or None
        ``"ExceptionType: message"`` followed by a short traceback when failed, else ``None``.
    wall_time : float
        Wall-clock time of the task function, s.
    started : str
        When the task function started, ISO 8601 with time zone (UTC).
    worker : str
        Where it ran, ``"host:pid"``.

    Raises
    ------
    ValueError
        When the status is not ``"ok"`` or ``"failed"``, an ``"ok"`` record has an error or a
        ``"failed"`` one has none, or the wall time is negative.
    """

    key: str
    status: Status
    responses: Mapping[str, float]
    labels: Mapping[str, Any]
    error: str | None
    wall_time: float
    started: str
    worker: str

    def __post_init__(self) -> None:
        if self.status not in ("ok", "failed"):
            raise ValueError(f"RunRecord.status = {self.status!r} must be 'ok' or 'failed'")
        if self.status == "ok" and self.error is not None:
            raise ValueError(f"RunRecord {self.key!r}: status 'ok' must have error None")
        if self.status == "failed" and not self.error:
            raise ValueError(f"RunRecord {self.key!r}: status 'failed' needs an error text")
        if not self.wall_time >= 0.0:
            raise ValueError(f"RunRecord.wall_time = {self.wall_time} s must be >= 0")
        object.__setattr__(self, "responses", {str(k): float(v) for k, v in self.responses.items()})
        object.__setattr__(self, "labels", dict(self.labels))

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON-ready dict (with a format number for later readers)."""
        return {
            "format": _FORMAT,
            "key": self.key,
            "status": self.status,
            "responses": dict(self.responses),
            "labels": dict(self.labels),
            "error": self.error,
            "wall_time": self.wall_time,
            "started": self.started,
            "worker": self.worker,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RunRecord:
        """Rebuild a record from :meth:`to_json`'s dict.

        Raises
        ------
        ValueError
            When a field is missing or invalid.
        """
        try:
            return cls(
                key=str(data["key"]),
                status=data["status"],
                responses=dict(data["responses"]),
                labels=dict(data["labels"]),
                error=data["error"],
                wall_time=float(data["wall_time"]),
                started=str(data["started"]),
                worker=str(data["worker"]),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"not a run record: {exc!r}") from exc


def _file_stem(key: str) -> str:
    """A safe, injective file name stem for a key.

    Letters, digits, ``-``, ``_`` and ``.`` are kept, everything else is percent-encoded; a
    leading ``.`` is encoded too, so that no record is hidden and none looks like a temporary file.
    Keys whose encoding is too long for a file name are shortened and made unique by a hash.
    """
    stem = quote(key, safe="-_.")
    if stem.startswith("."):
        stem = "%2E" + stem[1:]
    if len(stem) > _MAX_STEM:
        stem = f"{stem[: _MAX_STEM - 17]}-{sha256(key.encode()).hexdigest()[:16]}"
    return stem


class RunStore:
    """One JSON file per finished task under a folder: ``<folder>/runs/<key>.json``.

    Each record is written to a temporary file ``runs/.<key>.json.<random>.tmp`` and moved into
    place with :func:`os.replace` (atomic on POSIX and Windows), so a study killed at any moment
    never leaves a half-written record. Temporary files left by a killed writer are ignored by the
    readers and removed when a store is opened; a record that cannot be read (truncated, corrupt,
    or for another key) is logged as a warning and treated as not done, so its task runs again.
    One study writes to a store at a time.

    Parameters
    ----------
    folder : str or os.PathLike
        The store's folder; created when absent.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.runs = self.folder / _RUNS
        self.runs.mkdir(parents=True, exist_ok=True)
        for leftover in self.runs.glob(f".*{_TEMP_SUFFIX}"):
            logger.info("removing temporary file %s left by an interrupted write", leftover)
            leftover.unlink(missing_ok=True)

    def __repr__(self) -> str:
        return f"RunStore({str(self.folder)!r})"

    def path(self, key: str) -> Path:
        """The file that holds (or will hold) the record of ``key``."""
        return self.runs / f"{_file_stem(key)}{_SUFFIX}"

    def write(self, record: RunRecord) -> None:
        """Write ``record`` atomically, replacing any earlier record of the same key.

        Parameters
        ----------
        record : RunRecord
            The record to keep.
        """
        target = self.path(record.key)
        text = json.dumps(record.to_json(), indent=1, default=_json_default, allow_nan=True)
        temporary = self.runs / f".{target.name}.{uuid.uuid4().hex}{_TEMP_SUFFIX}"
        try:
            # No fsync: a killed process loses nothing written; after an OS crash a record that did
            # not reach the disk reads as corrupt, which the readers treat as "not done".
            with temporary.open("x", encoding="utf-8") as handle:
                handle.write(text)
            os.replace(temporary, target)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise

    def _read(self, path: Path) -> RunRecord | None:
        try:
            record = RunRecord.from_json(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError) as exc:  # JSONDecodeError and UnicodeDecodeError included
            logger.warning(
                "ignoring unreadable run record %s (%s); its task will run again", path, exc
            )
            return None
        if path.name != f"{_file_stem(record.key)}{_SUFFIX}":
            logger.warning(
                "ignoring run record %s: it holds key %r, which belongs in %s",
                path,
                record.key,
                self.path(record.key).name,
            )
            return None
        return record

    def read_all(self) -> list[RunRecord]:
        """All readable records, in file-name order.

        Returns
        -------
        list of RunRecord
            One record per readable ``runs/*.json`` file; unreadable ones are logged and skipped.
        """
        paths = sorted(p for p in self.runs.glob(f"*{_SUFFIX}") if not p.name.startswith("."))
        return [record for record in map(self._read, paths) if record is not None]

    def done(self) -> set[str]:
        """Keys of the tasks recorded with status ``"ok"``."""
        return {record.key for record in self.read_all() if record.status == "ok"}

    def failed(self) -> set[str]:
        """Keys of the tasks recorded with status ``"failed"``."""
        return {record.key for record in self.read_all() if record.status == "failed"}

    def to_frame(self) -> pd.DataFrame:
        """All records as a table.

        Returns
        -------
        pandas.DataFrame
            One row per record, columns ``key, status``, the labels, the responses (NaN where a
            record lacks one, e.g. a failed run), then ``error, wall_time`` (s), ``started`` and
            ``worker``.
        """
        return records_frame(self.read_all())


def records_frame(records: Iterable[RunRecord]) -> pd.DataFrame:
    """Records as a table, one row each, in the given order (see :meth:`RunStore.to_frame`).

    Raises
    ------
    ValueError
        When a name is both a label and a response.
    """
    records = list(records)
    label_names = list(dict.fromkeys(name for r in records for name in r.labels))
    response_names = list(dict.fromkeys(name for r in records for name in r.responses))
    clash = set(label_names) & set(response_names)
    if clash:
        raise ValueError(f"names used both as label and response: {', '.join(sorted(clash))}")
    rows = [
        {
            "key": r.key,
            "status": r.status,
            **{name: r.labels.get(name) for name in label_names},
            **{name: r.responses.get(name, math.nan) for name in response_names},
            "error": r.error,
            "wall_time": r.wall_time,
            "started": r.started,
            "worker": r.worker,
        }
        for r in records
    ]
    columns = ["key", "status", *label_names, *response_names, "error", "wall_time"]
    return pd.DataFrame(rows, columns=[*columns, "started", "worker"])


# ---------------------------------------------------------------------------------------------
# execution


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _error_text(exc: BaseException) -> str:
    head = f"{type(exc).__name__}: {exc}"
    frames = "".join(traceback.format_exception(exc, limit=-_TRACEBACK_FRAMES))
    text = f"{head}\n{frames}"
    return text if len(text) <= _MAX_ERROR else text[: _MAX_ERROR - 3] + "..."


def _checked_responses(key: str, result: Any) -> dict[str, float]:
    if not isinstance(result, Mapping):
        raise TypeError(
            f"task {key!r}: the task function returned {type(result).__name__}, "
            "expected a mapping of response names to floats"
        )
    responses: dict[str, float] = {}
    for name, value in result.items():
        if not isinstance(name, str):
            raise TypeError(f"task {key!r}: response name {name!r} must be a string")
        if name in RESERVED_COLUMNS:
            raise ValueError(f"task {key!r}: response {name!r} uses a reserved column name")
        try:
            responses[name] = float(value)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"task {key!r}: response {name!r} = {value!r} is not a float") from exc
    return responses


def execute_task(
    function: Callable[[Any], Mapping[str, float]], key: str, payload: Any
) -> RunRecord:
    """Run one task function and capture its outcome; runs inside the worker.

    Exceptions (subclasses of :class:`Exception`) become a ``"failed"`` record, so an exception that
    cannot be pickled never reaches the executor. The record has no labels: the parent adds them.

    Parameters
    ----------
    function : callable
        The task function.
    key : str
        The task's key.
    payload : Any
        The task's payload.

    Returns
    -------
    RunRecord
        The outcome, timed with a monotonic clock (s).
    """
    started = datetime.now(UTC).isoformat(timespec="milliseconds")
    begin = time.perf_counter()
    try:
        responses = _checked_responses(key, function(payload))
    except Exception as exc:
        wall_time = time.perf_counter() - begin
        return RunRecord(
            key, "failed", {}, {}, _error_text(exc), wall_time, started, _worker_name()
        )
    wall_time = time.perf_counter() - begin
    return RunRecord(key, "ok", responses, {}, None, wall_time, started, _worker_name())


def _lost_record(task: Task, exc: BaseException) -> RunRecord:
    """The record of a task whose outcome never came back (its payload did not pickle, its worker
    was killed...)."""
    started = datetime.now(UTC).isoformat(timespec="milliseconds")
    return RunRecord(task.key, "failed", {}, task.labels, _error_text(exc), 0.0, started, "unknown")


def _import_distributed() -> ModuleType:
    try:
        return importlib.import_module("distributed")
    except ImportError as exc:
        raise ImportError(
            "executor='dask' needs dask.distributed, which is not installed; "
            "install the optional extra: pip install 'tiremodels[dask]'"
        ) from exc


def _run_serial(
    tasks: Sequence[Task], function: Callable[[Any], Mapping[str, float]]
) -> Iterator[tuple[Task, RunRecord]]:
    for task in tasks:
        yield task, execute_task(function, task.key, task.payload)


def _run_processes(
    tasks: Sequence[Task], function: Callable[[Any], Mapping[str, float]], workers: int
) -> Iterator[tuple[Task, RunRecord]]:
    context = multiprocessing.get_context(START_METHOD)
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures: dict[Future[RunRecord], Task] = {
            pool.submit(execute_task, function, task.key, task.payload): task for task in tasks
        }
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    record = future.result()
                except BrokenProcessPool as exc:
                    # A worker died (segfault, out of memory, killed): every pending future fails
                    # with it, so none of them is recorded; the next call runs them again.
                    raise RuntimeError(
                        "a worker process died while running the study (seen at task "
                        f"{task.key!r}); finished tasks are saved and the next call runs the rest"
                    ) from exc
                except Exception as exc:  # e.g. the payload or the result did not pickle
                    record = _lost_record(task, exc)
                yield task, record
        finally:
            for future in futures:
                future.cancel()


def _run_dask(
    tasks: Sequence[Task],
    function: Callable[[Any], Mapping[str, float]],
    workers: int,
    scheduler: str | None,
) -> Iterator[tuple[Task, RunRecord]]:
    distributed = _import_distributed()
    cluster = None
    if scheduler is None:
        # A private cluster for this call, closed at the end: loopback only, no dashboard; the
        # scheduler's small HTTP server (health, metrics) on a free loopback port, not on 8787.
        cluster = distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            scheduler_kwargs=_QUIET_SCHEDULER,
        )
        client = distributed.Client(cluster)
    else:
        client = distributed.Client(scheduler)
    try:
        batch = uuid.uuid4().hex[:8]
        futures = {
            client.submit(
                execute_task,
                function,
                task.key,
                task.payload,
                key=f"tiremodels-run-{batch}-{index}",
                pure=False,
            ): task
            for index, task in enumerate(tasks)
        }
        try:
            for future in distributed.as_completed(futures):
                task = futures[future]
                try:
                    record = future.result()
                except Exception as exc:  # KilledWorker, a payload that did not serialise...
                    record = _lost_record(task, exc)
                yield task, record
        finally:
            client.cancel(list(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_tasks(
    tasks: Sequence[Task],
    function: Callable[[Any], Mapping[str, float]],
    store: RunStore,
    *,
    executor: ExecutorKind = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    description: str = "runs",
) -> pd.DataFrame:
    """Run the tasks that are not finished yet, recording each one as soon as it finishes.

    Tasks whose key the store holds as ``"ok"`` are skipped, and so are ``"failed"`` ones unless
    ``retry_failed``. The rest run on the chosen executor; each outcome is written to the store in
    this process as it arrives, in completion order. A task whose function raises is recorded as
    ``"failed"`` with the exception's type, message and a short traceback, and the study goes on.

    Parameters
    ----------
    tasks : sequence of Task
        The study; keys must be unique.
    function : callable
        Task function, ``function(task.payload) -> {name: float}``. For ``"processes"`` and
        ``"dask"`` it must be picklable (a module-level function, not a lambda or a closure).
    store : RunStore
        Where records are kept.
    executor : {"serial", "processes", "dask"}
        ``"serial"`` runs in this process; ``"processes"`` on a
        :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` processes started with
        :data:`START_METHOD`; ``"dask"`` on a ``distributed`` cluster: the scheduler at
        ``scheduler``, or a local cluster of ``workers`` processes on 127.0.0.1 that lives for this
        call. Needs the ``tiremodels[dask]`` extra.
    workers : int
        Number of worker processes (>= 1) for ``"processes"`` and a local Dask cluster.
    scheduler : str or None
        Address of a running Dask scheduler, e.g. ``"tcp://127.0.0.1:8786"``; only with
        ``executor="dask"``.
    retry_failed : bool
        Run the tasks recorded as ``"failed"`` again.
    progress : bool
        Show a tqdm progress bar (done/total, skipped tasks counted as done). It also stays hidden
        when the output is not a terminal.
    description : str
        The progress bar's label.

    Returns
    -------
    pandas.DataFrame
        The records of ``tasks``, in task order, as in :meth:`RunStore.to_frame`.

    Raises
    ------
    ValueError
        On duplicate keys (the message names the key), ``workers < 1``, an unknown executor, or a
        scheduler given to another executor.
    ImportError
        When ``executor="dask"`` and dask.distributed is not installed.
    RuntimeError
        When a worker process of the ``"processes"`` executor dies; finished tasks stay recorded.
    """
    if executor not in get_args(ExecutorKind):
        raise ValueError(
            f"executor = {executor!r} is not known; use one of: "
            + ", ".join(map(repr, get_args(ExecutorKind)))
        )
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r} must be an integer >= 1")
    if scheduler is not None and executor != "dask":
        raise ValueError(f"scheduler = {scheduler!r} is only used with executor='dask'")
    seen: set[str] = set()
    for task in tasks:
        if task.key in seen:
            raise ValueError(f"duplicate task key {task.key!r}: keys must be unique in a study")
        seen.add(task.key)
    if executor == "dask":
        _import_distributed()  # fail before any work when the extra is missing

    existing = {record.key: record for record in store.read_all()}
    skip_status = {"ok"} if retry_failed else {"ok", "failed"}
    pending = [
        task
        for task in tasks
        if task.key not in existing or existing[task.key].status not in skip_status
    ]
    skipped = len(tasks) - len(pending)
    logger.info(
        "%s: %d tasks, %d already recorded, %d to run (%s)",
        description,
        len(tasks),
        skipped,
        len(pending),
        executor,
    )

    outcomes: Iterator[tuple[Task, RunRecord]]
    if not pending:
        outcomes = iter(())
    elif executor == "serial":
        outcomes = _run_serial(pending, function)
    elif executor == "processes":
        outcomes = _run_processes(pending, function, min(workers, len(pending)))
    else:
        outcomes = _run_dask(pending, function, workers, scheduler)

    failures = 0
    first_failure = ""
    bar = tqdm(
        total=len(tasks),
        initial=skipped,
        desc=description,
        unit="run",
        disable=None if progress else True,
    )
    try:
        for task, outcome in outcomes:
            record = _with_labels(outcome, task)
            store.write(record)
            existing[task.key] = record
            if record.status == "failed":
                failures += 1
                first_line = (record.error or "").splitlines()[0]
                first_failure = first_failure or f"{task.key}: {first_line}"
                logger.info("%s: task %r failed: %s", description, task.key, first_line)
                bar.set_postfix(failed=failures)
            bar.update(1)
    finally:
        bar.close()
        closer = getattr(outcomes, "close", None)
        if callable(closer):
            closer()  # shuts the executor down also when interrupted
    if pending:
        logger.info("%s: ran %d tasks, %d failed", description, len(pending), failures)
    if failures:
        logger.warning(
            "%s: %d of %d tasks failed (their errors are in the store), first: %s",
            description, failures, len(pending), first_failure,
        )  # fmt: skip
    return records_frame(existing[task.key] for task in tasks)


def _with_labels(outcome: RunRecord, task: Task) -> RunRecord:
    """The worker's outcome with the task's labels; failed when a response name is also a label."""
    clash = sorted(set(outcome.responses) & set(task.labels))
    if clash:
        error = f"ValueError: response names also used as labels: {', '.join(clash)}"
        return replace(outcome, status="failed", responses={}, labels=task.labels, error=error)
    return replace(outcome, labels=task.labels)
