"""Speed of the FE tire: assembly throughput, hyper-reduction subsets and a rolling road run.

Measured in one process on one mesh of the 205/55R16 (``--mesh``, default ``fine``):

1. the size of the model: structural dofs, elements per group, stored entries of the tangent,
   cavity dofs;
2. the baseline: one sparse LU factorisation (``scipy.sparse.linalg.splu``, its default COLAMD
   ordering) of the inflated tangent on the free dofs (the bead dofs held by the rim removed);
3. ``Assembler.assemble`` at the inflated state, residual + tangent and residual only: over every
   element, over a seeded random 10 % of every group with weights (the hyper-reduction path), and
   over an empty selection (no element at all: the fixed cost of one call);
4. ``FETire.run`` of a ``--rolling-duration`` road run at 80 km/h, 4000 N over a coarse texture
   road with 2000 Hz output, on a freshly built tire: the wall time, split where
   ``TireSystem.free_rolling`` returns into the set-up (build, inflation, pressing to the load,
   free-rolling spin) and the time stepping (the ``lead_in`` of the options, then the recorded
   duration; one generalized-alpha step per output sample).

How to read the ratios (the machines are shared and noisy, so only ratios against the baseline
measured in the same process mean anything; the timings of 2 and 3 are the best of ``--repeat``):

* ``= X LU``: a wall time divided by the baseline LU. A Newton iteration of the time stepping
  costs at least one assembly and one LU of a matrix of about that size (larger: the step matrix
  also holds the cavity); what an iteration costs beyond ``assembly + 1 LU`` is overhead (sparse
  matrix algebra, contact, line-search evaluations).
* ``subset/full time``: the 10 % subset over the full assembly; 0.10 is perfect scaling. Then
  ``subset/full el/s`` (elements per second of the subset over those of the full mesh) is 1.0;
  a small ratio means a fixed cost per call or per group dominates, and a hyper-reduced model
  cannot be much faster than the full one until it is removed.
* ``per simulated second`` extrapolates the time-stepping wall time linearly to 1 s of rolling.

``--profile`` runs the road run once more on a fresh tire with cProfile switched on for the time
stepping only (the set-up is timed above; leaving it out makes the counts per time step exact),
prints the top 25 entries by cumulative time, the Newton counts (iterations, line-search
backtracks, halved steps) and the shares of the time stepping spent in assembly, contact,
sparse matrix construction and LU. The profiler slows Python-heavy code more than the compiled
LU, so read the shares as upper bounds for the Python parts.

    python benchmarks/fe.py [--mesh coarse|medium|fine] [--repeat N] [--rolling-duration S]
                            [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg

from tiremodels.data import tire_file
from tiremodels.fe import solvers
from tiremodels.fe.assembly import Assembler
from tiremodels.fetire import FETire
from tiremodels.fetire import system as tire_system
from tiremodels.fetire.system import TireSystem
from tiremodels.rigs import RoadRun, RoadRunResult
from tiremodels.road import parse_road_spec

TIRE = "205/55R16"
SPEED = 22.22  # m/s, 80 km/h
LOAD = 4000.0  # N
SAMPLE_RATE = 2000.0  # Hz
ROAD = "texture:length=40,seed=3"
SUBSET_SHARE = 0.1  # share of every group's elements in the hyper-reduction subset
SEED = 3
PROFILE_TOP = 25

#: What the time stepping is split into: label, module or class, attribute (disjoint calls).
TIME_SHARES: tuple[tuple[str, object, str], ...] = (
    ("structural assembly (Assembler.assemble)", Assembler, "assemble"),
    ("contact (TireSystem.contact_forces)", TireSystem, "contact_forces"),
    ("block matrices (fetire.system._blocks, bmat)", tire_system, "_blocks"),
    ("sums of sparse matrices (fe.solvers._combine)", solvers, "_combine"),
    ("restriction to the free dofs (fe.solvers._restrict)", solvers, "_restrict"),
    ("LU factorisation (splu)", scipy.sparse.linalg, "splu"),
)

StatsKey = tuple[str, int, str]


def best_time(function: Callable[[], object], repeat: int) -> float:
    """Best wall time [s] of ``repeat`` calls after one warm-up call."""
    function()
    samples = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        samples.append(time.perf_counter() - started)
    return min(samples)


def road_run(duration: float) -> RoadRun:
    """The rig of the rolling benchmark."""
    return RoadRun(
        road=parse_road_spec(ROAD),
        speed=SPEED,
        load=LOAD,
        duration=duration,
        sample_rate=SAMPLE_RATE,
    )


def random_subset(
    system: TireSystem, share: float, seed: int
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A seeded random ``share`` of every group's elements (at least one) and positive weights.

    The weights scale the sample up to its group (``n / k`` times a factor in [0.5, 1.5]), as
    the weights of an empirical cubature would.
    """
    rng = np.random.default_rng(seed)
    elements, weights = {}, {}
    for name in system.assembler.groups:
        count = system.assembler.n_elements(name)
        size = max(1, round(share * count))
        elements[name] = np.sort(rng.choice(count, size=size, replace=False))
        weights[name] = rng.uniform(0.5, 1.5, size) * count / size
    return elements, weights


