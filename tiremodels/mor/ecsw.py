"""Energy-conserving sampling and weighting (ECSW) of finite elements for hyper-reduction.

A reduced model ``u ~ V q`` needs the reduced internal force ``V^T r(V q) = sum_e V^T r_e(V q)``,
a sum over all elements. ECSW (Farhat, Avery, Chapman, Cortial 2014; Farhat, Chapman, Avery 2015)
replaces it by a weighted sum over a few sampled elements, ``sum_e xi_e V^T r_e``, with weights
``xi >= 0`` trained on a set of states ``u_1 .. u_s``. The training matrix ``G`` has one column
per element and one block of ``k`` rows per training state,

    G[j k : (j + 1) k, e] = V^T r_e(u_j),        b = G 1   (the full model's reduced forces),

and the weights solve ``min ||xi||_0`` subject to ``||G xi - b||_2 <= tau ||b||_2``, ``xi >= 0``.
Non-negative weights on whole elements keep the reduced force the gradient of a weighted energy,
which is what makes the hyper-reduced model stable. Equations: ``docs/theory/mem.md``, section 3.

Two solvers of that sparse problem:

* :func:`ecsw_nnls`, the greedy sparse non-negative least squares of ECSW, a Lawson-Hanson
  active-set variant: add the element whose column correlates most with the residual, solve the
  NNLS on the active columns, drop the zero weights, repeat until the tolerance is met. SciPy has
  no sparse / early-stopping NNLS (:func:`scipy.optimize.nnls` always solves the full problem to
  optimality, which selects up to ``min(rows, columns)`` elements and ignores ``tau``), so the
  outer greedy loop is written here; every inner solve on the active set is
  :func:`scipy.optimize.nnls`.
* :func:`ecsw_lp`, the L1 relaxation used by MEM: minimise ``sum(xi)`` subject to
  ``|G xi - b| <= tau |b|`` componentwise (``G xi = b`` when ``tau = 0``), solved by
  :func:`scipy.optimize.linprog` with HiGHS. A vertex solution has at most as many non-zero
  weights as ``G`` has rows, so the sampled set size is known before training.

:func:`training_matrix` builds ``G`` and ``b`` from an :class:`~tiremodels.fe.assembly.Assembler`,
and :meth:`SamplingResult.per_group` turns the sampled global columns back into the per-group
``elements`` and ``weights`` that :meth:`~tiremodels.fe.assembly.Assembler.assemble` takes.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_non_negative, require_positive
from tiremodels.fe.assembly import Assembler

__all__ = [
    "SamplingError",
    "SamplingMethod",
    "SamplingResult",
    "ecsw_lp",
    "ecsw_nnls",
    "ecsw_per_group",
    "tangent_training_matrix",
    "training_matrix",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
SamplingMethod = Literal["nnls", "lp"]

#: A greedy step must lower ``||r||`` by at least this fraction, else the NNLS has stalled.
MIN_DECREASE = 1e-12
#: HiGHS primal feasibility tolerance on the LP scaled to ``max |b| = 1``.
LP_FEASIBILITY = 1e-10
#: LP weights below this fraction of the largest weight are degenerate basic values: dropped.
LP_ZERO_WEIGHT = 1e-12


@dataclass(frozen=True, eq=False)
class SamplingResult:
    """Sampled elements and weights of an ECSW / MEM training.

    Attributes
    ----------
    elements : ndarray of int, shape (n_sampled,)
        Sampled columns of ``G`` (global element indices in the concatenated group numbering of
        :func:`training_matrix`), sorted ascending.
    weights : ndarray of float, shape (n_sampled,)
        Weight of every sampled element [-], > 0, aligned with ``elements``.
    relative_residual : float
        Reached accuracy ``||G xi - b||_2 / ||b||_2`` [-] (0 when ``b = 0``).
    tolerance : float
        Requested accuracy ``tau`` [-].
    iterations : int
        Greedy steps (NNLS) or simplex / interior-point iterations reported by HiGHS (LP).
    method : {"nnls", "lp"}
        Solver that produced the weights.
    wall_time : float
        Wall-clock time of the solve [s].
    n_columns : int
        Number of candidate elements (columns of ``G``).
    """

    elements: IntArray
    weights: FloatArray
    relative_residual: float
    tolerance: float
    iterations: int
    method: SamplingMethod
    wall_time: float
    n_columns: int

    def __post_init__(self) -> None:
        elements = np.array(self.elements, dtype=np.int64).reshape(-1)
        weights = np.array(self.weights, dtype=np.float64).reshape(-1)
        if elements.shape != weights.shape:
            raise ValueError(f"weights has {weights.size} entries, elements has {elements.size}")
        order = np.argsort(elements, kind="stable")
        elements, weights = elements[order], weights[order]
        if elements.size and (
            elements[0] < 0 or elements[-1] >= self.n_columns or np.any(np.diff(elements) == 0)
        ):
            raise ValueError(f"elements must be distinct indices in [0, {self.n_columns - 1}]")
        elements.setflags(write=False)
        weights.setflags(write=False)
        object.__setattr__(self, "elements", elements)
        object.__setattr__(self, "weights", weights)

    @property
    def n_elements(self) -> int:
        """Number of sampled elements."""
        return int(self.elements.size)

    def per_group(self, groups: Mapping[str, int]) -> dict[str, tuple[IntArray, FloatArray]]:
        """Split the sampled global columns into per-group element indices and weights.

        Parameters
        ----------
        groups : Mapping[str, int]
            Number of elements of every group, in the column order of ``G`` (the ``layout`` of
            :func:`training_matrix`); the counts must add up to ``n_columns``.

        Returns
        -------
        dict[str, tuple[ndarray of int, ndarray of float]]
            ``{group: (indices within the group, weights)}`` for every group, empty arrays for a
            group with no sampled element (so :meth:`~tiremodels.fe.assembly.Assembler.assemble`
            skips it). Pass ``elements={g: i for g, (i, w) in split.items()}`` and
            ``weights={g: w for g, (i, w) in split.items()}``; groups not in ``groups`` (e.g.
            contact kept on all elements) are then assembled in full.

        Raises
        ------
        ValueError
            If a count is negative or the counts do not add up to ``n_columns``.
        """
        names = list(groups)
        counts = np.array([groups[name] for name in names], dtype=np.int64)
        if np.any(counts < 0) or int(counts.sum()) != self.n_columns:
            raise ValueError(
                f"groups = {dict(groups)} must hold element counts >= 0 adding up to "
                f"n_columns = {self.n_columns}"
            )
        ends = np.cumsum(counts)
        starts = ends - counts
        lows = np.searchsorted(self.elements, starts)
        highs = np.searchsorted(self.elements, ends)
        return {
            name: (self.elements[low:high] - start, self.weights[low:high])
            for name, start, low, high in zip(names, starts, lows, highs, strict=True)
        }


class SamplingError(RuntimeError):
    """The element sampling did not reach the requested accuracy.

    Attributes
    ----------
    reason : str
        Why it stopped (stall, ``max_elements`` reached, LP status).
    relative_residual : float
        Best accuracy ``||G xi - b|| / ||b||`` reached [-] (NaN if the solver gave none).
    tolerance : float
        Requested accuracy [-].
    best : SamplingResult or None
        The last iterate (NNLS), for inspection or a looser acceptance.
    """

    def __init__(
        self,
        method: SamplingMethod,
        reason: str,
        *,
        relative_residual: float,
        tolerance: float,
        best: SamplingResult | None = None,
    ) -> None:
        count = "" if best is None else f" with {best.n_elements} elements"
        super().__init__(
            f"ECSW {method} failed{count}: {reason}; reached relative residual "
            f"{relative_residual:.3e}, tolerance {tolerance:.3e}"
        )
        self.reason = reason
        self.relative_residual = relative_residual
        self.tolerance = tolerance
        self.best = best


def _check_problem(G: ArrayLike, b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    matrix = np.asarray(G, dtype=np.float64)
    if matrix.ndim != 2 or matrix.shape[0] < 1 or matrix.shape[1] < 1:
        raise ValueError(f"G has shape {matrix.shape}, expected (n_rows >= 1, n_elements >= 1)")
    rhs = np.asarray(b, dtype=np.float64)
    if rhs.shape != (matrix.shape[0],):
        raise ValueError(f"b has shape {rhs.shape}, expected ({matrix.shape[0]},) like G's rows")
    if not np.all(np.isfinite(matrix)):
        raise ValueError("G must hold finite values")
    if not np.all(np.isfinite(rhs)):
        raise ValueError("b must hold finite values")
    return matrix, rhs


def _relative(residual: FloatArray, norm_b: float) -> float:
    return float(np.linalg.norm(residual) / norm_b) if norm_b > 0 else 0.0


def ecsw_nnls(
    G: ArrayLike,
    b: ArrayLike,
    tolerance: float,
    *,
    max_elements: int | None = None,
) -> SamplingResult:
    """Sparse non-negative weights by the greedy NNLS of ECSW (Lawson-Hanson active set).

    Starting from ``xi = 0``, every step adds the element ``e`` with the largest positive
    ``(G^T r)_e`` (``r = b - G xi``, the steepest descent direction of ``||r||^2 / 2`` among
    the inactive weights), solves :func:`scipy.optimize.nnls` on the active columns and drops the
    weights that came out zero, until ``||r||_2 <= tolerance ||b||_2``. Since every inner NNLS is
    optimal on its active set, a positive ``(G^T r)_e`` guarantees a strict decrease of
    ``||r||``, so the loop cannot cycle.

    Parameters
    ----------
    G : array_like, shape (n_rows, n_elements)
        Training matrix: column ``e`` holds element ``e``'s reduced forces over the training
        states (units of force [N], or [-] when normalised).
    b : array_like, shape (n_rows,)
        Target, normally ``G 1``.
    tolerance : float
        Relative accuracy ``tau`` > 0 [-] (typically 1e-3 .. 1e-6).
    max_elements : int, optional
        Most elements the sampled set may hold; default ``n_elements``.

    Returns
    -------
    SamplingResult
        ``method = "nnls"``; ``iterations`` = greedy steps.

    Raises
    ------
    ValueError
        If ``G`` or ``b`` have wrong shapes or non-finite values, ``tolerance`` is not > 0 or
        ``max_elements`` is not a positive integer.
    SamplingError
        If no element decreases the residual any more (stall) or ``max_elements`` would be
        exceeded before the tolerance is met; it names the accuracy reached and carries the
        last iterate as ``best``.
    """
    start_time = time.perf_counter()
    matrix, rhs = _check_problem(G, b)
    tau = require_positive("tolerance", tolerance)
    n_columns = matrix.shape[1]
    if max_elements is None:
        limit = n_columns
    elif isinstance(max_elements, bool) or not isinstance(max_elements, int | np.integer):
        raise ValueError(f"max_elements = {max_elements!r} must be an integer >= 1")
    elif max_elements < 1:
        raise ValueError(f"max_elements = {max_elements} must be >= 1")
    else:
        limit = int(max_elements)

    norm_b = float(np.linalg.norm(rhs))
    target = tau * norm_b
    active = np.zeros(0, dtype=np.int64)
    xi = np.zeros(0)
    residual = rhs.copy()
    norm_r = norm_b
    iterations = 0

    def result() -> SamplingResult:
        return SamplingResult(
            elements=active,
            weights=xi,
            relative_residual=_relative(residual, norm_b),
            tolerance=tau,
            iterations=iterations,
            method="nnls",
            wall_time=time.perf_counter() - start_time,
            n_columns=n_columns,
        )

    def fail(reason: str) -> SamplingError:
        best = result()
        return SamplingError(
            "nnls", reason, relative_residual=best.relative_residual, tolerance=tau, best=best
        )

    # every step strictly lowers ||r||, so no active set repeats; the bound only guards
    # against round-off cycling
    max_iterations = 3 * n_columns + 10
    while norm_r > target:
        if iterations >= max_iterations:
            raise fail(f"no convergence in {max_iterations} greedy steps")
        correlation = matrix.T @ residual
        correlation[active] = -np.inf
        candidate = int(np.argmax(correlation))
        if not correlation[candidate] > 0.0:
            raise fail("stalled: no element correlates positively with the residual")
        if active.size >= limit:
            raise fail(f"max_elements = {limit} reached")
        trial = np.append(active, candidate)
        try:
            weights, _ = scipy.optimize.nnls(matrix[:, trial], rhs, maxiter=10 * trial.size + 50)
        except RuntimeError as error:
            raise fail(f"inner NNLS failed ({error})") from error
        keep = weights > 0.0
        trial_xi = weights[keep]
        trial_active = trial[keep]
        trial_residual = rhs - matrix[:, trial_active] @ trial_xi
        trial_norm = float(np.linalg.norm(trial_residual))
        if trial_norm >= (1.0 - MIN_DECREASE) * norm_r:
            raise fail("stalled: adding the best element no longer decreases the residual")
        active, xi, residual, norm_r = trial_active, trial_xi, trial_residual, trial_norm
        iterations += 1
    return result()


def ecsw_lp(G: ArrayLike, b: ArrayLike, tolerance: float) -> SamplingResult:
    """Sparse non-negative weights by the L1 / linear-programming relaxation (MEM).

    Solves ``min sum(xi)`` subject to ``-tau |b| <= G xi - b <= tau |b|`` componentwise and
    ``xi >= 0`` (the equality-constrained ``G xi = b`` when ``tolerance = 0``) with
    :func:`scipy.optimize.linprog` (``method="highs"``), on the problem scaled to
    ``max |b| = 1``. HiGHS returns a basic (vertex) solution, which has at most ``n_rows``
    non-zero weights: the sampled set size is bounded before training. The componentwise bound
    implies ``||G xi - b||_2 <= tau ||b||_2`` up to the LP feasibility tolerance; the reported
    ``relative_residual`` is recomputed from the returned weights.

    Parameters
    ----------
    G : array_like, shape (n_rows, n_elements)
        Training matrix (see :func:`ecsw_nnls`).
    b : array_like, shape (n_rows,)
        Target, normally ``G 1``.
    tolerance : float
        Relative componentwise accuracy ``tau`` >= 0 [-].

    Returns
    -------
    SamplingResult
        ``method = "lp"``; ``iterations`` = HiGHS iterations.

    Raises
    ------
    ValueError
        If ``G`` or ``b`` have wrong shapes or non-finite values or ``tolerance`` < 0.
    SamplingError
        If HiGHS reports the LP infeasible or fails (``b`` outside the cone of ``G``'s columns).
    """
    start_time = time.perf_counter()
    matrix, rhs = _check_problem(G, b)
    tau = require_non_negative("tolerance", tolerance)
    n_columns = matrix.shape[1]
    scale = float(np.max(np.abs(rhs)))
    norm_b = float(np.linalg.norm(rhs))
    if scale == 0.0:
        elapsed = time.perf_counter() - start_time
        return SamplingResult(
            np.zeros(0, np.int64), np.zeros(0), 0.0, tau, 0, "lp", elapsed, n_columns
        )
    scaled, target = matrix / scale, rhs / scale
    slack = tau * np.abs(target)
    inequality = tau > 0.0  # tau = 0: the equality-constrained form G xi = b
    solution = scipy.optimize.linprog(
        np.ones(n_columns),
        A_ub=np.vstack([scaled, -scaled]) if inequality else None,
        b_ub=np.concatenate([target + slack, slack - target]) if inequality else None,
        A_eq=None if inequality else scaled,
        b_eq=None if inequality else target,
        bounds=(0.0, None),
        method="highs",
        options={"primal_feasibility_tolerance": LP_FEASIBILITY},
    )
    if solution.status != 0 or solution.x is None:
        raise SamplingError(
            "lp",
            f"linprog status {solution.status}: {solution.message}",
            relative_residual=float("nan"),
            tolerance=tau,
        )
    x = np.asarray(solution.x, dtype=np.float64)
    keep = x > LP_ZERO_WEIGHT * float(np.max(x, initial=0.0))
    elements = np.flatnonzero(keep).astype(np.int64)
    weights = x[keep]
    residual = rhs - matrix[:, elements] @ weights
    return SamplingResult(
        elements=elements,
        weights=weights,
        relative_residual=_relative(residual, norm_b),
        tolerance=tau,
        iterations=int(solution.nit),
        method="lp",
        wall_time=time.perf_counter() - start_time,
        n_columns=n_columns,
    )


def _training_states(states: Sequence[ArrayLike] | ArrayLike, n_dofs: int) -> FloatArray:
    """The training states as an (n_states, n_dofs) array; ``ValueError`` on a wrong shape."""
    U = np.asarray(states, dtype=np.float64)
    if U.ndim == 1:
        U = U[None, :]
    if U.ndim != 2 or U.shape[0] < 1 or U.shape[1] != n_dofs:
        raise ValueError(f"states has shape {U.shape}, expected (n_states >= 1, {n_dofs})")
    return U


def _group_names(assembler: Assembler, groups: Sequence[str] | None) -> list[str]:
    """The groups to sample (default all); ``ValueError`` for unknown or repeated names."""
    names = list(assembler.groups) if groups is None else list(groups)
    unknown = [name for name in names if name not in assembler.groups]
    if unknown:
        raise ValueError(f"groups {unknown} not in the assembler's {sorted(assembler.groups)}")
    if len(set(names)) != len(names) or not names:
        raise ValueError(f"groups = {names} must name each group once, at least one")
    return names


def _reference_state(reference: ArrayLike | None, n_dofs: int) -> FloatArray | None:
    """``u_ref`` as an (n_dofs,) array, or None; ``ValueError`` on a wrong shape."""
    if reference is None:
        return None
    base = np.asarray(reference, dtype=np.float64)
    if base.shape != (n_dofs,):
        raise ValueError(f"reference has shape {base.shape}, expected ({n_dofs},)")
    return base


def training_matrix(
    assembler: Assembler,
    basis: ArrayLike,
    states: Sequence[ArrayLike] | ArrayLike,
    groups: Sequence[str] | None = None,
    *,
    normalize: bool = False,
    reference: ArrayLike | None = None,
    linearised: bool = False,
) -> tuple[FloatArray, FloatArray, dict[str, int]]:
    """ECSW training matrix ``G`` and target ``b = G 1`` of an assembler's element groups.

    Column ``e`` of group ``g`` (columns concatenated in the order of ``groups``) and the row
    block of training state ``j`` hold ``G[j k : (j + 1) k, e] = V^T r_e(u_j)``, the element's
    residual (internal minus external force, e.g. minus the follower pressure load) scattered to
    its global dofs and projected on the basis. Groups left out of ``groups`` (e.g. contact,
    kept on all potential contact elements) are not sampled and stay fully assembled.

    Parameters
    ----------
    assembler : Assembler
        The full model's element groups.
    basis : array_like, shape (n_dofs, k)
        Reduced basis ``V`` [-], dense, full column rank (e.g. the mass-orthonormal vectors of
        :mod:`tiremodels.mor.basis`); the reduced force is the Galerkin projection ``V^T r``.
    states : sequence of array_like, shape (n_dofs,) each, or array_like (n_states, n_dofs)
        Training displacements ``u_j`` [m], one per row.
    groups : sequence of str, optional
        Groups to sample, default all groups of ``assembler`` in their order.
    normalize : bool, optional
        Divide state ``j``'s row block (and so ``b_j``) by ``||b_j||_2``, the norm of the full
        reduced force in that state, so every training state weighs equally: the constraint
        ``||G xi - b|| <= tau ||b||`` then bounds the root-mean-square of the per-state relative
        errors by ``tau``. Without it, states with large forces dominate. Then ``G`` is
        dimensionless [-].
    reference : array_like, shape (n_dofs,), optional
        Train the force increments ``V^T (r_e(u_j) - r_e(u_ref))`` instead of the forces: the
        reduced model then evaluates ``V^T r(u_ref) + sum_e xi_e V^T (r_e(u) - r_e(u_ref))``.
        In an inflated, loaded tire the element forces (pressure, membrane tension, prestressed
        rubber) nearly cancel; their increments do not, so the sampling stays accurate.
    linearised : bool, optional
        With ``reference``: train the nonlinear remainder of the increments,
        ``V^T (r_e(u_j) - r_e(u_ref) - K_e(u_ref) (u_j - u_ref))``, for a reduced model that
        projects the linear part ``V^T K(u_ref) V`` exactly (the ``"remainder"`` form of
        :class:`~tiremodels.mor.reduced.ProjectedForces`). Where the tire deforms little from
        ``u_ref`` the remainder vanishes, so few elements away from the contact patch are
        needed. With ``normalize``, each state's block is divided by the norm of its full
        force increment (not of the remainder): the increments then have unit norm, and a
        tolerance relative to ``sqrt(n_states)`` is one relative to the increments.

    Returns
    -------
    G : ndarray, shape (k n_states, n_elements)
        Training matrix [N] (or [-] when normalised), state-major rows.
    b : ndarray, shape (k n_states,)
        ``G 1``, the full model's reduced forces [N] (or [-]).
    layout : dict[str, int]
        Element count of every sampled group in column order; pass it to
        :meth:`SamplingResult.per_group`.

    Raises
    ------
    ValueError
        If the basis or the states do not match the assembler's dofs, a group is unknown or
        repeated, there are no states, or (``normalize``) a state's reduced forces cancel
        (``||b_j|| <= 1e-12 ||G_j||``, e.g. an equilibrium of the sampled forces alone), or
        ``linearised`` is asked without ``reference``.
    """
    V = np.asarray(basis, dtype=np.float64)
    n_dofs = assembler.n_dofs
    if V.ndim != 2 or V.shape[0] != n_dofs or V.shape[1] < 1:
        raise ValueError(f"basis has shape {V.shape}, expected ({n_dofs}, k >= 1)")
    U = _training_states(states, n_dofs)
    names = _group_names(assembler, groups)

    if linearised and reference is None:
        raise ValueError("linearised=True needs the reference state the increments start from")
    base = _reference_state(reference, n_dofs)

    k, n_states = V.shape[1], U.shape[0]
    blocks = []
    increments = np.zeros((n_states, k))  # the full reduced force (increment) of every state
    increment_sizes = np.zeros(n_states)  # sum over elements of ||V_e^T r_e||^2
    for name in names:
        dofs = assembler.mesh.element_dofs(assembler.groups[name].block)
        projector = V[dofs]  # (ne, n_dof_e, k): the basis rows of every element's dofs
        residuals = np.stack(
            [assembler.element_arrays(name, u, tangent=False).residual for u in U]
        )  # (n_states, ne, n_dof_e)
        if base is not None:
            at_base = assembler.element_arrays(name, base, tangent=linearised)
            residuals -= at_base.residual[None]
        projected = np.einsum("eik,sei->ske", projector, residuals)  # (n_states, k, ne)
        increments += projected.sum(axis=2)
        increment_sizes += np.einsum("ske,ske->s", projected, projected)
        if linearised:
            assert base is not None and at_base.tangent is not None
            steps = (U - base[None, :])[:, dofs]  # (n_states, ne, n_dof_e)
            linear = np.einsum("eij,sej->sei", at_base.tangent, steps)
            projected -= np.einsum("eik,sei->ske", projector, linear)
        blocks.append(projected.reshape(k * n_states, -1))
    G = np.concatenate(blocks, axis=1)
    if normalize:
        per_state = G.reshape(n_states, k, -1)
        forces = np.linalg.norm(increments, axis=1)
        sizes = np.sqrt(increment_sizes)
        cancelled = np.flatnonzero(forces <= 1e-12 * sizes)
        if cancelled.size:
            raise ValueError(
                f"states {cancelled.tolist()} have reduced forces that cancel "
                "(||b_j|| ~ 0, e.g. an equilibrium of the sampled groups); they cannot be "
                "normalised: add the external load to the training or use normalize=False"
            )
        G = (per_state / forces[:, None, None]).reshape(k * n_states, -1)
    layout = {name: assembler.n_elements(name) for name in names}
    return G, G.sum(axis=1), layout


def tangent_training_matrix(
    assembler: Assembler,
    states: Sequence[ArrayLike] | ArrayLike,
    directions: Sequence[ArrayLike],
    groups: Sequence[str] | None = None,
    *,
    reference: ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray, dict[str, int]]:
    """ECSW training rows for the tangent: each element's stiffness matrix on given directions.

    At state ``u_j`` with directions ``D_j = [d_j1 .. d_jm]`` (e.g. the lowest modes there),
    block ``(j, i)`` holds ``G[:, e] = D_j^T K_e(u_j) d_ji``: column ``i`` of element ``e``'s
    stiffness on the directions, whose sum over the elements is the modal stiffness matrix
    ``D_j^T K D_j``, the quantity that sets the modal frequencies. With ``reference`` the
    remainder ``D_j^T (K_e(u_j) - K_e(u_ref)) d_ji``, which is what the sampled elements carry
    when the linear part about ``u_ref`` is projected exactly (:func:`training_matrix` with
    ``linearised=True``). Every block is divided by the norm of the whole stiffness column
    ``||D_j^T K(u_j) d_ji||``: the sampling's error is relative to the stiffness along each
    direction. Without ``reference`` the blocks then have unit-norm targets; with it their
    targets are the remainders relative to the whole stiffness (below 1), as
    :func:`training_matrix` with ``linearised=True`` divides remainders by whole increments.
    Stacked under those, a tolerance relative to ``sqrt(number of blocks)`` is then relative
    to the root-sum-square of the whole quantities (``ecsw_per_group(..., scale=...)``).

    Matching the stiffness on a few directions, not its action on the whole basis, needs far
    fewer elements: the tire at rest lacks the free-rolling state's centrifugal belt tension,
    a tangent change all round the tire, which only a small share of the basis feels.

    Parameters
    ----------
    assembler : Assembler
        The full model's element groups.
    states : sequence of array_like, shape (n_dofs,) each, or array_like (n_states, n_dofs)
        Displacements ``u_j`` [m] where the tangent is trained.
    directions : sequence of array_like, shape (n_dofs, m_j) each
        Directions ``D_j`` [m] at every state, one per column, ``m_j >= 1``.
    groups : sequence of str, optional
        Groups to sample, default all, in their order.
    reference : array_like, shape (n_dofs,), optional
        ``u_ref`` of the remainder form.

    Returns
    -------
    G : ndarray, shape (sum_j m_j^2, n_elements)
        Training rows [-], block-major in the order of the states and their directions.
    b : ndarray, shape (sum_j m_j^2,)
        ``G 1`` [-].
    layout : dict[str, int]
        Element count of every group in column order.

    Raises
    ------
    ValueError
        If shapes do not match the assembler's dofs, the directions do not match the states, a
        group is unknown or repeated, or a direction has no stiffness (``D^T K d = 0``).
    """
    n_dofs = assembler.n_dofs
    U = _training_states(states, n_dofs)
    if len(directions) != U.shape[0]:
        raise ValueError(
            f"directions has {len(directions)} entries, expected one per state ({U.shape[0]})"
        )
    D = [np.asarray(d, dtype=np.float64) for d in directions]
    for j, d in enumerate(D):
        if d.ndim != 2 or d.shape[0] != n_dofs or d.shape[1] < 1:
            raise ValueError(f"directions[{j}] has shape {d.shape}, expected ({n_dofs}, m >= 1)")
    names = _group_names(assembler, groups)
    base = _reference_state(reference, n_dofs)

    dofs_of = {name: assembler.mesh.element_dofs(assembler.groups[name].block) for name in names}
    at_base: dict[str, FloatArray] = {}  # K_e(u_ref) per group, the same for every state
    if base is not None:
        for name in names:
            tangent = assembler.element_arrays(name, base).tangent
            assert tangent is not None
            at_base[name] = tangent
    per_state: list[FloatArray] = []  # (m_j, m_j, n_elements) per state: [i, :, e] = D^T K_e d_i
    for u, d in zip(U, D, strict=True):
        columns, whole = [], np.zeros((d.shape[1], d.shape[1]))
        for name in names:
            along = d[dofs_of[name]]  # (ne, n_dof_e, m)
            tangent = assembler.element_arrays(name, u).tangent
            assert tangent is not None
            stiffness = np.einsum("eki,ekl,elj->jie", along, tangent, along, optimize=True)
            whole += stiffness.sum(axis=2)
            if name in at_base:
                stiffness -= np.einsum(
                    "eki,ekl,elj->jie", along, at_base[name], along, optimize=True
                )
            columns.append(stiffness)
        sizes = np.linalg.norm(whole, axis=1)  # ||D^T K d_i|| for every direction i
        scale = np.abs(whole).max()
        flat = np.flatnonzero(sizes <= 1e-12 * scale) if scale > 0.0 else np.arange(sizes.size)
        if flat.size:
            raise ValueError(
                f"directions[{len(per_state)}] columns {flat.tolist()} have no stiffness "
                "(D^T K d = 0)"
            )
        per_state.append(np.concatenate(columns, axis=2) / sizes[:, None, None])
    G = np.concatenate([block.reshape(-1, block.shape[2]) for block in per_state])
    layout = {name: assembler.n_elements(name) for name in names}
    return G, G.sum(axis=1), layout


def ecsw_per_group(
    G: ArrayLike,
    b: ArrayLike,
    layout: Mapping[str, int],
    tolerance: float,
    method: SamplingMethod = "nnls",
    *,
    scale: float | None = None,
) -> SamplingResult:
    """Sample every element group on its own target, so the groups cannot trade errors.

    Group ``g`` (its columns ``G_g`` in the order of ``layout``) is sampled for ``b_g = G_g 1``
    with the absolute accuracy ``tau ||b|| / n_groups``, i.e. the relative tolerance
    ``min(tau ||b|| / (n_groups ||b_g||), 1/2)``; by the triangle inequality the union meets
    ``||G xi - b|| <= tau ||b||``. Sampling the groups together lets a large force of one group
    (e.g. the inflation pressure) be matched by elements of another and fails on an inflated
    tire; apart, every kernel keeps its own few elements.

    Parameters
    ----------
    G, b : array_like
        Training matrix and target (:func:`training_matrix`).
    layout : Mapping[str, int]
        Columns of every group, in order.
    tolerance : float
        ``tau`` > 0 [-].
    method : {"nnls", "lp"}
        Solver of each group's problem.
    scale : float, optional
        The norm ``tau`` is relative to, in place of ``||b||`` (e.g. ``sqrt(n_states)``, the
        norm of the normalised force increments, when ``G`` holds their nonlinear remainders:
        ``training_matrix(..., linearised=True)``). A group whose target is below
        ``1e-9 scale`` (a force linear in ``u``, whose remainder is round-off) gets no element.

    Returns
    -------
    SamplingResult
        The union over the groups, in the global column numbering; ``iterations`` summed;
        ``relative_residual`` relative to ``scale``.
    """
    start_time = time.perf_counter()
    matrix, rhs = _check_problem(G, b)
    tau = require_positive("tolerance", tolerance)
    counts = list(layout.values())
    if sum(counts) != matrix.shape[1]:
        raise ValueError(f"layout {dict(layout)} does not add up to {matrix.shape[1]} columns")
    norm_b = float(np.linalg.norm(rhs)) if scale is None else require_positive("scale", scale)
    solve = ecsw_nnls if method == "nnls" else ecsw_lp
    elements, weights = [], []
    iterations = 0
    offset = 0
    for count in counts:
        block = matrix[:, offset : offset + count]
        target = block.sum(axis=1)
        size = float(np.linalg.norm(target))
        if size > 1e-9 * norm_b and count > 0:
            relative = min(tau * norm_b / (len(counts) * size), 0.5)
            result = solve(block, target, relative)
            elements.append(result.elements + offset)
            weights.append(result.weights)
            iterations += result.iterations
        offset += count
    chosen = np.concatenate(elements) if elements else np.zeros(0, np.int64)
    values = np.concatenate(weights) if weights else np.zeros(0)
    residual = rhs - matrix[:, chosen] @ values
    return SamplingResult(
        elements=chosen,
        weights=values,
        relative_residual=_relative(residual, norm_b),
        tolerance=tau,
        iterations=iterations,
        method=method,
        wall_time=time.perf_counter() - start_time,
        n_columns=matrix.shape[1],
    )
