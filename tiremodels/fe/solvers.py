"""Solvers of the FE core: Newton, load stepping, eigenmodes and generalized-alpha time stepping.

Every solver is generic over callbacks: a system is a function of the unknowns that returns the
residual and its tangent (sparse or dense), so the solvers know nothing about meshes, elements or
materials. The full and the hyper-reduced model call the same solvers.

Units follow the callbacks (SI inside the project): residuals in N, displacements in m, matrices
in N/m (stiffness), kg (mass), N s/m (damping, gyroscopic), time in s, frequencies returned in Hz.

The algorithms as implemented are written out in ``docs/theory/fe_solvers.md``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple, Protocol, TypeAlias, cast

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray
from tqdm import tqdm

from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.lowrank import KeptFactors, LowRankTangent, UpdatedMatrix, low_rank_sum

__all__ = [
    "ORDERINGS",
    "AlphaStep",
    "ConvergenceError",
    "GeneralizedAlpha",
    "LoadSystem",
    "LowRankTangent",
    "Matrix",
    "NewtonResult",
    "Ordering",
    "ResidualTangent",
    "StateForce",
    "StepSolver",
    "TangentReuse",
    "TimeHistory",
    "eigenmodes",
    "gyroscopic_modes",
    "integrate",
    "load_stepping",
    "newton",
]

logger = logging.getLogger(__name__)

#: A system matrix: dense NumPy array or any SciPy sparse matrix / array.
Matrix: TypeAlias = NDArray[np.float64] | scipy.sparse.spmatrix | scipy.sparse.sparray

#: ``r, K = system(u)``: residual (n,) and tangent dr/du (n, n) at the unknowns ``u`` (n,).
ResidualTangent: TypeAlias = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], Matrix]]

#: A Newton system's tangent: a matrix, or a dense one with a low-rank part kept as factors.
SolverMatrix: TypeAlias = Matrix | UpdatedMatrix

#: ``r, K = system(u)`` as :func:`newton` takes it (an :class:`UpdatedMatrix` tangent too).
NewtonSystem: TypeAlias = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], SolverMatrix]]

#: A state force's tangent: a matrix, or a :class:`~tiremodels.fe.lowrank.LowRankTangent`.
StateTangent: TypeAlias = Matrix | LowRankTangent

#: ``f, K_u, K_v = force(u, v, t)``: a state- and time-dependent force (n,) on the residual side
#: (e.g. contact with a moving road and friction) with its tangents d f/d u and d f/d v (or None).
StateForce: TypeAlias = Callable[
    [NDArray[np.float64], NDArray[np.float64], float],
    tuple[NDArray[np.float64], StateTangent, StateTangent | None],
]

#: ``r, K = system(u, load_factor)``: residual and tangent at ``u`` under the load factor in [0, 1].
LoadSystem: TypeAlias = Callable[[NDArray[np.float64], float], tuple[NDArray[np.float64], Matrix]]

#: Armijo sufficient-decrease constant of the line search on phi = ||r||^2 / 2.
ARMIJO = 1e-4
#: Most step reductions one line search tries before it reports "no decrease".
MAX_BACKTRACKS = 12

#: Depth of the Anderson acceleration of :func:`integrate`'s Newton iterations with a kept
#: tangent (``tangent_reuse``); measured in docs/theory/fe_solvers.md, section 5 (a quarter
#: fewer residual evaluations, and far fewer failed steps that need exact tangents).
KEPT_TANGENT_ANDERSON = 4
#: Systems with at most this many free dofs are solved by dense eigen-solvers.
DENSE_EIGEN_LIMIT = 120
#: A load step that converged within this many Newton iterations is "easy": the increment grows.
EASY_ITERATIONS = 4
#: Factor an easy load step grows the increment by (capped at the initial increment 1 / steps).
GROWTH = 1.5


class ConvergenceError(RuntimeError):
    """A nonlinear solve failed: non-finite residual, no decrease, singular tangent, too many steps.

    Attributes
    ----------
    step : float or None
        The load factor (-) or the time (s) of the failing solve, when the caller named one.
    iteration : int
        The Newton iteration that failed (0: the start point).
    history : tuple of float
        Residual norms ``||r||_inf`` of the accepted iterates, the start point first.
    """

    def __init__(
        self,
        reason: str,
        *,
        step: float | None = None,
        iteration: int = 0,
        history: tuple[float, ...] = (),
    ) -> None:
        where = "" if step is None else f" at step {step:.6g}"
        trail = ", ".join(f"{value:.3e}" for value in history)
        super().__init__(
            f"Newton failed{where}, iteration {iteration}: {reason}; residual history [{trail}]"
        )
        self.reason = reason
        self.step = step
        self.iteration = iteration
        self.history = history


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`newton`.

    Attributes
    ----------
    solution : ndarray, shape (n,)
        The unknowns at convergence (units of the system, m for displacements).
    iterations : int
        Newton iterations taken (0 when the start point already satisfied the tolerance).
    history : tuple of float
        ``||r||_inf`` on the free dofs at the start point and after every iteration (N).
    converged : bool
        Always True for a returned result (failures raise :class:`ConvergenceError`).
    """

    solution: NDArray[np.float64]
    iterations: int
    history: tuple[float, ...]
    converged: bool = True


# --------------------------------------------------------------------------------------------
# linear algebra helpers
# --------------------------------------------------------------------------------------------


def _free_dofs(size: int, fixed: ArrayLike | None) -> NDArray[np.intp]:
    """Indices of the dofs that are not in ``fixed`` (sorted)."""
    if fixed is None:
        return np.arange(size, dtype=np.intp)
    constrained = np.unique(np.asarray(fixed, dtype=np.intp).ravel())
    if constrained.size and (constrained[0] < 0 or constrained[-1] >= size):
        raise ValueError(f"fixed = {constrained.tolist()} must index dofs in [0, {size - 1}]")
    return np.setdiff1d(np.arange(size, dtype=np.intp), constrained)


def _shape(matrix: Matrix) -> tuple[int, ...]:
    return tuple(int(extent) for extent in cast(Any, matrix).shape)


def _restrict(matrix: Matrix, free: NDArray[np.intp], size: int) -> Matrix:
    """The rows and columns ``free`` of ``matrix`` (CSC when sparse)."""
    if scipy.sparse.issparse(matrix):
        sparse = scipy.sparse.csr_matrix(cast(Any, matrix))
        if free.size == size:
            return sparse.tocsc()
        return sparse[free][:, free].tocsc()
    dense = np.asarray(matrix, dtype=np.float64)
    if free.size == size:
        return dense
    return dense[np.ix_(free, free)]


def _restrict_step(matrix: SolverMatrix, free: NDArray[np.intp], size: int) -> SolverMatrix:
    """:func:`_restrict` for a Newton tangent; an :class:`UpdatedMatrix` stays one when whole."""
    if isinstance(matrix, UpdatedMatrix):
        return matrix if free.size == size else _restrict(matrix.toarray(), free, size)
    return _restrict(matrix, free, size)


