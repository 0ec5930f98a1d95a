"""The ring's CasADi functions: built once per process and shared by every parameter set.

Every number of a model (springs, masses, Magic Formula coefficients, speed, load) enters the
functions as a symbolic parameter vector, and the effective road as a parametric linear look-up
table, so that ``with_parameters`` and a new road cost no rebuild: a DOE of hundreds of runs
builds each function once. Functions are cached by the size of the road table.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from tiremodels.rigidring.backend import CASADI
from tiremodels.rigidring.equations import OUTPUT_NAMES, STATE_NAMES, RingInputs, ring_derivatives
from tiremodels.rigidring.magic_formula import (
    LongitudinalCoefficients,
    RollingCoefficients,
    RollingRadiusCoefficients,
)

logger = logging.getLogger(__name__)

__all__ = [
    "CONSTANT_NAMES",
    "RingFunctions",
    "pack_parameters",
    "ring_functions",
    "rk4_interval",
]

CONSTANT_NAMES: tuple[str, ...] = (
    "belt_mass", "belt_inertia", "rim_inertia", "axle_mass",
    "c_bx", "k_bx", "c_bz", "k_bz", "c_bt", "k_bt", "c_rz", "k_rz",
    "unloaded_radius", "speed", "load", "axle_free", "relaxation_length", "drive_torque",
    "inflation_pressure", "low_speed_damping", "low_speed_limit",
)  # fmt: skip

_COEFFICIENT_TYPES: tuple[type[Any], ...] = (
    LongitudinalCoefficients,
    RollingCoefficients,
    RollingRadiusCoefficients,
)

N_STATES = len(STATE_NAMES)
N_OUTPUTS = len(OUTPUT_NAMES)


def _field_names(cls: type[Any]) -> tuple[str, ...]:
    return tuple(spec.name for spec in dataclasses.fields(cls))


def _symbolic_instance(cls: type[Any], symbols: list[Any]) -> Any:
    """An instance of a coefficient dataclass whose fields are CasADi symbols (no validation)."""
    instance = object.__new__(cls)
    for name in _field_names(cls):
        symbol = ca.SX.sym(f"{cls.__name__}.{name}")
        symbols.append(symbol)
        object.__setattr__(instance, name, symbol)
    return instance


def pack_parameters(
    constants: Mapping[str, float],
    longitudinal: LongitudinalCoefficients,
    rolling: RollingCoefficients,
    rolling_radius: RollingRadiusCoefficients,
) -> np.ndarray:
    """The numeric parameter vector, in the order the symbolic functions expect."""
    values = [float(constants[name]) for name in CONSTANT_NAMES]
    for instance in (longitudinal, rolling, rolling_radius):
        values.extend(float(getattr(instance, name)) for name in _field_names(type(instance)))
    return np.asarray(values, dtype=float)


@dataclass(frozen=True)
class RingFunctions:
    """The ring's CasADi functions (built once per process).

    The effective road enters as ``r = (w, dw/dx, beta_y)`` at the belt centre, so the road
    itself is not part of the functions: the CVODES path feeds ``r`` from a look-up table of the
    run's road, the RK4 path from road samples at the stage times, and the static solves a flat
    ``r = (level, 0, 0)``.

    Attributes
    ----------
    derivatives : casadi.Function
        (x[11], p, r[3]) -> dx/dt[11].
    outputs : casadi.Function
        (x[11], p, r[3]) -> y in the order of ``OUTPUT_NAMES``.
    jacobian : casadi.Function
        (x[11], p, r[3]) -> d(dx/dt)/dx [11 x 11] (road held fixed).
    n_parameters : int
        Length of the parameter vector p (see :func:`pack_parameters`).
    """

    derivatives: ca.Function
    outputs: ca.Function
    jacobian: ca.Function
    n_parameters: int


@functools.lru_cache(maxsize=1)
def ring_functions() -> RingFunctions:
    """Build (once per process) the ring's CasADi SX functions."""
    logger.debug("building the rigid-ring CasADi functions")
    state = ca.SX.sym("x", N_STATES)
    constant_symbols = {name: ca.SX.sym(name) for name in CONSTANT_NAMES}
    symbols: list[Any] = [constant_symbols[name] for name in CONSTANT_NAMES]
    longitudinal, rolling, rolling_radius = (
        _symbolic_instance(cls, symbols) for cls in _COEFFICIENT_TYPES
    )
    parameters = ca.vertcat(*symbols)
    road_input = ca.SX.sym("r", 3)

    def road(_: Any) -> tuple[Any, Any, Any]:
        return road_input[0], road_input[1], road_input[2]

    inputs = RingInputs(constant_symbols, longitudinal, rolling, rolling_radius)
    derivatives, outputs = ring_derivatives(
        [state[i] for i in range(N_STATES)], inputs, road, CASADI
    )
    xdot = ca.vertcat(*derivatives)
    y = ca.vertcat(*(outputs[name] for name in OUTPUT_NAMES))
    arguments = [state, parameters, road_input]
    names = ["x", "p", "r"]
    return RingFunctions(
        derivatives=ca.Function("ring_derivatives", arguments, [xdot], names, ["xdot"]),
        outputs=ca.Function("ring_outputs", arguments, [y], names, ["y"]),
        jacobian=ca.Function(
            "ring_jacobian", arguments, [ca.jacobian(xdot, state)], names, ["jac"]
        ),
        n_parameters=int(parameters.numel()),
    )


