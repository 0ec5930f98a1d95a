"""Speed of the non-pneumatic tire: a 10-point footprint curve (issue 7's target: under 60 s).

In one process, on one mesh of the default X-Tweel UTV (``--mesh``, default ``coarse``):

1. the size of the model (nodes, dofs, quads per part);
2. the baseline: one sparse LU factorisation (``scipy.sparse.linalg.splu``) of the unloaded
   tangent on the free dofs, the best of ``--repeat``;
3. the footprint curve: ``StaticLoad`` at ``--points`` deflections from 2.5 to 25 mm on a freshly
   built model (each point continues from the previous one; the radial stiffness from the
   linearised press), its wall time, per point, and as a multiple of the baseline LU.

The machines are shared and noisy: the ``x LU`` ratio is the number to compare between runs; the
absolute time is printed against the issue's 60 s target for 2 cores. The slip sweep (the
issue's second target, 21 points under 5 minutes) is not implemented yet.

    python benchmarks/npt.py [--mesh coarse|medium] [--points N] [--repeat N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from tiremodels.npt import NPTTire
from tiremodels.rigs import StaticLoad, StaticLoadResult

TARGET = 60.0  # s, issue 7: a 10-point footprint curve on 2 cores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", default="coarse", choices=("coarse", "medium"))
    parser.add_argument("--points", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=3)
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


if __name__ == "__main__":
    main()
