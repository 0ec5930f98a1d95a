"""ALE rolling terms on a non-rotating mesh: gyroscopic, convective-softening and centrifugal.

The mesh stays fixed in space while the material flows through it along circles about the axle
with the rigid-rotation velocity ``w = Omega x r`` (REFERENCE section 4, Nackenhorst 2004). With
the displacement ``u(X, t)`` on the spatial mesh the material acceleration is
``u_tt + 2 (w.grad) u_t + (w.grad)^2 (X + u)`` and the semi-discrete equation of motion reads

``M u'' + G u' + f_int(u) - K_Omega u = f_cf + f_ext``

with the terms assembled here (``docs/theory/fe_ale.md``).

Conventions (as ``elements.py``): wheel plane, x forward, z up, SI units; element dofs node by
node ``[u_x1, u_z1, ...]``; quad4 with 2x2 Gauss points, plane strain slab of ``thickness``.
**Spin sign**: ``Omega > 0`` is rolling forward (the rigid-ring convention), i.e. the wheel turns
*clockwise* seen with x to the right and z up, so relative to the centre ``c``

``w = Omega (z - c_z, -(x - c_x))``,   ``(w.grad) N = Omega dN/dphi``,
``dN/dphi = (z - c_z) dN/dx - (x - c_x) dN/dz``,

where ``phi`` is the angle measured clockwise (in the rolling direction, ``phi = -theta`` with
the mesh angle ``theta`` of :func:`~tiremodels.fe.mesh.annulus`). Only ``G`` changes sign with
the spin direction; ``K_Omega`` and ``f_cf`` are even in ``Omega``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_finite, require_positive
from tiremodels.fe.assembly import Assembler, select_elements
from tiremodels.fe.elements import GAUSS_WEIGHTS, SHAPE_AT_GAUSS, quad4_gradients
from tiremodels.fe.mesh import Mesh
from tiremodels.fe.solvers import newton

__all__ = [
    "AleArrays",
    "AleTerms",
    "quad4_ale_matrices",
    "quad4_convective_gradient",
    "steady_rolling",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class AleArrays(NamedTuple):
    """ALE element matrices of a quad4 block.

    Attributes
    ----------
    gyroscopic : ndarray, shape (ne, 8, 8)
        ``G_e = int rho (N^T (w.grad)N - ((w.grad)N)^T N) dV`` [N s/m = kg/s], skew-symmetric,
        multiplies the nodal velocities (the continuum ``2 int rho N^T (w.grad)N dV``).
    convective : ndarray, shape (ne, 8, 8)
        ``K_Omega_e = int rho ((w.grad)N)^T ((w.grad)N) dV`` [N/m], symmetric positive
        semi-definite; it *softens*: subtract it from the stiffness.
    centrifugal : ndarray, shape (ne, 8)
        ``f_cf_e = int rho Omega^2 N^T (X - c) dV`` [N], outward, an external load.
    """

    gyroscopic: FloatArray
    convective: FloatArray
    centrifugal: FloatArray


def _coords(coords: ArrayLike) -> FloatArray:
    X = np.asarray(coords, dtype=np.float64)
    if X.ndim != 3 or X.shape[1:] != (4, 2):
        raise ValueError(f"coords has shape {X.shape}, expected (ne, 4, 2)")
    return X


def _per_element(name: str, value: ArrayLike, n_elements: int, unit: str) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        array = np.full(n_elements, float(array))
    if array.shape != (n_elements,):
        raise ValueError(f"{name} has shape {array.shape}, expected a scalar or ({n_elements},)")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise ValueError(f"{name} must be finite and > 0 [{unit}]")
    return array


def _centre(centre: tuple[float, float]) -> FloatArray:
    c = np.asarray(centre, dtype=np.float64)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise ValueError(f"centre = {centre!r} must be two finite coordinates (x, z) [m]")
    return c


def _geometry(X: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Gauss point positions (ne, 4, 2), gradients dN_a/dX_i (ne, 4, 4, 2), det J (ne, 4)."""
    gradients, det = quad4_gradients(X)
    points = np.einsum("ga,eai->egi", SHAPE_AT_GAUSS, X)
    return points, gradients, det


