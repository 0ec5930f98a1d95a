"""Speed and accuracy of the MEM reduced FE tire against the full model, in one process.

For one mesh of the 205/55R16 (``--mesh``, default ``medium``, the paper-study mesh; ``xfine``
and ``xxfine`` are benchmark-only densities, :data:`XFINE` with about 2.4 times the fine mesh's
dofs and :data:`XXFINE` with the window's 2 mm all round, to see how the speed-up grows with
the model's size):

1. **offline**: a reduction trained for the run below (``--count`` static contact
   configurations over the recorded distance, their modes, the static training states, the
   basis and the element sampling), each stage timed; reused from ``--folder`` when it is there
   (then the offline times are those stored with it);
2. **sizes**: structural + cavity dofs and evaluated elements, full vs reduced, and the ratios;
3. **online**: the same rolling road run (``--road`` at 80 km/h, 4000 N, axle locked,
   2000 Hz, ``--duration`` s after the 0.05 s lead-in) on the full model and on the reduced
   one, after each found its free-rolling state and the shipped reduced one built its compiled
   kernels (timed separately as set-up); the wall-time
   ratio of the runs is the speed-up, measured in the same process one after the other. The
   reduced model runs twice: as shipped (compiled kernels for the residual, the structural
   tangent kept between Newton iterations, and with Numba installed each step's Newton loop
   compiled, :mod:`tiremodels.mor.compiled_step`, loaded in the set-up) and with the full
   model's NumPy kernels and full Newton (``kernels="numpy", reuse_tangent=False``), which
   separates what the reduction gains from what the solver gains. Each run also prints its
   Newton iterations per step, a count that the machine's load does not change;
4. **accuracy**: vertical hub-force PSD per third-octave band 20-400 Hz (largest band error
   in dB), time-history correlation of Fz and Fx, static load-deflection at 4000 N and the
   hub-fixed modal frequencies (unloaded, below 300 Hz), reduced against full;
5. **break-even**: the number of runs after which offline + reduced runs cost less than full
   runs, ``offline / (t_full - t_reduced)``;
6. **ceiling**: the reduced residual evaluations of each reduced run are counted (with the
   shipped run's time per evaluation, and what 100x would allow per evaluation), and the
   compiled kernel of the sampled elements is timed alone (one Python call per evaluation and
   no other work), with the two basis products every evaluation needs (``V_s q`` at the used
   dofs and ``V_s^T f``), and with those products in single precision. The fewer evaluations
   times that time is what a reduced step with no other cost (contact, solve, time stepping)
   would spend; ``t_full`` over it is the largest speed-up with this kernel (its backend is
   printed: C, or CasADi's virtual machine without a compiler), this integrator and this
   Newton tolerance (generous: the run with fewest evaluations computes element tangents as
   well, which the kernel timed here does not). It bounds a leaner step, not a faster kernel.

The machines are shared and noisy: only the ratios mean anything.

    python benchmarks/mem.py [--mesh coarse|medium|fine|xfine|xxfine] [--duration S] [--count N]
                             [--modes N] [--road SPEC]
                             [--basis-tolerance T] [--sampling-tolerance T] [--folder DIR]
                             [--json FILE] [--figure PNG]
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from tiremodels.data import tire_file
from tiremodels.fetire import FETire
from tiremodels.fetire.mesh import MESH_DENSITIES, MeshDensity
from tiremodels.mor import ReducedFETire, ReductionSettings, SnapshotPlan, train_reduction
from tiremodels.mor.compiled_step import warm_up
from tiremodels.mor.reduced import ProjectedForces, Reduction
from tiremodels.rigs import Modal, ModalResult, RoadRun, RoadRunResult, StaticLoad, StaticLoadResult
from tiremodels.road import parse_road_spec
from tiremodels.signals import band_levels, correlation, power_spectral_density

SPEED = 22.22  # m/s, 80 km/h
LOAD = 4000.0  # N
SAMPLE_RATE = 2000.0  # Hz
START = 2.0  # m
#: Half the fine mesh's spacing and angle step, one more element layer through the tread and
#: one more through the cavity: 9018 dofs (6012 structural) against the fine mesh's 3750 (2500).
XFINE = MeshDensity(0.002, math.radians(1.0), math.radians(30.0), 3, 5)
#: The window's 2 mm all round: 0.4 degree steps outside the window (2.2 mm at the tread
#: surface) and five layers through the 9 mm tread (1.8 mm), five cavity layers as :data:`XFINE`:
#: about 20,000 dofs, where the reductions keep about 225 (the paper's model reduces
#: 175,000 dofs by 125).
XXFINE = MeshDensity(0.002, math.radians(0.4), math.radians(30.0), 5, 5)
BENCHMARK_MESHES = {"xfine": XFINE, "xxfine": XXFINE}


def _reduction(args: argparse.Namespace, full: FETire) -> Reduction:
    folder = Path(args.folder) if args.folder else Path(tempfile.mkdtemp(prefix="mem-bench-"))
    saved = folder / "reduction.npz"
    if saved.is_file():
        print(f"reusing the reduction in {saved}")
        return Reduction.load(saved)[0]
    distance = SPEED * args.duration
    plan = SnapshotPlan(
        road=args.road, speed=SPEED, load=LOAD, start=START, distance=distance,
        count=args.count, modes=args.modes, cavity_modes=8, sample_rate=SAMPLE_RATE,
    )  # fmt: skip
    settings = ReductionSettings(
        basis_tolerance=args.basis_tolerance, sampling_tolerance=args.sampling_tolerance
    )
    return train_reduction(full, plan, folder, settings, progress=True)


class _CountedForces:
    """The reduced structural force with its evaluations counted (each a residual of the
    sampled elements, with or without their tangent)."""

    def __init__(self, forces: ProjectedForces) -> None:
        self.forces = forces
        self.evaluations = 0

    def __call__(self, q: np.ndarray, **options: Any) -> tuple[np.ndarray, np.ndarray]:
        self.evaluations += 1
        return self.forces(q, **options)

    def __getattr__(self, name: str) -> Any:
        if name == "forces":  # not set yet (copy, pickle): no recursion
            raise AttributeError(name)
        return getattr(self.forces, name)


def _per_call(function: Callable[[], object], calls: int = 400, repeats: int = 7) -> float:
    """Smallest mean wall time of ``calls`` calls over ``repeats`` repeats [s]."""
    best = math.inf
    for _ in range(repeats):
        clock = time.perf_counter()
        for _ in range(calls):
            function()
        best = min(best, (time.perf_counter() - clock) / calls)
    return best


def _kernel_times(forces: ProjectedForces, q: np.ndarray) -> tuple[float, float, float, str]:
    """Per-evaluation time of the sampled elements' compiled C function alone, with the two
    basis products around it, and with those products in single precision [s]; the kernel's
    backend."""
    forces(q, tangent=False)  # the compiled part (built in the set-up already)
    fast = forces._fast
    assert fast is not None
    kernels = fast.kernels
    np.copyto(kernels._u, (fast.reference + fast.basis @ q)[fast.unique_of_row])
    alone = _per_call(kernels._evaluate)

    def products(basis: np.ndarray, reference: np.ndarray, coordinates: np.ndarray) -> None:
        np.copyto(kernels._u, (reference + basis @ coordinates)[fast.unique_of_row])
        kernels._evaluate()
        gathered = np.bincount(fast.unique_of_row, kernels._residual, reference.size)
        basis.T @ gathered.astype(basis.dtype, copy=False)

    single = (fast.basis.astype(np.float32), fast.reference.astype(np.float32))
    q_single = q.astype(np.float32)
    return (
        alone,
        _per_call(lambda: products(fast.basis, fast.reference, q)),
        _per_call(lambda: products(*single, q_single)),
        kernels.backend,
    )


def _band_table(signal: np.ndarray) -> pd.DataFrame:
    """Third-octave band levels 20-400 Hz of one force history (one segment, its length)."""
    psd = power_spectral_density(signal, SAMPLE_RATE, segment_length=signal.size)
    return band_levels(psd, 20.0, 400.0)


def _band_errors(full: pd.DataFrame, reduced: pd.DataFrame) -> tuple[float, float]:
    """Largest |dB| difference of two :func:`_band_table` s, and its band centre [Hz]."""
    difference = np.abs(reduced["level_dB"].to_numpy() - full["level_dB"].to_numpy())
    worst = int(np.argmax(difference))
    return float(difference[worst]), float(full["nominal_Hz"].iloc[worst])


def _figure(
    title: str,
    series: dict[str, pd.DataFrame],
    levels: dict[str, pd.DataFrame],
    runs: dict[str, float],
    floors: dict[str, float],
    path: Path,
) -> None:
    """Full against reduced on the run, and where the reduced run's time goes, as one PNG."""
    full, reduced = series["full"], series["reduced"]
    figure = Figure(figsize=(9.0, 10.0), layout="constrained")
    history, bands, errors, times = figure.subplots(4, 1, height_ratios=(1.0, 1.0, 0.7, 0.9))
    history.plot(full["t"], full["Fz"], label="full", color="C0")
    history.plot(reduced["t"], reduced["Fz"], label="reduced", color="C1", ls="--")
    history.set_xlabel("time [s]")
    history.set_ylabel("axle Fz [N]")
    history.legend(loc="upper right")
    centres = levels["full"]["nominal_Hz"].to_numpy()
    positions = np.arange(centres.size)
    for name, marker in (("full", "o"), ("reduced", "x")):
        bands.plot(positions, levels[name]["level_dB"], marker=marker, label=name)
    bands.set_ylabel("Fz band level [dB re 1 N]")
    bands.legend(loc="upper right")
    difference = levels["reduced"]["level_dB"].to_numpy() - levels["full"]["level_dB"].to_numpy()
    errors.bar(positions, difference, color="C1")
    for bound in (-1.0, 1.0):
        errors.axhline(bound, color="C3", ls=":", lw=1.0)
    errors.set_ylabel("reduced - full [dB]")
    limit = max(1.5, 1.2 * float(np.max(np.abs(difference))))
    errors.set_ylim(-limit, limit)
    for ax in (bands, errors):
        ax.set_xticks(positions, [f"{c:g}" for c in centres], fontsize=7)
        ax.set_xlabel("third-octave band [Hz]")
    labels = ["full", "reduced\n(shipped)", "kernel +\nproducts only", "kernel only"]
    values = [runs["full"], runs["reduced"], floors["products"], floors["kernel"]]
    times.barh(labels, values, color=["C0", "C1", "0.6", "0.75"])
    times.axvline(runs["full"] / 100.0, color="C3", ls=":", lw=1.2, label="full / 100: the target")
    for row, value in enumerate(values):
        times.text(value * 1.1, row, f"{value:.2f} s ({runs['full'] / value:.0f}x)", va="center",
                   fontsize=8)  # fmt: skip
    times.set_xscale("log")
    times.set_xlim(min(values) / 3.0, runs["full"] * 4.0)
    times.invert_yaxis()
    times.set_xlabel("wall time of the run [s] (log); bars 3 and 4: the ceiling, no contact, "
                     "solve or Python")  # fmt: skip
    times.legend(loc="lower right")
    for ax in (history, bands, errors, times):
        ax.grid(True, alpha=0.3)
    figure.suptitle(f"{title}\ndotted: the 1 dB and 100x targets", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", default="medium", choices=(*MESH_DENSITIES, *BENCHMARK_MESHES))
    parser.add_argument("--duration", type=float, default=0.25)
    parser.add_argument("--count", type=int, default=24)
    parser.add_argument("--modes", type=int, default=20)
    parser.add_argument("--road", default="texture:length=40,seed=3")
    parser.add_argument("--basis-tolerance", type=float, default=1e-4)
    parser.add_argument("--sampling-tolerance", type=float, default=2e-3)
    parser.add_argument("--folder", default=None, help="reduction folder (reused if trained)")
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    parser.add_argument("--figure", default=None, help="also draw the comparison to this PNG")
    args = parser.parse_args()

    density = BENCHMARK_MESHES.get(args.mesh, args.mesh)
    full = FETire.from_tir(tire_file("205/55R16"), mesh=density)
    clock = time.perf_counter()
    reduction = _reduction(args, full)
    offline_here = time.perf_counter() - clock
    reduced = ReducedFETire(full, reduction)
    info = reduction.info
    offline = dict(info.get("wall_time", {}))
    offline_total = float(sum(offline.values())) or offline_here

    n_full = int(info["structural_dofs"]) + int(info["cavity_dofs"])
    n_reduced = reduction.structure_size + reduction.cavity_size
    elements = int(info["elements"])
    evaluated = reduced.system.forces.n_elements
    print(f"\nmesh {args.mesh}: dofs {n_full} -> {n_reduced} (/ {n_full / n_reduced:.1f}); "
          f"evaluated elements {elements} -> {evaluated} (/ {elements / max(evaluated, 1):.1f}); "
          f"contact on all {full.system.contact_nodes.size} window nodes")  # fmt: skip
    print("offline [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in offline.items()))

    rig = RoadRun(
        road=parse_road_spec(args.road), speed=SPEED, load=LOAD, start=START,
        duration=args.duration, sample_rate=SAMPLE_RATE,
    )  # fmt: skip
    setups, runs, series, iterations = {}, {}, {}, {}
    same_kernels = ReducedFETire(full, reduction, kernels="numpy", reuse_tangent=False)
    models = (("full", full), ("reduced", reduced), ("reduced, NumPy kernels", same_kernels))
    counted: dict[str, _CountedForces] = {}
    run_evaluations: dict[str, int] = {}
    for name, model in models:
        clock = time.perf_counter()
        model.system.free_rolling(LOAD, SPEED)
        if isinstance(model, ReducedFETire):
            # the compiled kernels are built (C code generated and compiled) on their first
            # residual call, once per process: set-up, not part of the run (about 0.5 s on the
            # fine mesh)
            model.system.forces(model.system.inflated(), tangent=False)
            if model.system.compiled_step:
                warm_up()  # Numba loads its compiled step from its disk cache (or compiles it)
        setups[name] = time.perf_counter() - clock
        if isinstance(model, ReducedFETire):
            counted[name] = _CountedForces(model.system.forces)
            model.system.forces = cast(ProjectedForces, counted[name])
        clock = time.perf_counter()
        result = cast(RoadRunResult, model.run(rig))
        runs[name] = time.perf_counter() - clock
        series[name] = result.timeseries
        # Newton iterations per recorded step: the count, unlike the wall time, is noise-free
        steps = max(len(result.timeseries) - 1, 1)
        iterations[name] = float(cast(int, result.info["newton_iterations"])) / steps
        evaluations = ""
        if name in counted:
            run_evaluations[name] = counted[name].evaluations
            solver = cast(ReducedFETire, model).system.step_solver
            if solver is not None:  # the compiled steps' evaluations, outside ProjectedForces
                run_evaluations[name] += solver.evaluations
                evaluations = (f", {solver.steps} steps compiled, {solver.fallbacks} in "
                               "Python")  # fmt: skip
            evaluations += f", {run_evaluations[name]} residual evaluations"
        print(f"{name}: set-up {setups[name]:.2f} s, run {runs[name]:.2f} s, "
              f"{iterations[name]:.2f} Newton iterations per step{evaluations}")  # fmt: skip
    speedup = runs["full"] / runs["reduced"]
    same_speedup = runs["full"] / runs["reduced, NumPy kernels"]
    with_setup = (runs["full"] + setups["full"]) / (runs["reduced"] + setups["reduced"])
    saving = runs["full"] - runs["reduced"]
    break_even = math.ceil(offline_total / saving) if saving > 0 else math.inf
    print(f"speed-up of the run: {speedup:.1f}x ({with_setup:.1f}x with the set-up); "
          f"with the NumPy kernels and full Newton: {same_speedup:.1f}x; "
          f"break-even after {break_even} runs of {args.duration:g} s")  # fmt: skip
    fewest = min(run_evaluations.values())
    kernel, with_products, with_single, backend = _kernel_times(
        counted["reduced"].forces, reduced.system._q(reduced.system.free_rolling(LOAD, SPEED))
    )
    ceilings = {
        label: runs["full"] / (fewest * seconds)
        for label, seconds in (
            ("kernel", kernel), ("products", with_products), ("single", with_single),
        )
    }  # fmt: skip
    print(f"ceiling over the {fewest} residual evaluations of the run with fewest, {backend} "
          f"kernel: the sampled elements' kernel alone {1e6 * kernel:.0f} us per evaluation "
          f"({ceilings['kernel']:.0f}x), with the two basis products {1e6 * with_products:.0f} "
          f"us ({ceilings['products']:.0f}x), those in single precision "
          f"{1e6 * with_single:.0f} us ({ceilings['single']:.0f}x): the speed-up of a step with "
          f"this kernel that spent nothing on contact, solve or time stepping")  # fmt: skip
    shipped_evaluation = runs["reduced"] / run_evaluations["reduced"]
    print(f"a shipped evaluation: {1e3 * shipped_evaluation:.2f} ms, of which the kernel and its "
          f"products {1e3 * with_products:.2f} ms ({100 * with_products / shipped_evaluation:.0f} "
          f"%); 100x allows {1e3 * runs['full'] / (100 * run_evaluations['reduced']):.2f} ms at "
          f"this count")  # fmt: skip
    same = series["reduced, NumPy kernels"]
    agreement = {c: correlation(same["t"], same[c], series["reduced"]["t"], series["reduced"][c])
                 for c in ("Fz", "Fx")}  # fmt: skip
    print(f"reduced as shipped against NumPy kernels and full Newton: correlation Fz "
          f"{agreement['Fz']:.5f}, Fx {agreement['Fx']:.5f}")  # fmt: skip

    a, b = series["full"], series["reduced"]
    levels = {name: _band_table(series[name]["Fz"].to_numpy()) for name in ("full", "reduced")}
    band_error, band = _band_errors(levels["full"], levels["reduced"])
    corr = {c: correlation(a["t"], a[c], b["t"], b[c]) for c in ("Fz", "Fx")}
    print(f"Fz PSD: largest third-octave error 20-400 Hz {band_error:.2f} dB (at {band:g} Hz); "
          f"correlation Fz {corr['Fz']:.4f}, Fx {corr['Fx']:.4f}")  # fmt: skip

    static = {
        name: cast(StaticLoadResult, model.run(StaticLoad(loads=(LOAD,)))).curve.iloc[0]
        for name, model in (("full", full), ("reduced", reduced))
    }
    deflection_error = static["reduced"]["deflection"] / static["full"]["deflection"] - 1.0
    stiffness_error = (
        static["reduced"]["radial_stiffness"] / static["full"]["radial_stiffness"] - 1.0
    )
    modes = {
        name: cast(ModalResult, model.run(Modal(max_frequency=300.0))).modes
        for name, model in (("full", full), ("reduced", reduced))
    }
    count = min(len(modes["full"]), len(modes["reduced"]))
    f_full = modes["full"]["frequency"].to_numpy()[:count]
    f_red = modes["reduced"]["frequency"].to_numpy()[:count]
    modal_error = float(np.max(np.abs(f_red / f_full - 1.0)))
    print(f"static at {LOAD:g} N: deflection {100 * deflection_error:+.3f} %, radial stiffness "
          f"{100 * stiffness_error:+.3f} %; modes below 300 Hz ({count}): largest frequency "
          f"error {100 * modal_error:.3f} %")  # fmt: skip

    if args.figure:
        floors = {"kernel": fewest * kernel, "products": fewest * with_products}
        title = (
            f"MEM reduced vs full FE tire, {args.mesh} mesh (benchmarks/mem.py)\n"
            f"{args.duration:g} s of {args.road} at {3.6 * SPEED:.0f} km/h, {LOAD:g} N"
        )
        _figure(title, series, levels, runs, floors, Path(args.figure))
        print(f"figure: {args.figure}")

    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "mesh": args.mesh, "dofs": [n_full, n_reduced],
                    "elements": [elements, evaluated], "offline": offline,
                    "setup": setups, "run": runs, "speedup": speedup,
                    "newton_iterations_per_step": iterations,
                    "speedup_numpy_kernels_full_newton": same_speedup,
                    "shipped_vs_numpy_correlation": agreement,
                    "break_even": break_even, "residual_evaluations": run_evaluations,
                    "ceiling_evaluations": fewest, "kernel_backend": backend,
                    "kernel_time": kernel, "kernel_time_with_products": with_products,
                    "kernel_time_with_single_precision_products": with_single,
                    "speedup_ceiling": ceilings, "shipped_evaluation_time": shipped_evaluation,
                    "band_error_dB": band_error,
                    "correlation": corr, "static_deflection_error": deflection_error,
                    "static_stiffness_error": stiffness_error, "modal_error": modal_error,
                },
                indent=2,
            )
        )  # fmt: skip


if __name__ == "__main__":
    main()
