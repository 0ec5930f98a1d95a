"""The time-domain stage: the ring's damping (and slip stiffness) from a dynamic cleat run.

A CasADi NLP solved by ipopt with multiple shooting (``docs/theory/calibration.md`` section 4):
the states at every output time are unknowns beside the damping parameters, each interval of
RK4 steps ties one to the next (equality constraints), and the objective is the squared misfit
of the ring's axle-force deviations on the reference's. CasADi gives the exact derivatives of
all of it (Jacobian of the constraints, Hessian of the Lagrangian); the standard errors come from
CasADi's Jacobian of the single-shooting residual at the optimum.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import casadi as ca
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from tiremodels.calibrate.plan import CalibrationError, CalibrationPlan
from tiremodels.calibrate.reference import ReferenceTests
from tiremodels.calibrate.stages import (
    StageFit,
    _correlation_table,
    _covariance,
    _parameter_table,
    force_deviations,
    signal_error_rows,
)
from tiremodels.rigidring import RigidRingTire
from tiremodels.rigidring.equations import OUTPUT_NAMES
from tiremodels.rigidring.magic_formula import LongitudinalCoefficients
from tiremodels.rigidring.symbolic import CONSTANT_NAMES, ring_functions, rk4_interval
from tiremodels.rigs import RoadRunResult

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

__all__ = ["DAMPING_BOUNDS", "fit_damping"]

#: The parameters of the time-domain fit and their bounds (DAMP_RESIDUAL in s).
DAMPING_BOUNDS: dict[str, tuple[float, float]] = {
    "DAMP_LONG": (0.002, 0.5),
    "DAMP_WINDUP": (0.002, 0.5),
    "DAMP_RESIDUAL": (0.0, 0.02),
    "LKX": (0.05, 2.0),
}
#: Typical sizes that scale the NLP's parameter unknowns.
_NOMINAL = {"DAMP_LONG": 0.05, "DAMP_WINDUP": 0.05, "DAMP_RESIDUAL": 0.002, "LKX": 1.0}
_DAMPERS = ("k_bx", "k_bz", "k_bt", "k_rz")
#: Weight of the pull towards the starting values, against the mean squared scaled misfit [-].
REGULARISATION_WEIGHT = 0.01
#: The spread of each starting value the pull allows, as a fraction of its typical size [-].
REGULARISATION_SPREAD = {"DAMP_LONG": 1.0, "DAMP_WINDUP": 1.0, "DAMP_RESIDUAL": 1.0, "LKX": 0.5}
#: Where LKX (the slip-stiffness scaling) sits in the packed parameter vector.
_LKX_INDEX = len(CONSTANT_NAMES) + [
    spec.name for spec in dataclasses.fields(LongitudinalCoefficients)
].index("lkx")


def _damping_map(
    model: RigidRingTire, load: float, speed: float, names: tuple[str, ...]
) -> FloatArray:
    """d(packed parameters)/d(damping parameters): the dampers are linear in them."""
    base = model.constants(load=load, speed=speed).as_dict()
    columns = []
    for name in names:
        if name == "LKX":  # a coefficient of the packed vector itself
            column = np.zeros(ring_functions().n_parameters)
            column[_LKX_INDEX] = 1.0
            columns.append(column)
            continue
        step = _NOMINAL[name]
        moved = model.with_parameters(**{name: model.parameters[name] + step})
        changed = moved.constants(load=load, speed=speed).as_dict()
        column = np.zeros(ring_functions().n_parameters)
        for damper in _DAMPERS:
            column[CONSTANT_NAMES.index(damper)] = (changed[damper] - base[damper]) / step
        columns.append(column)
    return np.column_stack(columns)


def fit_damping(
    tests: ReferenceTests,
    prior: RigidRingTire,
    current: RigidRingTire,
    plan: CalibrationPlan,
    *,
    max_iterations: int = 200,
) -> StageFit:
    """DAMP_LONG, DAMP_WINDUP, DAMP_RESIDUAL and LKX by a multiple-shooting fit of a cleat run.

    LKX scales the Magic Formula's longitudinal slip stiffness: over a cleat the tread's slip
    damps the belt's fore-aft motion (a damper C_kappa / V in the contact), which the reference's
    own tread contact may do more or less.

    The ring (``current``, the rim held by ``plan.held_rim_inertia`` as the reference's spin
    is) rolls over ``plan.dynamic``; its force deviations ``(Fz - Fz(0), Fx - Fx(0))`` are
    fitted to the reference's, each channel scaled by the reference's peak-to-peak.

    Raises
    ------
    CalibrationError
        If ipopt does not converge.
    """
    start = time.perf_counter()
    rig = plan.dynamic
    names = tuple(DAMPING_BOUNDS)
    held = current.with_parameters(rim_inertia=plan.held_rim_inertia)
    shooting = held.shooting_inputs(rig)
    prepared = shooting.prepared
    p0 = prepared.parameters
    load = float(p0[CONSTANT_NAMES.index("load")])
    speed = float(p0[CONSTANT_NAMES.index("speed")])
    theta0 = np.array([held.parameters[n] for n in names])
    scale = np.array([max(abs(t), _NOMINAL[n]) for t, n in zip(theta0, names, strict=True)])
    damping_map = _damping_map(held, load, speed, names)
    times = prepared.times
    reference = force_deviations(tests.dynamic, times)
    channel_scale = np.maximum(np.ptp(reference, axis=1), 1.0)
    intervals = shooting.road.shape[1]
    n_states = prepared.initial_state.size

    # ---- symbols: scaled parameters z (theta = scale z) and the states at every output time
    z = ca.MX.sym("z", len(names))
    states = ca.MX.sym("X", n_states, intervals + 1)
    parameters = ca.DM(p0) + ca.DM(damping_map) @ (ca.DM(scale) * z - ca.DM(theta0))
    step = rk4_interval(shooting.substeps).map(intervals, "serial")
    road = ca.DM(shooting.road)
    successors = step(states[:, :intervals], road, ca.repmat(parameters, 1, intervals),
                      shooting.interval)  # fmt: skip
    gaps = ca.vec(states[:, 1:] - successors)

    def residual_of(trajectory: ca.MX) -> ca.MX:
        node_road = ca.DM(shooting.node_road)
        belt_road = ca.vertcat(
            node_road[0, :] + node_road[1, :] * trajectory[1, :], node_road[1, :], node_road[2, :]
        )
        outputs = ring_functions().outputs.map(intervals + 1, "serial")(
            trajectory, ca.repmat(parameters, 1, intervals + 1), belt_road
        )
        fz = outputs[OUTPUT_NAMES.index("Fz"), :]
        fx = outputs[OUTPUT_NAMES.index("Fx"), :]
        misfit = ca.vertcat(
            (fz - fz[0] - ca.DM(reference[0]).T) / channel_scale[0],
            (fx - fx[0] - ca.DM(reference[1]).T) / channel_scale[1],
        )
        scaled: ca.MX = ca.vec(misfit.T) / math.sqrt(intervals + 1)
        return scaled

    # Tikhonov term towards the starting values (the modal stage's damping, the prior's LKX):
    # where the ring cannot follow the reference's response, the fit stays near them instead of
    # running to a bound (docs/theory/calibration.md section 4).
    spread = np.array([max(abs(t), _NOMINAL[n]) * REGULARISATION_SPREAD[n]
                       for t, n in zip(theta0, names, strict=True)])  # fmt: skip
    prior_term = (
        math.sqrt(REGULARISATION_WEIGHT) * (ca.DM(scale) * z - ca.DM(theta0)) / ca.DM(spread)
    )
    residual = ca.vertcat(residual_of(states), prior_term)
    objective = ca.sumsqr(residual)

    # ---- initial guess: the ring's own trajectory at the current damping
    accumulate = rk4_interval(shooting.substeps).mapaccum("ring_shooting_guess", intervals)
    guess = np.asarray(
        accumulate(prepared.initial_state, road, ca.repmat(ca.DM(p0), 1, intervals),
                   shooting.interval)
    )  # fmt: skip
    guess_states = np.column_stack([prepared.initial_state, guess])
    unknowns = ca.vertcat(ca.vec(states), z)
    solver = ca.nlpsol(
        "ring_damping_fit", "ipopt", {"x": unknowns, "f": objective, "g": gaps},
        {"print_time": False,
         "ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iterations, "tol": 1e-9}},
    )  # fmt: skip
    lower_states = np.full((n_states, intervals + 1), -np.inf)
    upper_states = np.full((n_states, intervals + 1), np.inf)
    lower_states[:, 0] = upper_states[:, 0] = prepared.initial_state  # the start is the state
    lower_z = np.array([DAMPING_BOUNDS[n][0] for n in names]) / scale
    upper_z = np.array([DAMPING_BOUNDS[n][1] for n in names]) / scale
    x0 = np.concatenate([guess_states.ravel(order="F"), theta0 / scale])
    solution = solver(
        x0=x0,
        lbx=np.concatenate([lower_states.ravel(order="F"), lower_z]),
        ubx=np.concatenate([upper_states.ravel(order="F"), upper_z]),
        lbg=0.0,
        ubg=0.0,
    )
    stats = solver.stats()
    if not stats.get("success", False):
        raise CalibrationError(
            f"the damping fit did not converge: ipopt {stats.get('return_status')} after "
            f"{stats.get('iter_count')} iterations"
        )
    z_best = np.asarray(solution["x"]).ravel()[-len(names) :]
    theta = scale * z_best
    values = dict(zip(names, map(float, theta), strict=True))

    # ---- standard errors: CasADi's Jacobian of the single-shooting residual at the optimum
    trajectory = accumulate(prepared.initial_state, road, ca.repmat(parameters, 1, intervals),
                            shooting.interval)  # fmt: skip
    single = ca.vertcat(
        residual_of(ca.horzcat(ca.DM(prepared.initial_state), trajectory)), prior_term
    )
    evaluate = ca.Function("ring_damping_residual", [z], [single, ca.jacobian(single, z)])
    residual_best, jacobian_z = (np.asarray(v) for v in evaluate(z_best))
    jacobian = jacobian_z / scale[None, :]
    covariance = _covariance(jacobian, residual_best.ravel())
    std = np.sqrt(np.diag(covariance))

    before_result = prior.with_parameters(rim_inertia=plan.held_rim_inertia).run(rig)
    after_result = held.with_parameters(**values).run(rig)
    assert isinstance(before_result, RoadRunResult) and isinstance(after_result, RoadRunResult)
    rows = signal_error_rows(
        reference, force_deviations(before_result, times), force_deviations(after_result, times),
        f"cleat at {rig.speed * 3.6:g} km/h",
    )  # fmt: skip
    initial_cost = float(np.sum(np.asarray(evaluate(theta0 / scale)[0]) ** 2))
    notes = [
        f"ipopt {stats.get('return_status')} in {stats.get('iter_count')} iterations; "
        f"{intervals} shooting intervals x {n_states} states, {shooting.substeps} RK4 "
        f"step(s) each; objective {initial_cost:.4g} -> {float(solution['f']):.4g}",
        "started from the damping of the modal stage: "
        + ", ".join(f"{n} = {t:.4g}" for n, t in zip(names, theta0, strict=True)),
    ]
    at_bound = [
        n for n, t in zip(names, theta, strict=True)
        if t <= DAMPING_BOUNDS[n][0] * 1.001 + 1e-12 or t >= DAMPING_BOUNDS[n][1] * 0.999
    ]  # fmt: skip
    if at_bound:
        notes.append(f"at a bound: {', '.join(at_bound)}")
    sources = {n: f"multiple-shooting fit, cleat at {rig.speed * 3.6:g} km/h" for n in names}
    return StageFit(
        name="dynamic",
        values=values,
        parameters=_parameter_table(
            prior.parameters, values, dict(zip(names, map(float, std), strict=True)), sources
        ),
        errors=pd.DataFrame(rows),
        correlation=_correlation_table(names, covariance),
        wall_time=time.perf_counter() - start,
        notes=notes,
    )