def cvodes_integrator(
    grid: np.ndarray, table: np.ndarray, times: np.ndarray, tolerance: float = 1e-7
) -> ca.Function:
    """A CVODES integrator for one road: the effective-road table is a fixed look-up.

    Parameters
    ----------
    grid : ndarray
        Road positions of the table [m], increasing.
    table : ndarray
        (3, n) channels w [m], dw/dx [-], beta_y [rad] at ``grid``.
    times : ndarray
        Output times after the start [s] (the start itself excluded).
    """
    functions = ring_functions()
    lookup = ca.interpolant("effective_road", "linear", [grid], table.ravel(order="F"))
    state = ca.MX.sym("x", N_STATES)
    parameters = ca.MX.sym("p", functions.n_parameters)
    road = lookup(state[1] + state[0])  # at the belt centre, s + dx
    ode = functions.derivatives(state, parameters, road)
    options = {
        "abstol": tolerance * 1e-2,
        "reltol": tolerance,
        "max_num_steps": 500_000,
        "max_step_size": float(np.min(np.diff(np.concatenate([[0.0], times])))),
    }
    return ca.integrator(
        "ring_cvodes", "cvodes", {"x": state, "p": parameters, "ode": ode}, 0.0, times, options
    )


def stage_offsets(substeps: int) -> np.ndarray:
    """Times of the RK4 stage road samples within one output interval, as fractions of it."""
    return np.arange(2 * substeps + 1) / (2.0 * substeps)


#: Output intervals per call of the accumulated RK4 block (amortises the per-call overhead).
RK4_BLOCK = 10


def rk4_integrate(
    initial: np.ndarray, road: np.ndarray, parameters: np.ndarray, interval: float, substeps: int
) -> np.ndarray:
    """Fixed-step RK4 over ``road.shape[1]`` output intervals; the states after each.

    Parameters
    ----------
    initial : ndarray
        State at the start (11).
    road : ndarray
        The road at the belt for every interval, sampled at the :func:`stage_offsets` of the
        interval, each sample (w, dw/dx, beta_y): shape (3 (2 substeps + 1), intervals).
        The sample is shifted to the belt position to first order, w(s + dx) = w(s) + w'(s) dx.
    parameters : ndarray
        Packed parameters (:func:`pack_parameters`).
    interval : float
        Output interval [s].
    substeps : int
        RK4 steps per interval.

    Returns
    -------
    ndarray
        States after each interval, shape (11, intervals).
    """
    steps = road.shape[1]
    blocks, rest = divmod(steps, RK4_BLOCK)
    parts = []
    state = initial
    if blocks:
        final, trajectory = _rk4_blocks(blocks, substeps)(
            state, road[:, : blocks * RK4_BLOCK], parameters, interval
        )
        parts.append(np.asarray(trajectory))
        state = np.asarray(final)[:, -1]  # mapaccum returns the accumulator after every block
    if rest:
        _, trajectory = _rk4_single(rest, substeps)(
            state, road[:, blocks * RK4_BLOCK :], parameters, interval
        )
        parts.append(np.asarray(trajectory))
    return np.hstack(parts)


@functools.lru_cache(maxsize=64)
def _rk4_blocks(blocks: int, substeps: int) -> ca.Function:
    """``blocks`` calls of an unrolled block of RK4_BLOCK intervals (cached)."""
    return _rk4_block(RK4_BLOCK, substeps).mapaccum("ring_rk4_blocks", blocks, 1)


@functools.lru_cache(maxsize=64)
def _rk4_single(steps: int, substeps: int) -> ca.Function:
    """``steps`` calls of a one-interval block (the remainder of a run, cached)."""
    return _rk4_block(1, substeps).mapaccum("ring_rk4_rest", steps, 1)


@functools.lru_cache(maxsize=16)
def _rk4_block(size: int, substeps: int) -> ca.Function:
    """(x, U[3 samples, size], p, h) -> (x after the block, states after each interval)."""
    interval = _rk4_interval(substeps)
    samples = 3 * (2 * substeps + 1)
    state = ca.SX.sym("x", N_STATES)
    road = ca.SX.sym("U", samples, size)
    parameters = ca.SX.sym("p", ring_functions().n_parameters)
    step = ca.SX.sym("h")
    current = state
    states = []
    for column in range(size):
        current = interval(current, road[:, column], parameters, step)
        states.append(current)
    return ca.Function(
        "ring_rk4_block", [state, road, parameters, step], [current, ca.horzcat(*states)]
    )


def rk4_interval(substeps: int) -> ca.Function:
    """One output interval of ``substeps`` RK4 steps: (x[11], u, p, h) -> x after it.

    ``u`` holds the road samples of the interval at :func:`stage_offsets` (3 per sample, w
    referred to the axle; shifted to the belt by ``dw/dx dx`` inside). Cached per process.
    """
    return _rk4_interval(substeps)


@functools.lru_cache(maxsize=16)
def _rk4_interval(substeps: int) -> ca.Function:
    """One output interval of ``substeps`` RK4 steps."""
    functions = ring_functions()
    f = functions.derivatives
    samples = 2 * substeps + 1
    state = ca.SX.sym("x", N_STATES)
    road = ca.SX.sym("u", 3 * samples)
    parameters = ca.SX.sym("p", functions.n_parameters)
    step = ca.SX.sym("h")

    def road_at(index: int, x: Any) -> Any:
        w, gradient, slope = road[3 * index], road[3 * index + 1], road[3 * index + 2]
        return ca.vertcat(w + gradient * x[1], gradient, slope)

    h = step / substeps
    x = state
    for k in range(substeps):
        begin, middle, end = 2 * k, 2 * k + 1, 2 * k + 2
        k1 = f(x, parameters, road_at(begin, x))
        x2 = x + h / 2 * k1
        k2 = f(x2, parameters, road_at(middle, x2))
        x3 = x + h / 2 * k2
        k3 = f(x3, parameters, road_at(middle, x3))
        x4 = x + h * k3
        k4 = f(x4, parameters, road_at(end, x4))
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("ring_rk4", [state, road, parameters, step], [x])
