"""Speed of the rigid ring: one 1 s cleat run at 60 km/h, 1 kHz output.

Compares, in one process, ``RigidRingTire.run`` (CVODES; fixed-step RK4 accumulated by CasADi's
``mapaccum``) with the same equations integrated by
``scipy.integrate.solve_ivp`` with a NumPy right-hand side (the equations are written once, for
both backends: ``tiremodels.rigidring.equations``). Both start from the same prepared inputs
(steady rolling state, effective road), and the baseline's preparation is timed with it.

Targets (issue #3): at least 20x faster than the baseline, at least 100x faster than real time.

    python benchmarks/rigid_ring.py [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from tiremodels.rigidring import RigidRingTire
from tiremodels.rigidring.backend import NUMPY
from tiremodels.rigidring.equations import OUTPUT_NAMES, ring_derivatives
from tiremodels.rigs import RoadRun
from tiremodels.road import TrapezoidCleat

SPEED = 60 / 3.6  # m/s
RIG = RoadRun(
    road=TrapezoidCleat(height=0.01, top_length=0.05, ramp_length=0.01, start=3.0),
    speed=SPEED,
    load=4000.0,
    duration=1.0,
    sample_rate=1000.0,
)


def scipy_baseline(model: RigidRingTire) -> np.ndarray:
    """The run integrated by solve_ivp (RK45, rtol 1e-7) with the NumPy equations; returns Fz."""
    prepared = model.prepare_road_run(RIG)
    grid, channels = prepared.road_grid, prepared.road_channels

    def road(x: float) -> tuple[float, float, float]:
        return (
            float(np.interp(x, grid, channels[0])),
            float(np.interp(x, grid, channels[1])),
            float(np.interp(x, grid, channels[2])),
        )

    def rhs(_: float, state: np.ndarray) -> list[float]:
        derivatives, _outputs = ring_derivatives(state, prepared.inputs, road, NUMPY)
        return [float(value) for value in derivatives]

    times = prepared.times
    solution = solve_ivp(
        rhs,
        (times[0], times[-1]),
        prepared.initial_state,
        t_eval=times,
        method="RK45",
        rtol=1e-7,
        atol=1e-9,
        max_step=float(times[1] - times[0]),
    )
    if not solution.success:
        raise RuntimeError(solution.message)
    fz = []
    for state in solution.y.T:
        _, outputs = ring_derivatives(state, prepared.inputs, road, NUMPY)
        fz.append(float(outputs["Fz"]))
    assert "Fz" in OUTPUT_NAMES
    return np.asarray(fz)


def timed(function: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Median wall time of ``repeats`` calls after one warm-up call, and the last result."""
    result = function()  # warm-up: builds (and compiles) the CasADi functions
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        samples.append(time.perf_counter() - started)
    return statistics.median(samples), result


def main() -> None:
    """Time every path and print the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats per path")
    args = parser.parse_args()

    cvodes = RigidRingTire.example()
    rk4 = cvodes.with_solver(integrator="rk4")

    baseline_time, baseline_fz = timed(lambda: scipy_baseline(cvodes), max(1, args.repeats // 2))
    rows = []
    for name, model in (("CVODES", cvodes), ("RK4", rk4)):
        seconds, result = timed(lambda m=model: m.run(RIG), args.repeats)  # type: ignore[misc]
        fz = result.timeseries["Fz"].to_numpy()  # type: ignore[attr-defined]
        difference = float(np.max(np.abs(fz - np.asarray(baseline_fz))))
        rows.append((name, seconds, difference))

    duration = RIG.run_duration
    print(f"1 s cleat run at 60 km/h, {RIG.sample_rate:g} Hz output ({RIG.road.describe()})")
    print(f"  scipy solve_ivp RK45 + NumPy RHS : {baseline_time * 1e3:9.1f} ms")
    for name, seconds, difference in rows:
        print(
            f"  {name:<32} : {seconds * 1e3:9.1f} ms   {baseline_time / seconds:7.1f}x baseline"
            f"   {duration / seconds:8.1f}x real time   max |dFz| vs baseline {difference:.2f} N"
        )
    best_name, best_seconds, _ = min(rows, key=lambda row: row[1])
    speedup, realtime = baseline_time / best_seconds, duration / best_seconds
    print(
        f"targets (>= 20x baseline, >= 100x real time): {best_name} gives {speedup:.0f}x and "
        f"{realtime:.0f}x -> {'met' if speedup >= 20 and realtime >= 100 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
