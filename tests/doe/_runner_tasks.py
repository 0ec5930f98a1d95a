"""Module-level, picklable task functions for the runner tests.

Each execution leaves a marker file ``<markers>/<key>.<uuid>`` *before* it computes, so executions
can be counted across processes (serial, worker processes, Dask workers, a killed subprocess).
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from tiremodels.doe.runner import Task


@dataclass(frozen=True)
class Payload:
    """Inputs of the test task functions: a value, where to leave markers, and how to behave."""

    key: str
    x: float
    markers: str
    sleep: float = 0.0
    fail_while: str | None = None  # the task raises while this file exists


def _mark(payload: Payload) -> None:
    Path(payload.markers, f"{payload.key}.{uuid.uuid4().hex}").touch()


def count_executions(markers: Path, key: str) -> int:
    """How many times the task ``key`` was executed."""
    return len(list(markers.glob(f"{key}.*")))


def square(payload: Payload) -> Mapping[str, float]:
    """``{"y": x**2, "z": x + 1}``; raises ``ZeroDivisionError`` while ``fail_while`` exists."""
    _mark(payload)
    if payload.sleep:
        time.sleep(payload.sleep)
    if payload.fail_while is not None and Path(payload.fail_while).exists():
        raise ZeroDivisionError(f"cannot run {payload.key}")
    return {"y": payload.x**2, "z": payload.x + 1.0}


def not_a_mapping(payload: Payload) -> Mapping[str, float]:
    """A broken task function: returns a list."""
    _mark(payload)
    return [payload.x]  # type: ignore[return-value]


def study(
    markers: Path, n: int, *, sleep: float = 0.0, fail_while: Path | None = None
) -> list[Task]:
    """``n`` tasks ``run-00 ...`` with ``x = 0, 1, ...``; ``run-01`` fails while ``fail_while``
    exists."""
    tasks = []
    for index in range(n):
        key = f"run-{index:02d}"
        poison = str(fail_while) if fail_while is not None and index == 1 else None
        payload = Payload(
            key=key, x=float(index), markers=str(markers), sleep=sleep, fail_while=poison
        )
        tasks.append(Task(key=key, payload=payload, labels={"run": index, "row": index % 3}))
    return tasks
