"""Contact patch half length and half width from the vertical tire deflection.

The MF-Swift contact-patch relations (Besselink, Schmeitz & Pacejka 2010) with the ``.tir``
``[CONTACT_PATCH]`` coefficients Q_RA1, Q_RA2, Q_RB1, Q_RB2. Equations and choices:
``docs/theory/magic_formula.md``, section "Contact patch".

Every function takes an ``ops`` backend (:mod:`tiremodels.rigidring.backend`) so the same code
evaluates NumPy arrays and CasADi SX symbols; array and symbol arguments are typed ``Any`` because
they may be either.
"""

from __future__ import annotations

from typing import Any

from tiremodels.rigidring.backend import NUMPY, Ops

__all__ = ["contact_half_length", "contact_half_width"]


def _relative_deflection(deflection: Any, unloaded_radius: float, ops: Ops) -> Any:
    """rho / R0 with rho clipped at 0 (a tire off the road has no contact patch)."""
    return ops.fmax(deflection, 0.0) / unloaded_radius


def contact_half_length(
    deflection: Any,
    unloaded_radius: float,
    q_ra1: float,
    q_ra2: float,
    ops: Ops = NUMPY,
) -> Any:
    """Half the contact length, a = R0 (Q_RA2 rho/R0 + Q_RA1 sqrt(rho/R0)).

    Parameters
    ----------
    deflection : float, array or CasADi SX
        Vertical tire deflection rho [m], > 0 when the tire is pressed on the road; values below
        0 are clipped to 0 (then a = 0).
    unloaded_radius : float
        Unloaded radius R0, ``UNLOADED_RADIUS`` [m].
    q_ra1 : float
        Square-root term ``Q_RA1`` [-].
    q_ra2 : float
        Linear term ``Q_RA2`` [-].
    ops : Ops
        Backend (:data:`~tiremodels.rigidring.backend.NUMPY` or ``CASADI``).

    Returns
    -------
    float, array or CasADi SX
        Half contact length a [m] (>= 0 for the usual positive coefficients). TNO 205/60R15 at
        4000 N (rho = 19.08 mm): 65.9 mm.
    """
    relative = _relative_deflection(deflection, unloaded_radius, ops)
    return unloaded_radius * (q_ra2 * relative + q_ra1 * ops.sqrt(relative))


def contact_half_width(
    deflection: Any,
    unloaded_radius: float,
    width: float,
    q_rb1: float,
    q_rb2: float,
    ops: Ops = NUMPY,
) -> Any:
    """Half the contact width, b = W (Q_RB2 rho/R0 + Q_RB1 (rho/R0)^(1/3)).

    Parameters
    ----------
    deflection : float, array or CasADi SX
        Vertical tire deflection rho [m]; values below 0 are clipped to 0 (then b = 0).
    unloaded_radius : float
        Unloaded radius R0 [m].
    width : float
        Nominal section width W, ``WIDTH`` [m].
    q_rb1 : float
        Cube-root term ``Q_RB1`` [-].
    q_rb2 : float
        Linear term ``Q_RB2`` [-].
    ops : Ops
        Backend.

    Returns
    -------
    float, array or CasADi SX
        Half contact width b [m]. TNO 205/60R15 at 4000 N: 70.6 mm.
    """
    relative = _relative_deflection(deflection, unloaded_radius, ops)
    return width * (q_rb2 * relative + q_rb1 * ops.power(relative, 1.0 / 3.0))
