"""A reduced road run's time step as one compiled Newton loop (Numba, the ``fast`` extra).

The reduced model's time step spends most of its time outside the element kernels: the window
contact with its road lookups, the Woodbury solve, Anderson's least squares and the Python
around them (``docs/theory/mem.md`` section 6.1). :class:`CompiledStepSolver` runs a whole
step's Newton iterations in one Numba function: the same generalized-alpha balance, the same
kept structural tangent, the same Anderson acceleration (depth
:data:`~tiremodels.fe.solvers.KEPT_TANGENT_ANDERSON`), line search and convergence test as
:func:`~tiremodels.fe.solvers.newton`. The sampled elements go through the C function the
CasADi kernels were compiled to (:meth:`~tiremodels.fe.compiled.CompiledResiduals.c_entry`),
called by its address.

Two things differ from the NumPy path, both below the Newton tolerance's effect
(``docs/theory/mem.md`` section 4.1):

- **the road** is a cubic spline of the contact's road (the averaged road of the run, with its
  lead-in), tabulated at :data:`ROAD_SPACING` over the run's road coordinates; its largest
  error at the cells' midpoints is measured when it is built, and a table above
  :data:`ROAD_TOLERANCE` is not used;
- **the linear solve** uses the explicit inverse of the kept part of the step matrix and the
  Woodbury identity with the contact's 2x2 node blocks (section 4.1 there): the same
  iteration matrix, another rounding.

A step it cannot take (Newton fails, an element inverts at the start, a node leaves the road
table, a halved step, exact tangents after a failure) goes back to the integrator's Python path
from the start (:class:`~tiremodels.fe.solvers.StepSolver`). Numba is optional: without it,
or with ``TIREMODELS_NUMBA=0``, :func:`build_step_solver` returns None and the reduced model
runs as before.
"""

from __future__ import annotations

import ctypes
import importlib.util
import logging
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from tiremodels.fe.solvers import ARMIJO, KEPT_TANGENT_ANDERSON, MAX_BACKTRACKS, AlphaStep

if TYPE_CHECKING:
    from tiremodels.fe.compiled import CEntry
    from tiremodels.fe.contact import RoadContact
    from tiremodels.road import Road

__all__ = [
    "NUMBA_VARIABLE",
    "ROAD_SPACING",
    "ROAD_TOLERANCE",
    "CompiledStepSolver",
    "RoadTable",
    "attach_rim",
    "numba_available",
    "warm_up",
]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Environment variable that turns the compiled step off (``0``).
NUMBA_VARIABLE = "TIREMODELS_NUMBA"
#: Spacing of the road table [m].
ROAD_SPACING = 5e-5
#: Largest error of the road table accepted [m], measured at every cell's midpoint. The
#: exactly averaged sampled roads (texture, ISO 8608, CRG) have a continuous slope and stay
#: near 3 nm; a cleat averaged by quadrature has slope jumps, which a cubic cannot follow
#: (0.4 um on the contract's 1 cm cleat, where the compiled step then took 161 Newton
#: iterations against the Python path's 117): such roads run in Python.
ROAD_TOLERANCE = 1e-8
#: Most cells of a road table (a run of 200 m at the default spacing; 128 MB).
ROAD_CELLS = 2**22
#: Margin of the road table beyond the window nodes' reference x [m] (nodes move less).
ROAD_MARGIN = 0.02
#: Status codes of the compiled Newton loop.
CONVERGED, FAILED, INADMISSIBLE, OFF_TABLE = 0, 1, 2, 3


def numba_available() -> bool:
    """Whether Numba is installed and the compiled step not turned off (:data:`NUMBA_VARIABLE`)."""
    if os.environ.get(NUMBA_VARIABLE, "1") == "0":
        return False
    return importlib.util.find_spec("numba") is not None


