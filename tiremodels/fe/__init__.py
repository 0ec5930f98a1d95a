"""Generic two-dimensional nonlinear finite elements in the wheel plane (x forward, z up, SI units).

``mesh`` builds meshes, ``materials`` holds the hyperelastic laws, ``elements`` the vectorised
element kernels and ``assembly`` scatters them into global residuals and sparse tangents, optionally
over an element subset with weights (hyper-reduction); ``solvers`` has Newton with load stepping,
the (gyroscopic) eigenvalue problems and generalized-alpha time integration. Equations:
``docs/theory/fe_core.md`` and ``docs/theory/fe_solvers.md``.
"""

from tiremodels.fe import assembly, elements, materials, mesh, solvers

__all__ = ["assembly", "elements", "materials", "mesh", "solvers"]
