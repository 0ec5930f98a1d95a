"""The Magic Formula pieces the rigid ring needs: pure longitudinal slip, rolling resistance, Re.

MF-Tyre 6.1/6.2 equations (Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., 2012, ch. 4 and the
MF-Tyre 6.1 equation manual), in-plane only: no lateral slip, no turn slip (zeta = 1), no
friction decay with slip speed (LMUV). The equations exactly as implemented, and every choice:
``docs/theory/magic_formula.md``.

Axes and signs are ISO-W (x forward, y left, z up): the slip ratio is
kappa = (Omega Re - V) / V (> 0 driving, < 0 braking), Fx > 0 drives the wheel forward, Fz > 0
presses the tire on the road, and forward rolling has Omega > 0 about y, so the rolling
resistance moment is My < 0.

Every function takes an ``ops`` backend (:mod:`tiremodels.rigidring.backend`) so the same code
evaluates NumPy arrays and CasADi SX symbols; array and symbol arguments are typed ``Any`` because
they may be either. The coefficient sets are frozen dataclasses of plain floats, read from
:class:`~tiremodels.properties.TireProperties` by ``from_properties``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar, Self

from tiremodels.properties import TireProperties
from tiremodels.rigidring.backend import NUMPY, Ops

__all__ = [
    "EPSILON_X",
    "ROLLING_SIGN_SPEED",
    "LongitudinalCoefficients",
    "RollingCoefficients",
    "RollingRadiusCoefficients",
    "effective_rolling_radius",
    "longitudinal_force",
    "longitudinal_slip_stiffness",
    "rolling_resistance_moment",
]

EPSILON_X = 1e-6
"""Guard in Bx = Kxk / (Cx Dx + eps) [N], so that Fz = 0 gives Bx = 0 instead of 0/0."""

MIN_LOAD_FRACTION = 1e-9
"""Loads below this fraction of FNOMIN give no rolling resistance moment (finite derivatives)."""

ROLLING_SIGN_SPEED = 0.01
"""Speed scale of the smooth sign tanh(Vx / v_s) in the rolling resistance moment [m/s]."""


@dataclass(frozen=True, kw_only=True)
class _CoefficientSet:
    """A frozen set of MF coefficients whose field names are ``.tir`` keys in lower case."""

    REQUIRED: ClassVar[tuple[str, ...]] = ()
    """Keys without a default."""

    @classmethod
    def _read(cls, properties: TireProperties) -> Self:
        """Read every field by its ``.tir`` key; a missing key takes the field's default.

        Raises
        ------
        MissingPropertyError
            If keys of ``REQUIRED`` are missing (one error names all of them).
        """
        values: dict[str, Any] = {
            key.lower(): value for key, value in properties.require(*cls.REQUIRED).items()
        }
        for spec in dataclasses.fields(cls):
            if spec.name not in values:
                default = None if spec.default is dataclasses.MISSING else spec.default
                values[spec.name] = properties.get(spec.name.upper(), default)
        return cls(**values)


def _load_increment(vertical_load: Any, nominal_load: float, lfzo: float) -> Any:
    """dfz = (Fz - Fz0') / Fz0' with Fz0' = FNOMIN LFZO [-]."""
    scaled_nominal = nominal_load * lfzo
    return (vertical_load - scaled_nominal) / scaled_nominal


def _pressure_increment(inflation_pressure: Any, nominal_pressure: float | None) -> Any:
    """dpi = (p - NOMPRES) / NOMPRES [-]; 0 when no pressure is given."""
    if inflation_pressure is None:
        return 0.0
    if nominal_pressure is None:
        raise ValueError(
            "an inflation pressure was given but the coefficients have no NOMPRES "
            "(nominal pressure) to compare it with"
        )
    return (inflation_pressure - nominal_pressure) / nominal_pressure


# ------------------------------------------------------------------------------------------------
# pure longitudinal slip


@dataclass(frozen=True, kw_only=True)
class LongitudinalCoefficients(_CoefficientSet):
    """MF 6.1/6.2 pure longitudinal slip coefficients (``[LONGITUDINAL_COEFFICIENTS]``).

    Field names are the ``.tir`` keys in lower case. All [-] except ``fnomin`` [N] and
    ``nompres`` [Pa]. Scaling factors (``[SCALING_COEFFICIENTS]``) default to 1.
    """

    pcx1: float
    pdx1: float
    pkx1: float
    fnomin: float
    pdx2: float = 0.0
    pdx3: float = 0.0
    pex1: float = 0.0
    pex2: float = 0.0
    pex3: float = 0.0
    pex4: float = 0.0
    pkx2: float = 0.0
    pkx3: float = 0.0
    phx1: float = 0.0
    phx2: float = 0.0
    pvx1: float = 0.0
    pvx2: float = 0.0
    ppx1: float = 0.0
    ppx2: float = 0.0
    ppx3: float = 0.0
    ppx4: float = 0.0
    lfzo: float = 1.0
    lcx: float = 1.0
    lmux: float = 1.0
    lex: float = 1.0
    lkx: float = 1.0
    lhx: float = 1.0
    lvx: float = 1.0
    nompres: float | None = None

    REQUIRED: ClassVar[tuple[str, ...]] = ("PCX1", "PDX1", "PKX1", "FNOMIN")
    """Keys without a default: without them the formula silently degenerates to Fx = 0."""

    @classmethod
    def from_properties(cls, properties: TireProperties) -> LongitudinalCoefficients:
        """Read the coefficients from a parameter set.

        PCX1, PDX1, PKX1 and FNOMIN are required; every other P*X coefficient defaults to 0
        (the effect switched off; the pressure terms PPX1..4 are absent from MF 5.2 files),
        scaling factors to 1, NOMPRES to None (no pressure dependence available).

        Raises
        ------
        MissingPropertyError
            If a required key is missing (the message names every missing key).
        """
        return cls._read(properties)


def longitudinal_slip_stiffness(
    vertical_load: Any,
    coefficients: LongitudinalCoefficients,
    inflation_pressure: Any = None,
    ops: Ops = NUMPY,
) -> Any:
    """Longitudinal slip stiffness Kxk = dFx0/dkappa at kx = 0 (shifts aside) [N].

    Kxk = Fz (PKX1 + PKX2 dfz) exp(PKX3 dfz) (1 + PPX1 dpi + PPX2 dpi^2) LKX, with Fz clipped at 0.
    At the nominal load and pressure Kxk = PKX1 Fz0.

    Parameters
    ----------
    vertical_load : float, array or CasADi SX
        Fz [N], > 0 pressing the tire on the road; values below 0 count as 0.
    coefficients : LongitudinalCoefficients
        MF coefficients.
    inflation_pressure : float, array, CasADi SX or None
        Inflation pressure p [Pa]; None means the nominal pressure (dpi = 0).
    ops : Ops
        Backend.

    Returns
    -------
    float, array or CasADi SX
        Kxk [N] (force per unit slip ratio), >= 0 for usual coefficients.
    """
    c = coefficients
    load = ops.fmax(vertical_load, 0.0)
    dfz = _load_increment(load, c.fnomin, c.lfzo)
    dpi = _pressure_increment(inflation_pressure, c.nompres)
    return (
        load
        * (c.pkx1 + c.pkx2 * dfz)
        * ops.exp(c.pkx3 * dfz)
        * (1.0 + c.ppx1 * dpi + c.ppx2 * dpi**2)
        * c.lkx
    )


def longitudinal_force(
    slip_ratio: Any,
    vertical_load: Any,
    coefficients: LongitudinalCoefficients,
    inflation_pressure: Any = None,
    camber: Any = 0.0,
    ops: Ops = NUMPY,
) -> Any:
    """Pure longitudinal slip force Fx0 of MF 6.1/6.2 [N].

    Fx0 = Dx sin(Cx atan(Bx kx - Ex (Bx kx - atan(Bx kx)))) + SVx with kx = kappa + SHx; the
    terms are listed in ``docs/theory/magic_formula.md``.

    Parameters
    ----------
    slip_ratio : float, array or CasADi SX
        kappa = (Omega Re - V) / V [-], > 0 driving, < 0 braking.
    vertical_load : float, array or CasADi SX
        Fz [N], > 0 pressing the tire on the road; Fz <= 0 gives Fx0 = 0.
    coefficients : LongitudinalCoefficients
        MF coefficients.
    inflation_pressure : float, array, CasADi SX or None
        Inflation pressure p [Pa]; None means the nominal pressure (dpi = 0).
    camber : float, array or CasADi SX
        Inclination angle gamma [rad] (enters only through PDX3 gamma^2).
    ops : Ops
        Backend.

    Returns
    -------
    float, array or CasADi SX
        Fx0 [N], ISO-W: > 0 drives the wheel forward (for kappa > 0), < 0 brakes.
    """
    c = coefficients
    load = ops.fmax(vertical_load, 0.0)
    dfz = _load_increment(load, c.fnomin, c.lfzo)
    dpi = _pressure_increment(inflation_pressure, c.nompres)

    horizontal_shift = (c.phx1 + c.phx2 * dfz) * c.lhx  # SHx
    kx = slip_ratio + horizontal_shift
    shape = c.pcx1 * c.lcx  # Cx
    friction = (  # mux
        (c.pdx1 + c.pdx2 * dfz)
        * (1.0 + c.ppx3 * dpi + c.ppx4 * dpi**2)
        * (1.0 - c.pdx3 * camber**2)
        * c.lmux
    )
    peak = friction * load  # Dx
    curvature = (  # Ex, limited to <= 1
        (c.pex1 + c.pex2 * dfz + c.pex3 * dfz**2) * (1.0 - c.pex4 * ops.sign(kx)) * c.lex
    )
    curvature = ops.fmin(curvature, 1.0)
    stiffness = longitudinal_slip_stiffness(load, c, inflation_pressure, ops)  # Kxk
    stiffness_factor = stiffness / (shape * peak + EPSILON_X)  # Bx
    vertical_shift = load * (c.pvx1 + c.pvx2 * dfz) * c.lvx * c.lmux  # SVx (LMUX' = LMUX)

    bk = stiffness_factor * kx
    return peak * ops.sin(shape * ops.atan(bk - curvature * (bk - ops.atan(bk)))) + vertical_shift


# ------------------------------------------------------------------------------------------------
# rolling resistance


@dataclass(frozen=True, kw_only=True)
class RollingCoefficients(_CoefficientSet):
    """MF 6.1/6.2 rolling resistance coefficients (``[ROLLING_COEFFICIENTS]``).

    ``qsy*`` and ``lmy`` [-], ``fnomin`` [N], ``nompres`` [Pa], ``longvl`` [m/s].
    """

    qsy1: float
    fnomin: float
    longvl: float
    qsy2: float = 0.0
    qsy3: float = 0.0
    qsy4: float = 0.0
    qsy7: float = 1.0
    qsy8: float = 0.0
    lmy: float = 1.0
    nompres: float | None = None

    REQUIRED: ClassVar[tuple[str, ...]] = ("QSY1", "FNOMIN", "LONGVL")
    """Keys without a default."""

    @classmethod
    def from_properties(cls, properties: TireProperties) -> RollingCoefficients:
        """Read the coefficients from a parameter set.

        QSY1, FNOMIN and LONGVL are required. QSY2..4 default to 0, QSY7 to 1 and QSY8 to 0 (so
        an MF 5.2 file, which has no QSY7/QSY8, gets the MF 5.2 law My proportional to Fz), LMY
        to 1, NOMPRES to None.

        Raises
        ------
        MissingPropertyError
            If a required key is missing.
        """
        return cls._read(properties)


def rolling_resistance_moment(
    vertical_load: Any,
    forward_speed: Any,
    longitudinal_force: Any,
    unloaded_radius: float,
    coefficients: RollingCoefficients,
    inflation_pressure: Any = None,
    ops: Ops = NUMPY,
) -> Any:
    """Rolling resistance moment My of MF 6.1/6.2, in-plane (camber terms QSY5, QSY6 omitted) [N m].

    ::

        My = -R0 Fz0 LMY (QSY1 + QSY2 Fx/Fz0 + QSY3 |Vx/V0| + QSY4 (Vx/V0)^4)
             (Fz/Fz0)^QSY7 (p/p0)^QSY8 tanh(Vx / v_s)

    with v_s = :data:`ROLLING_SIGN_SPEED`.

    Parameters
    ----------
    vertical_load : float, array or CasADi SX
        Fz [N], > 0 pressing the tire on the road; values below 0 count as 0 (My = 0).
    forward_speed : float, array or CasADi SX
        Longitudinal speed of the wheel centre Vx [m/s], > 0 rolling forward.
    longitudinal_force : float, array or CasADi SX
        Fx [N] (ISO-W, > 0 driving).
    unloaded_radius : float
        R0 [m].
    coefficients : RollingCoefficients
        MF coefficients (Fz0 = FNOMIN, V0 = LONGVL, p0 = NOMPRES).
    inflation_pressure : float, array, CasADi SX or None
        p [Pa]; None means p = p0.
    ops : Ops
        Backend.

    Returns
    -------
    float, array or CasADi SX
        My [N m] about the wheel y axis, ISO-W: < 0 when rolling forward (it opposes the spin),
        > 0 rolling backward; it passes smoothly through 0 at Vx = 0.
    """
    c = coefficients
    load = ops.fmax(vertical_load, 0.0)
    relative_speed = forward_speed / c.longvl
    # p / p0 = 1 + dpi; dpi = 0 without a pressure, ValueError for a pressure without NOMPRES
    pressure_factor = ops.power(1.0 + _pressure_increment(inflation_pressure, c.nompres), c.qsy8)
    resistance = (
        c.qsy1
        + c.qsy2 * longitudinal_force / c.fnomin
        + c.qsy3 * ops.abs(relative_speed)
        + c.qsy4 * relative_speed**4
    )
    smooth_sign = ops.tanh(forward_speed / ROLLING_SIGN_SPEED)
    # (Fz/Fz0)^QSY7 has an infinite slope at Fz = 0 for QSY7 < 1: evaluate it on a load kept
    # away from 0 and switch it off below, so derivatives stay finite when the tire lifts off.
    floor = MIN_LOAD_FRACTION * c.fnomin
    load_factor = ops.if_else(
        load > floor, ops.power(ops.fmax(load, floor) / c.fnomin, c.qsy7), 0.0
    )
    return (
        -unloaded_radius
        * c.fnomin
        * c.lmy
        * resistance
        * load_factor
        * pressure_factor
        * smooth_sign
    )


# ------------------------------------------------------------------------------------------------
# effective rolling radius


@dataclass(frozen=True, kw_only=True)
class RollingRadiusCoefficients(_CoefficientSet):
    """MF 6.1/6.2 effective rolling radius coefficients (``[VERTICAL]``, ``[MODEL]``).

    ``q_re0``, ``q_v1``, ``breff``, ``dreff``, ``freff``, ``pfz1`` [-]; ``fnomin`` [N];
    ``vertical_stiffness`` [N/m]; ``nompres`` [Pa]; ``longvl`` [m/s].
    """

    breff: float
    dreff: float
    freff: float
    fnomin: float
    vertical_stiffness: float
    longvl: float
    q_re0: float = 1.0
    q_v1: float = 0.0
    pfz1: float = 0.0
    nompres: float | None = None

    REQUIRED: ClassVar[tuple[str, ...]] = (
        "BREFF",
        "DREFF",
        "FREFF",
        "FNOMIN",
        "VERTICAL_STIFFNESS",
        "LONGVL",
    )
    """Keys without a default."""

    @classmethod
    def from_properties(cls, properties: TireProperties) -> RollingRadiusCoefficients:
        """Read the coefficients from a parameter set.

        BREFF, DREFF, FREFF, FNOMIN, VERTICAL_STIFFNESS and LONGVL are required; Q_RE0 defaults
        to 1 (free radius = R0), Q_V1 and PFZ1 to 0, NOMPRES to None.

        Raises
        ------
        MissingPropertyError
            If a required key is missing.
        """
        return cls._read(properties)


def effective_rolling_radius(
    deflection: Any,
    spin: Any,
    unloaded_radius: float,
    coefficients: RollingRadiusCoefficients,
    ops: Ops = NUMPY,
    *,
    inflation_pressure: Any = None,
) -> Any:
    """Effective rolling radius Re of MF 6.1/6.2 [m].

    R_Omega = R0 (Q_RE0 + Q_V1 (R0 Omega / V0)^2); Cz = VERTICAL_STIFFNESS (1 + PFZ1 dpi);
    rho_Fz0 = Fz0 / Cz; rho_d = rho / rho_Fz0;
    Re = R_Omega - rho_Fz0 (DREFF atan(BREFF rho_d) + FREFF rho_d).

    Parameters
    ----------
    deflection : float, array or CasADi SX
        Vertical tire deflection rho [m], > 0 loaded (used as given, not clipped).
    spin : float, array or CasADi SX
        Wheel spin Omega [rad/s] (ISO-W, > 0 rolling forward; only Omega^2 enters).
    unloaded_radius : float
        R0 [m].
    coefficients : RollingRadiusCoefficients
        MF coefficients (Fz0 = FNOMIN, V0 = LONGVL).
    ops : Ops
        Backend.
    inflation_pressure : float, array, CasADi SX or None
        p [Pa], keyword only; None means the nominal pressure (dpi = 0, Cz = VERTICAL_STIFFNESS).

    Returns
    -------
    float, array or CasADi SX
        Re [m], the radius for which kappa = (Omega Re - V) / V is zero in free rolling. TNO
        205/60R15 at rho = Fz0 / Cz and low speed: 0.3041 m.
    """
    c = coefficients
    dpi = _pressure_increment(inflation_pressure, c.nompres)
    free_radius = unloaded_radius * (
        c.q_re0 + c.q_v1 * (unloaded_radius * spin / c.longvl) ** 2
    )  # R_Omega
    vertical_stiffness = c.vertical_stiffness * (1.0 + c.pfz1 * dpi)  # Cz
    nominal_deflection = c.fnomin / vertical_stiffness  # rho_Fz0
    relative_deflection = deflection / nominal_deflection  # rho_d
    return free_radius - nominal_deflection * (
        c.dreff * ops.atan(c.breff * relative_deflection) + c.freff * relative_deflection
    )