@dataclass(frozen=True, eq=False)
class RoadTable:
    """A road's height as a cubic spline on a uniform grid, for compiled lookups.

    Attributes
    ----------
    first : float
        Road coordinate of the first knot [m].
    spacing : float
        Knot spacing [m].
    coefficients : ndarray, shape (n_cells, 4)
        Per cell, the cubic's coefficients from the highest power, in the cell's local
        coordinate ``s - s_i`` [m].
    error : float
        Largest difference from the road at the cells' midpoints [m].
    """

    first: float
    spacing: float
    coefficients: FloatArray
    error: float

    @classmethod
    def build(
        cls, road: Road, lower: float, upper: float, spacing: float = ROAD_SPACING
    ) -> RoadTable:
        """Tabulate ``road.height`` over ``[lower, upper]`` [m] (a not-a-knot cubic spline)."""
        if not (math.isfinite(lower) and math.isfinite(upper) and upper > lower):
            raise ValueError(f"the road table needs lower < upper, got [{lower}, {upper}] m")
        if not spacing > 0:
            raise ValueError(f"spacing = {spacing} m must be > 0")
        cells = max(math.ceil((upper - lower) / spacing), 3)
        knots = lower + spacing * np.arange(cells + 1)
        spline = CubicSpline(knots, np.asarray(road.height(knots), dtype=np.float64))
        middles = knots[:-1] + 0.5 * spacing
        error = float(np.max(np.abs(spline(middles) - road.height(middles))))
        coefficients = np.ascontiguousarray(spline.c.T)
        return cls(float(lower), float(spacing), coefficients, error)

    def height(self, s: FloatArray) -> FloatArray:
        """Heights [m] at road coordinates ``s`` [m] (NaN outside the table)."""
        return np.array([_road_height(self.first, self.spacing, self.coefficients, x) for x in s])


# --------------------------------------------------------------------------------------------
# the compiled functions (Numba is imported lazily: the module loads without it)
# --------------------------------------------------------------------------------------------


class _Arrays(NamedTuple):
    """Everything the compiled step reads, as arrays (one Numba type per reduction)."""

    mass: FloatArray  # (n, n)
    viscous: FloatArray  # (n, n): damping + gyroscopic
    linear: FloatArray  # (n, n): the internal force's linear part
    constant: FloatArray  # (n,): and its constant
    basis_used: FloatArray  # (n_moving, k): V at the sampled elements' dofs it moves
    moving: IntArray  # (n_moving,): their used-dof indices (the other rows of V are zero)
    reference_used: FloatArray  # (n_used,)
    unique_of_row: IntArray  # (n_rows,)
    weights: FloatArray  # (n_rows,)
    parameters: FloatArray  # the kernel's second input
    kernel_u: FloatArray  # (n_rows,): its first input
    kernel_r: FloatArray  # (n_rows,): its first output
    kernel_checks: FloatArray  # its second output
    arg_pointers: IntArray
    res_pointers: IntArray
    work_int: IntArray
    work_real: FloatArray
    gathered: FloatArray  # (n_used,)
    position: FloatArray  # (n_w, 2): window nodes' x, z at q = 0
    rows_xz: FloatArray  # (2 n_w, k): the window's V_x, then V_z rows
    rows_convective: FloatArray  # (n_w, k): its (D V)_x rows
    window_z: FloatArray  # (n_w,): reference z
    convective_offset: FloatArray  # (n_w,)
    stiffness: FloatArray  # (n_w,): node penalty stiffness [N/m]
    road: FloatArray  # (n_cells, 4): the road table
    inverse: FloatArray  # (n, n): the kept part of the step matrix, inverted
    inverse_columns_t: FloatArray  # (2 n_w, n): (inverse @ [V_x; V_z]^T)^T, zero cavity rows
    coupled: FloatArray  # (3 n_w, 2 n_w): [V_x; V_z; (D V)_x] @ (inverse @ [V_x; V_z]^T)[:k]


