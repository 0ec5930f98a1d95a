"""Penalty contact of tread nodes with a road that flows through the spatial (ALE) mesh.

The mesh does not rotate (REFERENCE section 4): the contact window stays at the bottom of the
tire and the road moves through it. At time ``t`` the road point under the spatial position ``x``
has the road coordinate ``s = x + V t + x0`` and the surface lies at ``z = h(s) + road_offset``,
with ``h`` any :class:`~tiremodels.road.Road`. Every candidate node ``i`` at the current position
``(x_i, z_i)`` has the vertical gap

    g_i = z_i - h(x_i + V t + x0) - road_offset          (> 0 open, < 0 penetrating)

(``gap="vertical"``, the default) or, with ``gap="normal"``, the signed distance to the road
curve found by closest-point projection (see :meth:`RoadContact.gaps`). The node carries the
penalty normal force ``f_n,i = k_p <-g_i> L_i b`` [N] with the tributary length
``L_i`` [m] of the node along the reference surface and the out-of-plane thickness ``b`` [m]. The
residual contribution (``residual = internal - external``, as in
:mod:`tiremodels.fe.assembly`) is the gradient of the penalty energy
``Pi_c = 1/2 sum_i k_p L_i b <-g_i>^2``, so the tangent is symmetric and includes the road slope
and curvature. Optional regularised Coulomb friction acts along x (vertical gap) or along the road
tangent at the projection point (normal gap). Wheel plane: x forward, z up
(ISO-W), SI units; a positive vertical contact force ``F_z`` pushes the tire up (pressing).
Equations: ``docs/theory/fe_contact.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import (
    require_choice,
    require_finite,
    require_non_negative,
    require_positive,
)
from tiremodels.road import Road

__all__ = [
    "ContactState",
    "GapKind",
    "PenaltyKind",
    "RoadContact",
    "VerticalTerms",
    "contact_length",
    "contact_window",
    "tributary_lengths",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
PenaltyKind = Literal["per_length", "per_node"]
GapKind = Literal["vertical", "normal"]

#: Iteration cap of the closest-point projection; smooth roads need 2-4 iterations, a kink of a
#: piecewise-linear road about 30 (bisection of a bracket of width 2 |g_vertical|).
_PROJECTION_MAX_ITERATIONS = 60
#: Projection step [m] per (1 m + |s|) below which a node counts as converged. That last step is
#: still taken and the road evaluated there, so a Newton iterate ends ~(1e-10 m)^2 / R from s*.
_PROJECTION_TOLERANCE = 1e-10
#: Floor of ``1 - kappa g`` in the normal-gap tangent (reached only at a focal point of the road,
#: where the closest point is not unique).
_MIN_FOCAL_FACTOR = 1e-9


class _Projection(NamedTuple):
    """Closest points of the candidate nodes on the road curve (all arrays per candidate)."""

    coordinate: FloatArray  # road coordinate s* of the closest point [m]
    height: FloatArray  # h(s*) + road_offset [m]
    slope: FloatArray  # h'(s*) [-]
    curvature: FloatArray  # h''(s*) [1/m]
    gaps: FloatArray  # signed normal distance [m], < 0 penetrating


class ContactState(NamedTuple):
    """Contact contribution to the global system at one state.

    Attributes
    ----------
    residual : ndarray, shape (n_dofs,)
        Contribution to ``residual = internal - external`` [N]: minus the contact force on the tire.
    tangent : scipy.sparse.csr_matrix, shape (n_dofs, n_dofs)
        ``d residual / d u`` at fixed velocity [N/m] (normal part symmetric; friction adds an
        unsymmetric row). Its pattern holds the 2x2 block of every candidate node, active or not.
    velocity_tangent : scipy.sparse.csr_matrix or None
        ``d residual / d velocity`` [N s/m] of the friction force (None without friction): the
        x-x entry of each node (vertical gap) or its 2x2 block (normal gap).
    gaps : ndarray, shape (n_candidates,)
        Gaps ``g_i`` [m] of the candidate nodes (< 0 penetrating): vertical or normal, as chosen
        by :attr:`RoadContact.gap`.
    active : ndarray of bool, shape (n_candidates,)
        ``g_i < 0``.
    normal_forces : ndarray, shape (n_candidates,)
        ``f_n,i = k_p <-g_i> L_i b`` [N], >= 0: the vertical component of the node's normal force
        (vertical gap) or its magnitude along the unit road normal (normal gap).
    friction_forces : ndarray, shape (n_candidates,)
        Friction force on each node [N] (0 without friction): its x component (vertical gap) or
        its component along the unit road tangent ``(1, h') / sqrt(1 + h'^2)`` (normal gap).
    total_force : ndarray, shape (2,)
        Sum of the contact forces on the tire, ``(F_x, F_z)`` [N]; ``F_z > 0`` presses the tire up.
    """

    residual: FloatArray
    tangent: sp.csr_matrix
    velocity_tangent: sp.csr_matrix | None
    gaps: FloatArray
    active: NDArray[np.bool_]
    normal_forces: FloatArray
    friction_forces: FloatArray
    total_force: FloatArray


def tributary_lengths(
    reference_nodes: ArrayLike,
    nodes: ArrayLike,
    segments: ArrayLike | None = None,
) -> FloatArray:
    """Reference surface length attributed to each contact node [m].

    Parameters
    ----------
    reference_nodes : array_like, shape (n_nodes, 2)
        Reference coordinates of all mesh nodes [m].
    nodes : array_like of int, shape (n_candidates,)
        Candidate contact nodes.
    segments : array_like of int, shape (n_segments, 2), optional
        Line2 connectivity of the surface (e.g. the mesh block ``"outer_surface"``); each segment
        gives half its length to each of its two nodes. Without it, ``nodes`` is taken as an
        ordered open chain: interior nodes get half of both neighbouring spans, the two end nodes
        half of one span.

    Returns
    -------
    ndarray, shape (n_candidates,)
        Tributary lengths ``L_i`` [m]; they sum to the surface length they cover.
    """
    coords = np.asarray(reference_nodes, dtype=np.float64)
    ids = np.asarray(nodes, dtype=np.int64).reshape(-1)
    if segments is None:
        if ids.size < 2:
            raise ValueError("tributary_lengths needs >= 2 ordered nodes or the segments")
        spans = np.linalg.norm(np.diff(coords[ids], axis=0), axis=1)
        lengths = np.zeros(ids.size)
        lengths[:-1] += 0.5 * spans
        lengths[1:] += 0.5 * spans
        return lengths
    conn = np.asarray(segments, dtype=np.int64)
    if conn.ndim != 2 or conn.shape[1] != 2:
        raise ValueError(f"segments has shape {conn.shape}, expected (n_segments, 2)")
    spans = np.linalg.norm(coords[conn[:, 1]] - coords[conn[:, 0]], axis=1)
    per_node = np.bincount(
        conn.ravel(), weights=np.repeat(0.5 * spans, 2), minlength=coords.shape[0]
    )
    result = np.asarray(per_node[ids], dtype=np.float64)
    if np.any(result <= 0.0):
        missing = ids[result <= 0.0].tolist()
        raise ValueError(f"contact nodes {missing} lie on none of the segments")
    return result


def contact_window(
    reference_nodes: ArrayLike,
    candidates: ArrayLike,
    x_limits: tuple[float, float],
    z_max: float | None = None,
) -> IntArray:
    """The candidate nodes inside a fixed spatial window, ordered by increasing x.

    The ALE mesh does not rotate, so the window where the road can touch the tread is fixed in
    space (at the bottom of the tire) and may be meshed finely.

    Parameters
    ----------
    reference_nodes : array_like, shape (n_nodes, 2)
        Reference coordinates [m].
    candidates : array_like of int
        Nodes that may touch (e.g. the mesh node set ``"outer"``).
    x_limits : tuple of float
        ``(x_min, x_max)`` of the window [m].
    z_max : float, optional
        Keep only nodes with reference ``z <= z_max`` [m] (the lower half of a ring: ``0``).

    Returns
    -------
    ndarray of int
        Node indices in the window, sorted by reference x (an ordered chain along the bottom).
    """
    coords = np.asarray(reference_nodes, dtype=np.float64)
    ids = np.asarray(candidates, dtype=np.int64).reshape(-1)
    x_min, x_max = (require_finite("x_limits", value, "m") for value in x_limits)
    if not x_min < x_max:
        raise ValueError(f"x_limits = {x_limits} must satisfy x_min < x_max")
    keep = (coords[ids, 0] >= x_min) & (coords[ids, 0] <= x_max)
    if z_max is not None:
        keep &= coords[ids, 1] <= z_max
    selected = ids[keep]
    ordered: IntArray = selected[np.argsort(coords[selected, 0], kind="stable")].astype(np.int64)
    return ordered


def contact_length(x: ArrayLike, normal_forces: ArrayLike) -> float:
    """Hertz-equivalent contact length from the second moment of the normal forces [m].

    ``L = 4 sqrt(sum f_i (x_i - x_c)^2 / sum f_i)`` with the centre of pressure
    ``x_c = sum f_i x_i / sum f_i``. It equals the patch length ``2 a`` exactly for the elliptic
    (Hertz) pressure ``p ~ sqrt(a^2 - x^2)`` (``2 a / sqrt(3) * 2 sqrt(3) / 2 = 1.15 * 2 a`` for a
    uniform one) and, being an integral of the force distribution, converges smoothly with mesh
    refinement, where the edge of the active set moves by whole node spacings.

    Parameters
    ----------
    x : array_like, shape (n,)
        Current x of the contact nodes [m].
    normal_forces : array_like, shape (n,)
        Normal forces of the nodes [N], >= 0.

    Returns
    -------
    float
        Equivalent length [m]; 0 without contact.
    """
    xs = np.asarray(x, dtype=np.float64).reshape(-1)
    f = np.asarray(normal_forces, dtype=np.float64).reshape(-1)
    if xs.shape != f.shape:
        raise ValueError(f"x has shape {xs.shape}, normal_forces {f.shape}: they must match")
    total = float(f.sum())
    if total <= 0.0:
        return 0.0
    centre = float(f @ xs) / total
    return 4.0 * math.sqrt(float(f @ (xs - centre) ** 2) / total)


class VerticalTerms(NamedTuple):
    """Per-node terms of the vertical-gap contact (:meth:`RoadContact.vertical_terms`).

    ``r_x, r_z`` the residual (minus the contact force) [N]; ``k_xx, k_xz, k_zx, k_zz`` the 2x2
    tangent per node [N/m] (symmetric without friction); ``slip_damping`` the derivative of ``r_x``
    with respect to the node's x velocity [N s/m] (None without friction); ``gaps`` [m],
    ``normal`` and ``friction`` forces [N].
    """

    r_x: FloatArray
    r_z: FloatArray
    k_xx: FloatArray
    k_xz: FloatArray
    k_zx: FloatArray
    k_zz: FloatArray
    slip_damping: FloatArray | None
    gaps: FloatArray
    normal: FloatArray
    friction: FloatArray


@dataclass(frozen=True, eq=False)
class RoadContact:
    """Node-to-road penalty contact with a road profile moving through the spatial mesh.

    Parameters
    ----------
    road : Road
        Height profile ``h(s)`` [m] over the road coordinate ``s`` [m] (z up).
    nodes : array_like of int
        Candidate contact nodes (tread nodes in the contact window), ordered along the surface
        when ``segments`` is not given (see :func:`contact_window`).
    penalty : float
        Penalty stiffness ``k_p`` > 0. With ``penalty_kind="per_length"`` (default) in Pa/m
        (pressure per metre of penetration; node force ``k_p <-g> L_i b``), so the patch and its
        pressure converge with mesh refinement; with ``"per_node"`` in N/m per node
        (``k_p <-g>``).
    road_offset : float
        Height of the road's zero level in the mesh frame [m] (for a ring centred at the axle,
        ``-R + delta`` presses it down by ``delta``).
    speed : float
        Road speed ``V`` [m/s] through the mesh: the road moves towards -x at ``V`` (the wheel
        travels forward), so at time ``t`` spatial ``x`` sits over road coordinate
        ``s = x + V t + x0``.
    start : float
        Road coordinate ``x0`` [m] under ``x = 0`` at ``t = 0``.
    friction : float
        Regularised Coulomb coefficient ``mu`` >= 0 (-); 0 (default) is frictionless.
    slip_regularisation : float
        Slip velocity ``eps`` > 0 [m/s] of ``tanh(v_slip / eps)``.
    thickness : float
        Out-of-plane thickness ``b`` [m] of the 2-D slab (per-length penalty only).
    segments : array_like of int, shape (n_segments, 2), optional
        Line2 surface connectivity for the tributary lengths (e.g. the mesh block
        ``"outer_surface"``); default: ``nodes`` as an ordered chain.
    penalty_kind : {"per_length", "per_node"}
        Meaning of ``penalty``.
    slope_step : float
        Step ``delta`` [m] of the central differences that give the road slope ``h'`` and
        curvature ``h''`` from ``road.height`` (the :class:`~tiremodels.road.Road` protocol has no
        derivative). At kinks of piecewise-linear roads the slope is the average of both sides.
    gap : {"vertical", "normal"}
        Gap measure. ``"vertical"`` (default): ``g = z - h(s) - road_offset`` at the road point
        under the node. ``"normal"``: the signed distance from the node to the road curve by
        closest-point projection (:meth:`gaps`), with friction along the road tangent.
    penalty_smoothing : float
        Penetration ``s`` >= 0 [m] over which the penalty force is blended in quadratically
        (C1 law, see :meth:`_penalty`); 0 (default): the plain ``k_p <-g>``.

    Notes
    -----
    Vertical gap: for a road slope ``h'`` it equals the normal gap times ``sqrt(1 + h'^2)``, i.e.
    the normal gap to first order in the slope. The force is the gradient of the penalty energy,
    so it acts along the (unnormalised) road normal ``(-h', 1)``: its vertical component is
    ``f_n`` and its x component ``-h' f_n``.

    Normal gap: with the unit normal ``n = (-h', 1) / J`` and tangent ``t = (1, h') / J``,
    ``J = sqrt(1 + h'^2)``, and the signed curvature ``kappa = h'' / J^3`` [1/m] at the closest
    point, ``dg/dx = n`` and ``d2g/dx2 = -kappa / (1 - kappa g) t t^T``; the force on the tire is
    ``f_n n`` and the tangent ``c H n n^T + f_n kappa / (1 - kappa g) t t^T`` (``c`` the node
    stiffness, ``H = 1`` when active). Friction acts along ``t`` with the slip velocity
    ``t . (v + (V, 0))``. Equations: ``docs/theory/fe_contact.md``, section 5.

    ``nodes`` and ``segments`` are stored as read-only int arrays; instances compare by identity
    (use :func:`dataclasses.replace` to move the road, e.g. ``road_offset`` in a load ramp).
    """

    road: Road
    nodes: ArrayLike
    penalty: float
    road_offset: float = 0.0
    speed: float = 0.0
    start: float = 0.0
    friction: float = 0.0
    slip_regularisation: float = 0.01
    thickness: float = 1.0
    segments: ArrayLike | None = None
    penalty_kind: PenaltyKind = "per_length"
    slope_step: float = 1e-5
    penalty_smoothing: float = 0.0
    gap: GapKind = "vertical"
    _ids: IntArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.road, Road):
            raise ValueError(f"road = {self.road!r} must implement the Road protocol")
        ids = np.array(self.nodes, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            raise ValueError("nodes must hold at least one candidate contact node")
        if ids.min() < 0:
            raise ValueError(f"nodes must be >= 0 (min {ids.min()})")
        if np.unique(ids).size != ids.size:
            raise ValueError("nodes must not repeat a node")
        ids.setflags(write=False)
        object.__setattr__(self, "_ids", ids)
        object.__setattr__(self, "nodes", ids)
        if self.segments is not None:
            conn = np.array(self.segments, dtype=np.int64)
            if conn.ndim != 2 or conn.shape[1] != 2:
                raise ValueError(f"segments has shape {conn.shape}, expected (n_segments, 2)")
            conn.setflags(write=False)
            object.__setattr__(self, "segments", conn)
        require_positive("penalty", self.penalty, "Pa/m or N/m")
        require_finite("road_offset", self.road_offset, "m")
        require_finite("speed", self.speed, "m/s")
        require_finite("start", self.start, "m")
        require_non_negative("friction", self.friction)
        require_positive("slip_regularisation", self.slip_regularisation, "m/s")
        require_positive("thickness", self.thickness, "m")
        require_choice("penalty_kind", self.penalty_kind, ("per_length", "per_node"))
        require_positive("slope_step", self.slope_step, "m")
        require_non_negative("penalty_smoothing", self.penalty_smoothing, "m")
        require_choice("gap", self.gap, ("vertical", "normal"))

    # ---------------------------------------------------------------- kinematics

    def road_coordinate(self, x: ArrayLike, time: float) -> FloatArray:
        """Road coordinate ``s = x + V t + x0`` [m] under the spatial x [m] at ``time`` [s]."""
        return np.asarray(x, dtype=np.float64) + self.speed * float(time) + self.start

    def surface(self, x: ArrayLike, time: float) -> FloatArray:
        """Road surface height in the mesh frame, ``h(s) + road_offset`` [m], under spatial x."""
        return self.road.height(self.road_coordinate(x, time)) + self.road_offset

    def _road_profile(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Surface height ``h + road_offset`` [m], h' [-] and h'' [1/m] at road coordinates s."""
        heights = np.asarray(self.road.height(s), dtype=np.float64)
        return heights + self.road_offset, *self._slope_curvature(s, heights)

    def _slope_curvature(self, s: FloatArray, heights: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Slope h' [-] and curvature h'' [1/m] at road coordinates s, where h(s) = heights [m].

        Central differences over ``slope_step``, both sides in one road call.
        """
        d = self.slope_step
        sides = np.asarray(self.road.height(np.concatenate([s + d, s - d])), dtype=np.float64)
        h_plus, h_minus = sides[: s.size], sides[s.size :]
        return (h_plus - h_minus) / (2.0 * d), (h_plus - 2.0 * heights + h_minus) / d**2

    def gaps(self, positions: ArrayLike, time: float = 0.0) -> FloatArray:
        """Gaps of the candidate nodes [m], vertical or normal as chosen by :attr:`gap`.

        The normal gap is the signed distance from the node ``p = (x, z)`` to the road curve
        ``r(s) = (s - V t - x0, h(s) + road_offset)`` at its closest point ``s*``, found from
        ``F(s) = (p - r(s)) . r'(s) = 0`` by Newton's method safeguarded by bisection, starting
        at the vertical foot point ``s0 = x + V t + x0`` inside the bracket
        ``|s - s0| <= |g_vertical|`` (the closest point cannot be farther). Slopes are central
        differences, so a kink of a piecewise-linear road is a corner rounded over
        ``2 slope_step`` and a node facing it projects onto the corner. The gap is
        ``g = n . (p - r(s*))`` with the unit normal ``n = (-h', 1) / sqrt(1 + h'^2)``: negative
        below the road. The projection is local (the nearest point near the vertical foot); it is
        unique while ``|g|`` is below the road's radius of curvature.

        Parameters
        ----------
        positions : array_like, shape (n_nodes, 2)
            Current coordinates ``(x, z)`` [m] of all mesh nodes (reference + displacement).
        time : float
            Time [s].

        Returns
        -------
        ndarray, shape (n_candidates,)
            Vertical ``g_i = z_i - h(x_i + V t + x0) - road_offset`` or normal gaps [m]; < 0
            penetrating.
        """
        current = self._candidate_positions(positions)
        if self.gap == "normal":
            return self._project(current, time).gaps
        return current[:, 1] - self.surface(current[:, 0], time)

    def _project(self, current: FloatArray, time: float) -> _Projection:
        """Closest points of the nodes at ``current`` (shape (n, 2), [m]) on the road curve."""
        x, z = current[:, 0], current[:, 1]
        shift = self.speed * float(time) + self.start  # road coordinate under x = 0 [m]
        s = self.road_coordinate(x, time)  # start: the vertical foot point
        height, slope, curvature = (np.empty_like(s) for _ in range(3))
        lower, upper = np.empty_like(s), np.empty_like(s)
        step_before_last = np.full_like(s, math.inf)
        last_step = np.full_like(s, math.inf)
        pending = np.arange(s.size)
        for iteration in range(_PROJECTION_MAX_ITERATIONS):
            here = s[pending]
            h, hp, hpp = self._road_profile(here)
            height[pending], slope[pending], curvature[pending] = h, hp, hpp
            dx = x[pending] - (here - shift)  # node minus road point [m]
            dz = z[pending] - h
            if iteration == 0:
                reach = np.abs(dz)  # the vertical foot is |g_vertical| away
                lower[pending], upper[pending] = here - reach, here + reach
            stationarity = dx + dz * hp  # F = (p - r) . r' [m]; F > 0: s* lies ahead
            convexity = 1.0 + hp**2 - dz * hpp  # -dF/ds = d2(|p - r|^2 / 2)/ds2 [-]
            lo = np.where(stationarity > 0.0, here, lower[pending])
            hi = np.where(stationarity < 0.0, here, upper[pending])
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = stationarity / convexity
            tolerance = _PROJECTION_TOLERANCE * (1.0 + np.abs(here))
            # Newton if converged, or if it stays inside the bracket and halves the step before
            # last (rtsafe); else bisect (kinks, where F jumps, or a concave distance function)
            use_newton = (convexity > 0.0) & (
                (np.abs(newton) <= tolerance)
                | (
                    (here + newton > lo)
                    & (here + newton < hi)
                    & (np.abs(newton) <= 0.5 * np.abs(step_before_last[pending]))
                )
            )
            step = np.where(use_newton, newton, 0.5 * (lo + hi) - here)
            step = np.where(stationarity == 0.0, 0.0, step)
            done = (np.abs(step) <= tolerance) | (hi - lo <= tolerance)
            if iteration == _PROJECTION_MAX_ITERATIONS - 1:
                done[:] = True
            lower[pending], upper[pending] = lo, hi
            step_before_last[pending] = last_step[pending]
            last_step[pending] = step
            s[pending] = here + step
            moved = pending[done & (step != 0.0)]
            if moved.size:
                # take the last (small) step too and evaluate the road there, so that s*, the
                # profile and the gap belong together (Newton: the error is that step squared)
                h, hp, hpp = self._road_profile(s[moved])
                height[moved], slope[moved], curvature[moved] = h, hp, hpp
            pending = pending[~done]
            if pending.size == 0:
                break
        jacobian = np.sqrt(1.0 + slope**2)  # |r'(s*)|
        gaps = ((z - height) - (x - (s - shift)) * slope) / jacobian
        return _Projection(s, height, slope, curvature, gaps)

    def tributary(self, reference_nodes: ArrayLike) -> FloatArray:
        """Tributary lengths ``L_i`` [m] of the candidates (see :func:`tributary_lengths`)."""
        return tributary_lengths(reference_nodes, self._ids, self.segments)

    def node_stiffness(self, reference_nodes: ArrayLike) -> FloatArray:
        """Penalty stiffness of each candidate node, ``k_p L_i b`` or ``k_p`` [N/m]."""
        if self.penalty_kind == "per_node":
            return np.full(self._ids.size, float(self.penalty))
        return self.penalty * self.thickness * self.tributary(reference_nodes)

    def _candidate_positions(self, positions: ArrayLike) -> FloatArray:
        coords = np.asarray(positions, dtype=np.float64)
        if coords.ndim != 2 or coords.shape[1] != 2:
            raise ValueError(f"positions has shape {coords.shape}, expected (n_nodes, 2)")
        if self._ids.max() >= coords.shape[0]:
            raise ValueError(
                f"contact node {int(self._ids.max())} is outside the {coords.shape[0]} nodes"
            )
        result: FloatArray = coords[self._ids]
        return result

    # ---------------------------------------------------------------- forces

    def forces(
        self,
        u: ArrayLike,
        reference_nodes: ArrayLike,
        time: float = 0.0,
        velocity: ArrayLike | None = None,
    ) -> ContactState:
        """Contact residual, tangent and forces at the displacement ``u`` and ``time``.

        Parameters
        ----------
        u : array_like, shape (n_dofs,)
            Global displacement [m], node ``i`` at dofs ``2 i`` (x) and ``2 i + 1`` (z).
        reference_nodes : array_like, shape (n_nodes, 2)
            Reference coordinates [m] (``mesh.nodes``); current positions are ``X + u``.
        time : float
            Time [s] (positions the road, ``s = x + V t + x0``).
        velocity : array_like, shape (n_dofs,), optional
            Material velocity of the nodes in the spatial frame [m/s] (for the ALE mesh: the
            rigid-rotation velocity plus the deformation rate). Needed for friction only: the slip
            velocity is ``v_x + V`` (node minus road, the road moves at ``-V``), with the normal
            gap its component ``t . (v_x + V, v_z)`` along the unit road tangent ``t``. Without
            it the friction force is skipped (static solves).

        Returns
        -------
        ContactState
            Residual (``-`` contact force) [N], tangent [N/m], friction velocity tangent
            [N s/m], gaps [m], active set, normal and friction forces per node [N] and the total
            contact force on the tire ``(F_x, F_z)`` [N], ``F_z > 0`` pressing.
        """
        X = np.asarray(reference_nodes, dtype=np.float64)
        n_dofs = 2 * X.shape[0] if X.ndim == 2 else -1
        disp = np.asarray(u, dtype=np.float64).reshape(-1)
        if disp.shape != (n_dofs,):
            raise ValueError(f"u has shape {disp.shape}, expected ({n_dofs},)")
        ids = self._ids
        current = self._candidate_positions(X) + disp.reshape(-1, 2)[ids]
        stiffness = self.node_stiffness(X)
        node_velocity: FloatArray | None = None
        if self.friction > 0.0 and velocity is not None:
            vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
            if vel.shape != (n_dofs,):
                raise ValueError(f"velocity has shape {vel.shape}, expected ({n_dofs},)")
            node_velocity = vel.reshape(-1, 2)[ids]
        if self.gap == "normal":
            return self._normal_gap_state(current, time, stiffness, node_velocity, n_dofs)

        terms = self.vertical_terms(current, time, stiffness, node_velocity)
        velocity_tangent: sp.csr_matrix | None = None
        if terms.slip_damping is not None:
            velocity_tangent = sp.csr_matrix(
                (terms.slip_damping, (2 * ids, 2 * ids)), shape=(n_dofs, n_dofs)
            )
        r_x, r_z, k_xx, k_xz = terms.r_x, terms.r_z, terms.k_xx, terms.k_xz
        k_zx, k_zz = terms.k_zx, terms.k_zz
        gaps, normal, friction = terms.gaps, terms.normal, terms.friction
        return self._state(
            n_dofs,
            np.stack([r_x, r_z], axis=1),
            np.stack([np.stack([k_xx, k_xz], axis=1), np.stack([k_zx, k_zz], axis=1)], axis=1),
            velocity_tangent,
            gaps,
            normal,
            friction,
        )

    def vertical_terms(
        self,
        current: FloatArray,
        time: float,
        stiffness: FloatArray,
        node_velocity: FloatArray | None = None,
    ) -> VerticalTerms:
        """Per-node force and tangent terms of the vertical-gap contact (see :meth:`forces`).

        Parameters
        ----------
        current : ndarray, shape (n_candidates, 2)
            Current positions of the candidate nodes [m].
        time : float
            Time [s].
        stiffness : ndarray, shape (n_candidates,)
            Node penalty stiffness [N/m] (:meth:`node_stiffness`).
        node_velocity : ndarray, shape (n_candidates, 2), optional
            Material velocity of the nodes [m/s]; friction is skipped without it.

        Returns
        -------
        VerticalTerms
            Residual components [N], the 2x2 tangent per node [N/m], the friction velocity
            tangent on the x dofs [N s/m] (None without friction), gaps, normal and friction
            forces. A reduced model projects these on its basis without sparse matrices.
        """
        # the height at every node, the slope and the curvature only where a node is below the
        # road: elsewhere force and tangent are zero whatever they are (a third of the road
        # lookups, the hot spot of a reduced road run)
        road, heights, gaps = self._vertical_gaps(current, time)
        depth, on = self._penalty(gaps)
        normal = stiffness * depth
        slope = np.zeros(gaps.size)
        curvature = np.zeros(gaps.size)
        below = np.flatnonzero(depth > 0.0)
        if below.size:
            slope[below], curvature[below] = self._slope_curvature(road[below], heights[below])

        # normal part: r = -f_n (-h', 1) ; K = c H grad g grad g^T + f_n h'' e_x e_x^T
        r_x = normal * slope
        r_z = -normal
        k_xx = stiffness * on * slope**2 + normal * curvature
        k_xz = -stiffness * on * slope
        k_zx = k_xz
        k_zz = stiffness * on

        friction = np.zeros(gaps.size)
        slip_damping: FloatArray | None = None
        if node_velocity is not None:
            slip = node_velocity[:, 0] + self.speed
            shape = np.tanh(slip / self.slip_regularisation)
            friction = -self.friction * normal * shape
            r_x = r_x - friction
            # d f_n / d(x, z) = c H (h', -1); r_x += mu tanh * f_n
            k_xx = k_xx + self.friction * shape * stiffness * on * slope
            k_xz = k_xz - self.friction * shape * stiffness * on
            dr_dv = self.friction * normal * (1.0 - shape**2) / self.slip_regularisation
            slip_damping = dr_dv

        return VerticalTerms(r_x, r_z, k_xx, k_xz, k_zx, k_zz, slip_damping, gaps, normal, friction)

    def vertical_normal_forces(
        self, current: FloatArray, time: float, stiffness: FloatArray
    ) -> FloatArray:
        """Normal forces of the vertical-gap contact, without tangents or road slopes.

        The ``normal`` of :meth:`vertical_terms` for a sample's contact force, from one road
        lookup instead of two.

        Parameters
        ----------
        current : ndarray, shape (n_candidates, 2)
            Current positions of the candidate nodes [m].
        time : float
            Time [s].
        stiffness : ndarray, shape (n_candidates,)
            Node penalty stiffness [N/m] (:meth:`node_stiffness`).

        Returns
        -------
        ndarray, shape (n_candidates,)
            Normal force of every candidate node [N], >= 0.
        """
        gaps = self._vertical_gaps(current, time)[2]
        normal: FloatArray = stiffness * self._penalty(gaps)[0]
        return normal

    def _vertical_gaps(
        self, current: FloatArray, time: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Road coordinates [m], road heights [m] and vertical gaps [m] under the nodes."""
        road = self.road_coordinate(current[:, 0], time)
        heights = np.asarray(self.road.height(road), dtype=np.float64)
        return road, heights, current[:, 1] - (heights + self.road_offset)

    def _normal_gap_state(
        self,
        current: FloatArray,
        time: float,
        stiffness: FloatArray,
        node_velocity: FloatArray | None,
        n_dofs: int,
    ) -> ContactState:
        """:meth:`forces` with the normal gap (``docs/theory/fe_contact.md``, section 5)."""
        foot = self._project(current, time)
        gaps = foot.gaps
        depth, on = self._penalty(gaps)
        normal = stiffness * depth  # f_n, along the unit normal [N]
        jacobian = np.sqrt(1.0 + foot.slope**2)
        unit_normal = np.stack([-foot.slope, np.ones_like(foot.slope)], axis=1) / jacobian[:, None]
        unit_tangent = np.stack([np.ones_like(foot.slope), foot.slope], axis=1) / jacobian[:, None]
        kappa = foot.curvature / jacobian**3  # signed curvature [1/m]
        # d2g/dx2 = -beta t t^T; 1 - kappa g > 0 at every closest point (a distance minimum)
        beta = kappa / np.maximum(1.0 - kappa * gaps, _MIN_FOCAL_FACTOR)
        nn = np.einsum("ni,nj->nij", unit_normal, unit_normal)
        tt = np.einsum("ni,nj->nij", unit_tangent, unit_tangent)

        # r = -f_n n ; K = c H n n^T + f_n beta t t^T
        residual = -normal[:, None] * unit_normal
        tangent = (stiffness * on)[:, None, None] * nn + (normal * beta)[:, None, None] * tt

        friction = np.zeros(gaps.size)
        velocity_tangent: sp.csr_matrix | None = None
        if node_velocity is not None:
            relative = node_velocity + np.array([self.speed, 0.0])  # node minus road point [m/s]
            slip = np.einsum("ni,ni->n", unit_tangent, relative)
            shape = np.tanh(slip / self.slip_regularisation)
            d_shape = (1.0 - shape**2) / self.slip_regularisation  # [s/m]
            mu = self.friction
            friction = -mu * normal * shape  # along t [N]
            residual = residual - friction[:, None] * unit_tangent
            # d(mu f_n S t)/dx: f_n via g, t and the slip via dt/dx = beta n t^T
            tn = np.einsum("ni,nj->nij", unit_tangent, unit_normal)
            approach = np.einsum("ni,ni->n", unit_normal, relative)  # (v - v_road) . n [m/s]
            tangent = tangent + (
                (-mu * shape * stiffness * on)[:, None, None] * tn
                + (mu * normal * shape * beta)[:, None, None] * tn.transpose(0, 2, 1)
                + (mu * normal * d_shape * approach * beta)[:, None, None] * tt
            )
            velocity_tangent = self._block_matrix(
                n_dofs, (mu * normal * d_shape)[:, None, None] * tt
            )

        return self._state(n_dofs, residual, tangent, velocity_tangent, gaps, normal, friction)

    def penalty_slope(self, gaps: ArrayLike) -> FloatArray:
        """Slope ``phi'``: ``d f_n / d(-g)`` per node stiffness [-] at ``gaps`` [m]."""
        return self._penalty(np.asarray(gaps, dtype=np.float64))[1]

    def _penalty(self, gaps: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Effective penetration ``phi(-g)`` [m] and its slope ``phi'`` [-] of the penalty law.

        Without smoothing ``phi(d) = <d>``; with ``penalty_smoothing = s > 0`` the law is C1:
        ``d^2 / (2 s)`` for ``0 < d < s`` and ``d - s / 2`` beyond, so the force grows smoothly
        from zero as a node touches the road (Newton does not cycle between touching and not).
        """
        depth = -gaps
        smoothing = self.penalty_smoothing
        if smoothing <= 0.0:
            return np.maximum(depth, 0.0), (depth > 0.0).astype(np.float64)
        slope = np.clip(depth / smoothing, 0.0, 1.0)
        effective = np.where(
            depth < smoothing, 0.5 * slope * np.maximum(depth, 0.0), depth - 0.5 * smoothing
        )
        return effective, slope

    def _block_matrix(self, n_dofs: int, blocks: FloatArray) -> sp.csr_matrix:
        """Sparse matrix from one 2x2 block per candidate node (shape (n_candidates, 2, 2))."""
        dofs = np.stack([2 * self._ids, 2 * self._ids + 1], axis=1)
        rows = np.broadcast_to(dofs[:, :, None], blocks.shape).ravel()
        cols = np.broadcast_to(dofs[:, None, :], blocks.shape).ravel()
        return sp.csr_matrix((blocks.ravel(), (rows, cols)), shape=(n_dofs, n_dofs))

    def _state(
        self,
        n_dofs: int,
        residual_blocks: FloatArray,
        tangent_blocks: FloatArray,
        velocity_tangent: sp.csr_matrix | None,
        gaps: FloatArray,
        normal: FloatArray,
        friction: FloatArray,
    ) -> ContactState:
        """Scatter the per-node residuals (n, 2) and tangents (n, 2, 2) into a ContactState."""
        ids = self._ids
        residual = np.zeros(n_dofs)
        residual[2 * ids] = residual_blocks[:, 0]
        residual[2 * ids + 1] = residual_blocks[:, 1]
        total = np.array([-float(residual_blocks[:, 0].sum()), -float(residual_blocks[:, 1].sum())])
        return ContactState(
            residual=residual,
            tangent=self._block_matrix(n_dofs, tangent_blocks),
            velocity_tangent=velocity_tangent,
            gaps=gaps,
            active=gaps < 0.0,
            normal_forces=normal,
            friction_forces=friction,
            total_force=total,
        )

    def patch_extent(self, positions: ArrayLike, time: float = 0.0) -> tuple[float, float]:
        """Spatial x interval [m] where the road is penetrated, from the gaps between nodes.

        The gap is interpolated linearly along the ordered candidates (their order in ``nodes``);
        the patch runs between the outermost sign changes, so its length converges with mesh
        refinement instead of jumping by whole node spacings.

        Parameters
        ----------
        positions : array_like, shape (n_nodes, 2)
            Current coordinates [m] of all mesh nodes.
        time : float
            Time [s].

        Returns
        -------
        tuple of float
            ``(x_rear, x_front)`` [m]; ``(nan, nan)`` without contact.
        """
        x = self._candidate_positions(positions)[:, 0]
        g = self.gaps(positions, time)
        inside = np.flatnonzero(g < 0.0)
        if inside.size == 0:
            return (math.nan, math.nan)
        ends = []
        for index, neighbour in ((inside[0], inside[0] - 1), (inside[-1], inside[-1] + 1)):
            if 0 <= neighbour < g.size:
                weight = g[index] / (g[index] - g[neighbour])
                ends.append(float(x[index] + weight * (x[neighbour] - x[index])))
            else:
                ends.append(float(x[index]))
        return (min(ends), max(ends))
