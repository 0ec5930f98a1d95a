"""Vectorised element kernels: every function evaluates all elements of a block at once.

Conventions (``docs/theory/fe_core.md``):

- wheel plane, x forward, z up, SI units; element dofs are ordered node by node,
  ``[u_x1, u_z1, u_x2, u_z2, ...]``;
- the residual is ``internal force - external force`` [N], so ``tangent = d residual / d u``
  [N/m] is the stiffness; an applied load enters the residual with a minus sign;
- ``quad4`` elements are bilinear, counter-clockwise, integrated with 2x2 Gauss points, total
  Lagrangian (all integrals over the reference configuration), plane strain with the out-of-plane
  ``thickness`` [m] of the modelled slab.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.materials import Material

__all__ = [
    "GAUSS_POINTS",
    "GAUSS_WEIGHTS",
    "SHAPE_AT_GAUSS",
    "ElementArrays",
    "Formulation",
    "Quad4Reference",
    "line2_inflated_membrane",
    "line2_pressure",
    "line2_spring",
    "line2_truss",
    "quad4_body_load",
    "quad4_gauss_points",
    "quad4_gradients",
    "quad4_internal",
    "quad4_mass",
    "quad4_reference",
]

FloatArray = NDArray[np.float64]
Formulation = Literal["full", "fbar"]

_NODE_XI = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_G = 1.0 / np.sqrt(3.0)
#: 2x2 Gauss points in the reference square, shape (4, 2), ordered like the element nodes.
GAUSS_POINTS: FloatArray = _G * _NODE_XI
#: Gauss weights (all 1 on the square [-1, 1]^2), shape (4,).
GAUSS_WEIGHTS: FloatArray = np.ones(4)


def _shape(points: FloatArray) -> FloatArray:
    """Bilinear shape functions at reference points, shape (n_points, 4)."""
    out: FloatArray = 0.25 * np.prod(1.0 + points[:, None, :] * _NODE_XI[None, :, :], axis=2)
    return out


def _shape_derivatives(points: FloatArray) -> FloatArray:
    """dN_a/dxi_j at reference points, shape (n_points, 4, 2)."""
    one_plus = 1.0 + points[:, None, :] * _NODE_XI[None, :, :]
    out: FloatArray = 0.25 * _NODE_XI[None, :, :] * one_plus[:, :, ::-1]
    return out


#: Shape functions at the Gauss points, ``SHAPE_AT_GAUSS[g, a] = N_a(xi_g)``, shape (4, 4).
SHAPE_AT_GAUSS: FloatArray = _shape(GAUSS_POINTS)
_DSHAPE_GAUSS = _shape_derivatives(GAUSS_POINTS)
_DSHAPE_CENTRE = _shape_derivatives(np.zeros((1, 2)))


class ElementArrays(NamedTuple):
    """Element residuals, tangents and energies of a block.

    Attributes
    ----------
    residual : ndarray, shape (ne, n_dof_e)
        Internal minus external force per element dof [N].
    tangent : ndarray, shape (ne, n_dof_e, n_dof_e) or None
        d residual / d u [N/m]; None when not requested.
    energy : ndarray, shape (ne,)
        Stored elastic energy per element [J] (zero for follower loads, which have none).
    """

    residual: FloatArray
    tangent: FloatArray | None
    energy: FloatArray


def _per_element(name: str, value: ArrayLike, n_elements: int) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        return np.full(n_elements, float(array))
    if array.shape != (n_elements,):
        raise ValueError(f"{name} has shape {array.shape}, expected a scalar or ({n_elements},)")
    return array


def _check_block(name: str, array: ArrayLike, n_nodes: int) -> FloatArray:
    out = np.asarray(array, dtype=np.float64)
    if out.ndim != 3 or out.shape[1:] != (n_nodes, 2):
        raise ValueError(f"{name} has shape {out.shape}, expected (ne, {n_nodes}, 2)")
    return out


def _line2_blocks(coords: ArrayLike, displacement: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Checked reference coordinates and displacements of a line2 block, (ne, 2, 2) each."""
    X = _check_block("coords", coords, 2)
    u = _check_block("displacement", displacement, 2)
    if u.shape != X.shape:
        raise ValueError(f"displacement has shape {u.shape}, coords {X.shape}")
    return X, u