class _Rim(NamedTuple):
    """What an output sample reads: the rim elements' kernel and the rim rows, summed.

    The rim nodes do not move in the reduced model (the basis vanishes there), so the axle
    force ``(Fx, Fz, My)`` is a fixed linear functional ``T`` of the rim rows' reaction:
    ``-sum`` of the x rows, of the z rows, and the moment ``-sum (z r_x - x r_z)`` about the
    axle. Each linear operator's rim rows come here as their ``T`` products.
    """

    basis_used: FloatArray  # (n_moving, k): V at the rim elements' dofs it moves
    moving: IntArray
    reference_used: FloatArray
    unique_of_row: IntArray
    weights: FloatArray  # ones
    parameters: FloatArray
    kernel_u: FloatArray
    kernel_r: FloatArray
    kernel_checks: FloatArray
    arg_pointers: IntArray
    res_pointers: IntArray
    work_int: IntArray
    work_real: FloatArray
    gathered: FloatArray
    fixed_used: IntArray  # (n_fixed,): each rim dof's used-dof index, -1 if none
    resultant: FloatArray  # (3, n_fixed): T, from the rim rows to (Fx, Fz, My)
    linear_constant: FloatArray  # (3,): T times the springs' rim rows
    linear_rows: FloatArray  # (3, k)
    mass_rows: FloatArray  # (3, k): T (M V)[fixed]
    damping_rows: FloatArray
    gyroscopic_rows: FloatArray
    softening_rows: FloatArray
    load: FloatArray  # (3,)
    coupling_rows: FloatArray  # (3, k_a): T (S^T V_a)[fixed], zero columns without
    air: FloatArray  # (2, k_a): the cavity's pressure resultant on the rim


class _Scalars(NamedTuple):
    address: int  # the kernel's C function
    road_first: float
    road_spacing: float
    speed: float
    start: float
    road_offset: float
    slope_step: float
    smoothing: float
    friction: float
    slip_regularisation: float
    omega: float
    tolerance: float
    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float
    h: float


def _road_height(first: float, spacing: float, coefficients: FloatArray, s: float) -> float:
    cell = math.floor((s - first) / spacing)
    if cell < 0 or cell >= coefficients.shape[0]:
        return math.nan
    t = s - (first + cell * spacing)
    c = coefficients[cell]
    return float(((c[0] * t + c[1]) * t + c[2]) * t + c[3])


def _functions(*, sampler: bool = False) -> Any:
    """The compiled Newton loop, or the sampler (:mod:`tiremodels.mor._step_kernels`)."""
    from tiremodels.mor import _step_kernels

    return _step_kernels.sample if sampler else _step_kernels.newton


def warm_up() -> bool:
    """Load (or compile) the compiled step now, not in the first road run; True if available.

    Numba compiles it once per installation (about half a minute) and caches it on disk; a
    process then loads it in well under a second.
    """
    if not numba_available():
        return False
    empty = np.zeros(0)
    arrays = _empty(_Arrays)
    scalars = _Scalars(0, *([0.0] * (len(_Scalars._fields) - 1)))
    _functions()(arrays, scalars, empty, empty, empty, empty, empty, empty, 0.0, 1, 0.0, 0, 0)
    _functions(sampler=True)(arrays, scalars, _empty(_Rim), 0, empty, empty, empty, empty, 0.0)
    return True


def _empty(kind: Any) -> Any:
    """An ``_Arrays`` or ``_Rim`` of empty arrays of the right types (to compile, not to run)."""
    empty, square, index = np.zeros(0), np.zeros((0, 0)), np.zeros(0, dtype=np.int64)
    return kind(
        **{
            name: index if name in _INTEGER_FIELDS else square if name in _MATRIX_FIELDS else empty
            for name in kind._fields
        }
    )


_INTEGER_FIELDS = (
    "moving", "unique_of_row", "arg_pointers", "res_pointers", "work_int", "fixed_used",
)  # fmt: skip
_MATRIX_FIELDS = (
    "mass", "viscous", "linear", "basis_used", "position", "rows_xz", "rows_convective", "road",
    "inverse", "inverse_columns_t", "coupled", "linear_rows", "mass_rows", "damping_rows",
    "gyroscopic_rows", "softening_rows", "coupling_rows", "air", "resultant",
)  # fmt: skip