def quad4_convective_gradient(
    coords: ArrayLike, centre: tuple[float, float] = (0.0, 0.0)
) -> FloatArray:
    """Derivative of the shape functions along the material streamlines, per unit spin.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference (spatial mesh) node coordinates (x, z) [m], counter-clockwise.
    centre : tuple of float, optional
        Rotation centre (the axle) (x, z) [m].

    Returns
    -------
    ndarray, shape (ne, 4, 4)
        ``dN_a/dphi`` at Gauss point ``g`` as ``[e, g, a]`` [1/rad], with ``phi`` the clockwise
        angle about ``centre`` (the rolling direction for ``Omega > 0``):
        ``dN/dphi = (z - c_z) dN/dx - (x - c_x) dN/dz``, so ``(w.grad) N = Omega dN/dphi``
        [1/s]. (``dN/dphi = -dN/dtheta`` for the counter-clockwise mesh angle ``theta``.)
    """
    X = _coords(coords)
    c = _centre(centre)
    points, gradients, _ = _geometry(X)
    rel = points - c
    out: FloatArray = (
        rel[:, :, None, 1] * gradients[..., 0] - rel[:, :, None, 0] * gradients[..., 1]
    )
    return out


def _unit_matrices(
    coords: ArrayLike,
    density: ArrayLike,
    thickness: ArrayLike,
    centre: tuple[float, float],
) -> AleArrays:
    """The ALE element arrays for ``Omega = 1`` rad/s (G scales with Omega, the rest Omega^2)."""
    X = _coords(coords)
    ne = X.shape[0]
    c = _centre(centre)
    rho = _per_element("density", density, ne, "kg/m^3")
    thick = _per_element("thickness", thickness, ne, "m")
    points, gradients, det = _geometry(X)
    rel = points - c
    dphi = rel[:, :, None, 1] * gradients[..., 0] - rel[:, :, None, 0] * gradients[..., 1]
    mass_weight = det * GAUSS_WEIGHTS[None, :] * (rho * thick)[:, None]  # rho dV [kg]
    eye = np.eye(2)
    coupling = np.einsum("ga,egb,eg->eab", SHAPE_AT_GAUSS, dphi, mass_weight)
    gyro = np.einsum("eab,ij->eaibj", coupling - coupling.transpose(0, 2, 1), eye)
    conv = np.einsum("ega,egb,eg,ij->eaibj", dphi, dphi, mass_weight, eye)
    cf = np.einsum("ga,egi,eg->eai", SHAPE_AT_GAUSS, rel, mass_weight)
    return AleArrays(gyro.reshape(ne, 8, 8), conv.reshape(ne, 8, 8), cf.reshape(ne, 8))


def quad4_ale_matrices(
    coords: ArrayLike,
    density: ArrayLike,
    thickness: ArrayLike,
    omega: float,
    centre: tuple[float, float] = (0.0, 0.0),
) -> AleArrays:
    """Gyroscopic, convective and centrifugal ALE element arrays of bilinear quads.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference (spatial mesh) node coordinates [m].
    density : float or array_like, shape (ne,)
        Mass density [kg/m^3], > 0.
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m], > 0.
    omega : float
        Spin [rad/s]; > 0 rolls forward (clockwise seen with x right, z up).
    centre : tuple of float, optional
        Rotation centre (x, z) [m].

    Returns
    -------
    AleArrays
        ``G_e`` [kg/s] (skew, linear in ``omega``), ``K_Omega_e`` [N/m] (symmetric psd, to be
        subtracted from the stiffness, ``omega^2``) and ``f_cf_e`` [N] (outward, ``omega^2``),
        all with 2x2 Gauss quadrature. ``G_e`` is the skew form
        ``int rho (N^T (w.grad)N - ((w.grad)N)^T N) dV``, equal to the continuum
        ``2 int rho N^T (w.grad)N dV`` because ``div(rho w) = 0`` (see the theory page).
    """
    spin = require_finite("omega", omega, "rad/s")
    unit = _unit_matrices(coords, density, thickness, centre)
    return AleArrays(spin * unit.gyroscopic, spin**2 * unit.convective, spin**2 * unit.centrifugal)


