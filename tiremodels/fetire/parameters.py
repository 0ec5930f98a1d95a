"""Parameters and cross-section geometry of the FE tire, derived from ``TireProperties``.

The wheel-plane model needs a handful of lengths and material constants the ``.tir`` format does
not carry (tread and belt thickness, rubber modulus, cord stiffness, sidewall meridian length).
They are derived here from the tire size with documented rules, or taken from typical published
values for passenger-car radial tires; every default states where it comes from
(``docs/theory/fe.md``, section "Parameters"). SI units throughout; the wheel plane has x
forward and z up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from tiremodels.properties import TireProperties

__all__ = [
    "PARAMETER_UNITS",
    "CrossSection",
    "cross_section",
    "default_parameters",
]

#: Atmospheric pressure [Pa] (cavity air density from the absolute pressure).
ATMOSPHERIC_PRESSURE = 101_325.0
#: Specific gas constant of air [J/(kg K)].
AIR_GAS_CONSTANT = 287.05

#: Every parameter of :class:`~tiremodels.fetire.FETire` with its unit.
PARAMETER_UNITS: Mapping[str, str] = MappingProxyType(
    {
        "inflation_pressure": "Pa",
        "tread_shear_modulus": "Pa",
        "tread_bulk_modulus": "Pa",
        "tread_density": "kg/m^3",
        "tread_thickness": "m",
        "belt_shear_modulus": "Pa",
        "belt_density": "kg/m^3",
        "belt_thickness": "m",
        "belt_membrane_stiffness": "N/m",
        "sidewall_radial_stiffness": "N/m^2",
        "sidewall_tangential_stiffness": "N/m^2",
        "sidewall_arc_length": "m",
        "damping_ratio": "-",
        "contact_penalty": "Pa/m",
        "contact_smoothing": "m",
        "friction": "-",
        "friction_slip_velocity": "m/s",
        "rim_modulus": "Pa",
        "rim_density": "kg/m^3",
        "rim_thickness": "m",
        "rim_disc_stiffness": "N/m^2",
        "air_temperature": "K",
        "air_sound_speed": "m/s",
    }
)


@dataclass(frozen=True)
class CrossSection:
    """Radii and widths of the in-plane model [m].

    Attributes
    ----------
    outer_radius : float
        Unloaded tread radius ``R0`` (``UNLOADED_RADIUS``).
    belt_outer_radius, inner_radius : float
        Outer face of the belt package and the inner liner (``R0 - tread``, ``- belt``).
    rim_radius : float
        Bead seat radius (``RIM_RADIUS``).
    bead_radius : float
        Where the free sidewall starts: the rim flange top, ``rim_radius + flange_height``.
    tread_width : float
        Out-of-plane thickness of the tread and belt slab (the belt width).
    rim_width : float
        ``RIM_WIDTH``, the rim slab and cavity reference width.
    section_width : float
        ``WIDTH``, the largest width of the inflated section.
    sidewall_offset : float
        Axial offset between bead and belt edge, ``(tread_width - rim_width) / 2``.
    sidewall_arc_length : float
        Meridian length of one sidewall: the circular arc from the flange top to the belt edge
        through the section's widest point.
    cavity_width : float
        Width of the slab that gives the annular cavity the cross-section area of the real one.
    """

    outer_radius: float
    belt_outer_radius: float
    inner_radius: float
    rim_radius: float
    bead_radius: float
    tread_width: float
    rim_width: float
    section_width: float
    sidewall_offset: float
    sidewall_arc_length: float
    cavity_width: float


#: Rim flange height [m]: ETRTO/TRA J flange, 17.5 mm.
FLANGE_HEIGHT = 0.0175
#: Belt width as a fraction of the section width (typical passenger radials: 0.75-0.85).
BELT_WIDTH_RATIO = 0.8


def _arc_through(chord: float, sagitta: float) -> float:
    """Length [m] of the circular arc over ``chord`` with the given ``sagitta`` (bulge)."""
    radius = (chord**2 / 4.0 + sagitta**2) / (2.0 * sagitta)
    half = math.asin(min(1.0, chord / (2.0 * radius)))
    if sagitta > radius:  # more than a half circle
        half = math.pi - half
    return 2.0 * radius * half


def cross_section(
    properties: TireProperties,
    tread_thickness: float,
    belt_thickness: float,
    arc_length: float | None = None,
) -> CrossSection:
    """Cross-section of the wheel-plane model from the tire's ``.tir`` dimensions.

    Parameters
    ----------
    properties : TireProperties
        Needs ``UNLOADED_RADIUS``, ``WIDTH``, ``RIM_RADIUS`` and ``RIM_WIDTH``.
    tread_thickness, belt_thickness : float
        Radial thickness of the tread rubber and of the belt package [m].
    arc_length : float, optional
        Sidewall meridian length [m]; default the arc through the flange top, the widest point
        of the section (at mid-height) and the belt edge.

    Raises
    ------
    ValueError
        If the layers do not fit between the rim flange and the tread surface.
    """
    values = properties.require("UNLOADED_RADIUS", "WIDTH", "RIM_RADIUS", "RIM_WIDTH")
    outer = values["UNLOADED_RADIUS"]
    belt_outer = outer - tread_thickness
    inner = belt_outer - belt_thickness
    rim = values["RIM_RADIUS"]
    bead = rim + FLANGE_HEIGHT
    if inner <= bead + 0.02:
        raise ValueError(
            f"tread_thickness + belt_thickness = {tread_thickness + belt_thickness:.4g} m leave "
            f"{inner - bead:.4g} m of sidewall between flange top and inner liner "
            "(expected > 0.02 m)"
        )
    section = values["WIDTH"]
    rim_width = values["RIM_WIDTH"]
    tread_width = BELT_WIDTH_RATIO * section
    offset = 0.5 * (tread_width - rim_width)
    height = inner - bead
    # widest point at mid-height: bulge of the meridian beyond the bead-to-belt-edge chord
    chord = math.hypot(height, offset)
    sagitta = 0.5 * section - 0.5 * (0.5 * (tread_width + rim_width))
    length = _arc_through(chord, max(sagitta, 1e-3)) if arc_length is None else arc_length
    # cavity area: rim well to inner liner, bounded by the two bulged sidewalls (two arc
    # segments beyond the trapezoid between the beads and the belt edges)
    trapezoid = 0.5 * (tread_width + rim_width) * (inner - rim)
    segment = 2.0 / 3.0 * chord * max(sagitta, 0.0)  # parabolic segment area per sidewall
    area = trapezoid + 2.0 * segment
    return CrossSection(
        outer_radius=outer,
        belt_outer_radius=belt_outer,
        inner_radius=inner,
        rim_radius=rim,
        bead_radius=bead,
        tread_width=tread_width,
        rim_width=rim_width,
        section_width=section,
        sidewall_offset=offset,
        sidewall_arc_length=length,
        cavity_width=area / (inner - rim),
    )


def default_parameters(properties: TireProperties) -> dict[str, float]:
    """Default FE parameters of a tire (SI), with the origin of each value.

    Geometry comes from the ``.tir`` dimensions; the belt density makes the tread-plus-belt ring
    carry the ``.tir`` ``BELT_MASS``; the inflation pressure is ``INFLPRES``. Material values are
    typical published values for passenger-car radial tires (``docs/theory/fe.md``).
    """
    tread_thickness = 0.009  # slick tread + subtread, typical passenger radial: 8-10 mm
    belt_thickness = 0.003  # two steel belts + cap ply, typical 2.5-3.5 mm
    section = cross_section(properties, tread_thickness, belt_thickness)
    tread_density = 1150.0  # filled tread rubber, 1100-1200 kg/m^3
    b = section.tread_width
    tread_area = math.pi * (section.outer_radius**2 - section.belt_outer_radius**2)
    belt_area = math.pi * (section.belt_outer_radius**2 - section.inner_radius**2)
    belt_mass = properties.get("BELT_MASS")
    if belt_mass is None:
        belt_density = 2500.0
    else:
        rest = belt_mass - tread_density * tread_area * b
        if rest <= 0.0:
            raise ValueError(
                f"BELT_MASS = {belt_mass:.4g} kg is less than the tread rubber alone "
                f"({tread_density * tread_area * b:.4g} kg)"
            )
        belt_density = rest / (belt_area * b)
    pressure = properties.get("INFLPRES") or properties.get("NOMPRES") or 2.0e5
    return {
        "inflation_pressure": float(pressure),
        "tread_shear_modulus": 1.5e6,  # tread compound, small-strain E ~ 4.5 MPa
        # 10 G: the plane-strain slab cannot bulge sideways; an effective compressibility
        # stands for the lateral bulging of the 3-D tread (F-bar elements)
        "tread_bulk_modulus": 1.5e7,
        "tread_density": tread_density,
        "tread_thickness": tread_thickness,
        "belt_shear_modulus": 3.0e6,  # skim rubber between the cords
        "belt_density": belt_density,
        "belt_thickness": belt_thickness,
        # circumferential E t of the belt package (steel belts at +/-22 deg with cap ply),
        # split between two cord layers at the inner and outer face of the belt
        "belt_membrane_stiffness": 1.6e7,
        # structural (pressure-free) sidewall stiffness per unit circumference (ply + rubber),
        # chosen with the pressure terms for a rim-fixed rotational mode near 38 Hz and a
        # translational mode near 70 Hz at 2 bar (REFERENCE section 4: 35-45 and 75-100 Hz)
        "sidewall_radial_stiffness": 4.0e5,
        "sidewall_tangential_stiffness": 1.5e5,
        "sidewall_arc_length": section.sidewall_arc_length,
        "damping_ratio": 0.04,  # rubber hysteresis as Rayleigh damping, 50 and 300 Hz
        "contact_penalty": 2.0e9,  # 0.1 mm penetration at 2 bar contact pressure
        "contact_smoothing": 5.0e-5,  # C1 penalty blended in over 0.05 mm of penetration
        "friction": 1.0,  # dry asphalt
        # regularised Coulomb: full friction above this slip speed, viscous "stick" below
        # (large enough for Newton to converge in a few iterations per time step on coarse roads)
        "friction_slip_velocity": 0.5,
        "rim_modulus": 7.0e10,  # aluminium alloy
        "rim_density": 2700.0,
        "rim_thickness": 0.006,
        "rim_disc_stiffness": 5.0e7,  # alloy wheel disc: first in-plane rim mode > 400 Hz
        "air_temperature": 293.15,
        "air_sound_speed": 343.0,  # dry air at 20 deg C
    }


def air_density(inflation_pressure: float, temperature: float) -> float:
    """Cavity air density [kg/m^3] at the absolute pressure ``p_atm + p`` (ideal gas)."""
    return (ATMOSPHERIC_PRESSURE + inflation_pressure) / (AIR_GAS_CONSTANT * temperature)