class CompiledStepSolver:
    """Solves a reduced road run's time steps in one compiled call each.

    Built by :func:`build_step_solver`; an :class:`~tiremodels.fe.solvers.StepSolver`.

    Attributes
    ----------
    evaluations : int
        Residual evaluations of the compiled steps.
    steps, fallbacks : int
        Steps solved here, and steps handed back to the Python path.
    road : RoadTable
        The road table.
    """

    def __init__(
        self,
        arrays: _Arrays,
        scalars: _Scalars,
        kept: Any,
        base: Any,
        road: RoadTable,
        library: ctypes.CDLL,
    ) -> None:
        self._arrays = arrays
        self._scalars = scalars
        self._kept = kept  # the _ReusedTangent: its tangent and whether it is exact now
        self._base = base  # tangent -> the kept part of the step matrix
        self._tangent: FloatArray | None = None
        self.road = road
        self._libraries = [library]  # the kernels' libraries, kept loaded with the solver
        self.evaluations = 0
        self.steps = 0
        self.fallbacks = 0
        self._newton = _functions()
        self._sampler = _functions(sampler=True)
        self._rim: _Rim | None = None
        self._rim_address = 0

    def sample(
        self, time: float, z: FloatArray, rate: FloatArray, acceleration: FloatArray
    ) -> tuple[float, ...] | None:
        """``(Fx, Fz, My, normal force)`` of an output sample, or None (the Python sample).

        The same formulas as the reduced model's ``_reaction`` and normal forces, compiled;
        None without a rim kernel or when a node is off the road table.
        """
        if self._rim is None:
            return None
        k = self._arrays.basis_used.shape[1]
        fx, fz, my, normal, status = self._sampler(
            self._arrays, self._scalars, self._rim, self._rim_address,
            np.ascontiguousarray(z[:k]), np.ascontiguousarray(rate[:k]),
            np.ascontiguousarray(acceleration[:k]), np.ascontiguousarray(z[k:]), float(time),
        )  # fmt: skip
        if status != 0:
            return None
        return float(fx), float(fz), float(my), float(normal)

    def _refresh(self) -> None:
        """The inverse and the Woodbury blocks of the step matrix's kept part."""
        tangent = self._kept.tangent
        if tangent is self._tangent:
            return
        A = self._arrays
        k = A.basis_used.shape[1]
        inverse = np.linalg.inv(self._base(tangent))
        n_window = A.window_z.size
        columns = np.zeros((inverse.shape[0], 2 * n_window))
        columns[:k] = A.rows_xz.T
        inverse_columns = inverse @ columns
        rows = np.concatenate([A.rows_xz, A.rows_convective])
        self._arrays = A._replace(
            inverse=np.ascontiguousarray(inverse),
            inverse_columns_t=np.ascontiguousarray(inverse_columns.T),
            coupled=np.ascontiguousarray(rows @ inverse_columns[:k]),
        )
        self._tangent = tangent

    def __call__(self, step: AlphaStep, start: FloatArray) -> tuple[FloatArray, int] | None:
        """The step's new acceleration and Newton iterations, or None (the Python path)."""
        S = self._scalars
        # a halved step needs another step matrix; the times' round-off does not
        if self._kept.exact or self._kept.tangent is None or abs(step.h - S.h) > 1e-9 * S.h:
            return None
        if step.h != S.h:
            S = S._replace(h=step.h)
        self._refresh()
        try:
            solution, iterations, evaluations, status = self._newton(
                self._arrays, S, np.ascontiguousarray(start, dtype=np.float64),
                step.u_pred, step.v_pred, step.u_old, step.v_old, step.a_old, step.time_f,
                KEPT_TANGENT_ANDERSON, ARMIJO, MAX_BACKTRACKS, 30,
            )  # fmt: skip
        except np.linalg.LinAlgError:  # a singular capacitance: the Python path decides
            self.fallbacks += 1
            return None
        self.evaluations += int(evaluations)
        if status != CONVERGED:
            self.fallbacks += 1
            logger.debug(
                "compiled step to %.6g s: %s, the Python path", step.time_f,
                {FAILED: "no convergence", INADMISSIBLE: "inadmissible start",
                 OFF_TABLE: "a node off the road table"}[int(status)],
            )  # fmt: skip
            return None
        self.steps += 1
        return np.asarray(solution, dtype=np.float64), int(iterations)