def print_size(tire: FETire) -> None:
    """Dofs, elements per group, tangent entries and cavity dofs."""
    system = tire.system
    assembler = system.assembler
    coupled = system.cavity()  # (cavity, coupling S, ...)
    cavity, coupling = coupled[0], coupled[1]
    free = system.n_structure - system.fixed.size
    print(tire.describe())
    print(
        f"  structure: {system.n_structure} dofs ({free} free, {system.fixed.size} fixed at the "
        f"rim), {system.mesh.n_nodes} nodes; tangent nnz {assembler.nnz} "
        f"({assembler.nnz / system.n_structure:.1f} per row)"
    )
    total = sum(assembler.n_elements(name) for name in assembler.groups)
    print(f"  elements: {total} in {len(assembler.groups)} groups:")
    for name, group in assembler.groups.items():
        print(f"    {name:<20} {assembler.n_elements(name):6d}  {group.kind}")
    print(
        f"  cavity: {cavity.n_dofs} pressure dofs, coupling nnz {coupling.nnz}; contact window: "
        f"{system.contact_nodes.size} nodes"
    )


def lu_baseline(system: TireSystem, repeat: int) -> float:
    """Best time [s] of one ``splu`` of the inflated tangent on the free dofs."""
    tangent = system.assembler.assemble(system.inflated()).tangent
    assert tangent is not None
    free = np.setdiff1d(np.arange(system.n_structure), system.fixed)
    restricted = sp.csc_matrix(tangent[free][:, free])
    seconds = best_time(lambda: scipy.sparse.linalg.splu(restricted), repeat)
    print(
        f"baseline: splu of the inflated tangent on the free dofs ({restricted.shape[0]} rows, "
        f"nnz {restricted.nnz}), best of {repeat}: {seconds * 1e3:.3f} ms = 1 LU"
    )
    return seconds


def print_assembly(system: TireSystem, repeat: int, lu: float) -> None:
    """Throughput of the full, the subset and the empty assembly, with and without tangent."""
    assembler = system.assembler
    u = system.inflated()
    elements, weights = random_subset(system, SUBSET_SHARE, SEED)
    empty = {name: np.zeros(0, dtype=np.int64) for name in assembler.groups}
    n_full = sum(assembler.n_elements(name) for name in assembler.groups)
    n_subset = sum(selected.size for selected in elements.values())
    print(
        f"assembly at the inflated state, best of {repeat} (10 % subset: {n_subset} of {n_full} "
        f"elements, seed {SEED}, weighted):"
    )
    print(
        f"  {'':<26} {'time':>11} {'elements/s':>11} {'= X LU':>8} {'subset/full time':>17}"
        f" {'subset/full el/s':>17}"
    )
    for tangent in (True, False):
        label = "residual + tangent" if tangent else "residual only"
        full = best_time(lambda t=tangent: assembler.assemble(u, tangent=t), repeat)  # type: ignore[misc]
        subset = best_time(
            lambda t=tangent: assembler.assemble(u, elements, weights, tangent=t),  # type: ignore[misc]
            repeat,
        )
        fixed = best_time(lambda t=tangent: assembler.assemble(u, empty, tangent=t), repeat)  # type: ignore[misc]
        full_rate, subset_rate = n_full / full, n_subset / subset
        print(f"  {label + ', all':<26} {full * 1e3:8.3f} ms {full_rate:11.3g} {full / lu:8.2f}")
        print(
            f"  {label + ', 10 %':<26} {subset * 1e3:8.3f} ms {subset_rate:11.3g} "
            f"{subset / lu:8.2f} {subset / full:17.3f} {subset_rate / full_rate:17.3f}"
        )
        print(
            f"  {label + ', empty':<26} {fixed * 1e3:8.3f} ms {'':>11} {fixed / lu:8.2f} "
            f"{fixed / full:17.3f}"
        )


