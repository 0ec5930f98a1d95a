"""Speed of the DOE runner: the full rigid-ring dynamics study (3 speeds x 18 x 8 = 432 runs).

Runs the bundled ``rigid_ring_dynamics_l18`` study twice in one script, each into a fresh store:
serially, then on 2 local worker processes, and prints both wall times and their ratio.
Target (issue #4): under 60 s on 2 workers.

    python benchmarks/doe.py [--workers N]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from tiremodels.study import run_study

STUDY = "rigid_ring_dynamics_l18"


def timed_run(executor: str, workers: int, folder: Path) -> tuple[float, float, int]:
    """Wall times [s] of the runs and of the whole study (with analysis, report); run count."""
    started = time.perf_counter()
    result = run_study(STUDY, folder, executor=executor, workers=workers, progress=False)  # type: ignore[arg-type]
    return result.wall_time, time.perf_counter() - started, len(result.runs)


def main() -> None:
    """Time the study serially and on local processes."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        serial_runs, serial, runs = timed_run("serial", 1, Path(scratch) / "serial")
        parallel_runs, parallel, _ = timed_run("processes", args.workers, Path(scratch) / "pool")
    print(f"{STUDY}: {runs} runs; wall time of the runs / of the whole study with its report")
    print(f"  serial            : {serial_runs:6.1f} s / {serial:6.1f} s")
    print(
        f"  {args.workers} local processes : {parallel_runs:6.1f} s / {parallel:6.1f} s   "
        f"(runs {serial_runs / parallel_runs:.2f}x faster)"
    )
    print(f"target (whole study < 60 s on 2 workers): {'met' if parallel < 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
