"""The resumable study runner: store, resume, failures, executors, a hard kill."""

from __future__ import annotations

import json
import logging
import math
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from tests.doe._runner_tasks import Payload, count_executions, not_a_mapping, square, study
from tiremodels.doe.runner import RunRecord, RunStore, Task, run_tasks

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def markers(tmp_path: Path) -> Path:
    folder = tmp_path / "markers"
    folder.mkdir()
    return folder


@pytest.fixture
def store(tmp_path: Path) -> RunStore:
    return RunStore(tmp_path / "store")


def _responses(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[["key", "y", "z"]].reset_index(drop=True)


# ---------------------------------------------------------------------------------------------
# serial runs, resume, failures


def test_serial_run_writes_one_record_per_task_and_a_rerun_computes_nothing(
    store: RunStore, markers: Path
) -> None:
    tasks = study(markers, 5)
    frame = run_tasks(tasks, square, store, progress=False)

    assert sorted(p.name for p in store.runs.iterdir()) == [f"run-{i:02d}.json" for i in range(5)]
    assert store.done() == {t.key for t in tasks}
    assert list(frame["key"]) == [t.key for t in tasks]
    assert list(frame["y"]) == [0.0, 1.0, 4.0, 9.0, 16.0]
    assert all(count_executions(markers, t.key) == 1 for t in tasks)

    again = run_tasks(tasks, square, RunStore(store.folder), progress=False)

    assert all(count_executions(markers, t.key) == 1 for t in tasks)
    pd.testing.assert_frame_equal(again, frame)


def test_result_frame_has_labels_responses_and_run_metadata(store: RunStore, markers: Path) -> None:
    frame = run_tasks(study(markers, 3), square, store, progress=False)

    expected = ["key", "status", "run", "row", "y", "z", "error", "wall_time", "started", "worker"]
    assert list(frame.columns) == expected
    assert list(frame["run"]) == [0, 1, 2]
    assert (frame["status"] == "ok").all()
    assert frame["error"].isna().all()
    assert (frame["wall_time"] >= 0).all()
    assert frame["worker"].str.match(r"^.+:\d+$").all()
    assert pd.to_datetime(frame["started"]).notna().all()


def test_failing_task_is_recorded_with_its_error_and_the_others_finish(
    store: RunStore, markers: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    poison = tmp_path / "poison"
    poison.touch()
    with caplog.at_level(logging.WARNING, logger="tiremodels.doe.runner"):
        frame = run_tasks(study(markers, 4, fail_while=poison), square, store, progress=False)

    failed = frame.set_index("key").loc["run-01"].to_dict()
    assert failed["status"] == "failed"
    assert str(failed["error"]).startswith("ZeroDivisionError: cannot run run-01")
    assert "Traceback" in str(failed["error"])
    assert math.isnan(failed["y"])
    assert store.failed() == {"run-01"}
    assert store.done() == {"run-00", "run-02", "run-03"}
    assert "run-01" in caplog.text


def test_failed_task_is_skipped_on_rerun_unless_retry_failed_which_reruns_only_it(
    store: RunStore, markers: Path, tmp_path: Path
) -> None:
    poison = tmp_path / "poison"
    poison.touch()
    tasks = study(markers, 4, fail_while=poison)
    run_tasks(tasks, square, store, progress=False)
    poison.unlink()

    run_tasks(tasks, square, store, progress=False)
    assert count_executions(markers, "run-01") == 1
    assert store.failed() == {"run-01"}

    frame = run_tasks(tasks, square, store, retry_failed=True, progress=False)
    assert count_executions(markers, "run-01") == 2
    assert all(count_executions(markers, t.key) == 1 for t in tasks if t.key != "run-01")
    assert (frame["status"] == "ok").all()
    assert frame.set_index("key").loc["run-01", "y"] == 1.0
    assert store.failed() == set()


def test_task_function_returning_a_non_mapping_is_recorded_as_failed(
    store: RunStore, markers: Path
) -> None:
    frame = run_tasks(study(markers, 2), not_a_mapping, store, progress=False)

    assert (frame["status"] == "failed").all()
    assert (
        frame["error"]
        .str.startswith("TypeError: task 'run-00': the task function returned list")
        .any()
    )


def test_result_frame_holds_only_the_given_tasks_in_task_order(
    store: RunStore, markers: Path
) -> None:
    tasks = study(markers, 6)
    run_tasks(tasks, square, store, progress=False)

    subset = [tasks[4], tasks[0], tasks[2]]
    frame = run_tasks(subset, square, store, progress=False)

    assert list(frame["key"]) == ["run-04", "run-00", "run-02"]
    assert list(frame["y"]) == [16.0, 0.0, 4.0]
    assert len(store.to_frame()) == 6


# ---------------------------------------------------------------------------------------------
# the store


def test_corrupt_record_is_treated_as_not_done_and_recomputed(
    store: RunStore, markers: Path, caplog: pytest.LogCaptureFixture
) -> None:
    tasks = study(markers, 3)
    run_tasks(tasks, square, store, progress=False)
    record = store.path("run-02")
    record.write_text(record.read_text()[:25])  # a truncated file

    with caplog.at_level(logging.WARNING, logger="tiremodels.doe.runner"):
        assert store.done() == {"run-00", "run-01"}
        frame = run_tasks(tasks, square, store, progress=False)

    assert "unreadable run record" in caplog.text
    assert count_executions(markers, "run-02") == 2
    assert count_executions(markers, "run-00") == 1
    assert (frame["status"] == "ok").all()
    assert store.done() == {t.key for t in tasks}
    json.loads(record.read_text())  # rewritten whole


def test_leftover_temporary_file_is_ignored_and_removed_when_the_store_opens(
    store: RunStore, markers: Path
) -> None:
    run_tasks(study(markers, 2), square, store, progress=False)
    leftover = store.runs / ".run-01.json.0123abcd.tmp"
    leftover.write_text('{"key": "run-01", "stat')

    assert store.done() == {"run-00", "run-01"}
    assert len(store.read_all()) == 2
    RunStore(store.folder)
    assert not leftover.exists()


def test_keys_with_unsafe_characters_round_trip_through_safe_file_names(
    store: RunStore, markers: Path
) -> None:
    keys = ["a/b", "..", ".hidden", "with space", "ümlaut", "x" * 300]
    tasks = [
        Task(k, Payload(key=f"k{i}", x=float(i), markers=str(markers))) for i, k in enumerate(keys)
    ]
    frame = run_tasks(tasks, square, store, progress=False)

    assert list(frame["key"]) == keys
    assert store.done() == set(keys)
    names = [p.name for p in store.runs.iterdir()]
    assert len(names) == len(keys)
    assert all(not n.startswith(".") and "/" not in n and len(n) <= 255 for n in names)


def test_record_written_for_one_key_but_holding_another_is_ignored(
    store: RunStore, markers: Path, caplog: pytest.LogCaptureFixture
) -> None:
    run_tasks(study(markers, 2), square, store, progress=False)
    store.path("run-01").write_text(store.path("run-00").read_text())

    with caplog.at_level(logging.WARNING, logger="tiremodels.doe.runner"):
        assert store.done() == {"run-00"}
    assert "belongs in run-00.json" in caplog.text


def test_run_record_rejects_inconsistent_status_and_error() -> None:
    with pytest.raises(ValueError, match="status 'ok' must have error None"):
        RunRecord("k", "ok", {"y": 1.0}, {}, "boom", 0.1, "2026-01-01T00:00:00+00:00", "h:1")
    with pytest.raises(ValueError, match="needs an error text"):
        RunRecord("k", "failed", {}, {}, None, 0.1, "2026-01-01T00:00:00+00:00", "h:1")
    with pytest.raises(ValueError, match="must be 'ok' or 'failed'"):
        RunRecord("k", "done", {}, {}, None, 0.1, "t", "h:1")  # type: ignore[arg-type]


def test_task_rejects_an_empty_key_reserved_label_names_and_unstorable_labels() -> None:
    with pytest.raises(ValueError, match=r"Task\.key"):
        Task("", None)
    with pytest.raises(ValueError, match="label 'status' uses a reserved column name"):
        Task("k", None, labels={"status": 1})
    with pytest.raises(ValueError, match="cannot be stored as JSON"):
        Task("k", None, labels={"when": object()})


# ---------------------------------------------------------------------------------------------
# argument checks


def test_duplicate_keys_raise_naming_the_key(store: RunStore, markers: Path) -> None:
    tasks = study(markers, 3)
    with pytest.raises(ValueError, match="duplicate task key 'run-01'"):
        run_tasks([*tasks, tasks[1]], square, store, progress=False)
    assert count_executions(markers, "run-00") == 0


@pytest.mark.parametrize("workers", [0, -1])
def test_fewer_than_one_worker_is_rejected(store: RunStore, workers: int) -> None:
    with pytest.raises(ValueError, match=f"workers = {workers} must be an integer >= 1"):
        run_tasks([], square, store, workers=workers)


def test_unknown_executor_and_a_scheduler_without_dask_are_rejected(store: RunStore) -> None:
    with pytest.raises(ValueError, match="executor = 'threads' is not known"):
        run_tasks([], square, store, executor="threads")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="only used with executor='dask'"):
        run_tasks([], square, store, executor="processes", scheduler="tcp://127.0.0.1:1")


def test_dask_executor_without_distributed_names_the_dask_extra(
    store: RunStore, markers: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    with pytest.raises(ImportError, match=r"tiremodels\[dask\]"):
        run_tasks(study(markers, 2), square, store, executor="dask", progress=False)
    assert count_executions(markers, "run-00") == 0


# ---------------------------------------------------------------------------------------------
# executors


def test_processes_executor_with_two_workers_gives_the_same_responses_as_serial(
    tmp_path: Path, markers: Path
) -> None:
    tasks = study(markers, 6)
    serial = run_tasks(tasks, square, RunStore(tmp_path / "serial"), progress=False)
    parallel = run_tasks(
        tasks,
        square,
        RunStore(tmp_path / "parallel"),
        executor="processes",
        workers=2,
        progress=False,
    )

    pd.testing.assert_frame_equal(_responses(parallel), _responses(serial))
    assert all(count_executions(markers, t.key) == 2 for t in tasks)
    assert parallel["worker"].nunique() <= 2
    assert not parallel["worker"].isin(serial["worker"]).any()  # ran in other processes


@pytest.fixture(scope="module")
def dask_scheduler() -> Iterator[str]:
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        # the scheduler's health/metrics HTTP server on a free loopback port, not 8787
        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def test_dask_executor_on_a_local_cluster_gives_the_same_responses_as_serial(
    tmp_path: Path, markers: Path, dask_scheduler: str
) -> None:
    poison = tmp_path / "poison"
    poison.touch()
    tasks = study(markers, 6, fail_while=poison)
    serial = run_tasks(tasks, square, RunStore(tmp_path / "serial"), progress=False)
    store = RunStore(tmp_path / "dask")
    on_dask = run_tasks(
        tasks, square, store, executor="dask", scheduler=dask_scheduler, progress=False
    )

    pd.testing.assert_frame_equal(_responses(on_dask), _responses(serial))
    assert list(on_dask["status"]) == list(serial["status"])
    assert str(on_dask.set_index("key").loc["run-01", "error"]).startswith("ZeroDivisionError")
    assert all(count_executions(markers, t.key) == 2 for t in tasks)

    run_tasks(tasks, square, store, executor="dask", scheduler=dask_scheduler, progress=False)
    assert all(count_executions(markers, t.key) == 2 for t in tasks)


def test_dask_executor_without_a_scheduler_runs_on_a_private_loopback_cluster(
    tmp_path: Path, markers: Path
) -> None:
    pytest.importorskip("distributed")
    tasks = study(markers, 3)
    frame = run_tasks(
        tasks, square, RunStore(tmp_path / "store"), executor="dask", workers=1, progress=False
    )

    assert list(frame["y"]) == [0.0, 1.0, 4.0]
    assert frame["worker"].nunique() == 1


# ---------------------------------------------------------------------------------------------
# a hard kill


def _wait_for_records(
    runs: Path, count: int, proc: subprocess.Popen[bytes], timeout: float
) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len([p for p in runs.glob("*.json") if not p.name.startswith(".")]) >= count:
            return
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the study process ended before the kill: {err.decode()[-2000:]}")
        time.sleep(0.01)
    proc.kill()
    pytest.fail(f"fewer than {count} records after {timeout} s")


def test_killed_study_resumes_without_rerunning_recorded_tasks(
    tmp_path: Path, markers: Path
) -> None:
    n = 12
    folder = tmp_path / "store"
    script = tmp_path / "study.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import sys
            from pathlib import Path
            sys.path.insert(0, {str(REPO_ROOT)!r})
            from tests.doe._runner_tasks import square, study
            from tiremodels.doe.runner import RunStore, run_tasks
            tasks = study(Path({str(markers)!r}), {n}, sleep=0.2)
            run_tasks(tasks, square, RunStore({str(folder)!r}), progress=False)
            """
        )
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        _wait_for_records(folder / "runs", 3, proc, timeout=60.0)
    finally:
        proc.kill()
        proc.communicate()

    runs = folder / "runs"
    recorded = set()
    for path in runs.iterdir():
        if path.name.startswith("."):  # a temporary file of a write cut by the kill
            assert path.name.endswith(".tmp")
            continue
        recorded.add(json.loads(path.read_text())["key"])  # every record is complete JSON
    assert 3 <= len(recorded) < n

    tasks = study(markers, n, sleep=0.0)
    store = RunStore(folder)
    assert not [p for p in runs.iterdir() if p.name.startswith(".")]
    frame = run_tasks(tasks, square, store, progress=False)

    assert (frame["status"] == "ok").all()
    assert store.done() == {t.key for t in tasks}
    counts = {t.key: count_executions(markers, t.key) for t in tasks}
    assert all(counts[key] == 1 for key in recorded)
    assert all(1 <= count <= 2 for count in counts.values())
    assert sum(count - 1 for count in counts.values()) <= 1  # only the task in flight ran twice
