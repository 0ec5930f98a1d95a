"""From ``.tir`` keys to the rigid ring's springs, dampers and masses.

See ``docs/theory/rigid_ring.md`` for the derivation.

The mapping (REFERENCE section 2.3; every interpretation is listed in the theory page)::

    c_bx = c_bz = BELT_MASS (2 pi FREQ_LONG)^2
    k_bx = k_bz = 2 DAMP_LONG BELT_MASS (2 pi FREQ_LONG)
    c_bt = BELT_IYY (2 pi FREQ_WINDUP)^2
    k_bt = 2 DAMP_WINDUP BELT_IYY (2 pi FREQ_WINDUP)
    1 / C_z = 1 / c_bz + 1 / c_rz                     C_z = VERTICAL_STIFFNESS (1 + PFZ1 dpi)
    k_rz = DAMP_RESIDUAL c_rz + 2 residual_damping_ratio sqrt(c_rz BELT_MASS)

plus two bounded laws of this project's choosing (the MF-Swift laws are not public), the second
in the equations of motion (:mod:`.equations`)::

    stiffening by load and speed:  c -> c (1 + tanh(Q_BV (Fz / FNOMIN) (|V| / LONGVL)))
    low-speed contact damping:     F_t -> F_t + DAMP_VLOW (K_x / sigma) exp(-(V/VXLOW)^2) (-V_sx)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from tiremodels.properties import TireProperties

__all__ = [
    "MF_LONGITUDINAL_KEYS",
    "PLAIN_PARAMETER_DEFAULTS",
    "RING_KEYS",
    "RingConstants",
    "ring_constants",
    "ring_parameters_from_properties",
]

# .tir keys the ring itself uses, by what they describe.
RING_KEYS: tuple[str, ...] = (
    "UNLOADED_RADIUS", "WIDTH", "INFLPRES", "NOMPRES",
    "MASS", "IYY", "BELT_MASS", "BELT_IYY",
    "FNOMIN", "VERTICAL_STIFFNESS", "PFZ1",
    "FREQ_LONG", "FREQ_WINDUP", "DAMP_LONG", "DAMP_WINDUP", "DAMP_RESIDUAL", "DAMP_VLOW",
    "Q_BVX", "Q_BVT",
    "Q_RA1", "Q_RA2", "Q_RB1", "Q_RB2",
    "ELLIPS_SHIFT", "ELLIPS_LENGTH", "ELLIPS_HEIGHT", "ELLIPS_ORDER", "ELLIPS_MAX_STEP",
    "LONGVL", "VXLOW",
    "Q_RE0", "Q_V1", "BREFF", "DREFF", "FREFF",
    "QSY1", "QSY2", "QSY3", "QSY4", "QSY7", "QSY8", "LMY",
)  # fmt: skip

# The MF 6.x pure longitudinal slip keys (LONGITUDINAL_COEFFICIENTS and their scalings).
MF_LONGITUDINAL_KEYS: tuple[str, ...] = (
    "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
    "PHX1", "PHX2", "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
    "LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX",
)  # fmt: skip

# Keys that may be absent from a file and then take the MF default (scalings 1, the rest 0).
_OPTIONAL_DEFAULTS: dict[str, float] = {
    **{key: 1.0 for key in ("LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LMY")},
    **{key: 0.0 for key in ("PPX1", "PPX2", "PPX3", "PPX4", "PDX3", "PEX3", "PEX4", "PFZ1")},
    **{key: 0.0 for key in ("Q_BVX", "Q_BVT", "DAMP_VLOW", "QSY2", "QSY3", "QSY4", "Q_V1")},
    "QSY7": 1.0,
    "QSY8": 0.0,
    "VXLOW": 1.0,
}

# Parameters with plain physical names (not .tir keys) and their defaults [assumed, see docs].
PLAIN_PARAMETER_DEFAULTS: dict[str, float] = {
    "cam_count": 2.0,  # cams over the tandem base [-]; 2 is the classic tandem
    "rim_inertia": 1.0,  # polar inertia of rim + wheel + non-belt tire parts [kg m^2]
    "axle_mass": 30.0,  # mass carried by the free axle (wheel, hub, rig) [kg]
    "residual_damping_ratio": 0.0,  # extra residual damping as a ratio of sqrt(c_rz m_b) [-]
}


def ring_parameters_from_properties(properties: TireProperties) -> dict[str, float]:
    """All parameters of a rigid-ring model built from a property set (SI units).

    Raises
    ------
    MissingPropertyError
        If a required key is missing; optional MF keys take their MF defaults.
    """
    values: dict[str, float] = {}
    missing: list[str] = []
    for key in RING_KEYS + MF_LONGITUDINAL_KEYS:
        found = properties.get(key)
        if found is None:
            if key in _OPTIONAL_DEFAULTS:
                found = _OPTIONAL_DEFAULTS[key]
            else:
                missing.append(key)
                continue
        values[key] = float(found)
    if missing:
        properties.require(*missing)  # raises, naming every missing key and the source
    values.update(PLAIN_PARAMETER_DEFAULTS)
    return values


@dataclass(frozen=True)
class RingConstants:
    """Springs [N/m, N m/rad], dampers [N s/m, N m s/rad] and inertias of the ring.

    Attributes use the symbols of ``docs/theory/rigid_ring.md``.
    """

    belt_mass: float
    belt_inertia: float
    rim_inertia: float
    axle_mass: float
    c_bx: float
    k_bx: float
    c_bz: float
    k_bz: float
    c_bt: float
    k_bt: float
    c_rz: float
    k_rz: float
    vertical_stiffness: float

    def as_dict(self) -> dict[str, float]:
        """The constants by name."""
        return dict(self.__dict__)


def _pressure_ratio(values: Mapping[str, float]) -> float:
    return (values["INFLPRES"] - values["NOMPRES"]) / values["NOMPRES"]


def ring_constants(
    values: Mapping[str, float], static_load: float = 0.0, speed: float = 0.0
) -> RingConstants:
    """Derive the ring's constants from its parameters at an operating point.

    Parameters
    ----------
    values : Mapping[str, float]
        The model's parameters (``.tir`` keys and plain names), SI.
    static_load : float
        Vertical load of the operating point [N] (for the Q_BVX / Q_BVT stiffening).
    speed : float
        Forward speed of the operating point [m/s] (for the Q_BVX / Q_BVT stiffening).

    Raises
    ------
    ValueError
        If VERTICAL_STIFFNESS is not below the sidewall stiffness c_bz (no positive residual
        stiffness exists then); the message gives both numbers.
    """
    belt_mass = values["BELT_MASS"]
    belt_inertia = values["BELT_IYY"]
    omega_long = 2.0 * math.pi * values["FREQ_LONG"]
    omega_windup = 2.0 * math.pi * values["FREQ_WINDUP"]
    c_b = belt_mass * omega_long**2
    k_b = 2.0 * values["DAMP_LONG"] * belt_mass * omega_long
    c_bt = belt_inertia * omega_windup**2
    k_bt = 2.0 * values["DAMP_WINDUP"] * belt_inertia * omega_windup

    vertical_stiffness = values["VERTICAL_STIFFNESS"] * (
        1.0 + values["PFZ1"] * _pressure_ratio(values)
    )
    if vertical_stiffness >= c_b:
        raise ValueError(
            f"VERTICAL_STIFFNESS = {vertical_stiffness:.6g} N/m (at INFLPRES) must be below the "
            f"sidewall stiffness c_bz = BELT_MASS (2 pi FREQ_LONG)^2 = {c_b:.6g} N/m"
        )
    c_rz = 1.0 / (1.0 / vertical_stiffness - 1.0 / c_b)
    k_rz = values["DAMP_RESIDUAL"] * c_rz + 2.0 * values["residual_damping_ratio"] * math.sqrt(
        c_rz * belt_mass
    )

    operating = (max(static_load, 0.0) / values["FNOMIN"]) * (abs(speed) / values["LONGVL"])
    translation_factor = 1.0 + math.tanh(values["Q_BVX"] * operating)
    rotation_factor = 1.0 + math.tanh(values["Q_BVT"] * operating)

    c_bx = c_b * translation_factor
    c_bz = c_b * translation_factor
    c_bt_loaded = c_bt * rotation_factor
    return RingConstants(
        belt_mass=belt_mass,
        belt_inertia=belt_inertia,
        rim_inertia=values["rim_inertia"],
        axle_mass=values["axle_mass"],
        c_bx=c_bx,
        k_bx=k_b,
        c_bz=c_bz,
        k_bz=k_b,
        c_bt=c_bt_loaded,
        k_bt=k_bt,
        c_rz=c_rz,
        k_rz=k_rz,
        vertical_stiffness=vertical_stiffness,
    )
