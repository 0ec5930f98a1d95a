"""The wheel-plane mesh of the FE tire: tread, belt, sidewalls, rim and air cavity.

The mesh does not rotate (ALE): the contact window stays at the bottom, so the circumferential
node spacing is fine there and coarse elsewhere (:func:`window_angles`). Node rings from the
inside out: hub (flexible rim only), rim well and flange (flexible rim only), bead (the flange
top, where the free sidewall starts), inner liner, belt outer face, tread layers up to the tread
surface. Every ring has the same angles, so the sidewall elements are radial and the cavity mesh
conforms to the inner liner and the rim. Wheel plane: x forward, z up, the axle at the origin;
angles are measured from +x towards +z, the contact window is centred at ``3 pi / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from tiremodels._validation import require_choice, require_positive
from tiremodels.fe.mesh import Mesh, polar_grid
from tiremodels.fetire.parameters import CrossSection

__all__ = ["MESH_DENSITIES", "MeshDensity", "TireMesh", "build_tire_mesh", "window_angles"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Angle of the bottom of the tire, the centre of the contact window [rad].
BOTTOM = 1.5 * math.pi


@dataclass(frozen=True)
class MeshDensity:
    """How finely the tire is meshed.

    Attributes
    ----------
    window_spacing : float
        Circumferential node spacing on the tread surface in the contact window [m].
    coarse_angle : float
        Node angle step away from the contact window [rad].
    window_half_angle : float
        Half opening of the finely meshed window about the bottom [rad].
    tread_layers : int
        Element layers through the tread rubber.
    cavity_layers : int
        Element layers of the air cavity between rim and inner liner.
    """

    window_spacing: float
    coarse_angle: float
    window_half_angle: float
    tread_layers: int
    cavity_layers: int

    def __post_init__(self) -> None:
        require_positive("window_spacing", self.window_spacing, "m")
        require_positive("coarse_angle", self.coarse_angle, "rad")
        if not 0.0 < self.window_half_angle < 0.5 * math.pi:
            raise ValueError(
                f"window_half_angle = {self.window_half_angle} rad must be in (0, pi/2)"
            )
        for name in ("tread_layers", "cavity_layers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} = {value!r} must be an integer >= 1")


#: Named densities: ``coarse`` for tests and notebooks, ``medium`` for quick studies, ``fine``
#: for the paper study (window elements of 4 mm resolve road wavelengths down to V / 400 Hz).
MESH_DENSITIES: dict[str, MeshDensity] = {
    "coarse": MeshDensity(0.012, math.radians(7.5), math.radians(28.0), 1, 2),
    "medium": MeshDensity(0.006, math.radians(4.0), math.radians(28.0), 2, 3),
    "fine": MeshDensity(0.004, math.radians(2.0), math.radians(30.0), 2, 4),
}


def window_angles(radius: float, density: MeshDensity) -> FloatArray:
    """Node angles in ``[0, 2 pi)``, fine in the contact window, graded to coarse outside.

    The target spacing is ``window_spacing / radius`` within ``window_half_angle`` of the
    bottom and grows linearly to ``coarse_angle`` over one more window half-angle; nodes sit at
    equal steps of ``int dtheta / spacing(theta)``, one of them exactly at the bottom.
    """
    fine = density.window_spacing / radius
    coarse = max(density.coarse_angle, fine)
    grid = np.linspace(0.0, 2.0 * math.pi, 20001)
    distance = np.abs(((grid - BOTTOM + math.pi) % (2.0 * math.pi)) - math.pi)
    ramp = np.clip((distance - density.window_half_angle) / density.window_half_angle, 0.0, 1.0)
    spacing = fine + (coarse - fine) * ramp
    density_integral = np.concatenate(
        [[0.0], np.cumsum(0.5 * (1.0 / spacing[1:] + 1.0 / spacing[:-1]) * np.diff(grid))]
    )
    count = max(round(density_integral[-1]), 8)
    # shift so that the bottom is a node: measure the integral from the bottom
    start = float(np.interp(BOTTOM, grid, density_integral))
    levels = (start + density_integral[-1] * np.arange(count) / count) % density_integral[-1]
    angles = np.sort(np.interp(levels, density_integral, grid) % (2.0 * math.pi))
    return np.asarray(angles, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class TireMesh:
    """The structural mesh, the cavity mesh and the index sets the model needs.

    Attributes
    ----------
    structure : Mesh
        Blocks ``"belt"`` and ``"tread"`` (quad4), ``"belt_inner_ply"`` and ``"belt_outer_ply"``
        (line2 rebar chains), ``"inner_liner"`` (line2, inflation load), ``"tread_surface"``
        (line2, contact), ``"sidewall"`` (line2 from bead to inner liner); with a flexible rim
        also ``"rim_well"``, ``"rim_flange"`` (quad4), ``"rim_surface"`` (line2, the well's
        face against the cavity) and ``"disc"`` (line2 from the hub node).
        Node sets ``"tread_surface"``, ``"inner_liner"``, ``"bead"`` and, flexible rim only,
        ``"rim_surface"`` (rim well outer face, against the cavity) and ``"hub"``.
    cavity : Mesh
        Air cavity (block ``"air"``) between the rim radius and the inner liner, with line2
        blocks ``"outer_surface"`` (inner liner) and ``"inner_surface"`` (rim well).
    angles : ndarray
        Node angles of every ring [rad].
    section : CrossSection
        Radii and widths used.
    rim : {"rigid", "flexible"}
        Rim representation.
    """

    structure: Mesh
    cavity: Mesh
    angles: FloatArray
    section: CrossSection
    rim: Literal["rigid", "flexible"]

    def ring_tributary(self, radius: float) -> FloatArray:
        """Arc length [m] each node of a ring at ``radius`` carries (half of each neighbour)."""
        theta = self.angles
        gaps = np.diff(np.concatenate([theta, [theta[0] + 2.0 * math.pi]]))
        result: FloatArray = radius * 0.5 * (gaps + np.roll(gaps, 1))
        return result


def build_tire_mesh(
    section: CrossSection,
    density: MeshDensity,
    rim: Literal["rigid", "flexible"] = "rigid",
    rim_thickness: float = 0.006,
) -> TireMesh:
    """Build the tire and cavity meshes.

    Parameters
    ----------
    section : CrossSection
        Radii and widths (:func:`~tiremodels.fetire.parameters.cross_section`).
    density : MeshDensity
        Mesh density.
    rim : {"rigid", "flexible"}
        ``"rigid"``: the bead nodes are the rim (held by the axle); ``"flexible"``: an alloy rim
        well and flange meshed with quads, tied to the beads, on a wheel disc of springs to a
        hub node.
    rim_thickness : float
        Radial thickness of the rim well [m] (flexible rim).

    Returns
    -------
    TireMesh
    """
    require_choice("rim", rim, ("rigid", "flexible"))
    require_positive("rim_thickness", rim_thickness, "m")
    angles = window_angles(section.outer_radius, density)
    n = angles.size
    tread_radii = np.linspace(
        section.belt_outer_radius, section.outer_radius, density.tread_layers + 1
    )
    radii = np.concatenate([[section.inner_radius], tread_radii])
    ring = polar_grid(radii, angles)
    ids = np.arange(ring.n_nodes).reshape(radii.size, n)
    following = np.roll(ids, -1, axis=1)
    quads = ring.blocks["ring"].reshape(radii.size - 1, n, 4)
    nodes = [ring.nodes]
    offset = ring.n_nodes

    def new_ring(radius: float) -> IntArray:
        nonlocal offset
        nodes.append(np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1))
        created = np.arange(offset, offset + n, dtype=np.int64)
        offset += n
        return created

    blocks: dict[str, IntArray] = {
        "belt": quads[0],
        "tread": quads[1:].reshape(-1, 4),
        "belt_inner_ply": np.stack([ids[0], following[0]], axis=1),
        "belt_outer_ply": np.stack([ids[1], following[1]], axis=1),
        "inner_liner": ring.blocks["inner_surface"],
        "tread_surface": ring.blocks["outer_surface"],
    }
    kinds = {name: "quad4" if name in ("belt", "tread") else "line2" for name in blocks}
    node_sets: dict[str, IntArray] = {"tread_surface": ids[-1], "inner_liner": ids[0]}

    if rim == "rigid":
        bead = new_ring(section.bead_radius)
    else:
        well_inner = new_ring(section.rim_radius - rim_thickness)
        well_outer = new_ring(section.rim_radius)
        bead = new_ring(section.bead_radius)
        for name, inner, outer in (
            ("rim_well", well_inner, well_outer),
            ("rim_flange", well_outer, bead),
        ):
            blocks[name] = np.stack([inner, outer, np.roll(outer, -1), np.roll(inner, -1)], axis=1)
            kinds[name] = "quad4"
        hub = offset
        nodes.append(np.zeros((1, 2)))
        offset += 1
        blocks["disc"] = np.stack([np.full(n, hub), well_inner], axis=1)
        kinds["disc"] = "line2"
        # the rim well's face against the cavity, traversed with the rim on its left: a
        # positive pressure pushes into the rim (the inflation pressure on the well)
        blocks["rim_surface"] = np.stack([well_outer, np.roll(well_outer, -1)], axis=1)
        kinds["rim_surface"] = "line2"
        node_sets["rim_surface"] = well_outer
        node_sets["hub"] = np.array([hub])
    blocks["sidewall"] = np.stack([bead, ids[0]], axis=1)
    kinds["sidewall"] = "line2"
    node_sets["bead"] = bead
    structure = Mesh(
        nodes=np.concatenate(nodes), blocks=blocks, block_kinds=kinds, node_sets=node_sets
    )
    cavity_radii = np.linspace(section.rim_radius, section.inner_radius, density.cavity_layers + 1)
    cavity_grid = polar_grid(cavity_radii, angles)
    cavity = Mesh(
        nodes=cavity_grid.nodes,
        blocks={
            "air": cavity_grid.blocks["ring"],
            "outer_surface": cavity_grid.blocks["outer_surface"],
            "inner_surface": cavity_grid.blocks["inner_surface"],
        },
        block_kinds={"air": "quad4", "outer_surface": "line2", "inner_surface": "line2"},
        node_sets=dict(cavity_grid.node_sets),
    )
    return TireMesh(structure=structure, cavity=cavity, angles=angles, section=section, rim=rim)