class AleTerms:
    """Assembled ALE terms of one or several quad4 blocks of a mesh.

    Parameters
    ----------
    mesh : Mesh
        The (non-rotating) mesh.
    blocks : Mapping[str, tuple]
        ``{block: (density [kg/m^3], thickness [m])}`` for the quad4 blocks that carry mass;
        each value a scalar or one per block element.
    centre : tuple of float, optional
        Rotation centre, the axle (x, z) [m].

    Notes
    -----
    The element arrays are computed once for ``Omega = 1`` rad/s and scaled: ``G`` with
    ``Omega``, ``K_Omega`` and ``f_cf`` with ``Omega^2``.
    """

    def __init__(
        self,
        mesh: Mesh,
        blocks: Mapping[str, tuple[ArrayLike, ArrayLike]],
        centre: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if not blocks:
            raise ValueError("blocks must name at least one quad4 block")
        self.mesh = mesh
        self.centre = (float(_centre(centre)[0]), float(_centre(centre)[1]))
        self._dofs: dict[str, IntArray] = {}
        self._unit: dict[str, AleArrays] = {}
        for name, (density, thickness) in blocks.items():
            if name not in mesh.blocks:
                raise ValueError(f"block {name!r} not in mesh (blocks {sorted(mesh.blocks)})")
            if mesh.block_kinds[name] != "quad4":
                raise ValueError(f"block {name!r} is {mesh.block_kinds[name]}, expected quad4")
            coords = mesh.nodes[mesh.blocks[name]]
            self._dofs[name] = mesh.element_dofs(name)
            self._unit[name] = _unit_matrices(coords, density, thickness, self.centre)

    @property
    def n_dofs(self) -> int:
        """Number of global dofs."""
        return self.mesh.n_dofs

    def _selection(
        self,
        name: str,
        elements: Mapping[str, ArrayLike] | None,
        weights: Mapping[str, ArrayLike] | None,
    ) -> tuple[IntArray, FloatArray]:
        return select_elements(name, int(self._dofs[name].shape[0]), elements, weights)

    def matrices(
        self,
        omega: float,
        elements: Mapping[str, ArrayLike] | None = None,
        weights: Mapping[str, ArrayLike] | None = None,
    ) -> tuple[sp.csr_matrix, sp.csr_matrix, FloatArray]:
        """Global ``G``, ``K_Omega`` and ``f_cf`` at the spin ``omega``.

        Parameters
        ----------
        omega : float
            Spin [rad/s]; > 0 rolls forward (clockwise seen with x right, z up).
        elements : Mapping[str, array_like of int], optional
            Element indices per block name (as :meth:`Assembler.assemble`); a block not in the
            mapping uses all its elements.
        weights : Mapping[str, array_like of float], optional
            Weight per selected element; default 1.

        Returns
        -------
        G : scipy.sparse.csr_matrix, shape (n_dofs, n_dofs)
            Gyroscopic matrix [kg/s], skew; enters as ``+ G u'``.
        K_omega : scipy.sparse.csr_matrix, shape (n_dofs, n_dofs)
            Convective stiffness [N/m], symmetric psd; enters as ``- K_omega u``.
        f_cf : ndarray, shape (n_dofs,)
            Centrifugal load [N], outward; enters on the load side.
        """
        spin = require_finite("omega", omega, "rad/s")
        n = self.n_dofs
        rows, cols, g_data, k_data = [], [], [], []
        f_cf = np.zeros(n)
        for name, unit in self._unit.items():
            selected, w = self._selection(name, elements, weights)
            if selected.size == 0:
                continue
            dofs = self._dofs[name][selected]
            rows.append(np.repeat(dofs, 8, axis=1).ravel())
            cols.append(np.tile(dofs, (1, 8)).ravel())
            g_data.append((w[:, None, None] * unit.gyroscopic[selected]).ravel())
            k_data.append((w[:, None, None] * unit.convective[selected]).ravel())
            f_cf += np.bincount(
                dofs.ravel(), weights=(w[:, None] * unit.centrifugal[selected]).ravel(), minlength=n
            )
        if rows:
            r, c = np.concatenate(rows), np.concatenate(cols)
            G = sp.csr_matrix((spin * np.concatenate(g_data), (r, c)), shape=(n, n))
            K = sp.csr_matrix((spin**2 * np.concatenate(k_data), (r, c)), shape=(n, n))
        else:
            G = sp.csr_matrix((n, n))
            K = sp.csr_matrix((n, n))
        return G, K, spin**2 * f_cf


def steady_rolling(
    assembler: Assembler,
    ale: AleTerms,
    omega: float,
    u0: ArrayLike,
    fixed: ArrayLike | None,
    *,
    external: ArrayLike | None = None,
    elements: Mapping[str, ArrayLike] | None = None,
    weights: Mapping[str, ArrayLike] | None = None,
    ale_elements: Mapping[str, ArrayLike] | None = None,
    ale_weights: Mapping[str, ArrayLike] | None = None,
    steps: int = 1,
    tolerance: float = 1e-8,
    max_iterations: int = 30,
) -> FloatArray:
    """Steady ALE state of the spinning body: Newton on the ALE static residual.

    Solves ``r(u) = f_int(u) - K_Omega(omega) u - f_cf(omega) - f_ext = 0`` (``u' = u'' = 0``
    on the spatial mesh), tangent ``K_t(u) - K_Omega``, with :func:`~tiremodels.fe.solvers.newton`
    and the spin ramped linearly over ``steps`` increments.

    Parameters
    ----------
    assembler : Assembler
        Internal forces (and follower loads such as inflation) ``r_int(u)`` [N] with tangent.
    ale : AleTerms
        ALE terms of the same mesh.
    omega : float
        Spin [rad/s]; > 0 rolls forward.
    u0 : array_like, shape (n_dofs,)
        Start displacement [m]; its values at ``fixed`` are kept (prescribed displacements).
    fixed : array_like of int or None
        Constrained dofs (remove the rigid-body modes of a free body).
    external : array_like, shape (n_dofs,), optional
        Constant external load ``f_ext`` [N] (e.g. a vertical axle load).
    elements, weights : Mapping, optional
        Element subset and weights of the assembler groups (hyper-reduction).
    ale_elements, ale_weights : Mapping, optional
        Element subset and weights of the ALE blocks.
    steps : int, optional
        Spin increments ``omega k / steps``, ``k = 1..steps``.
    tolerance : float, optional
        Newton relative tolerance [-].
    max_iterations : int, optional
        Newton iterations per increment.

    Returns
    -------
    ndarray, shape (n_dofs,)
        The steady displacement on the spatial mesh [m].

    Raises
    ------
    tiremodels.fe.solvers.ConvergenceError
        If an increment does not converge.
    """
    spin = require_finite("omega", omega, "rad/s")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps = {steps!r} must be an integer >= 1")
    require_positive("tolerance", tolerance)
    n = ale.n_dofs
    if assembler.n_dofs != n:
        raise ValueError(f"assembler has {assembler.n_dofs} dofs, ale has {n}")
    u = np.array(u0, dtype=np.float64)
    if u.shape != (n,):
        raise ValueError(f"u0 has shape {u.shape}, expected ({n},)")
    f_ext = np.zeros(n) if external is None else np.asarray(external, dtype=np.float64)
    if f_ext.shape != (n,):
        raise ValueError(f"external has shape {f_ext.shape}, expected ({n},)")
    for k in range(1, steps + 1):
        spin_k = spin * k / steps
        _, K_omega, f_cf = ale.matrices(spin_k, ale_elements, ale_weights)
        load = f_cf + f_ext

        def system(
            x: FloatArray, K_omega: sp.csr_matrix = K_omega, load: FloatArray = load
        ) -> tuple[FloatArray, sp.csr_matrix]:
            out = assembler.assemble(x, elements, weights)
            assert out.tangent is not None
            return out.residual - K_omega @ x - load, sp.csr_matrix(out.tangent - K_omega)

        result = newton(
            system,
            u,
            tolerance=tolerance,
            max_iterations=max_iterations,
            fixed=fixed,
            step=spin_k,
        )
        u = result.solution
    return u
