"""Speed of the non-pneumatic tire: footprint curve (target under 60 s), slip sweep (under 5 min).

In one process, on one mesh of the default X-Tweel UTV (``--mesh``, default ``coarse``):

1. the size of the model (nodes, dofs, quads per part);
2. the baseline: one sparse LU factorisation (``scipy.sparse.linalg.splu``) of the unloaded
   tangent on the free dofs, the best of ``--repeat``;
3. the footprint curve: ``StaticLoad`` at ``--points`` deflections from 2.5 to 25 mm on a freshly
   built model (each point continues from the previous one; the radial stiffness from the
   linearised press), its wall time, per point, and as a multiple of the baseline LU.

4. with ``--sweep N`` (N >= 2): ``SlipSweep`` at 10 km/h and 20 mm over N slip ratios from -20 to
   +20 % (the issue asks for 21), free rolling included, its wall time, per point and in LUs;
   the driving and braking branches on two processes (``--branch-workers 1``: one).

The machines are shared and noisy: the ``x LU`` ratio is the number to compare between runs; the
absolute time is printed against the issue's targets for 2 cores (60 s, 5 min).

    python benchmarks/npt.py [--mesh coarse|medium] [--points N] [--repeat N] [--sweep N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from tiremodels.npt import NPTTire
from tiremodels.npt.rolling import RollingSettings
from tiremodels.rigs import SlipSweep, StaticLoad, StaticLoadResult

TARGET = 60.0  # s, issue 7: a 10-point footprint curve on 2 cores
SWEEP_TARGET = 300.0  # s, issue 7: a 21-point slip sweep on 2 cores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", default="coarse", choices=("coarse", "medium"))
    parser.add_argument("--points", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sweep", type=int, default=0, help="slip-sweep points (0: skip)")
    parser.add_argument(
        "--branch-workers", type=int, default=2, choices=(1, 2),
        help="processes of the sweep: driving and braking side by side (default 2)",
    )  # fmt: skip
    args = parser.parse_args()

    clock = time.perf_counter()
    tire = NPTTire(mesh=args.mesh)
    system = tire.system
    build = time.perf_counter() - clock
    mesh = system.npt.mesh
    quads = {name: block.shape[0] for name, block in mesh.blocks.items() if block.shape[1] == 4}
    print(f"mesh {args.mesh}: {mesh.n_nodes} nodes, {mesh.n_dofs} dofs, quads {quads}; "
          f"built in {build:.2f} s")  # fmt: skip

    tangent = system.assembler.assemble(np.zeros(mesh.n_dofs)).tangent
    free = np.setdiff1d(np.arange(mesh.n_dofs), system.fixed)
    matrix = sp.csc_matrix(sp.csr_matrix(tangent)[free][:, free])
    best = np.inf
    for _ in range(args.repeat):
        clock = time.perf_counter()
        spla.splu(matrix)
        best = min(best, time.perf_counter() - clock)
    print(f"baseline: one LU of the {free.size}-dof tangent, {best * 1e3:.1f} ms")

    deflections = tuple(float(d) for d in np.linspace(0.0025, 0.025, args.points))
    fresh = NPTTire(mesh=args.mesh)
    clock = time.perf_counter()
    result = fresh.run(StaticLoad(deflections=deflections))
    wall = time.perf_counter() - clock
    assert isinstance(result, StaticLoadResult)
    curve = result.curve
    print(f"footprint curve, {args.points} points 2.5-25 mm: {wall:.1f} s "
          f"({wall / args.points:.2f} s a point, = {wall / best:.0f} LU); "
          f"target {TARGET:.0f} s: {'met' if wall < TARGET else 'NOT met'}")  # fmt: skip
    print(curve[["deflection", "Fz", "radial_stiffness", "contact_length"]].to_string(index=False))

    if args.sweep >= 2:
        ratios = tuple(float(k) for k in np.round(np.linspace(-0.2, 0.2, args.sweep), 6))
        rig = SlipSweep(speed=10.0 / 3.6, deflection=0.02, slip_ratios=ratios)
        clock = time.perf_counter()
        rolling = RollingSettings(branch_workers=args.branch_workers)
        sweep = NPTTire(mesh=args.mesh, rolling=rolling).run(rig)
        wall = time.perf_counter() - clock
        print(f"slip sweep, {args.sweep} points -20..+20 % at 20 mm: {wall:.1f} s "
              f"({wall / args.sweep:.1f} s a point, = {wall / best:.0f} LU, "
              f"{sweep.info['rolling_steps']} rolling increments); target "
              f"{SWEEP_TARGET:.0f} s: {'met' if wall < SWEEP_TARGET else 'NOT met'}")  # fmt: skip
        print(sweep.table.to_string(index=False))  # type: ignore[attr-defined]


if __name__ == "__main__":
    main()