#: Fill-reducing orderings :func:`newton` accepts (SuperLU's ``permc_spec``).
Ordering: TypeAlias = Literal["MMD_AT_PLUS_A", "COLAMD", "MMD_ATA", "NATURAL"]
ORDERINGS: tuple[Ordering, ...] = ("MMD_AT_PLUS_A", "COLAMD", "MMD_ATA", "NATURAL")


def _solve(
    matrix: SolverMatrix,
    rhs: NDArray[np.float64],
    ordering: Ordering = "MMD_AT_PLUS_A",
) -> NDArray[np.float64]:
    """Solve ``matrix x = rhs`` directly; ``ArithmeticError`` when singular or non-finite."""
    try:
        if isinstance(matrix, UpdatedMatrix):
            solution = matrix.solve(rhs)
        elif scipy.sparse.issparse(matrix):
            # default: minimum degree on A^T + A, far less fill than COLAMD on the ring-shaped
            # tire meshes; spoked meshes (the NPT) fill far less with COLAMD
            lu = scipy.sparse.linalg.splu(
                scipy.sparse.csc_matrix(cast(Any, matrix)), permc_spec=ordering
            )
            solution = np.asarray(lu.solve(rhs), dtype=float)
        else:
            solution = np.asarray(np.linalg.solve(np.asarray(matrix), rhs), dtype=float)
    except (RuntimeError, np.linalg.LinAlgError) as error:
        raise ArithmeticError(f"singular tangent ({error})") from error
    if not np.all(np.isfinite(solution)):
        raise ArithmeticError("the linear solve gave a non-finite correction")
    return solution


def _to_dense(matrix: Matrix | LowRankTangent | UpdatedMatrix) -> NDArray[np.float64]:
    if isinstance(matrix, LowRankTangent | UpdatedMatrix):
        return matrix.toarray()
    if scipy.sparse.issparse(matrix):
        return np.asarray(scipy.sparse.csr_matrix(cast(Any, matrix)).toarray(), dtype=np.float64)
    return np.asarray(matrix, dtype=np.float64)


def _matvec(matrix: Matrix, vector: NDArray[Any]) -> NDArray[Any]:
    """``matrix @ vector`` for a vector (n,) or a block of vectors (n, k)."""
    product = np.asarray(cast(Any, matrix) @ vector)
    return product.ravel() if vector.ndim == 1 else product


def _combine(terms: Sequence[tuple[float, Matrix | LowRankTangent]]) -> Matrix:
    """``sum(c * A)`` over the terms; sparse when every matrix is sparse, dense otherwise."""
    if all(scipy.sparse.issparse(matrix) for _, matrix in terms):

        def scaled(coefficient: float, matrix: Matrix | LowRankTangent) -> Any:
            sparse = scipy.sparse.csr_matrix(cast(Any, matrix))
            return sparse if coefficient == 1.0 else coefficient * sparse

        total: Any = scaled(*terms[0])
        for coefficient, matrix in terms[1:]:
            total = total + scaled(coefficient, matrix)
        return cast(Matrix, total)
    # one result and one scratch array: a temporary per term would be allocated (and, from
    # 128 kB, mapped and unmapped) in every call, which can cost more than the sums
    coefficient, first = terms[0]
    dense = np.multiply(_to_dense(first), coefficient)  # a new array, also for 1.0
    scratch = np.empty_like(dense)
    for coefficient, matrix in terms[1:]:
        np.multiply(_to_dense(matrix), coefficient, out=scratch)
        dense += scratch
    return dense


def _norm(vector: NDArray[np.float64]) -> float:
    return float(np.max(np.abs(vector))) if vector.size else 0.0


# --------------------------------------------------------------------------------------------
# Newton
# --------------------------------------------------------------------------------------------


def _trial(
    system: NewtonSystem,
    trial: NDArray[np.float64],
    free: NDArray[np.intp],
    tangent: SolverMatrix,
) -> tuple[NDArray[np.float64], SolverMatrix]:
    """Residual on the free dofs and tangent at a trial point; NaN where it is inadmissible."""
    try:
        residual, trial_tangent = system(trial.copy())
    except InadmissibleStateError as error:
        # an inverted element is a step too long: backtrack like a non-finite residual
        logger.debug("newton: inadmissible trial state (%s)", error)
        return np.full(free.size, math.nan), tangent
    return np.asarray(residual, dtype=float).ravel()[free], trial_tangent


def _converged(
    norm: float, step_size: float, u: NDArray[np.float64], tolerance: float, scale: float
) -> bool:
    """The residual test, or a correction at round-off with a small residual (stagnation)."""
    return norm <= tolerance * scale or (
        step_size <= tolerance * max(_norm(u), 1.0) and norm <= math.sqrt(tolerance) * scale
    )