def attach_rim(
    solver: CompiledStepSolver,
    *,
    entry: CEntry,
    basis_used: FloatArray,
    reference_used: FloatArray,
    unique_of_row: IntArray,
    fixed_used: IntArray,
    linear_constant: FloatArray,
    linear_rows: FloatArray,
    mass_rows: FloatArray,
    damping_rows: FloatArray,
    gyroscopic_rows: FloatArray,
    softening_rows: FloatArray,
    load: FloatArray,
    coupling_rows: FloatArray,
    air: FloatArray,
    basis_rows: FloatArray,
    position: FloatArray,
) -> None:
    """Give ``solver`` the rim rows and the rim elements' kernel: compiled output samples.

    The rows are summed into the axle force here (:class:`_Rim`); a basis that moves the rim
    (``basis_rows`` not zero, which the reductions here never make) keeps the Python samples.
    """
    if np.any(basis_rows != 0.0):
        logger.info("compiled samples: the basis moves the rim; the Python samples")
        return
    library, address = _loaded(entry)
    if address is None:
        return
    x, z = position[:, 0], position[:, 1]
    resultant = np.zeros((3, 2 * x.size))
    resultant[0, 0::2] = -1.0  # Fx = -sum r_x
    resultant[1, 1::2] = -1.0  # Fz = -sum r_z
    resultant[2, 0::2] = -z  # My = -sum (z r_x - x r_z)
    resultant[2, 1::2] = x
    solver._rim = _Rim(
        **_kernel_fields(entry, basis_used, reference_used, unique_of_row, np.ones(entry.n_rows)),
        fixed_used=_owned(fixed_used, np.int64),
        resultant=_owned(resultant),
        linear_constant=_owned(resultant @ linear_constant),
        linear_rows=_owned(resultant @ linear_rows),
        mass_rows=_owned(resultant @ mass_rows),
        damping_rows=_owned(resultant @ damping_rows),
        gyroscopic_rows=_owned(resultant @ gyroscopic_rows),
        softening_rows=_owned(resultant @ softening_rows),
        load=_owned(resultant @ load),
        coupling_rows=_owned(resultant @ coupling_rows),
        air=_owned(air),
    )
    solver._rim_address = address
    solver._libraries.append(library)


def _loaded(entry: CEntry) -> tuple[ctypes.CDLL, int | None]:
    """The kernel's shared library, loaded, and its C function's address (None if absent)."""
    library = ctypes.CDLL(str(entry.library))
    return library, ctypes.cast(getattr(library, entry.symbol), ctypes.c_void_p).value


def _kernel_fields(
    entry: CEntry,
    basis_used: FloatArray,
    reference_used: FloatArray,
    unique_of_row: IntArray,
    weights: FloatArray,
) -> dict[str, Any]:
    """The fields of a C kernel's evaluation (``_Arrays`` and ``_Rim`` have them alike).

    Only the basis rows that move a dof are kept (on the rim elements, half are the rim's).
    """
    moving = np.flatnonzero(np.any(basis_used != 0.0, axis=1))
    return {
        "basis_used": _owned(basis_used[moving]),
        "moving": _owned(moving, np.int64),
        "reference_used": _owned(reference_used),
        "unique_of_row": _owned(unique_of_row, np.int64),
        "weights": _owned(weights),
        "parameters": _owned(entry.parameters),
        "kernel_u": np.zeros(entry.n_rows),
        "kernel_r": np.zeros(entry.n_rows),
        "kernel_checks": np.zeros(max(entry.n_checks, 1)),
        "arg_pointers": np.zeros(max(entry.n_arg, 2), dtype=np.int64),
        "res_pointers": np.zeros(max(entry.n_res, 2), dtype=np.int64),
        "work_int": np.zeros(max(entry.n_iw, 1), dtype=np.int64),
        "work_real": np.zeros(max(entry.n_w, 1)),
        "gathered": np.zeros(reference_used.size),
    }