class _SetupHook:
    """Wraps ``free_rolling`` of one system: the moment it returns ends the set-up of a road run.

    ``TireSystem.road_run`` first finds the free-rolling state, then steps in time. ``then`` is
    called at that moment (the profiler is switched on there).
    """

    def __init__(self, system: TireSystem, then: Callable[[], object] | None = None) -> None:
        self.finished: float | None = None
        original = system.free_rolling

        def free_rolling(*args: Any, **kwargs: Any) -> Any:
            state = original(*args, **kwargs)
            self.finished = time.perf_counter()
            if then is not None:
                then()
            return state

        system.free_rolling = free_rolling  # type: ignore[method-assign]


def print_rolling(mesh: str, duration: float, lu: float) -> float:
    """Wall time of one road run on a fresh tire, split into set-up and time stepping.

    Returns the wall time of the time stepping [s].
    """
    tire = FETire.from_tir(tire_file(TIRE), mesh=mesh)
    rig = road_run(duration)
    started = time.perf_counter()
    hook = _SetupHook(tire.system)
    result = tire.run(rig)
    wall = time.perf_counter() - started
    assert hook.finished is not None
    setup = hook.finished - started
    stepping = wall - setup
    lead_in, substeps = tire.options.lead_in, tire.options.substeps
    simulated = lead_in + duration
    steps = round(simulated * SAMPLE_RATE * substeps)
    recorded_steps = round(duration * SAMPLE_RATE * substeps)
    assert isinstance(result, RoadRunResult)
    iterations = result.info["newton_iterations"]
    assert isinstance(iterations, int)
    fz = result.timeseries["Fz"].to_numpy()
    print(
        f"road run: {duration:g} s at {SPEED * 3.6:.0f} km/h, {LOAD:g} N, {SAMPLE_RATE:g} Hz "
        f"({rig.road.describe()}); Fz {fz.min():.0f} .. {fz.max():.0f} N"
    )
    print(f"  wall time            {wall:9.2f} s = {wall / lu:8.0f} LU")
    print(
        f"  set-up               {setup:9.2f} s = {setup / lu:8.0f} LU  (build, inflation, "
        "press to the load, free-rolling spin)"
    )
    print(
        f"  time stepping        {stepping:9.2f} s = {stepping / lu:8.0f} LU  ({steps} steps = "
        f"{lead_in:g} s lead-in + {duration:g} s; {stepping / steps * 1e3:.1f} ms "
        f"= {stepping / steps / lu:.0f} LU per step)"
    )
    print(
        f"  Newton iterations    {iterations:9d}  in the {recorded_steps} recorded steps "
        f"({iterations / recorded_steps:.2f} per step; result.info, the lead-in steps not counted)"
    )
    per_second = stepping / simulated
    print(
        f"  per simulated second {per_second:9.1f} s = {per_second / lu:8.0f} LU  (time "
        f"stepping extrapolated: {per_second:.0f}x slower than real time)"
    )
    return stepping


def _key(owner: object, name: str) -> StatsKey | None:
    """The pstats key of a Python function, None when it does not exist (any more)."""
    function = getattr(owner, name, None)
    code = getattr(function, "__code__", None)
    if code is None:
        return None
    return (code.co_filename, code.co_firstlineno, code.co_name)


def _entry(stats: pstats.Stats, owner: object, name: str) -> tuple[Any, ...] | None:
    key = _key(owner, name)
    table: dict[StatsKey, tuple[Any, ...]] = stats.stats  # type: ignore[attr-defined]
    return None if key is None else table.get(key)


def _calls_from(stats: pstats.Stats, owner: object, name: str, caller: object, by: str) -> int:
    """Calls of ``owner.name`` made by ``caller.by`` (0 if either is missing)."""
    entry, caller_key = _entry(stats, owner, name), _key(caller, by)
    if entry is None or caller_key is None or caller_key not in entry[4]:
        return 0
    return int(entry[4][caller_key][1])