class _Anderson:
    """Anderson acceleration (type II, depth ``m``) of the iteration ``x <- x + d(x)``.

    With the differences ``dX``, ``dD`` of the last ``m + 1`` iterates and corrections, the
    accelerated step is ``d - (dX + dD) gamma`` with ``gamma = argmin |d - dD gamma|``
    (Walker & Ni 2011). Returns None while there is no history.
    """

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self.restart()

    def restart(self) -> None:
        """Forget the history (after a step that was not the accelerated one)."""
        self._x: NDArray[np.float64] | None = None
        self._d: NDArray[np.float64] | None = None
        self._dx: list[NDArray[np.float64]] = []
        self._dd: list[NDArray[np.float64]] = []

    def __call__(
        self, x: NDArray[np.float64], d: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        if self._x is not None and self._d is not None:
            self._dx = [*self._dx, x - self._x][-self.depth :]
            self._dd = [*self._dd, d - self._d][-self.depth :]
        self._x, self._d = x.copy(), d.copy()
        if not self._dd:
            return None
        differences = np.stack(self._dd, axis=1)
        gamma = np.linalg.lstsq(differences, d, rcond=None)[0]
        step: NDArray[np.float64] = d - (np.stack(self._dx, axis=1) + differences) @ gamma
        return step if np.all(np.isfinite(step)) else None


def newton(
    system: NewtonSystem,
    start: ArrayLike,
    *,
    tolerance: float = 1e-8,
    max_iterations: int = 30,
    line_search: bool = True,
    fixed: ArrayLike | None = None,
    step: float | None = None,
    ordering: Ordering = "MMD_AT_PLUS_A",
    anderson: int = 0,
) -> NewtonResult:
    """Solve ``r(u) = 0`` by Newton's method with a backtracking line search.

    Converged when ``||r||_inf <= tolerance * max(||r0||_inf, 1)`` on the free dofs (``r0``: the
    residual at ``start``), or when the correction ``||du||_inf <= tolerance * max(||u||_inf, 1)``
    while the residual is within ``sqrt(tolerance) * max(||r0||_inf, 1)`` (stagnation at
    round-off). See ``docs/theory/fe_solvers.md`` section 1.

    Parameters
    ----------
    system : callable
        ``r, K = system(u)``: residual (n,) in N and tangent ``dr/du`` (n, n) in N/m, sparse or
        dense (or an :class:`~tiremodels.fe.lowrank.UpdatedMatrix`, solved by the Woodbury
        identity), at the unknowns ``u`` (n,) in m.
    start : array_like, shape (n,)
        Initial guess (m); its values at the ``fixed`` dofs are kept.
    tolerance : float, optional
        Relative tolerance (-) of the residual and correction tests.
    max_iterations : int, optional
        Most Newton iterations.
    line_search : bool, optional
        Backtrack (Armijo on ``||r||^2``, safeguarded quadratic interpolation) when a full step
        does not decrease the residual enough; without it the full step is always taken.
    fixed : array_like of int, optional
        Constrained dof indices: their rows and columns are eliminated and their values stay at
        ``start``. The residual at these dofs (the reaction) is ignored.
    step : float, optional
        Load factor (-) or time (s) the solve belongs to; only named in errors and logs.
    ordering : str, optional
        Fill-reducing column ordering of the sparse LU (:data:`ORDERINGS`, SuperLU's
        ``permc_spec``).
    anderson : int, optional
        Depth ``m`` of Anderson acceleration (0: none), for a ``system`` whose tangent is not
        exact (a kept tangent: modified Newton converges linearly). The Newton corrections are
        the residuals of a fixed-point map; the accelerated step combines the last ``m + 1``
        of them by least squares. It is taken when its full length passes the line search
        test; otherwise the plain correction is, with backtracking, and the history restarts.

    Returns
    -------
    NewtonResult
        Solution, iterations, residual history.

    Raises
    ------
    ConvergenceError
        Non-finite residual at the start, singular tangent, a line search without decrease
        (or a non-finite residual without line search), or ``max_iterations`` reached.
    """
    if not tolerance > 0:
        raise ValueError(f"tolerance = {tolerance} must be > 0")
    if max_iterations < 1:
        raise ValueError(f"max_iterations = {max_iterations} must be >= 1")
    if ordering not in ORDERINGS:
        raise ValueError(f"ordering = {ordering!r} must be one of {ORDERINGS}")
    if isinstance(anderson, bool) or not isinstance(anderson, int) or anderson < 0:
        raise ValueError(f"anderson = {anderson!r} must be an integer >= 0")
    u = np.array(start, dtype=float).ravel()
    free = _free_dofs(u.size, fixed)

    try:
        residual, tangent = system(u.copy())
    except InadmissibleStateError as error:
        raise ConvergenceError(f"inadmissible start point ({error})", step=step) from error
    residual_free = np.asarray(residual, dtype=float).ravel()[free]
    norm = _norm(residual_free)
    history = [norm]
    if not math.isfinite(norm):
        raise ConvergenceError("non-finite residual at the start point", step=step, history=(norm,))
    scale = max(norm, 1.0)
    if norm <= tolerance * scale:
        return NewtonResult(u, 0, tuple(history))

    accelerator = _Anderson(anderson) if anderson else None
    for iteration in range(1, max_iterations + 1):
        try:
            correction = -_solve(_restrict_step(tangent, free, u.size), residual_free, ordering)
        except ArithmeticError as error:
            raise ConvergenceError(
                str(error), step=step, iteration=iteration, history=tuple(history)
            ) from error

        phi = 0.5 * float(residual_free @ residual_free)
        accelerated = None if accelerator is None else accelerator(u[free], correction)
        if accelerated is not None:
            trial = u.copy()
            trial[free] += accelerated
            trial_free, trial_tangent = _trial(system, trial, free, tangent)
            trial_phi = 0.5 * float(trial_free @ trial_free)
            if math.isfinite(trial_phi) and trial_phi <= (1.0 - 2.0 * ARMIJO) * phi:
                u, residual_free, tangent = trial, trial_free, trial_tangent
                norm = _norm(residual_free)
                history.append(norm)
                logger.debug(
                    "newton%s: iteration %d, |r| = %.3e, accelerated",
                    "" if step is None else f" (step {step:.6g})", iteration, norm,
                )  # fmt: skip
                if _converged(norm, _norm(accelerated), u, tolerance, scale):
                    return NewtonResult(u, iteration, tuple(history))
                continue
            assert accelerator is not None
            accelerator.restart()  # the plain step follows, from this iterate
            accelerator(u[free], correction)

        alpha = 1.0
        for backtrack in range(MAX_BACKTRACKS + 1):
            trial = u.copy()
            trial[free] += alpha * correction
            trial_free, trial_tangent = _trial(system, trial, free, tangent)
            trial_phi = 0.5 * float(trial_free @ trial_free)
            finite = math.isfinite(trial_phi)
            if not line_search:
                if not finite:
                    raise ConvergenceError(
                        "non-finite residual", step=step, iteration=iteration,
                        history=(*history, math.nan),
                    )  # fmt: skip
                break
            # Exact Newton direction: d phi / d alpha at 0 is -2 phi.
            if finite and trial_phi <= (1.0 - 2.0 * ARMIJO * alpha) * phi:
                break
            if backtrack == MAX_BACKTRACKS:
                raise ConvergenceError(
                    "line search found no decrease", step=step, iteration=iteration,
                    history=tuple(history),
                )  # fmt: skip
            if finite:
                # minimiser of the quadratic through phi(0), phi'(0) = -2 phi, phi(alpha)
                curvature = trial_phi - phi + 2.0 * phi * alpha
                candidate = phi * alpha**2 / curvature if curvature > 0 else 0.5 * alpha
                alpha = min(max(candidate, 0.1 * alpha), 0.5 * alpha)
            else:
                alpha *= 0.5

        u, residual_free, tangent = trial, trial_free, trial_tangent
        norm = _norm(residual_free)
        history.append(norm)
        step_size = alpha * _norm(correction)
        logger.debug(
            "newton%s: iteration %d, |r| = %.3e, |du| = %.3e, alpha = %.3g",
            "" if step is None else f" (step {step:.6g})", iteration, norm, step_size, alpha,
        )  # fmt: skip
        if _converged(norm, step_size, u, tolerance, scale):
            return NewtonResult(u, iteration, tuple(history))

    raise ConvergenceError(
        f"no convergence in {max_iterations} iterations",
        step=step, iteration=max_iterations, history=tuple(history),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# load stepping
# --------------------------------------------------------------------------------------------


def load_stepping(
    system: LoadSystem,
    start: ArrayLike,
    *,
    steps: int = 10,
    min_step: float = 1e-4,
    fixed: ArrayLike | None = None,
    tolerance: float = 1e-8,
    max_iterations: int = 30,
    line_search: bool = True,
    progress: bool = False,
    ordering: Ordering = "MMD_AT_PLUS_A",
) -> NDArray[np.float64]:
    """Ramp a load factor from 0 to 1, solving with :func:`newton` at each increment.

    The increment starts at ``1 / steps``; a failed solve halves it and retries from the last
    converged state (cutback); a solve that needed at most ``EASY_ITERATIONS`` iterations grows
    it by ``GROWTH``, never beyond ``1 / steps``. See ``docs/theory/fe_solvers.md`` section 2.

    Parameters
    ----------
    system : callable
        ``r, K = system(u, load_factor)``: residual (N) and tangent (N/m) at ``u`` (m) under
        ``load_factor`` in [0, 1] (-).
    start : array_like, shape (n,)
        Solution (or guess) at load factor 0 (m); its values at ``fixed`` dofs are kept.
    steps : int, optional
        Number of equal increments when nothing fails; the largest increment is ``1 / steps``.
    min_step : float, optional
        Smallest increment (-) a cutback may reach before giving up.
    fixed : array_like of int, optional
        Constrained dof indices (see :func:`newton`).
    tolerance, max_iterations, line_search : optional
        Passed to :func:`newton`.
    progress : bool, optional
        Show a tqdm bar of the load factor.
    ordering : str, optional
        Sparse LU ordering, passed to :func:`newton`.

    Returns
    -------
    ndarray, shape (n,)
        The solution at load factor 1 (m).

    Raises
    ------
    ConvergenceError
        When the increment would fall below ``min_step``; names the last converged load factor
        and chains the last Newton failure.
    """
    if steps < 1:
        raise ValueError(f"steps = {steps} must be >= 1")
    if not 0 < min_step <= 1.0 / steps:
        raise ValueError(f"min_step = {min_step} must be in (0, 1/steps = {1.0 / steps:.6g}]")
    u = np.array(start, dtype=float).ravel()
    largest = 1.0 / steps
    increment = largest
    load = 0.0
    solves = cutbacks = 0
    bar = tqdm(total=1.0, desc="load stepping", unit="load", disable=None if progress else True)
    try:
        while load < 1.0:
            target = min(load + increment, 1.0)
            if 1.0 - target < 0.5 * min_step:
                target = 1.0  # do not leave a sliver below min_step for the last increment
            try:
                result = newton(
                    _at_load(system, target),
                    u,
                    tolerance=tolerance,
                    max_iterations=max_iterations,
                    line_search=line_search,
                    fixed=fixed,
                    step=target,
                    ordering=ordering,
                )
            except ConvergenceError as error:
                increment = 0.5 * (target - load)
                cutbacks += 1
                logger.info(
                    "load stepping: no convergence at load factor %.6g (%s); increment -> %.3g",
                    target, error.reason, increment,
                )  # fmt: skip
                if increment < min_step:
                    raise ConvergenceError(
                        f"load increment {increment:.3g} below min_step {min_step:.3g} "
                        f"after the last converged load factor {load:.6g} ({error.reason})",
                        step=load, iteration=error.iteration, history=error.history,
                    ) from error  # fmt: skip
                continue
            solves += 1
            bar.update(target - load)
            load = target
            u = result.solution
            if result.iterations <= EASY_ITERATIONS:
                increment = min(GROWTH * increment, largest)
    finally:
        bar.close()
    logger.info("load stepping: %d increments, %d cutbacks", solves, cutbacks)
    return u


def _at_load(system: LoadSystem, load: float) -> ResidualTangent:
    """``system`` with the load factor bound to ``load``."""

    def at_load(u: NDArray[np.float64]) -> tuple[NDArray[np.float64], Matrix]:
        return system(u, load)

    return at_load


# --------------------------------------------------------------------------------------------
# eigenmodes
# --------------------------------------------------------------------------------------------


def _expand(modes: NDArray, free: NDArray[np.intp], size: int) -> NDArray:
    full = np.zeros((size, modes.shape[1]), dtype=modes.dtype)
    full[free] = modes
    return full


def _nearest(values: NDArray, target: complex, count: int) -> NDArray[np.intp]:
    """Indices of the ``count`` entries of ``values`` closest to ``target`` (stable order)."""
    return np.argsort(np.abs(values - target), kind="stable")[:count]


def _sign_convention(vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signs that make the first component within half of each column's largest positive.

    Not the largest component itself: symmetric structures have mirror-equal extremes, and
    round-off would pick either.
    """
    magnitude = np.abs(vectors)
    leading = np.argmax(magnitude >= 0.5 * magnitude.max(axis=0), axis=0)
    signs = np.sign(vectors[leading, np.arange(vectors.shape[1])])
    return np.where(signs == 0, 1.0, signs)


def eigenmodes(
    stiffness: Matrix,
    mass: Matrix,
    count: int,
    *,
    shift: float = 0.0,
    fixed: ArrayLike | None = None,
    warn_unstable: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Natural frequencies and mass-normalised modes of ``K phi = omega^2 M phi``.

    Sparse systems use ``scipy.sparse.linalg.eigsh`` in shift-invert mode (``sigma = shift``);
    systems with at most ``DENSE_EIGEN_LIMIT`` free dofs (or asking for nearly all modes) use
    ``scipy.linalg.eigh``. Both return the ``count`` eigenvalues nearest ``shift``, sorted
    ascending. See ``docs/theory/fe_solvers.md`` section 3.

    Parameters
    ----------
    stiffness : sparse or dense matrix, shape (n, n)
        Symmetric stiffness (N/m). Singular (free-free) stiffness needs a nonzero ``shift``
        on the sparse path, e.g. a small negative one.
    mass : sparse or dense matrix, shape (n, n)
        Symmetric positive definite mass (kg) on the free dofs.
    count : int
        Number of modes.
    shift : float, optional
        Shift ``sigma`` in eigenvalue units, ``omega^2`` in (rad/s)^2: the modes nearest it.
    fixed : array_like of int, optional
        Constrained dofs: eliminated; the modes are zero there.

    warn_unstable : bool, optional
        Log a warning for negative eigenvalues (False where they are expected, e.g. the
        symmetric part of a rolling tangent with friction, used only for its shapes).

    Returns
    -------
    frequencies : ndarray, shape (count,)
        ``sqrt(omega^2) / 2 pi`` in Hz, ascending (negative eigenvalues, i.e. unstable modes,
        are reported as 0 Hz with a logged warning).
    modes : ndarray, shape (n, count)
        Mode shapes with ``phi^T M phi = I``; the largest component of each is positive.
    """
    size = _shape(stiffness)[0]
    free = _free_dofs(size, fixed)
    if not 1 <= count <= free.size:
        raise ValueError(f"count = {count} must be in [1, {free.size}] (free dofs)")
    k_free = _restrict(stiffness, free, size)
    m_free = _restrict(mass, free, size)
    dense = free.size <= DENSE_EIGEN_LIMIT or count >= free.size - 1
    if dense:
        values, vectors = scipy.linalg.eigh(_to_dense(k_free), _to_dense(m_free))
        chosen = _nearest(values, shift, count)
        values, vectors = values[chosen], vectors[:, chosen]
    else:
        values, vectors = scipy.sparse.linalg.eigsh(
            scipy.sparse.csc_matrix(k_free), k=count, M=scipy.sparse.csc_matrix(m_free),
            sigma=shift, which="LM",
        )  # fmt: skip
    order = np.argsort(values, kind="stable")
    values = np.asarray(values[order], dtype=float)
    vectors = np.asarray(vectors[:, order], dtype=float)

    modal_mass = np.sum(vectors * _matvec(m_free, vectors), axis=0)
    vectors = vectors / np.sqrt(modal_mass)
    vectors = vectors * _sign_convention(vectors)

    negative = values < -1e-9 * max(float(np.max(np.abs(values))), 1e-300)
    if np.any(negative) and warn_unstable:
        logger.warning("eigenmodes: %d negative eigenvalues (unstable)", int(negative.sum()))
    frequencies = np.sqrt(np.clip(values, 0.0, None)) / (2.0 * math.pi)
    logger.debug("eigenmodes (%s): %s Hz", "dense" if dense else "eigsh", frequencies)
    return frequencies, _expand(vectors, free, size)


def gyroscopic_modes(
    stiffness: Matrix,
    gyroscopic: Matrix,
    mass: Matrix,
    count: int,
    *,
    shift: float = 0.0,
    fixed: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Natural frequencies of the rotating system ``(lambda^2 M + lambda G + K) x = 0``.

    First-order linearisation ``A z = lambda B z`` with ``z = (x, lambda x)``,
    ``A = [[0, I], [-K, -G]]``, ``B = diag(I, M)``; eigenvalues nearest ``i shift`` by
    shift-invert of ``A - sigma B`` (complex sparse LU and ``scipy.sparse.linalg.eigs``), or by
    ``scipy.linalg.eig`` for small systems. Each whirl pair ``lambda, conj(lambda)`` is reported
    once, as the frequency ``|Im lambda| / 2 pi``. See ``docs/theory/fe_solvers.md`` section 4.

    Parameters
    ----------
    stiffness : sparse or dense matrix, shape (n, n)
        Stiffness including the convective softening and any prestress (N/m).
    gyroscopic : sparse or dense matrix, shape (n, n)
        Skew-symmetric gyroscopic matrix ``G`` (N s/m), e.g. ``2 m Omega [[0, -1], [1, 0]]``.
    mass : sparse or dense matrix, shape (n, n)
        Symmetric positive definite mass (kg).
    count : int
        Number of natural frequencies.
    shift : float, optional
        Angular frequency ``omega`` (rad/s) near which the frequencies are wanted
        (``sigma = i omega``).
    fixed : array_like of int, optional
        Constrained dofs: eliminated; the modes are zero there.

    Returns
    -------
    frequencies : ndarray, shape (count,)
        Positive natural frequencies ``|Im lambda| / 2 pi`` in Hz, ascending: for a spinning
        isotropic body the backward and forward whirl, ``(omega_0 -/+ Omega) / 2 pi``.
    modes : ndarray of complex, shape (n, count)
        Displacement part ``x`` of each eigenvector, normalised to ``x^H M x = 1``.
    """
    size = _shape(stiffness)[0]
    free = _free_dofs(size, fixed)
    n = free.size
    if not 1 <= count <= n:
        raise ValueError(f"count = {count} must be in [1, {n}] (free dofs)")
    k_free: Any = scipy.sparse.csc_matrix(cast(Any, _restrict(stiffness, free, size)))
    g_free: Any = scipy.sparse.csc_matrix(cast(Any, _restrict(gyroscopic, free, size)))
    m_free: Any = scipy.sparse.csc_matrix(cast(Any, _restrict(mass, free, size)))
    identity: Any = scipy.sparse.identity(n, format="csc")
    a: Any = scipy.sparse.bmat([[None, identity], [-k_free, -g_free]], format="csc")
    b: Any = scipy.sparse.bmat([[identity, None], [None, m_free]], format="csc")
    sigma = 1j * shift
    # Both members of every conjugate pair may sit near sigma (sigma = 0): ask for twice as many.
    wanted = min(2 * count + 2, 2 * n)
    dense = n <= DENSE_EIGEN_LIMIT or wanted >= 2 * n - 1
    if dense:
        values, vectors = scipy.linalg.eig(a.toarray(), b.toarray())
    else:
        lu = scipy.sparse.linalg.splu((a - sigma * b).astype(complex).tocsc())
        operator = scipy.sparse.linalg.LinearOperator(
            (2 * n, 2 * n), matvec=lambda z: lu.solve(np.asarray(b @ z, dtype=complex)),
            dtype=complex,
        )  # fmt: skip
        mu, vectors = scipy.sparse.linalg.eigs(operator, k=wanted, which="LM")
        values = sigma + 1.0 / mu
    values = np.asarray(values, dtype=complex)
    finite = np.isfinite(values)
    values, vectors = values[finite], vectors[:, finite]
    # one member per conjugate pair: the one with Im >= 0 (real eigenvalues: frequency 0)
    tolerance = 1e-9 * max(float(np.max(np.abs(values))), 1.0)
    upper = values.imag >= -tolerance
    values, vectors = values[upper], vectors[:, upper]
    if values.size < count:
        raise ConvergenceError(
            f"gyroscopic_modes found {values.size} of {count} frequencies near {shift} rad/s"
        )
    chosen = _nearest(values, sigma, count)
    values, vectors = values[chosen], vectors[:n, chosen]
    frequencies = np.abs(values.imag) / (2.0 * math.pi)
    order = np.argsort(frequencies, kind="stable")
    frequencies, vectors = frequencies[order], np.asarray(vectors[:, order], dtype=complex)
    modal_mass = np.real(np.sum(vectors.conj() * _matvec(m_free, vectors), axis=0))
    vectors = vectors / np.sqrt(modal_mass)
    logger.debug("gyroscopic_modes (%s): %s Hz", "dense" if dense else "eigs", frequencies)
    return np.asarray(frequencies, dtype=float), _expand(vectors, free, size)


# --------------------------------------------------------------------------------------------
# generalized-alpha time integration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GeneralizedAlpha:
    """Generalized-alpha time integration parameters (Chung & Hulbert 1993).

    Attributes
    ----------
    spectral_radius : float
        High-frequency spectral radius ``rho_inf`` in [0, 1] (-): 1 gives no numerical
        dissipation (energy-conserving for linear undamped systems), 0 annihilates the highest
        frequencies in one step.
    """

    spectral_radius: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ValueError(f"spectral_radius = {self.spectral_radius} must be in [0, 1]")

    def parameters(self) -> tuple[float, float, float, float]:
        """Return ``(alpha_m, alpha_f, beta, gamma)`` (-) for second order and ``rho_inf``.

        ``alpha_m = (2 rho - 1) / (rho + 1)``, ``alpha_f = rho / (rho + 1)``,
        ``gamma = 1/2 - alpha_m + alpha_f``, ``beta = (1 - alpha_m + alpha_f)^2 / 4``.
        """
        rho = self.spectral_radius
        alpha_m = (2.0 * rho - 1.0) / (rho + 1.0)
        alpha_f = rho / (rho + 1.0)
        gamma = 0.5 - alpha_m + alpha_f
        beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
        return alpha_m, alpha_f, beta, gamma


class StepSolver(Protocol):
    """A faster solver of one time step's Newton system, tried before :func:`newton`.

    ``step_solver(step, start)`` returns the new acceleration and its Newton iterations, or
    None when it does not apply to this step or fails; :func:`integrate` then solves the step
    as without it (its starts, retries and halvings). It must solve the same equations as
    ``step`` to the integrator's tolerance.
    """

    def __call__(
        self, step: AlphaStep, start: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], int] | None:
        """The solution ``a_{n+1}`` and the iterations, or None."""


class TangentReuse(Protocol):
    """How :func:`integrate` steers an ``internal`` that keeps its tangent between evaluations."""

    def accepted(self, iterations: int) -> None:
        """A step converged in ``iterations`` Newton iterations (back to keeping a tangent)."""

    def refresh(self) -> bool:
        """A step failed: exact tangents until the next accepted step; True if that is new."""


@dataclass(frozen=True)
class TimeHistory:
    """Result of :func:`integrate`, one row per output time.

    Attributes
    ----------
    times : ndarray, shape (n_t,)
        Time (s).
    displacement, velocity, acceleration : ndarray, shape (n_t, n)
        Unknowns (m), their rates (m/s) and accelerations (m/s^2).
    iterations : ndarray of int, shape (n_t,)
        Newton iterations of each step (0 for the initial state).

    With ``integrate(..., store=False)`` the times and states hold only the first and the last
    output time; ``iterations`` still has one entry per output time.
    """

    times: NDArray[np.float64]
    displacement: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    iterations: NDArray[np.int64] = field(repr=False)


class _Tangents(NamedTuple):
    """The tangents of :class:`_Balance`: ``d/du`` of ``f_int`` and of ``f_s``, ``d f_s / dv``."""

    internal: Matrix
    state: StateTangent | None
    velocity: StateTangent | None


@dataclass(frozen=True)
class _Balance:
    """Residual ``M a + (C + G) v + f_int(u) + f_s(u, v, t) - f_ext(t)`` (N) and its tangents.

    Returns the residual and the tangents of the internal and the state force, kept apart (the
    viscous matrix is added by the caller). ``constant_sum`` remembers the step matrix's part
    of the mass and viscous matrices, ``internal_sum`` that part plus the internal tangent's
    while ``internal`` returns the same tangent object (modified Newton). ``factors`` keeps the
    LU factors of that sum for state forces with :class:`~tiremodels.fe.lowrank.LowRankTangent`
    tangents.
    """

    mass: Matrix
    viscous: Matrix | None
    internal: ResidualTangent
    external: Callable[[float], NDArray[np.float64]]
    state_force: StateForce | None = None
    constant_sum: _SameSum = field(default_factory=lambda: _SameSum(), repr=False)
    internal_sum: _SameSum = field(default_factory=lambda: _SameSum(), repr=False)
    factors: KeptFactors = field(default_factory=KeptFactors, repr=False)

    def __call__(
        self,
        u: NDArray[np.float64],
        v: NDArray[np.float64],
        a: NDArray[np.float64],
        time: float,
    ) -> tuple[NDArray[np.float64], _Tangents]:
        force, tangent = self.internal(u)
        residual = _matvec(self.mass, a) + np.asarray(force, dtype=np.float64).ravel()
        residual -= np.asarray(self.external(time), dtype=np.float64).ravel()
        if self.viscous is not None:
            residual += _matvec(self.viscous, v)
        if self.state_force is None:
            return residual, _Tangents(tangent, None, None)
        extra, extra_u, velocity_tangent = self.state_force(u, v, time)
        residual += np.asarray(extra, dtype=np.float64).ravel()
        return residual, _Tangents(tangent, extra_u, velocity_tangent)


class _SameSum:
    """:func:`_combine`, returning its last sum again for the same matrix objects and factors.

    An ``internal`` that keeps its tangent returns the same object again; the mass and the
    viscous matrices are the same throughout. Their weighted sum is then formed once, not in
    every Newton iteration. A returned matrix must not be changed in place (none is).
    """

    def __init__(self) -> None:
        self._terms: list[tuple[float, Matrix]] = []
        self._sum: Matrix | None = None

    def __call__(self, terms: list[tuple[float, Matrix]]) -> Matrix:
        same = len(terms) == len(self._terms) and all(
            coefficient == old_coefficient and matrix is old_matrix
            for (coefficient, matrix), (old_coefficient, old_matrix) in zip(
                terms, self._terms, strict=True
            )
        )
        if not same or self._sum is None:
            self._terms, self._sum = list(terms), _combine(terms)
        return self._sum


@dataclass(frozen=True)
class AlphaStep:
    """One generalized-alpha step as a Newton system in the new acceleration ``a_{n+1}``.

    ``u_pred, v_pred`` are the Newmark predictors, ``u_old, v_old, a_old`` the state at the
    step's start, ``time_f`` the alpha-weighted time [s] the balance is evaluated at.
    """

    balance: _Balance
    scheme: GeneralizedAlpha
    h: float
    time_f: float
    u_pred: NDArray[np.float64]
    v_pred: NDArray[np.float64]
    u_old: NDArray[np.float64]
    v_old: NDArray[np.float64]
    a_old: NDArray[np.float64]

    def __call__(self, a_new: NDArray[np.float64]) -> tuple[NDArray[np.float64], SolverMatrix]:
        alpha_m, alpha_f, beta, gamma = self.scheme.parameters()
        h = self.h
        u_new = self.u_pred + beta * h * h * a_new
        v_new = self.v_pred + gamma * h * a_new
        u_f = (1.0 - alpha_f) * u_new + alpha_f * self.u_old
        v_f = (1.0 - alpha_f) * v_new + alpha_f * self.v_old
        a_m = (1.0 - alpha_m) * a_new + alpha_m * self.a_old
        residual, tangents = self.balance(u_f, v_f, a_m, self.time_f)
        # d residual / d a_new: the part of M, C + G and dF_int/du, then the state force's
        c_u, c_v = (1.0 - alpha_f) * beta * h * h, (1.0 - alpha_f) * gamma * h
        constant = [(1.0 - alpha_m, self.balance.mass)]
        if self.balance.viscous is not None:
            constant.append((c_v, self.balance.viscous))
        matrix = self.balance.constant_sum(constant)
        matrix = self.balance.internal_sum([(1.0, matrix), (c_u, tangents.internal)])
        varying = [
            (coefficient, tangent)
            for coefficient, tangent in ((c_u, tangents.state), (c_v, tangents.velocity))
            if tangent is not None
        ]
        if not varying:
            return residual, matrix
        low_rank = [(c, tangent) for c, tangent in varying if isinstance(tangent, LowRankTangent)]
        if low_rank and len(low_rank) == len(varying) and isinstance(matrix, np.ndarray):
            # the rest stays the same object: Newton solves by the Woodbury identity with its
            # kept factors (tiremodels.fe.lowrank)
            return residual, UpdatedMatrix(matrix, low_rank_sum(low_rank), self.balance.factors)
        return residual, _combine([(1.0, matrix), *varying])


def _alpha_interval(
    balance: _Balance,
    scheme: GeneralizedAlpha,
    interval: tuple[float, float],
    state: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    *,
    tolerance: float,
    max_iterations: int,
    fixed: ArrayLike | None,
    cutbacks: int,
    tangent_reuse: TangentReuse | None = None,
    secant: NDArray[np.float64] | None = None,
    step_solver: StepSolver | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], int]:
    """Advance ``(u, v, a)`` over one interval by one step, or by halves when it fails.

    ``secant`` [m/s] is the last step's mean velocity ``(u_n - u_{n-1}) / h_{n-1}`` (None at
    the first step): Newton starts from ``u_n + h secant``, and from ``u_n + h v_n`` when that
    fails (docs/theory/fe_solvers.md, section 5). A step that fails from both is retried at
    full length when ``tangent_reuse.refresh()`` says the retry will compute exact tangents
    (it was keeping one), from constant velocity, then halved. A ``step_solver`` is tried
    first, from the first start; when it returns None the step goes on as without it.
    """
    _, alpha_f, beta, gamma = scheme.parameters()
    start, end = interval
    u, v, a = state
    h = end - start
    u_pred = u + h * v + h * h * (0.5 - beta) * a
    v_pred = v + h * (1.0 - gamma) * a
    step_system = AlphaStep(
        balance, scheme, h, start + (1.0 - alpha_f) * h, u_pred, v_pred, u_old=u, v_old=v,
        a_old=a,
    )  # fmt: skip

    # Newton starts from u_n + h s with the last step's mean velocity s = (u_n - u_{n-1}) / h
    # (over the last output interval, also after a halved step). The trapezoidal rule
    # (rho_inf = 1) makes s = (v_n + v_{n-1}) / 2 exactly, and nearly so at the road runs'
    # rho_inf = 0.8: the explanation (not measured) is that the mean of two steps averages out
    # the step-to-step alternation of the stiff components' velocities (penalty contact).
    # When that start is inadmissible, or Newton fails from it, the constant-velocity start
    # u_n + h v_n is next (the first step's start), with the same tangents, before any retry
    # or halving; when that is inadmissible, a_n (constant acceleration). Measured on the
    # texture road run: 22 % fewer iterations for the full model on the medium mesh than from
    # constant velocity, which took 37 % fewer than from a_n (docs/theory/fe_solvers.md,
    # section 5; decision 0023).
    constant_velocity = -(0.5 - beta) / beta * a
    starts = [constant_velocity, a]
    mean_velocity: NDArray[np.float64] | None = None
    if secant is not None:
        mean_velocity = constant_velocity + (secant - v) / (beta * h)
        if fixed is not None:  # held dofs keep zero acceleration exactly, not round-off
            held = np.asarray(fixed, dtype=np.intp)
            mean_velocity[held] = constant_velocity[held]
        starts.insert(0, mean_velocity)
    # a kept tangent converges linearly: accelerate it
    depth = KEPT_TANGENT_ANDERSON if tangent_reuse is not None else 0

    def solve() -> NewtonResult:
        """Newton from ``starts[0]``; a start that is inadmissible, or the mean velocity when
        Newton fails from it, gives way to the next for good."""
        while True:
            try:
                return newton(
                    step_system, starts[0], tolerance=tolerance, max_iterations=max_iterations,
                    fixed=fixed, step=end, anderson=depth,
                )  # fmt: skip
            except ConvergenceError as error:
                inadmissible = error.iteration == 0 and error.reason.startswith("inadmissible")
                if not (inadmissible or starts[0] is mean_velocity) or len(starts) == 1:
                    raise
                logger.debug(
                    "integrate: step to %.6g s: %s, the next start", end,
                    "inadmissible start" if inadmissible else "failed from the mean velocity",
                )  # fmt: skip
                starts.pop(0)

    if step_solver is not None:
        solved = step_solver(step_system, starts[0])
        if solved is not None:
            a_new, count = solved
            return u_pred + beta * h * h * a_new, v_pred + gamma * h * a_new, a_new, count
    try:
        result = solve()
    except ConvergenceError:
        retried: NewtonResult | None = None
        if tangent_reuse is not None and tangent_reuse.refresh():
            logger.debug("integrate: step to %.6g s failed with a kept tangent, retrying", end)
            try:
                retried = solve()
            except ConvergenceError:
                if cutbacks <= 0:
                    raise
        if retried is None:
            if cutbacks <= 0:
                raise
            middle = 0.5 * (start + end)
            logger.debug("integrate: step to %.6g s failed, halving it", end)
            first = _alpha_interval(
                balance, scheme, (start, middle), state, tolerance=tolerance,
                max_iterations=max_iterations, fixed=fixed, cutbacks=cutbacks - 1,
                tangent_reuse=tangent_reuse, secant=secant, step_solver=step_solver,
            )  # fmt: skip
            second = _alpha_interval(
                balance, scheme, (middle, end), first[:3], tolerance=tolerance,
                max_iterations=max_iterations, fixed=fixed, cutbacks=cutbacks - 1,
                tangent_reuse=tangent_reuse, secant=(first[0] - u) / (middle - start),
                step_solver=step_solver,
            )  # fmt: skip
            return second[0], second[1], second[2], first[3] + second[3]
        result = retried
    a_new = result.solution
    return u_pred + beta * h * h * a_new, v_pred + gamma * h * a_new, a_new, result.iterations


def integrate(
    mass: Matrix,
    damping: Matrix | None,
    internal: ResidualTangent,
    external: Callable[[float], NDArray[np.float64]],
    u0: ArrayLike,
    v0: ArrayLike,
    times: ArrayLike,
    *,
    scheme: GeneralizedAlpha | None = None,
    fixed: ArrayLike | None = None,
    tolerance: float = 1e-8,
    max_iterations: int = 30,
    progress: bool = False,
    gyroscopic: Matrix | None = None,
    state_force: StateForce | None = None,
    max_cutbacks: int = 0,
    callback: Callable[
        [int, float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], None
    ]
    | None = None,
    store: bool = True,
    tangent_reuse: TangentReuse | None = None,
    step_solver: StepSolver | None = None,
) -> TimeHistory:
    """Integrate ``M a + (C + G) v + f_int(u) = f_ext(t)`` by the generalized-alpha method.

    Each step solves, for the new acceleration ``a_{n+1}`` with :func:`newton`, the
    alpha-weighted balance ``M a_{n+1-alpha_m} + (C + G) v_{n+1-alpha_f} + f_int(u_{n+1-alpha_f})
    = f_ext(t_{n+1-alpha_f})`` with Newmark updates of ``u`` and ``v``, starting from
    ``u_n + h (u_n - u_{n-1}) / h_{n-1}`` (the last step's mean velocity; ``u_n + h v_n`` at the
    first step and when Newton fails from the first). The initial acceleration comes from the
    equation at
    ``times[0]``. See ``docs/theory/fe_solvers.md`` section 5.

    Parameters
    ----------
    mass : sparse or dense matrix, shape (n, n)
        Mass (kg), positive definite on the free dofs.
    damping : sparse or dense matrix, shape (n, n), or None
        Viscous damping ``C`` (N s/m); None for none.
    internal : callable
        ``f, K = internal(u)``: internal force (N) and its tangent (N/m) at ``u`` (m). It may
        return the same tangent object again (a kept tangent): the step matrix's part of the
        mass, damping and that tangent is then not formed anew. A returned matrix must not be
        changed in place afterwards.
    external : callable
        ``f_ext(t)``: external force (N), shape (n,), at time ``t`` (s).
    u0, v0 : array_like, shape (n,)
        Initial displacement (m) and velocity (m/s).
    times : array_like, shape (n_t,)
        Strictly increasing output times (s); each interval is one step.
    scheme : GeneralizedAlpha, optional
        Parameters; default ``GeneralizedAlpha()`` (``rho_inf = 1``).
    fixed : array_like of int, optional
        Dofs with zero acceleration: they keep ``u0 + v0 t`` (held when ``v0`` is 0 there).
    tolerance, max_iterations : optional
        Passed to :func:`newton` for every step.
    progress : bool, optional
        Show a tqdm bar over the steps.
    gyroscopic : sparse or dense matrix, shape (n, n), optional
        Skew-symmetric gyroscopic matrix ``G`` (N s/m) of a rotating (ALE) body.
    state_force : callable, optional
        ``f, K_u, K_v = state_force(u, v, t)``: a force on the residual side that depends on
        the state and the time (N), e.g. contact with a road moving through the mesh and
        friction, with its tangents (N/m, N s/m; ``K_v`` may be None). It is evaluated at the
        alpha-weighted state ``(u, v)_{n+1-alpha_f}`` and time, like ``f_int``. Tangents given
        as :class:`~tiremodels.fe.lowrank.LowRankTangent` s (on one ``columns`` array) keep
        their factors: with a dense, unchanged rest of the step matrix, each Newton step is
        solved by the Woodbury identity with that rest's kept LU factors.
    max_cutbacks : int, optional
        When a step fails, split it into two halves and retry, at most this many times in a
        row (0: fail at once). The output times stay as given.
    callback : callable, optional
        ``callback(index, time, u, v, a)`` after every accepted step (and for the initial
        state, index 0): record outputs such as axle reactions without storing the history.
    store : bool, optional
        Keep the displacement, velocity and acceleration of every step (default). False keeps
        only the first and the last row (long runs with a ``callback``).
    tangent_reuse : TangentReuse, optional
        For an ``internal`` that keeps its tangent between evaluations (modified Newton): told
        the Newton iterations of every accepted step (``accepted``); when a step fails it is
        asked to compute exact tangents until the step is accepted (``refresh``), and the step
        is retried at full length before any halving. Its Newton iterations are
        Anderson-accelerated (:data:`KEPT_TANGENT_ANDERSON`).
    step_solver : StepSolver, optional
        Tried first on every step (e.g. a compiled Newton loop of a reduced model); a step it
        returns None for is solved as without it.

    Returns
    -------
    TimeHistory
        Displacement, velocity, acceleration at every time, and the Newton iterations.

    Raises
    ------
    ConvergenceError
        When a step fails; ``step`` is the time (s) the step ends at.
    """
    scheme = GeneralizedAlpha() if scheme is None else scheme
    _, _alpha_f, _beta, _gamma = scheme.parameters()
    t = np.asarray(times, dtype=float).ravel()
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("times must hold at least two strictly increasing values (s)")
    u = np.array(u0, dtype=float).ravel()
    v = np.array(v0, dtype=float).ravel()
    size = u.size
    if v.size != size or _shape(mass) != (size, size):
        raise ValueError(
            f"u0, v0 and mass must agree in size, got {size}, {v.size}, {_shape(mass)}"
        )
    free = _free_dofs(size, fixed)

    present = [(1.0, matrix) for matrix in (damping, gyroscopic) if matrix is not None]
    viscous = _combine(present) if present else None

    balance = _Balance(mass, viscous, internal, external, state_force)

    # initial acceleration: M a0 = f_ext(t0) - (C + G) v0 - f_int(u0) on the free dofs
    a = np.zeros(size)
    residual0, _ = balance(u, v, a, float(t[0]))
    try:
        a[free] = -_solve(_restrict(mass, free, size), residual0[free])
    except ArithmeticError as error:
        raise ValueError(f"mass matrix is singular on the free dofs ({error})") from error

    rows = t.size if store else 2
    displacement = np.empty((rows, size))
    velocity = np.empty((rows, size))
    acceleration = np.empty((rows, size))
    iterations = np.zeros(t.size, dtype=np.int64)
    displacement[0], velocity[0], acceleration[0] = u, v, a
    if callback is not None:
        callback(0, float(t[0]), u, v, a)

    bar = tqdm(total=t.size - 1, desc="time steps", unit="step", disable=None if progress else True)
    try:
        secant: NDArray[np.float64] | None = None  # the last step's mean velocity
        for index in range(1, t.size):
            u_old = u
            u, v, a, count = _alpha_interval(
                balance, scheme, (float(t[index - 1]), float(t[index])), (u, v, a),
                tolerance=tolerance, max_iterations=max_iterations, fixed=fixed,
                cutbacks=max_cutbacks, tangent_reuse=tangent_reuse, secant=secant,
                step_solver=step_solver,
            )  # fmt: skip
            secant = (u - u_old) / (t[index] - t[index - 1])
            if tangent_reuse is not None:
                tangent_reuse.accepted(count)
            row = index if store else 1
            displacement[row], velocity[row], acceleration[row] = u, v, a
            iterations[index] = count
            if callback is not None:
                callback(index, float(t[index]), u, v, a)
            bar.update(1)
    finally:
        bar.close()
    logger.info(
        "integrate: %d steps, rho_inf = %g, %d Newton iterations",
        t.size - 1, scheme.spectral_radius, int(iterations.sum()),
    )  # fmt: skip
    kept = t if store else t[[0, -1]]
    return TimeHistory(kept, displacement, velocity, acceleration, iterations)
