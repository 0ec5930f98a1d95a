"""Generic two-dimensional nonlinear finite elements in the wheel plane (x forward, z up, SI units).

``mesh`` builds meshes, ``materials`` holds the hyperelastic laws, ``elements`` the vectorised
element kernels and ``assembly`` scatters them into global residuals and sparse tangents, optionally
over an element subset with weights (hyper-reduction); ``solvers`` has Newton with load stepping,
the (gyroscopic) eigenvalue problems and generalized-alpha time integration; ``ale`` the rolling
terms on a non-rotating mesh; ``contact`` the penalty contact with a road flowing through the
spatial mesh; ``acoustics`` the air cavity. Equations: ``docs/theory/fe_*.md``.
"""

from tiremodels.fe import acoustics, ale, assembly, contact, elements, materials, mesh, solvers

__all__ = [
    "acoustics",
    "ale",
    "assembly",
    "contact",
    "elements",
    "materials",
    "mesh",
    "solvers",
]
