"""The tire air cavity: a scalar acoustic pressure field on a quad4 mesh, plane 2-D.

One pressure dof per node, numbered like the nodes (pressure dof ``i`` = node ``i``). The plane
field lives in the wheel plane (x forward, z up) and is integrated per unit depth times a
``thickness`` [m], the cavity width. Rigid walls (``dp/dn = 0``) are the natural boundary
condition. With the air swirling rigidly with the rim and belt, ``v0 = Omega x (r - centre)``,
the convected Helmholtz equation ``(d/dt + v0.grad)^2 p - c^2 lap p = 0`` (REFERENCE section 4)
discretises to

    M_a p'' + G_a p' + (K_a + K_Ga) p = 0,

and the cavity couples to the structure through :func:`coupling_matrix` on a shared boundary.
Equations, scaling and signs: ``docs/theory/fe_acoustics.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from tiremodels._validation import require_finite, require_positive
from tiremodels.fe.elements import GAUSS_WEIGHTS, SHAPE_AT_GAUSS, quad4_gradients
from tiremodels.fe.mesh import Mesh
from tiremodels.fe.solvers import eigenmodes, gyroscopic_modes

__all__ = [
    "Air",
    "Cavity",
    "conforming_pairs",
    "coupling_matrix",
    "quad4_acoustic",
    "quad4_acoustic_convection",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# dN_a / dxi_j at the 2x2 Gauss points, shape (4 points, 4 nodes, 2)


@dataclass(frozen=True)
class Air:
    """Properties of the cavity air at rest.

    Parameters
    ----------
    sound_speed : float, optional
        Speed of sound ``c`` [m/s], > 0 (343 m/s: dry air at 20 degC).
    density : float, optional
        Mean density ``rho`` [kg/m^3], > 0. Enters only the coupling to the structure
        (``M_sa = rho S``, see :func:`coupling_matrix`). At an inflation pressure of 2.5e5 Pa
        gauge the cavity air is about 3.5 times denser than at ambient pressure.
    """

    sound_speed: float = 343.0
    density: float = 1.2

    def __post_init__(self) -> None:
        require_positive("sound_speed", self.sound_speed, "m/s")
        require_positive("density", self.density, "kg/m^3")


def _check_coords(coords: ArrayLike) -> FloatArray:
    X = np.asarray(coords, dtype=np.float64)
    if X.ndim != 3 or X.shape[1:] != (4, 2):
        raise ValueError(f"coords has shape {X.shape}, expected (ne, 4, 2)")
    return X


def _gradients(X: FloatArray, thickness: float) -> tuple[FloatArray, FloatArray]:
    """Shape-function gradients ``dN_a/dx_i`` (ne, g, 4, 2) and Gauss volumes (ne, g) [m^3]."""
    gradients, det = quad4_gradients(X)
    volumes: FloatArray = det * GAUSS_WEIGHTS[None, :] * thickness
    return gradients, volumes


def quad4_acoustic(
    coords: ArrayLike, air: Air, thickness: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """Acoustic stiffness and mass of bilinear quads (pressure formulation, 2x2 Gauss).

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Node coordinates [m], counter-clockwise.
    air : Air
        Air properties (only ``sound_speed`` is used).
    thickness : float, optional
        Out-of-plane depth of the plane cavity [m], > 0.

    Returns
    -------
    stiffness : ndarray, shape (ne, 4, 4)
        ``K_a = int grad N^T grad N dV`` [m], symmetric positive semi-definite, the constant
        vector in its null space.
    mass : ndarray, shape (ne, 4, 4)
        ``M_a = (1 / c^2) int N^T N dV`` [s^2 m], symmetric positive definite.

    Notes
    -----
    The wave equation ``(1/c^2) p'' - lap p = 0`` is tested as it stands, i.e. the momentum
    balance divided by ``rho`` (the coupling then carries ``rho``, :func:`coupling_matrix`).
    Multiply both matrices by ``1 / rho`` for the energy-consistent scaling.
    """
    X = _check_coords(coords)
    h = require_positive("thickness", thickness, "m")
    grad, vol = _gradients(X, h)
    stiffness: FloatArray = np.einsum("eg,egai,egbi->eab", vol, grad, grad)
    c2 = air.sound_speed**2
    mass: FloatArray = np.einsum("eg,ga,gb->eab", vol, SHAPE_AT_GAUSS, SHAPE_AT_GAUSS) / c2
    return stiffness, mass


def quad4_acoustic_convection(
    coords: ArrayLike,
    air: Air,
    thickness: float,
    omega: float,
    centre: tuple[float, float] = (0.0, 0.0),
) -> tuple[FloatArray, FloatArray]:
    """Gyroscopic and convective matrices of air in rigid-body swirl (convected Helmholtz).

    The mean flow is ``v0 = Omega e_y x (r - centre) = Omega (-(z - z_c), x - x_c)``: positive
    ``omega`` turns from +x towards +z (counter-clockwise in the x-z plane), like the wheel
    angle of :func:`~tiremodels.fe.mesh.annulus`.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Node coordinates [m], counter-clockwise.
    air : Air
        Air properties (only ``sound_speed`` is used).
    thickness : float
        Out-of-plane depth [m], > 0.
    omega : float
        Swirl angular velocity ``Omega`` [rad/s].
    centre : tuple of float, optional
        Centre of rotation (x, z) [m].

    Returns
    -------
    gyroscopic : ndarray, shape (ne, 4, 4)
        ``G_a = (1/c^2) int [N^T (v0.grad N) - (v0.grad N)^T N] dV`` [s m], skew-symmetric: the
        skew form of ``(2/c^2) int N^T (v0.grad N) dV`` (equal to it when ``div v0 = 0`` and
        ``v0.n = 0`` on the walls).
    convective : ndarray, shape (ne, 4, 4)
        ``K_Ga = -(1/c^2) int (v0.grad N)^T (v0.grad N) dV`` [m], symmetric negative
        semi-definite (softening); add it to ``K_a``.
    """
    X = _check_coords(coords)
    h = require_positive("thickness", thickness, "m")
    rate = require_finite("omega", omega, "rad/s")
    grad, vol = _gradients(X, h)
    points = np.einsum("ga,eai->egi", SHAPE_AT_GAUSS, X)
    rel = points - np.asarray(centre, dtype=np.float64)
    velocity = rate * np.stack([-rel[..., 1], rel[..., 0]], axis=-1)
    convected = np.einsum("egi,egai->ega", velocity, grad)  # v0 . grad N_a at the Gauss points
    c2 = air.sound_speed**2
    half: FloatArray = np.einsum("eg,ga,egb->eab", vol, SHAPE_AT_GAUSS, convected) / c2
    gyroscopic: FloatArray = half - np.swapaxes(half, 1, 2)
    convective: FloatArray = -np.einsum("eg,ega,egb->eab", vol, convected, convected) / c2
    return gyroscopic, convective


def _assemble(connectivity: IntArray, blocks: FloatArray, size: int) -> sp.csr_matrix:
    rows = np.repeat(connectivity, connectivity.shape[1], axis=1).ravel()
    cols = np.tile(connectivity, (1, connectivity.shape[1])).ravel()
    matrix = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(size, size))
    return sp.csr_matrix(matrix)


class Cavity:
    """Assembled acoustic matrices of a cavity mesh (one pressure dof per node).

    Parameters
    ----------
    mesh : Mesh
        Cavity mesh, e.g. :func:`~tiremodels.fe.mesh.annulus` between rim and belt; every node
        must belong to ``block``.
    block : str
        Name of the quad4 block that fills the cavity.
    air : Air
        Air properties.
    thickness : float
        Out-of-plane depth of the cavity (its width) [m], > 0.
    centre : tuple of float, optional
        Centre of the swirl (the wheel centre) (x, z) [m].

    Raises
    ------
    ValueError
        If ``block`` is not a quad4 block of ``mesh`` or leaves nodes without an element.
    """

    def __init__(
        self,
        mesh: Mesh,
        block: str,
        air: Air,
        thickness: float,
        centre: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if mesh.block_kinds.get(block) != "quad4":
            raise ValueError(
                f"block {block!r} must be a quad4 block of the mesh (blocks "
                f"{dict(mesh.block_kinds)})"
            )
        connectivity = mesh.blocks[block]
        used = np.zeros(mesh.n_nodes, dtype=bool)
        used[connectivity.ravel()] = True
        if not np.all(used):
            raise ValueError(
                f"{int((~used).sum())} nodes belong to no element of block {block!r}: the "
                "pressure dofs are the node indices, so the cavity mesh may hold no other nodes"
            )
        self.mesh = mesh
        self.block = block
        self.air = air
        self.thickness = require_positive("thickness", thickness, "m")
        self.centre = (float(centre[0]), float(centre[1]))
        self._coords: FloatArray = mesh.nodes[connectivity]
        stiffness, mass = quad4_acoustic(self._coords, air, self.thickness)
        self._stiffness = _assemble(connectivity, stiffness, mesh.n_nodes)
        self._mass = _assemble(connectivity, mass, mesh.n_nodes)

    @property
    def n_dofs(self) -> int:
        """Number of pressure dofs (= number of nodes)."""
        return self.mesh.n_nodes

    @property
    def stiffness(self) -> sp.csr_matrix:
        """Acoustic stiffness ``K_a = int grad N^T grad N dV`` [m], shape (n, n)."""
        return self._stiffness

    @property
    def mass(self) -> sp.csr_matrix:
        """Acoustic mass ``M_a = (1 / c^2) int N^T N dV`` [s^2 m], shape (n, n)."""
        return self._mass

    @property
    def volume(self) -> float:
        """Cavity volume, area of the block times ``thickness`` [m^3]."""
        return float(self._mass.sum()) * self.air.sound_speed**2

    def convection(self, omega: float) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Swirl matrices for the air turning rigidly at ``omega`` [rad/s] about ``centre``.

        Parameters
        ----------
        omega : float
            Angular velocity [rad/s], positive from +x towards +z.

        Returns
        -------
        gyroscopic : scipy.sparse.csr_matrix, shape (n, n)
            Skew-symmetric ``G_a`` [s m] (multiplies ``p'``).
        convective : scipy.sparse.csr_matrix, shape (n, n)
            Symmetric negative semi-definite ``K_Ga`` [m] (adds to ``K_a``).
        """
        gyroscopic, convective = quad4_acoustic_convection(
            self._coords, self.air, self.thickness, omega, self.centre
        )
        connectivity = self.mesh.blocks[self.block]
        return (
            _assemble(connectivity, gyroscopic, self.n_dofs),
            _assemble(connectivity, convective, self.n_dofs),
        )

    def modes(
        self, count: int, omega: float = 0.0
    ) -> tuple[FloatArray, NDArray[np.float64] | NDArray[np.complex128]]:
        """Lowest rigid-walled cavity modes (``dp/dn = 0`` on every boundary).

        Parameters
        ----------
        count : int
            Number of modes, >= 1; the first is the constant-pressure mode at 0 Hz.
        omega : float, optional
            Swirl angular velocity [rad/s]. Zero: the symmetric problem
            ``K_a phi = w^2 M_a phi`` (:func:`~tiremodels.fe.solvers.eigenmodes`); nonzero: the
            gyroscopic problem ``(lambda^2 M_a + lambda G_a + K_a + K_Ga) p = 0``
            (:func:`~tiremodels.fe.solvers.gyroscopic_modes`), whose degenerate pairs split into
            waves travelling with and against the swirl.

        Returns
        -------
        frequencies : ndarray, shape (count,)
            Natural frequencies [Hz], ascending.
        modes : ndarray, shape (n, count)
            Pressure mode shapes normalised to ``phi^H M_a phi = 1`` [1/(s m^(1/2))]; real for
            ``omega = 0``, complex otherwise (``p(t) = Re(phi exp(i 2 pi f t))``).
        """
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"count = {count!r} must be an integer >= 1")
        rate = require_finite("omega", omega, "rad/s")
        # eigenvalue scale of the lowest nonzero mode ~ (c / R)^2, R the largest node radius
        rel = self.mesh.nodes - np.asarray(self.centre)
        radius = max(float(np.max(np.hypot(rel[:, 0], rel[:, 1]))), 1e-12)
        scale = self.air.sound_speed / radius  # [rad/s]
        if rate == 0.0:
            # K_a is singular (constant mode): shift slightly below zero for shift-invert
            return eigenmodes(self._stiffness, self._mass, count, shift=-1e-4 * scale**2)
        gyroscopic, convective = self.convection(rate)
        stiffness = cast(Any, self._stiffness + convective)
        frequencies, vectors = gyroscopic_modes(
            stiffness, gyroscopic, self._mass, count + 1, shift=1e-3 * scale
        )
        # The constant mode is a double (Jordan) eigenvalue 0 of the gyroscopic problem: the
        # solver may report it once or twice; keep one.
        zero = frequencies < 1e-6 * scale / (2.0 * math.pi)
        keep = np.ones(frequencies.size, dtype=bool)
        if int(zero.sum()) > 1:
            keep[np.flatnonzero(zero)[1:]] = False
        return frequencies[keep][:count], vectors[:, keep][:, :count]