def _two_node_tangent(block: FloatArray) -> FloatArray:
    """``[[k, -k], [-k, k]]`` (ne, 4, 4) from a 2x2 block ``k`` (ne, 2, 2) per element."""
    ne = block.shape[0]
    signs = np.array([[1.0, -1.0], [-1.0, 1.0]])
    tangent: FloatArray = np.einsum("ab,eij->eaibj", signs, block).reshape(ne, 4, 4)
    return tangent


def _reference_gradients(coords: FloatArray, dshape: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Shape-function gradients dN_a/dX_i, shape (ne, g, 4, 2), and det(dX/dxi), shape (ne, g)."""
    jac = np.einsum("eai,gaj->egij", coords, dshape)
    det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
    if np.any(det <= 0.0):
        bad = int(np.argmin(det.min(axis=1)))
        raise InadmissibleStateError(
            f"quad4 element {bad} has a non-positive Jacobian (inverted or cw)"
        )
    inv = np.empty_like(jac)
    inv[..., 0, 0] = jac[..., 1, 1]
    inv[..., 0, 1] = -jac[..., 0, 1]
    inv[..., 1, 0] = -jac[..., 1, 0]
    inv[..., 1, 1] = jac[..., 0, 0]
    inv /= det[..., None, None]
    gradients = np.einsum("gaj,egji->egai", dshape, inv)
    return gradients, det


def _inverse_transpose(F: FloatArray) -> tuple[FloatArray, FloatArray]:
    J = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    G = np.empty_like(F)
    G[..., 0, 0] = F[..., 1, 1]
    G[..., 0, 1] = -F[..., 1, 0]
    G[..., 1, 0] = -F[..., 0, 1]
    G[..., 1, 1] = F[..., 0, 0]
    G /= J[..., None, None]
    return G, J


def quad4_gauss_points(
    coords: ArrayLike, thickness: ArrayLike = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Reference positions of the 2x2 Gauss points and their integration weights.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference node coordinates [m].
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m].

    Returns
    -------
    points : ndarray, shape (ne, 4, 2)
        Gauss point coordinates [m].
    weights : ndarray, shape (ne, 4)
        Reference volume per Gauss point, ``det(dX/dxi) w_g thickness`` [m^3].
    """
    X = _check_block("coords", coords, 4)
    _, det = _reference_gradients(X, _DSHAPE_GAUSS)
    thick = _per_element("thickness", thickness, X.shape[0])
    points = np.einsum("ga,eai->egi", SHAPE_AT_GAUSS, X)
    return points, det * GAUSS_WEIGHTS[None, :] * thick[:, None]


def quad4_body_load(
    coords: ArrayLike, body_force: ArrayLike, thickness: ArrayLike = 1.0
) -> FloatArray:
    """Consistent nodal forces of a body force given at the Gauss points.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference node coordinates [m].
    body_force : array_like, shape (ne, 4, 2)
        Force per reference volume at the Gauss points of :func:`quad4_gauss_points` [N/m^3].
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m].

    Returns
    -------
    ndarray, shape (ne, 8)
        External nodal forces ``int N_a b dV`` [N] (add with a minus sign to a residual).
    """
    _, weights = quad4_gauss_points(coords, thickness)
    b = np.asarray(body_force, dtype=np.float64)
    if b.shape != (*weights.shape, 2):
        raise ValueError(f"body_force has shape {b.shape}, expected {(*weights.shape, 2)}")
    loads: FloatArray = np.einsum("ga,egi,eg->eai", SHAPE_AT_GAUSS, b, weights)
    return loads.reshape(b.shape[0], 8)


def quad4_gradients(coords: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Shape-function gradients ``dN_a/dX_i`` (ne, 4, 4, 2) [1/m] at the 2x2 Gauss points and
    ``det(dX/dxi)`` (ne, 4) [m^2]; raises ValueError for an inverted or clockwise element."""
    return _reference_gradients(np.asarray(coords, dtype=np.float64), _DSHAPE_GAUSS)


class Quad4Reference(NamedTuple):
    """What quads need of their reference geometry, computed once (:func:`quad4_reference`).

    ``gradients`` (ne, 4, 4, 2) [1/m] and ``det`` (ne, 4) [m^2] at the Gauss points,
    ``centre`` (ne, 1, 4, 2) [1/m] the gradients at the element centre (F-bar).
    """

    gradients: FloatArray
    det: FloatArray
    centre: FloatArray

    def take(self, elements: ArrayLike) -> Quad4Reference:
        """The rows of some elements."""
        index = np.asarray(elements)
        return Quad4Reference(self.gradients[index], self.det[index], self.centre[index])


def quad4_reference(coords: ArrayLike) -> Quad4Reference:
    """Reference shape-function gradients of quads (coords (ne, 4, 2) [m]), for reuse."""
    X = np.asarray(coords, dtype=np.float64)
    gradients, det = _reference_gradients(X, _DSHAPE_GAUSS)
    centre, _ = _reference_gradients(X, _DSHAPE_CENTRE)
    return Quad4Reference(gradients, det, centre)


def quad4_internal(
    coords: ArrayLike,
    displacement: ArrayLike,
    material: Material,
    thickness: ArrayLike = 1.0,
    formulation: Formulation = "fbar",
    *,
    tangent: bool = True,
    reference: Quad4Reference | None = None,
) -> ElementArrays:
    """Internal forces, stiffness and energy of bilinear plane-strain quads (total Lagrangian).

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference node coordinates [m], counter-clockwise.
    displacement : array_like, shape (ne, 4, 2)
        Nodal displacements [m].
    material : Material
        Plane-strain hyperelastic law.
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m].
    formulation : {"fbar", "full"}
        ``"full"``: standard displacement element with 2x2 Gauss points (locks for
        near-incompressible rubber). ``"fbar"``: the F-bar element of de Souza Neto et al. (1996),
        ``Fbar = (J0 / J)^(1/2) F`` with ``J0 = det F`` at the element centre, which removes
        volumetric locking.
    tangent : bool, optional
        Compute the element tangent (False returns ``tangent=None``).
    reference : Quad4Reference, optional
        The reference gradients of these elements (:func:`quad4_reference`), when the caller
        keeps them; computed from ``coords`` otherwise.

    Returns
    -------
    ElementArrays
        ``residual (ne, 8)`` [N], ``tangent (ne, 8, 8)`` [N/m], ``energy (ne,)`` [J].

    Notes
    -----
    The element energy is ``Pi_e = sum_g W(Fbar_g) dV_g``; the residual is its exact gradient
    ``dPi_e/du`` and the tangent its exact Hessian, so both formulations give symmetric tangents.
    This is the variationally consistent F-bar; de Souza Neto's original virtual-work form (which
    varies ``F`` instead of ``Fbar``) has an unsymmetric tangent. The consistent form is chosen so
    that a weighted sum of element residuals stays the gradient of a weighted energy
    (hyper-reduction). Equations: ``docs/theory/fe_core.md``, section 3.
    """
    X = _check_block("coords", coords, 4)
    u = _check_block("displacement", displacement, 4)
    if u.shape != X.shape:
        raise ValueError(f"displacement has shape {u.shape}, coords {X.shape}")
    if formulation not in ("full", "fbar"):
        raise ValueError(f"formulation = {formulation!r} must be one of 'full', 'fbar'")
    ne = X.shape[0]
    thick = _per_element("thickness", thickness, ne)
    if reference is None:
        reference = quad4_reference(X)
    elif reference.det.shape[0] != ne:
        raise ValueError(f"reference holds {reference.det.shape[0]} elements, coords {ne}")
    B, det = reference.gradients, reference.det  # (ne, g, 4, 2), (ne, g)
    dV = det * GAUSS_WEIGHTS[None, :] * thick[:, None]  # (ne, g)
    eye = np.eye(2)
    F = eye + np.einsum("eai,egaJ->egiJ", u, B)  # (ne, g, 2, 2)
    n_g = B.shape[1]
    # D[e, g, i, J, b, k] = d(Fbar_iJ)/d(u_bk); for "full" Fbar = F and D = delta_ik B_bJ
    D = np.zeros((ne, n_g, 2, 2, 4, 2))
    Bt = B.transpose(0, 1, 3, 2)
    D[:, :, 0, :, :, 0] = Bt
    D[:, :, 1, :, :, 1] = Bt
    if formulation == "fbar":
        B0 = reference.centre  # (ne, 1, 4, 2)
        F0 = eye + np.einsum("eai,egaJ->egiJ", u, B0)
        G, J = _inverse_transpose(F)
        G0, J0 = _inverse_transpose(F0)
        if np.any(J <= 0.0) or np.any(J0 <= 0.0):
            raise InadmissibleStateError(
                "det F must be > 0 at every Gauss point and element centre"
            )
        alpha = np.sqrt(J0 / J)  # (ne, g)
        g = np.matmul(B, G.transpose(0, 1, 3, 2))  # g_bk = G_kL B_bL = d ln J / d u_bk
        g0 = np.matmul(B0, G0.transpose(0, 1, 3, 2))  # d ln J0 / d u_bk, (ne, 1, 4, 2)
        q = (g0 - g).reshape(ne, n_g, 8)  # 2 d ln(alpha) / d u_bk
        D_flat = D.reshape(ne, n_g, 4, 8)
        D_flat += 0.5 * F.reshape(ne, n_g, 4, 1) * q[:, :, None, :]
        D_flat *= alpha[..., None, None]
        F_eval = alpha[..., None, None] * F
    else:
        J = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
        if np.any(J <= 0.0):
            raise InadmissibleStateError("det F must be > 0 at every Gauss point")
        D_flat = D.reshape(ne, n_g, 4, 8)
        F_eval = F
    response = material.evaluate(F_eval.reshape(-1, 2, 2))
    P = response.stress.reshape(ne, n_g, 4)
    PdV = P * dV[..., None]
    residual = np.matmul(PdV[:, :, None, :], D_flat).sum(axis=(1, 2))
    energy = np.einsum("eg,eg->e", response.energy.reshape(ne, n_g), dV)
    if not tangent:
        return ElementArrays(residual, None, energy)
    A = response.tangent.reshape(ne, n_g, 4, 4)
    DtA = np.matmul(D_flat.transpose(0, 1, 3, 2) * dV[..., None, None], A)
    K = np.matmul(DtA, D_flat).sum(axis=1)
    if formulation == "fbar":
        # geometric part: P : d^2 Fbar / du du (docs/theory/fe_core.md eq. 3.6), summed over
        # the Gauss points with weight alpha dV as (ne, 8, n_g) @ (ne, n_g, 8) products
        w = alpha * dV
        ws = w * np.einsum("egp,egp->eg", P, F.reshape(ne, n_g, 4))  # alpha dV (P : F)
        pb = np.matmul(B, P.reshape(ne, n_g, 2, 2).transpose(0, 1, 3, 2)).reshape(ne, n_g, 8)
        pq = np.matmul((0.5 * w[..., None] * pb).transpose(0, 2, 1), q)
        K += pq + pq.transpose(0, 2, 1)
        K += np.matmul((0.25 * ws[..., None] * q).transpose(0, 2, 1), q)
        gf = g.reshape(ne, n_g, 8)
        outer = np.matmul((0.5 * ws[..., None] * gf).transpose(0, 2, 1), gf)
        g0f = g0.reshape(ne, 8)
        outer -= 0.5 * ws.sum(axis=1)[:, None, None] * g0f[:, :, None] * g0f[:, None, :]
        # P : d^2 Fbar contains g_ck g_bl: the outer product with the two components swapped
        K += outer.reshape(ne, 4, 2, 4, 2).transpose(0, 3, 2, 1, 4).reshape(ne, 8, 8)
    return ElementArrays(residual, K, energy)


def quad4_mass(coords: ArrayLike, density: ArrayLike, thickness: ArrayLike = 1.0) -> FloatArray:
    """Consistent mass matrices of bilinear quads, ``M_ab = int rho N_a N_b dV`` per direction.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference node coordinates [m].
    density : float or array_like, shape (ne,)
        Reference mass density [kg/m^3].
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m].

    Returns
    -------
    ndarray, shape (ne, 8, 8)
        Mass matrices [kg] in the node-by-node dof order.
    """
    _, weights = quad4_gauss_points(coords, thickness)
    rho = _per_element("density", density, weights.shape[0])
    scalar = np.einsum("ga,gb,eg,e->eab", SHAPE_AT_GAUSS, SHAPE_AT_GAUSS, weights, rho)
    ne = scalar.shape[0]
    mass: FloatArray = np.einsum("eab,ij->eaibj", scalar, np.eye(2))
    return mass.reshape(ne, 8, 8)


def line2_truss(
    coords: ArrayLike,
    displacement: ArrayLike,
    axial_stiffness: ArrayLike,
    prestrain: ArrayLike = 0.0,
    *,
    tangent: bool = True,
) -> ElementArrays:
    """Geometrically nonlinear truss (rebar) line elements, Green strain, total Lagrangian.

    A rebar layer (belt cords, carcass plies) is a chain of these elements through the nodes of
    the rubber elements it is embedded in: the cords share the rubber displacements and add only
    axial stiffness.

    Parameters
    ----------
    coords : array_like, shape (ne, 2, 2)
        Reference node coordinates [m].
    displacement : array_like, shape (ne, 2, 2)
        Nodal displacements [m].
    axial_stiffness : float or array_like, shape (ne,)
        EA [N] of the modelled width (cord stiffness per unit width times ``thickness``), >= 0.
    prestrain : float or array_like, shape (ne,)
        Green strain of the reference configuration relative to the stress-free cord [-]:
        ``> 0`` is pretension (axial force ``EA * prestrain`` at zero displacement).

    Returns
    -------
    ElementArrays
        ``residual (ne, 4)`` [N], ``tangent (ne, 4, 4)`` [N/m], ``energy (ne,)`` [J].

    Notes
    -----
    ``E = (l^2 - L^2) / (2 L^2)``, ``N = EA (E + prestrain)``,
    energy ``EA L / 2 (E + prestrain)^2``, residual ``N / L [-d, d]`` with ``d`` the current
    element vector, tangent
    ``EA / L^3 [-d, d] [-d, d]^T + N / L [[I, -I], [-I, I]]``.
    """
    X, u = _line2_blocks(coords, displacement)
    ne = X.shape[0]
    EA = _per_element("axial_stiffness", axial_stiffness, ne)
    if np.any(EA < 0.0):
        raise ValueError("axial_stiffness must be >= 0 N")
    eps0 = _per_element("prestrain", prestrain, ne)
    ref = X[:, 1] - X[:, 0]
    L2 = np.einsum("ei,ei->e", ref, ref)
    L = np.sqrt(L2)
    d = ref + u[:, 1] - u[:, 0]
    strain = (np.einsum("ei,ei->e", d, d) - L2) / (2.0 * L2) + eps0
    force = EA * strain
    b = np.concatenate([-d, d], axis=1)  # (ne, 4) = L^2 dE/du
    residual = (force / L)[:, None] * b
    energy = 0.5 * EA * L * strain**2
    if not tangent:
        return ElementArrays(residual, None, energy)
    pattern = np.kron(np.array([[1.0, -1.0], [-1.0, 1.0]]), np.eye(2))
    K = (EA / (L2 * L))[:, None, None] * np.einsum("ep,eq->epq", b, b) + (force / L)[
        :, None, None
    ] * pattern
    return ElementArrays(residual, K, energy)


def line2_pressure(
    coords: ArrayLike,
    displacement: ArrayLike,
    pressure: ArrayLike,
    thickness: ArrayLike = 1.0,
) -> tuple[FloatArray, FloatArray]:
    """Follower pressure on boundary segments in the deformed configuration.

    The load on segment ``x1 -> x2`` is ``p * thickness * n`` with ``n = R90 (x2 - x1)`` the left
    normal of the segment direction (rotated +90 degrees from x towards z, length = current
    segment length), split equally onto both nodes. Traverse a loaded boundary with the body on
    the left and a positive pressure pushes into the body (the usual compressive surface
    pressure, e.g. inflation on the inner liner); the caller orders the segments.

    Parameters
    ----------
    coords : array_like, shape (ne, 2, 2)
        Reference node coordinates [m].
    displacement : array_like, shape (ne, 2, 2)
        Nodal displacements [m].
    pressure : float or array_like, shape (ne,)
        Pressure [Pa].
    thickness : float or array_like, shape (ne,)
        Out-of-plane thickness [m].

    Returns
    -------
    residual : ndarray, shape (ne, 4)
        Minus the nodal forces [N] (residual = internal - external).
    tangent : ndarray, shape (ne, 4, 4)
        d residual / d u [N/m], the (unsymmetric) load stiffness of the follower load.
    """
    X, u = _line2_blocks(coords, displacement)
    ne = X.shape[0]
    scale = 0.5 * _per_element("pressure", pressure, ne) * _per_element("thickness", thickness, ne)
    x = X + u
    t = x[:, 1] - x[:, 0]
    normal = np.stack([-t[:, 1], t[:, 0]], axis=1)
    force = scale[:, None] * normal
    residual = -np.concatenate([force, force], axis=1)
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    # d force_a / d u_b = scale R90 s_b, s = (-1, +1) for every loaded node a
    block = np.kron(np.array([[-1.0, 1.0], [-1.0, 1.0]]), rot)
    K = -scale[:, None, None] * block
    return residual, K


def line2_spring(
    coords: ArrayLike,
    displacement: ArrayLike,
    axial_stiffness: ArrayLike,
    transverse_stiffness: ArrayLike,
    *,
    tangent: bool = True,
) -> ElementArrays:
    """Linear two-node springs with stiffnesses along and across their reference direction.

    Used for the structural (pressure-independent) part of a tire sidewall between bead and
    belt, and for the wheel disc between hub and rim. On the non-rotating ALE mesh the
    displacements are deformations about the rigidly rotating state, so a linear spring in the
    fixed reference frame of the element is adequate (``docs/theory/fe.md``).

    Parameters
    ----------
    coords : array_like, shape (ne, 2, 2)
        Reference node coordinates [m]; ``e = (X2 - X1) / |X2 - X1|`` is the axial direction.
    displacement : array_like, shape (ne, 2, 2)
        Nodal displacements [m].
    axial_stiffness, transverse_stiffness : float or array_like, shape (ne,)
        Spring rates ``k_a`` along ``e`` and ``k_t`` along ``R90 e`` [N/m], >= 0.

    Returns
    -------
    ElementArrays
        ``residual (ne, 4)`` [N], ``tangent (ne, 4, 4)`` [N/m], ``energy (ne,)`` [J].

    Notes
    -----
    With ``d = u2 - u1`` and ``D = k_a e e^T + k_t n n^T``: energy ``d^T D d / 2``, residual
    ``[-D d, D d]``, tangent ``[[D, -D], [-D, D]]``.
    """
    X, u = _line2_blocks(coords, displacement)
    ne = X.shape[0]
    ka = _per_element("axial_stiffness", axial_stiffness, ne)
    kt = _per_element("transverse_stiffness", transverse_stiffness, ne)
    if np.any(ka < 0.0) or np.any(kt < 0.0):
        raise ValueError("spring stiffnesses must be >= 0 N/m")
    ref = X[:, 1] - X[:, 0]
    e = ref / np.linalg.norm(ref, axis=1)[:, None]
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)
    D = ka[:, None, None] * np.einsum("ei,ej->eij", e, e) + kt[:, None, None] * np.einsum(
        "ei,ej->eij", n, n
    )
    d = u[:, 1] - u[:, 0]
    f = np.einsum("eij,ej->ei", D, d)
    residual = np.concatenate([-f, f], axis=1)
    energy = 0.5 * np.einsum("ei,ei->e", d, f)
    if not tangent:
        return ElementArrays(residual, None, energy)
    K = _two_node_tangent(D)
    return ElementArrays(residual, K, energy)


#: Largest chord / arc-length ratio of an inflated membrane strip (taut limit, see below).
TAUT_CHORD_RATIO = 0.995


def _arc_half_angle(ratio: FloatArray) -> FloatArray:
    """Solve ``sin(phi) / phi = ratio`` for ``phi`` in (0, pi), ratio in (0, 1), by Newton."""
    # start from the series sin(phi)/phi ~ 1 - phi^2/6 (near taut) blended with the loose end
    phi = np.where(ratio > 0.5, np.sqrt(6.0 * (1.0 - ratio)), np.pi * (1.0 - ratio))
    phi = np.clip(phi, 1e-6, np.pi - 1e-9)
    for _ in range(50):
        s, c = np.sin(phi), np.cos(phi)
        value = s / phi - ratio
        slope = (phi * c - s) / phi**2
        step = value / slope
        phi = np.clip(phi - step, 0.5 * phi, 0.5 * (phi + np.pi))
        if np.all(np.abs(step) < 1e-14 * phi):
            break
    return phi


def line2_inflated_membrane(
    coords: ArrayLike,
    displacement: ArrayLike,
    pressure: ArrayLike,
    arc_length: ArrayLike,
    depth: ArrayLike,
    offset: ArrayLike = 0.0,
    *,
    tangent: bool = True,
) -> ElementArrays:
    """Inflated, inextensible membrane strips spanning two nodes (pneumatic tire sidewalls).

    Each element stands for a circumferential strip of ``depth`` [m] of sidewall membrane of
    meridian length ``l`` between the bead (node 1) and the belt edge (node 2). Under the
    pressure ``p`` the meridian is a circular arc over the chord ``c``; the pressure does the
    work ``p A(c) depth`` with ``A`` the area between arc and chord, so the element energy is
    ``Pi = -p depth A(c)`` and the chord pulls its ends together with the force
    ``N = -p depth dA/dc = p depth rho cos(phi)`` (``rho`` the arc radius, ``phi`` its half
    angle), the membrane tension ``T = p rho`` projected on the chord. Both ``N`` and its
    stiffness ``dN/dc`` are proportional to the pressure: this is what makes the radial and
    tangential stiffness of the tire model rise with inflation.

    Parameters
    ----------
    coords : array_like, shape (ne, 2, 2)
        Reference node coordinates [m] in the wheel plane.
    displacement : array_like, shape (ne, 2, 2)
        Nodal displacements [m].
    pressure : float or array_like, shape (ne,)
        Inflation pressure [Pa], >= 0.
    arc_length : float or array_like, shape (ne,)
        Meridian length ``l`` of the membrane [m], > 0.
    depth : float or array_like, shape (ne,)
        Circumferential length of membrane each element carries, summed over the sidewalls it
        represents [m], > 0.
    offset : float or array_like, shape (ne,)
        Fixed out-of-plane (axial) offset ``a`` between the two ends [m]; the chord is
        ``c = sqrt(d^2 + a^2)`` with ``d`` the in-plane node distance.
    tangent : bool, optional
        Compute the element tangent.

    Returns
    -------
    ElementArrays
        ``residual (ne, 4)`` [N], ``tangent (ne, 4, 4)`` [N/m] (symmetric, the Hessian of
        ``Pi``), ``energy (ne,)`` [J].

    Raises
    ------
    ValueError
        If a chord reaches ``TAUT_CHORD_RATIO`` of its arc length: an inextensible membrane
        cannot be pulled straight (the model's limit; the stiffness diverges there).

    Notes
    -----
    With ``c = l sin(phi) / phi``, ``rho = l / (2 phi)``:
    ``A = rho^2 (phi - sin(phi) cos(phi))``, ``dA/dc = -rho cos(phi)`` and
    ``d(rho cos phi)/dc = (phi sin(phi) + cos(phi)) / (2 (sin(phi) - phi cos(phi)))``.
    In-plane, with ``t = (x2 - x1) / d``: residual ``N d/c [-t, t]``, tangent
    ``[[k, -k], [-k, k]]`` with ``k = (dN/dc d^2/c^2 + N a^2/c^3) t t^T + N/c (I - t t^T)``.
    Equations: ``docs/theory/fe.md``, section "Sidewall".
    """
    X, u = _line2_blocks(coords, displacement)
    ne = X.shape[0]
    p = _per_element("pressure", pressure, ne)
    length = _per_element("arc_length", arc_length, ne)
    width = _per_element("depth", depth, ne)
    a = _per_element("offset", offset, ne)
    if np.any(p < 0.0):
        raise ValueError("pressure must be >= 0 Pa")
    if np.any(length <= 0.0) or np.any(width <= 0.0):
        raise ValueError("arc_length and depth must be > 0 m")
    x = X + u
    vec = x[:, 1] - x[:, 0]
    d = np.linalg.norm(vec, axis=1)
    c = np.sqrt(d**2 + a**2)
    ratio = c / length
    if np.any(ratio >= TAUT_CHORD_RATIO) or np.any(d <= 0.0):
        bad = int(np.argmax(ratio))
        raise InadmissibleStateError(
            f"inflated membrane element {bad}: chord {c[bad]:.6g} m is "
            f"{ratio[bad]:.4f} of its arc length {length[bad]:.6g} m (must stay below "
            f"{TAUT_CHORD_RATIO}: an inextensible sidewall cannot be pulled straight)"
        )
    phi = _arc_half_angle(ratio)
    s, co = np.sin(phi), np.cos(phi)
    rho = length / (2.0 * phi)
    area = rho**2 * (phi - s * co)
    force = p * width * rho * co  # chord tension N [N], > 0 pulls the ends together
    energy = -p * width * area
    t = vec / d[:, None]
    along = (force * d / c)[:, None] * t
    residual = np.concatenate([-along, along], axis=1)
    if not tangent:
        return ElementArrays(residual, None, energy)
    stiffness = p * width * (phi * s + co) / (2.0 * (s - phi * co))  # dN/dc [N/m]
    tt = np.einsum("ei,ej->eij", t, t)
    k = ((stiffness * d**2 / c**2 + force * a**2 / c**3)[:, None, None] * tt) + (
        (force / c)[:, None, None] * (np.eye(2)[None] - tt)
    )
    K = _two_node_tangent(k)
    return ElementArrays(residual, K, energy)