def _owned(values: Any, dtype: Any = np.float64) -> Any:
    """A C-contiguous, writeable array (one Numba type for every run's arrays)."""
    return np.require(values, dtype=dtype, requirements=["C", "W"])


def build_step_solver(
    *,
    entry: CEntry,
    basis_used: FloatArray,
    reference_used: FloatArray,
    unique_of_row: IntArray,
    weights: FloatArray,
    mass: FloatArray,
    viscous: FloatArray,
    linear: FloatArray,
    constant: FloatArray,
    contact: RoadContact,
    stiffness: FloatArray,
    position: FloatArray,
    rows: FloatArray,
    window_z: FloatArray,
    convective_offset: FloatArray,
    omega: float,
    scheme: tuple[float, float, float, float],
    h: float,
    duration: float,
    tolerance: float,
    kept: Any,
    base: Any,
) -> CompiledStepSolver | None:
    """A :class:`CompiledStepSolver` for one road run, or None (with the reason logged).

    Parameters are the reduced run's pieces: the kernel's C entry and the sampled elements'
    rows; the balance's mass, viscous and linear matrices and constant (on all unknowns,
    structure then cavity); the vertical-gap contact, its node stiffness [N/m], the window's
    reference positions [m] and basis rows ``[V_x; V_z; (D V)_x]``; the spin ``omega``
    [rad/s]; the scheme's ``(alpha_m, alpha_f, beta, gamma)``; the time step and the run's
    length from the lead-in's start [s]; Newton's tolerance; the kept tangent (a
    ``_ReusedTangent``) and ``base(tangent)``, the kept part of the step matrix.
    """
    if not numba_available():
        return None
    if contact.gap != "vertical":
        logger.info("compiled step: only the vertical gap is compiled; the Python path")
        return None
    x = position[:, 0]
    travel = (contact.speed * np.array([0.0, duration])).tolist()
    lower = float(x.min()) - ROAD_MARGIN + min(travel) + contact.start - 2 * contact.slope_step
    upper = float(x.max()) + ROAD_MARGIN + max(travel) + contact.start + 2 * contact.slope_step
    if (upper - lower) / ROAD_SPACING > ROAD_CELLS:
        logger.info("compiled step: the run is too long for a road table; the Python path")
        return None
    road = RoadTable.build(contact.road, lower, upper)
    if not road.error <= ROAD_TOLERANCE:
        logger.info(
            "compiled step: the road table is off by %.3g m (> %.3g m); the Python path",
            road.error, ROAD_TOLERANCE,
        )  # fmt: skip
        return None
    library, address = _loaded(entry)
    if address is None:
        return None
    n = mass.shape[0]
    n_window = window_z.size
    arrays = _Arrays(
        mass=_owned(mass),
        viscous=_owned(viscous),
        linear=_owned(linear),
        constant=_owned(constant),
        **_kernel_fields(entry, basis_used, reference_used, unique_of_row, weights),
        position=_owned(position),
        rows_xz=_owned(rows[: 2 * window_z.size]),
        rows_convective=_owned(rows[2 * window_z.size :]),
        window_z=_owned(window_z),
        convective_offset=_owned(convective_offset),
        stiffness=_owned(stiffness),
        road=road.coefficients,
        inverse=np.zeros((n, n)),
        inverse_columns_t=np.zeros((2 * n_window, n)),
        coupled=np.zeros((3 * n_window, 2 * n_window)),
    )
    alpha_m, alpha_f, beta, gamma = scheme
    scalars = _Scalars(
        address=address,
        road_first=road.first,
        road_spacing=road.spacing,
        speed=float(contact.speed),
        start=float(contact.start),
        road_offset=float(contact.road_offset),
        slope_step=float(contact.slope_step),
        smoothing=float(contact.penalty_smoothing),
        friction=float(contact.friction),
        slip_regularisation=float(contact.slip_regularisation),
        omega=float(omega),
        tolerance=float(tolerance),
        alpha_m=alpha_m,
        alpha_f=alpha_f,
        beta=beta,
        gamma=gamma,
        h=float(h),
    )
    return CompiledStepSolver(arrays, scalars, kept, base, road, library)