def _boundary_segments(cavity: Cavity, boundary: str) -> IntArray:
    mesh = cavity.mesh
    if mesh.block_kinds.get(boundary) != "line2":
        raise ValueError(
            f"boundary {boundary!r} must be a line2 block of the cavity mesh (blocks "
            f"{dict(mesh.block_kinds)})"
        )
    segments = mesh.blocks[boundary]
    # every segment must be an edge of a cavity quad, traversed with that quad on its left
    quads = mesh.blocks[cavity.block]
    edges: dict[tuple[int, int], int] = {}
    for e, quad in enumerate(quads.tolist()):
        for a in range(4):
            edges[(quad[a], quad[(a + 1) % 4])] = e
    for k, (i, j) in enumerate(segments.tolist()):
        if (i, j) not in edges:
            reverse = "; it is traversed with the cavity on its right" if (j, i) in edges else ""
            raise ValueError(
                f"segment {k} ({i}, {j}) of {boundary!r} is not an edge of block "
                f"{cavity.block!r} traversed with the cavity on its left{reverse}"
            )
    return segments


def conforming_pairs(
    cavity: Cavity, boundary: str, structure_nodes: ArrayLike, tolerance: float = 1e-9
) -> IntArray:
    """Match the nodes of a cavity boundary with coinciding structure nodes.

    Parameters
    ----------
    cavity : Cavity
        The cavity.
    boundary : str
        line2 block of the cavity mesh on the shared boundary.
    structure_nodes : array_like, shape (n_s, 2)
        Structure node coordinates [m] (reference configuration).
    tolerance : float, optional
        Largest distance of coinciding nodes [m].

    Returns
    -------
    ndarray of int, shape (m, 2)
        Pairs ``(cavity node, structure node)``, one per node of ``boundary``.

    Raises
    ------
    ValueError
        If a boundary node has no structure node within ``tolerance`` (non-conforming meshes).
    """
    segments = _boundary_segments(cavity, boundary)
    positions = np.asarray(structure_nodes, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise ValueError(f"structure_nodes has shape {positions.shape}, expected (n_s, 2)")
    ids = np.unique(segments)
    gap, nearest = cKDTree(positions).query(cavity.mesh.nodes[ids])
    gap, nearest = np.atleast_1d(gap), np.atleast_1d(nearest)
    if np.any(gap > tolerance):
        bad = int(ids[np.argmax(gap)])
        raise ValueError(
            f"cavity node {bad} of {boundary!r} has no structure node within {tolerance:.3g} m "
            f"(nearest {gap.max():.3g} m): the meshes must be conforming"
        )
    return np.stack([ids, nearest.astype(np.int64)], axis=1)


def coupling_matrix(
    structure_nodes: ArrayLike,
    node_pairs: ArrayLike,
    cavity: Cavity,
    boundary: str,
    *,
    tolerance: float = 1e-9,
) -> sp.csr_matrix:
    """Vibro-acoustic coupling ``S = int N_p^T n^T N_u dS`` on a shared boundary.

    ``n`` is the unit normal pointing out of the cavity into the structure; the boundary
    segments must be traversed with the cavity on their left (as both line2 blocks of
    :func:`~tiremodels.fe.mesh.annulus` are), so ``n`` is the right normal of each segment.
    ``N_p`` and ``N_u`` are the same linear functions on the conforming nodes (consistent
    segment matrix ``L h / 6 [[2, 1], [1, 2]]``). With the structural dofs ``u`` ordered
    ``[u_x0, u_z0, u_x1, ...]`` and the cavity equation of :class:`Cavity`:

    - ``S u`` [m^3]: rows sum to ``int u.n dS``, the linearised growth of the cavity volume;
      the cavity equation reads ``M_a p'' + ... + K_a p = -rho S u''`` (``M_sa = rho S``);
    - ``S^T p`` [N]: the consistent nodal forces of the cavity pressure on the structure (it
      pushes along ``n``, into the structure); the structure equation reads
      ``M u'' + ... = f + S^T p`` (``K_sa = -S^T`` on the left-hand side).

    Parameters
    ----------
    structure_nodes : array_like, shape (n_s, 2)
        Structure node coordinates [m]; fixes the column count ``2 n_s`` and checks conformity.
    node_pairs : array_like of int, shape (m, 2)
        ``(cavity node, structure node)`` for every node of ``boundary``
        (:func:`conforming_pairs` builds them from the coordinates).
    cavity : Cavity
        The cavity.
    boundary : str
        line2 block of the cavity mesh on the shared boundary, e.g. ``"outer_surface"`` (belt
        inner liner) or ``"inner_surface"`` (rim) of an annulus.
    tolerance : float, optional
        Largest allowed distance of paired nodes [m].

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_a, 2 n_s)
        ``S`` [m^2].

    Raises
    ------
    ValueError
        If a boundary node is unpaired, paired twice, or its partner does not coincide.
    """
    segments = _boundary_segments(cavity, boundary)
    positions = np.asarray(structure_nodes, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise ValueError(f"structure_nodes has shape {positions.shape}, expected (n_s, 2)")
    pairs = np.asarray(node_pairs, dtype=np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ValueError(f"node_pairs has shape {pairs.shape}, expected (m, 2)")
    n_a, n_s = cavity.n_dofs, positions.shape[0]
    if pairs.size and (
        pairs[:, 0].min() < 0
        or pairs[:, 0].max() >= n_a
        or pairs[:, 1].min() < 0
        or pairs[:, 1].max() >= n_s
    ):
        raise ValueError("node_pairs refers to nodes outside the cavity or the structure")
    partner = np.full(n_a, -1, dtype=np.int64)
    for cavity_node, structure_node in pairs.tolist():
        if partner[cavity_node] >= 0 and partner[cavity_node] != structure_node:
            raise ValueError(f"cavity node {cavity_node} is paired twice")
        partner[cavity_node] = structure_node
    ids = np.unique(segments)
    if np.any(partner[ids] < 0):
        missing = ids[partner[ids] < 0]
        raise ValueError(f"cavity nodes {missing[:5].tolist()} of {boundary!r} have no partner")
    gap = np.linalg.norm(cavity.mesh.nodes[ids] - positions[partner[ids]], axis=1)
    if np.any(gap > tolerance):
        bad = int(ids[np.argmax(gap)])
        raise ValueError(
            f"cavity node {bad} is {gap.max():.3g} m from its structure partner "
            f"(tolerance {tolerance:.3g} m): the meshes must be conforming"
        )
    X = cavity.mesh.nodes[segments]  # (ns, 2, 2)
    tangent = X[:, 1] - X[:, 0]
    normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # right normal, length L
    consistent = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    # values[s, a, b, i] = h/6 (2 or 1) n_i L for cavity node a, structure node b, component i
    values = cavity.thickness * consistent[None, :, :, None] * normal[:, None, None, :]
    rows = np.broadcast_to(segments[:, :, None, None], values.shape)
    structure = partner[segments]
    cols = 2 * structure[:, None, :, None] + np.arange(2)[None, None, None, :]
    cols = np.broadcast_to(cols, values.shape)
    matrix = sp.coo_matrix((values.ravel(), (rows.ravel(), cols.ravel())), shape=(n_a, 2 * n_s))
    return sp.csr_matrix(matrix)
