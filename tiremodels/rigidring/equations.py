"""The rigid ring's equations of motion, written once for NumPy and CasADi.

The equations as implemented, and every interpretation, are in ``docs/theory/rigid_ring.md``.

State (ISO-W: x forward, z up; spins > 0 rolling forward)::

    s      road position of the axle (wheel centre) [m]          s' = V
    dx     belt centre ahead of the axle [m]
    v_dx   its rate [m/s]
    z_a    axle height [m] (constant for a fixed axle)
    v_za   its rate [m/s]
    z_b    belt centre height [m]
    v_zb   its rate [m/s]
    phi    wind-up angle theta_b - theta_a [rad]
    w_b    belt spin [rad/s]
    w_a    rim spin [rad/s]
    kappa  transient (relaxed) contact slip [-]

Contact with the effective road plane (height w, slope beta_y at x = s + dx): residual deflection
``rho_c = R0 - (z_b - w) cos(beta_y)``, normal force ``F_n = max(0, c_rz rho_c + k_rz rho_c')``
(zero when lifted off), tangential force ``F_t = Fx_MF(kappa, F_n)``; the slip relaxes as
``sigma kappa' + |V_c| kappa = w_b R_e - V_c`` with ``V_c = V + v_dx``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from tiremodels.rigidring.backend import Ops
from tiremodels.rigidring.magic_formula import (
    LongitudinalCoefficients,
    RollingCoefficients,
    RollingRadiusCoefficients,
    effective_rolling_radius,
    longitudinal_force,
    longitudinal_slip_stiffness,
    rolling_resistance_moment,
)

__all__ = [
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "RingInputs",
    "ring_derivatives",
]

STATE_NAMES: tuple[str, ...] = (
    "s", "dx", "v_dx", "z_a", "v_za", "z_b", "v_zb", "phi", "w_b", "w_a", "kappa",
)  # fmt: skip
S, DX, VDX, ZA, VZA, ZB, VZB, PHI, WB, WA, KAPPA = range(len(STATE_NAMES))

OUTPUT_NAMES: tuple[str, ...] = (
    "Fx", "Fz", "My", "contact_normal_force", "contact_tangential_force",
    "effective_height", "effective_slope", "axle_z", "omega", "slip",
)  # fmt: skip

RoadLookup = Callable[[Any], tuple[Any, Any, Any]]
"""x [m] -> (effective height w [m], dw/dx [-], effective slope beta_y [rad])."""


class RingInputs:
    """The numbers (or symbols) the equations read, by name.

    ``constants`` holds the springs, dampers and inertias of
    :class:`~tiremodels.rigidring.parameters.RingConstants` plus ``unloaded_radius`` [m],
    ``speed`` V [m/s], ``load`` [N] (pulls the free axle down), ``axle_free`` (1 or 0),
    ``relaxation_length`` sigma [m], ``drive_torque`` on the rim [N m], ``inflation_pressure``
    [Pa], ``low_speed_damping`` (DAMP_VLOW) [s] and ``low_speed_limit`` (VXLOW) [m/s]. The
    three coefficient sets feed the Magic Formula pieces.
    """

    def __init__(
        self,
        constants: Mapping[str, Any],
        longitudinal: LongitudinalCoefficients,
        rolling: RollingCoefficients,
        rolling_radius: RollingRadiusCoefficients,
    ) -> None:
        self.constants = constants
        self.longitudinal = longitudinal
        self.rolling = rolling
        self.rolling_radius = rolling_radius


def ring_derivatives(
    state: Sequence[Any], inputs: RingInputs, road: RoadLookup, ops: Ops
) -> tuple[list[Any], dict[str, Any]]:
    """Time derivatives of the state and the output signals.

    Parameters
    ----------
    state : sequence
        The 11 states of :data:`STATE_NAMES` (floats, arrays or CasADi symbols).
    inputs : RingInputs
        Constants and coefficient sets.
    road : callable
        Effective road lookup at a road position x [m].
    ops : Ops
        The math backend (``NUMPY`` or ``CASADI``).

    Returns
    -------
    derivatives : list
        d(state)/dt in the order of :data:`STATE_NAMES`.
    outputs : dict
        The signals of :data:`OUTPUT_NAMES`: axle forces of the road on the tire ``Fx``, ``Fz``
        [N] (ISO-W, Fz > 0 pressing), the wind-up torque passed to the rim ``My`` [N m], the
        contact normal and tangential forces [N], the effective road ``w`` [m] and ``beta_y``
        [rad] under the belt, the axle height [m], the rim spin [rad/s] and the transient slip.
    """
    c = inputs.constants
    s, dx, v_dx = state[S], state[DX], state[VDX]
    z_a, v_za = state[ZA], state[VZA]
    z_b, v_zb = state[ZB], state[VZB]
    phi, w_b, w_a, kappa = state[PHI], state[WB], state[WA], state[KAPPA]
    speed = c["speed"]
    radius = c["unloaded_radius"]

    # Effective road plane under the belt centre.
    belt_x = s + dx
    height, height_gradient, slope = road(belt_x)
    cos_slope = ops.cos(slope)
    contact_speed = speed + v_dx  # forward speed of the belt centre over the road
    height_rate = height_gradient * contact_speed
    residual = radius - (z_b - height) * cos_slope
    residual_rate = -(v_zb - height_rate) * cos_slope
    pressing = c["c_rz"] * residual + c["k_rz"] * residual_rate
    normal_force = ops.if_else(residual > 0, ops.fmax(pressing, 0), 0)

    # Slip model on the effective plane.
    deflection = ops.fmax(residual + (z_b - z_a), 0)
    rolling_radius = effective_rolling_radius(
        deflection, w_b, radius, inputs.rolling_radius, ops=ops,
        inflation_pressure=c["inflation_pressure"],
    )  # fmt: skip
    slip_velocity = w_b * rolling_radius - contact_speed  # -V_sx
    # Low-speed damping of the contact (DAMP_VLOW): a damper beside the standstill contact spring
    # K_x / sigma, faded out above VXLOW (a bounded law of this project, docs/theory/rigid_ring.md).
    contact_stiffness = (
        longitudinal_slip_stiffness(
            normal_force, inputs.longitudinal, c["inflation_pressure"], ops=ops
        )
        / c["relaxation_length"]
    )
    fade = ops.exp(-((contact_speed / c["low_speed_limit"]) ** 2))
    tangential_force = (
        longitudinal_force(
            kappa, normal_force, inputs.longitudinal, c["inflation_pressure"], ops=ops
        )
        + c["low_speed_damping"] * contact_stiffness * fade * slip_velocity
    )
    rolling_moment = rolling_resistance_moment(
        normal_force, contact_speed, tangential_force, radius, inputs.rolling,
        c["inflation_pressure"], ops=ops,
    )  # fmt: skip
    sin_slope = ops.sin(slope)
    contact_fx = tangential_force * cos_slope - normal_force * sin_slope
    contact_fz = tangential_force * sin_slope + normal_force * cos_slope
    lever = radius - ops.fmax(residual, 0)
    contact_moment = -lever * tangential_force + rolling_moment

    # Sidewall springs and dampers, acting on the belt (the rim gets the opposite).
    relative_z = z_b - z_a
    sidewall_fx = -(c["c_bx"] * dx + c["k_bx"] * v_dx)
    sidewall_fz = -(c["c_bz"] * relative_z + c["k_bz"] * (v_zb - v_za))
    sidewall_moment = -(c["c_bt"] * phi + c["k_bt"] * (w_b - w_a))

    derivatives = [
        speed + 0 * s,
        v_dx,
        (sidewall_fx + contact_fx) / c["belt_mass"],
        c["axle_free"] * v_za,
        c["axle_free"] * (-sidewall_fz - c["load"]) / c["axle_mass"],
        v_zb,
        (sidewall_fz + contact_fz) / c["belt_mass"],
        w_b - w_a,
        (sidewall_moment + contact_moment) / c["belt_inertia"],
        (-sidewall_moment + c["drive_torque"]) / c["rim_inertia"],
        (slip_velocity - ops.abs(contact_speed) * kappa) / c["relaxation_length"],
    ]
    outputs = {
        "Fx": -sidewall_fx,
        "Fz": -sidewall_fz,
        "My": -sidewall_moment,
        "contact_normal_force": normal_force,
        "contact_tangential_force": tangential_force,
        "effective_height": height,
        "effective_slope": slope,
        "axle_z": z_a,
        "omega": w_a,
        "slip": kappa,
    }
    return derivatives, outputs
