"""Two-dimensional meshes in the wheel plane (x forward, z up, SI units).

A :class:`Mesh` holds reference node coordinates, element blocks (``quad4`` solids and ``line2``
lines for rebar layers and loaded boundaries) and named node sets. Node ``i`` owns the degrees of
freedom ``2 i`` (x) and ``2 i + 1`` (z). The generators :func:`rectangle` and :func:`annulus` build
the structured meshes used by the tests and by the tire model.
Equations: ``docs/theory/fe_core.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_positive

__all__ = ["BLOCK_KINDS", "NODES_PER_ELEMENT", "Mesh", "annulus", "polar_grid", "rectangle"]

#: Element kinds a block may hold.
BLOCK_KINDS = ("quad4", "line2")
#: Number of nodes of each element kind.
NODES_PER_ELEMENT: Mapping[str, int] = MappingProxyType({"quad4": 4, "line2": 2})


_Array = TypeVar("_Array", bound=np.ndarray)


def _frozen(array: _Array) -> _Array:
    array.setflags(write=False)
    return array


def _require_count(name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} = {value!r} must be an integer >= {minimum}")
    if value < minimum:
        raise ValueError(f"{name} = {value} must be >= {minimum}")
    return int(value)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A 2-D mesh: reference nodes, element blocks and node sets.

    Parameters
    ----------
    nodes : array_like, shape (n_nodes, 2)
        Reference coordinates (x, z) [m].
    blocks : Mapping[str, array_like of int]
        Connectivity per block: ``(ne, 4)`` node indices for ``quad4`` (counter-clockwise),
        ``(ne, 2)`` for ``line2``.
    block_kinds : Mapping[str, str]
        Element kind of every block, ``"quad4"`` or ``"line2"``.
    node_sets : Mapping[str, array_like of int], optional
        Named sets of node indices (boundary conditions, output).

    Raises
    ------
    ValueError
        If shapes do not match, an index is out of range, a ``quad4`` element is not
        counter-clockwise and convex (corner Jacobians must be > 0) or a ``line2`` element has zero
        length.

    Notes
    -----
    Node ``i`` has the degrees of freedom ``2 i`` (x) and ``2 i + 1`` (z); ``n_dofs = 2 n_nodes``.
    Arrays are stored read-only.
    """

    nodes: NDArray[np.float64]
    blocks: Mapping[str, NDArray[np.int64]]
    block_kinds: Mapping[str, str]
    node_sets: Mapping[str, NDArray[np.int64]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        nodes = np.array(self.nodes, dtype=np.float64)
        if nodes.ndim != 2 or nodes.shape[1] != 2 or nodes.shape[0] < 1:
            raise ValueError(f"nodes has shape {nodes.shape}, expected (n_nodes >= 1, 2)")
        if not np.all(np.isfinite(nodes)):
            raise ValueError("nodes must hold finite coordinates [m]")
        n_nodes = nodes.shape[0]
        if set(self.blocks) != set(self.block_kinds):
            raise ValueError(
                f"blocks {sorted(self.blocks)} and block_kinds {sorted(self.block_kinds)} "
                "must name the same blocks"
            )
        blocks: dict[str, NDArray[np.int64]] = {}
        for name, connectivity in self.blocks.items():
            kind = self.block_kinds[name]
            if kind not in BLOCK_KINDS:
                raise ValueError(f"block_kinds[{name!r}] = {kind!r} must be one of {BLOCK_KINDS}")
            conn = np.array(connectivity, dtype=np.int64)
            n_per = NODES_PER_ELEMENT[kind]
            if conn.ndim != 2 or conn.shape[1] != n_per:
                raise ValueError(
                    f"block {name!r} ({kind}) has shape {conn.shape}, expected (ne, {n_per})"
                )
            if conn.size and (conn.min() < 0 or conn.max() >= n_nodes):
                raise ValueError(
                    f"block {name!r} refers to nodes outside [0, {n_nodes - 1}] "
                    f"(min {conn.min()}, max {conn.max()})"
                )
            _check_geometry(name, kind, nodes[conn])
            blocks[name] = _frozen(conn)
        node_sets: dict[str, NDArray[np.int64]] = {}
        for name, members in self.node_sets.items():
            ids = np.array(members, dtype=np.int64).reshape(-1)
            if ids.size and (ids.min() < 0 or ids.max() >= n_nodes):
                raise ValueError(f"node set {name!r} refers to nodes outside [0, {n_nodes - 1}]")
            node_sets[name] = _frozen(ids)
        object.__setattr__(self, "nodes", _frozen(nodes))
        object.__setattr__(self, "blocks", MappingProxyType(blocks))
        object.__setattr__(self, "block_kinds", MappingProxyType(dict(self.block_kinds)))
        object.__setattr__(self, "node_sets", MappingProxyType(node_sets))

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom, ``2 n_nodes`` (x and z per node)."""
        return 2 * self.n_nodes

    def dofs(self, node_ids: ArrayLike) -> NDArray[np.int64]:
        """Degrees of freedom of the given nodes, ``[2 i, 2 i + 1]`` per node, flattened.

        Parameters
        ----------
        node_ids : array_like of int
            Node indices.

        Returns
        -------
        ndarray of int, shape (2 len(node_ids),)
            Interleaved x and z dofs.
        """
        ids = np.asarray(node_ids, dtype=np.int64).reshape(-1)
        return np.stack([2 * ids, 2 * ids + 1], axis=1).reshape(-1)

    def element_dofs(self, block: str) -> NDArray[np.int64]:
        """Degrees of freedom of every element of a block, shape ``(ne, 2 nodes_per_element)``."""
        conn = self.blocks[block]
        return np.stack([2 * conn, 2 * conn + 1], axis=2).reshape(conn.shape[0], -1)


def _check_geometry(name: str, kind: str, coords: NDArray[np.float64]) -> None:
    if coords.shape[0] == 0:
        return
    if kind == "line2":
        lengths = np.linalg.norm(coords[:, 1] - coords[:, 0], axis=1)
        if np.any(lengths <= 0.0):
            bad = int(np.argmin(lengths))
            raise ValueError(f"block {name!r}: line2 element {bad} has zero length")
        return
    # corner Jacobians of a bilinear quad: cross product of the two edges leaving each corner
    following = np.roll(coords, -1, axis=1) - coords
    preceding = np.roll(coords, 1, axis=1) - coords
    cross = following[..., 0] * preceding[..., 1] - following[..., 1] * preceding[..., 0]
    scale = np.max(np.abs(coords), axis=(1, 2)) ** 2 + 1e-300
    if np.any(cross <= 1e-12 * scale[:, None]):
        bad = int(np.argmin(np.min(cross / scale[:, None], axis=1)))
        raise ValueError(
            f"block {name!r}: quad4 element {bad} is not counter-clockwise and convex "
            f"(corner Jacobians {cross[bad].tolist()} m^2 must all be > 0)"
        )


def rectangle(
    width: float,
    height: float,
    nx: int,
    nz: int,
    origin: tuple[float, float] = (0.0, 0.0),
) -> Mesh:
    """Structured quad4 mesh of a rectangle.

    Parameters
    ----------
    width, height : float
        Side lengths along x and z [m], > 0.
    nx, nz : int
        Number of elements along x and z, >= 1.
    origin : tuple of float, optional
        Lower-left corner (x, z) [m].

    Returns
    -------
    Mesh
        Block ``"domain"`` (quad4, ``nx * nz`` elements, counter-clockwise; element ``j nx + i``
        is column ``i``, row ``j``); node sets ``"left"``, ``"right"``, ``"bottom"``, ``"top"``.
        Node ``j (nx + 1) + i`` sits at ``origin + (width i / nx, height j / nz)``.
    """
    width = require_positive("width", width, "m")
    height = require_positive("height", height, "m")
    nx = _require_count("nx", nx)
    nz = _require_count("nz", nz)
    x = origin[0] + width * np.arange(nx + 1) / nx
    z = origin[1] + height * np.arange(nz + 1) / nz
    xx, zz = np.meshgrid(x, z)
    nodes = np.stack([xx.ravel(), zz.ravel()], axis=1)
    ids = np.arange((nx + 1) * (nz + 1)).reshape(nz + 1, nx + 1)
    quads = np.stack(
        [ids[:-1, :-1].ravel(), ids[:-1, 1:].ravel(), ids[1:, 1:].ravel(), ids[1:, :-1].ravel()],
        axis=1,
    )
    return Mesh(
        nodes=nodes,
        blocks={"domain": quads},
        block_kinds={"domain": "quad4"},
        node_sets={"left": ids[:, 0], "right": ids[:, -1], "bottom": ids[0], "top": ids[-1]},
    )


def annulus(inner_radius: float, outer_radius: float, n_theta: int, n_radial: int) -> Mesh:
    """Structured quad4 mesh of a full ring centred at the origin, periodic in theta.

    Parameters
    ----------
    inner_radius, outer_radius : float
        Radii [m], ``0 < inner_radius < outer_radius``.
    n_theta : int
        Elements around the circumference, >= 3 (a ring needs three sides to enclose area).
    n_radial : int
        Elements through the thickness, >= 1.

    Returns
    -------
    Mesh
        Node ``j n_theta + i`` sits at radius ``r_j`` (``j = 0`` inner) and angle
        ``theta_i = 2 pi i / n_theta`` measured from +x towards +z. Block ``"ring"`` (quad4,
        counter-clockwise); line2 block ``"outer_surface"`` ordered by increasing theta and line2
        block ``"inner_surface"`` ordered by decreasing theta: both are traversed with the ring on
        their left, so a positive :func:`~tiremodels.fe.elements.line2_pressure` pushes into the
        ring (external pressure on the tread, inflation pressure on the inner liner). Node sets
        ``"inner"`` and ``"outer"``.
    """
    inner_radius = require_positive("inner_radius", inner_radius, "m")
    outer_radius = require_positive("outer_radius", outer_radius, "m")
    if outer_radius <= inner_radius:
        raise ValueError(
            f"outer_radius = {outer_radius:.6g} m must be > inner_radius = {inner_radius:.6g} m"
        )
    n_theta = _require_count("n_theta", n_theta, 3)
    n_radial = _require_count("n_radial", n_radial)
    theta = 2.0 * math.pi * np.arange(n_theta) / n_theta
    radius = inner_radius + (outer_radius - inner_radius) * np.arange(n_radial + 1) / n_radial
    return polar_grid(radius, theta)


def polar_grid(radii: ArrayLike, angles: ArrayLike) -> Mesh:
    """Structured quad4 mesh of a full ring on given radii and angles (periodic in angle).

    Parameters
    ----------
    radii : array_like, shape (n_r,)
        Strictly increasing node radii [m], ``n_r >= 2``, the first > 0.
    angles : array_like, shape (n_theta,)
        Strictly increasing node angles [rad] in ``[0, 2 pi)``, measured from +x towards +z,
        ``n_theta >= 3``; the spacing may vary (refinement of a contact window).

    Returns
    -------
    Mesh
        As :func:`annulus`: node ``j n_theta + i`` at ``radii[j]`` and ``angles[i]``; block
        ``"ring"`` (quad4), line2 blocks ``"outer_surface"`` (increasing angle) and
        ``"inner_surface"`` (decreasing angle), both traversed with the ring on their left;
        node sets ``"inner"`` and ``"outer"``.
    """
    radius = np.asarray(radii, dtype=np.float64).reshape(-1)
    theta = np.asarray(angles, dtype=np.float64).reshape(-1)
    if radius.size < 2 or radius[0] <= 0.0 or np.any(np.diff(radius) <= 0.0):
        raise ValueError(f"radii = {radius.tolist()} must be >= 2 strictly increasing values > 0 m")
    if (
        theta.size < 3
        or np.any(np.diff(theta) <= 0.0)
        or theta[0] < 0.0
        or theta[-1] >= 2.0 * math.pi
    ):
        raise ValueError("angles must be >= 3 strictly increasing values in [0, 2 pi) rad")
    n_theta, n_radial = theta.size, radius.size - 1
    rr, tt = np.meshgrid(radius, theta, indexing="ij")
    nodes = np.stack([(rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel()], axis=1)
    ids = np.arange((n_radial + 1) * n_theta).reshape(n_radial + 1, n_theta)
    following = np.roll(ids, -1, axis=1)
    quads = np.stack(
        [
            ids[:-1].ravel(),
            ids[1:].ravel(),
            following[1:].ravel(),
            following[:-1].ravel(),
        ],
        axis=1,
    )
    outer = np.stack([ids[-1], following[-1]], axis=1)
    inner = np.stack([following[0], ids[0]], axis=1)
    return Mesh(
        nodes=nodes,
        blocks={"ring": quads, "outer_surface": outer, "inner_surface": inner},
        block_kinds={"ring": "quad4", "outer_surface": "line2", "inner_surface": "line2"},
        node_sets={"inner": ids[0], "outer": ids[-1]},
    )