def print_newton_counts(stats: pstats.Stats, lu: float, stepping: float) -> None:
    """Steps, Newton iterations, line-search backtracks and LU cost of the time stepping.

    ``stepping`` is the wall time [s] of the same time stepping without the profiler (the run
    is deterministic, so its counts are those of the profiled run).
    """
    interval = _entry(stats, solvers, "_alpha_interval")
    evaluations = _entry(stats, getattr(solvers, "_AlphaStep", None), "__call__")
    factorisations = _entry(stats, scipy.sparse.linalg, "splu")
    if interval is None or evaluations is None or factorisations is None:
        print("  (Newton counts: a solver function was renamed; update benchmarks/fe.py)")
        return
    steps, solves = int(interval[0]), int(interval[1])
    iterations = _calls_from(stats, solvers, "_solve", solvers, "newton")
    backtracks = int(evaluations[1]) - solves - iterations
    print(
        f"  time steps {steps}; Newton solves {solves} ({(solves - steps) // 2} failed and were "
        "retried as two half steps)"
    )
    print(
        f"  Newton iterations {iterations} ({iterations / steps:.2f} per step); residual + "
        f"tangent evaluations {int(evaluations[1])} = {solves} starts + {iterations} iterations"
        f" + {backtracks} line-search backtracks"
    )
    mean_lu = factorisations[3] / max(factorisations[1], 1)
    print(
        f"  LU factorisations {int(factorisations[1])}, mean {mean_lu * 1e3:.3f} ms = "
        f"{mean_lu / lu:.2f} baseline LU (the step matrix couples the cavity)"
    )
    per_iteration = stepping / max(iterations, 1)
    per_evaluation = stepping / max(int(evaluations[1]), 1)
    print(
        f"  without the profiler: {per_iteration * 1e3:.2f} ms = {per_iteration / lu:.1f} LU per "
        f"Newton iteration, {per_evaluation * 1e3:.2f} ms = {per_evaluation / lu:.1f} LU per "
        "evaluation"
    )


def print_time_shares(stats: pstats.Stats) -> None:
    """Cumulative time of the main parts of a time step, as shares of the time stepping."""
    total = _entry(stats, solvers, "integrate")
    if total is None:
        print("  (time shares: fe.solvers.integrate not found)")
        return
    print(f"  where the time stepping goes ({total[3]:.2f} s in fe.solvers.integrate):")
    accounted = 0.0
    for label, owner, name in TIME_SHARES:
        entry = _entry(stats, owner, name)
        if entry is None:
            print(f"    {label:<54} not found")
            continue
        accounted += entry[3]
        print(f"    {label:<54} {entry[3]:8.2f} s {entry[3] / total[3]:6.1%}  {entry[1]} calls")
    rest = total[3] - accounted
    label = "the rest (Python bookkeeping, vectors, recording)"
    print(f"    {label:<54} {rest:8.2f} s {rest / total[3]:6.1%}")


def print_profile(mesh: str, duration: float, lu: float, stepping: float) -> None:
    """The road run once more on a fresh tire, its time stepping under cProfile.

    ``stepping`` is the wall time [s] of the time stepping of the unprofiled run.
    """
    tire = FETire.from_tir(tire_file(TIRE), mesh=mesh)
    rig = road_run(duration)
    profiler = cProfile.Profile()
    _SetupHook(tire.system, then=profiler.enable)
    try:
        tire.run(rig)
    finally:
        profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    print(f"profile of the time stepping of the road run (cProfile, top {PROFILE_TOP}):")
    print_newton_counts(stats, lu, stepping)
    print_time_shares(stats)
    stats.strip_dirs().sort_stats("cumulative").print_stats(PROFILE_TOP)
    print(text.getvalue().rstrip())


def main() -> None:
    """Print the size, the baseline, the assembly throughput and the road run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", choices=("coarse", "medium", "fine"), default="fine")
    parser.add_argument("--repeat", type=int, default=20, help="timed repeats, the best is kept")
    parser.add_argument(
        "--rolling-duration", type=float, default=0.1, help="recorded length of the road run [s]"
    )
    parser.add_argument("--profile", action="store_true", help="profile the road run")
    args = parser.parse_args()
    repeat = max(1, args.repeat)

    tire = FETire.from_tir(tire_file(TIRE), mesh=args.mesh)
    print_size(tire)
    lu = lu_baseline(tire.system, repeat)
    print_assembly(tire.system, repeat, lu)
    stepping = print_rolling(args.mesh, args.rolling_duration, lu)
    if args.profile:
        print_profile(args.mesh, args.rolling_duration, lu, stepping)


if __name__ == "__main__":
    main()
