"""Geometry and mesh of the non-pneumatic tire in the wheel plane (X-Tweel UTV class).

From the hub outwards (``docs/theory/npt.md`` section 1):

- a **rigid hub** of radius ``hub_radius``: the inner surface of the inner ring is bonded to it
  (node set ``"hub"``);
- the **inner ring**, polyurethane, ``inner_ring_thickness`` thick;
- the **spokes**: ``spoke_pairs`` pairs of curved polyurethane plates from the inner ring to the
  shear band, a pair every ``360 / spoke_pairs`` degrees (15 deg for the 24 pairs of the paper),
  the two spokes of a pair ``pair_spacing`` of a pitch apart and bowed away from each other by a
  sagitta of ``spoke_bow`` times their length (they buckle sideways when compressed);
- the **shear band**, polyurethane, ``shear_band_thickness`` thick, with two nearly inextensible
  reinforcement layers (nylon cords, line2 blocks ``"membrane_inner"``, ``"membrane_outer"``)
  ``membrane_separation`` apart around its mid-surface, the low-modulus shear layer between them;
- the **tread**, an equivalent continuous layer ``tread_thickness`` thick standing for the blocks
  that repeat every 20 deg: its moduli are the rubber's times ``tread_coverage`` (the land share
  of the circumference), and the contact area is length x width x coverage.

The paper (``../shared/seeds/002_a700d83cbb738314.txt``) gives the product's size, the materials,
the spoke-pair pitch and the reinforcement, not the thicknesses and the spoke shape: those are
chosen here (defaults below, reasons in ``docs/theory/npt.md``) and only the force-deflection
curve may calibrate them. Wheel plane: x forward, z up, angles from +x towards +z; the bottom
of the tire is at ``-pi / 2``, where spoke pair 0 sits. SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from tiremodels._validation import require_count, require_positive
from tiremodels.fe.mesh import Mesh

__all__ = ["NPT_MESH_DENSITIES", "NPTGeometry", "NPTMesh", "NPTMeshDensity", "build_npt_mesh"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Angle of the bottom of the tire [rad] (contact), where spoke pair 0 is centred.
BOTTOM = -0.5 * math.pi


@dataclass(frozen=True)
class NPTGeometry:
    """Dimensions of a non-pneumatic tire [m, -]; defaults: Michelin X-Tweel UTV 26x9N14.

    Attributes
    ----------
    outer_radius : float
        Unloaded tread radius: 330.2 mm (26 in diameter, the paper's Table 1).
    width : float
        Tread width: 228.6 mm (9 in, Table 1); the out-of-plane thickness of the 2-D model.
    hub_radius : float
        Radius of the rigid hub: 177.8 mm (the 14 in wheel).
    inner_ring_thickness : float
        Polyurethane ring on the hub (chosen: 6 mm).
    spoke_pairs : int
        Number of spoke pairs: 24 (one pair spans 15 deg, the paper).
    spoke_thickness : float
        Thickness of a spoke plate: 1.7 mm, calibrated so that the press to 20 mm gives the
        paper's largest test force, 3563.5 N (:func:`tiremodels.npt.calibration.
        calibrate_spoke_thickness`: 1.69 mm).
    spoke_bow : float
        Sagitta of a spoke's curve over its length (chosen: 0.08).
    pair_spacing : float
        Angle between the two spokes of a pair as a share of the pair pitch (chosen: 0.25, so
        that the clear distance at mid-length is about the same inside a pair, where the two
        spokes bow apart, and between pairs, where they bow towards each other).
    shear_band_thickness : float
        Polyurethane shear band (chosen: 16 mm).
    membrane_separation : float
        Distance between the two reinforcement layers, the shear layer's height ``h``
        (10 mm: from ``p ~ G h / R`` with the polyurethane's G = 20.9 MPa and a contact pressure
        of 0.65 MPa, REFERENCE section 5).
    tread_thickness : float
        Tread (chosen: 12 mm).
    tread_coverage : float
        Land share of the tread blocks in (0, 1] (chosen: 0.65).
    """

    outer_radius: float = 0.3302
    width: float = 0.2286
    hub_radius: float = 0.1778
    inner_ring_thickness: float = 0.006
    spoke_pairs: int = 24
    spoke_thickness: float = 0.0017
    spoke_bow: float = 0.08
    pair_spacing: float = 0.25
    shear_band_thickness: float = 0.016
    membrane_separation: float = 0.010
    tread_thickness: float = 0.012
    tread_coverage: float = 0.65

    def __post_init__(self) -> None:
        for name in (
            "outer_radius", "width", "hub_radius", "inner_ring_thickness", "spoke_thickness",
            "shear_band_thickness", "membrane_separation", "tread_thickness",
        ):  # fmt: skip
            require_positive(name, getattr(self, name), "m")
        require_count("spoke_pairs", self.spoke_pairs, 3)
        if not 0.0 <= self.spoke_bow < 0.3:
            raise ValueError(f"spoke_bow = {self.spoke_bow} must be in [0, 0.3) (sagitta/length)")
        if not 0.0 < self.pair_spacing < 1.0:
            raise ValueError(f"pair_spacing = {self.pair_spacing} must be in (0, 1) of a pitch")
        if not 0.0 < self.tread_coverage <= 1.0:
            raise ValueError(f"tread_coverage = {self.tread_coverage} must be in (0, 1]")
        if not self.membrane_separation < self.shear_band_thickness:
            raise ValueError(
                f"membrane_separation = {self.membrane_separation} m must be less than "
                f"shear_band_thickness = {self.shear_band_thickness} m"
            )
        if not self.spoke_length > 5.0 * self.spoke_thickness:
            raise ValueError(
                f"the spokes would be {self.spoke_length * 1e3:.1f} mm long (outer_radius "
                "minus tread, shear band, inner ring and hub radius): they must be more than "
                f"5 spoke thicknesses ({5e3 * self.spoke_thickness:.0f} mm)"
            )
        gap = self.spoke_gap
        if gap <= self.spoke_thickness:
            raise ValueError(
                f"neighbouring bowed spokes would overlap (gap {gap * 1e3:.1f} mm at mid-length); "
                "reduce spoke_bow or spoke_thickness, or change pair_spacing"
            )

    # ---------------------------------------------------------------- derived radii

    @property
    def spoke_root_radius(self) -> float:
        """Outer radius of the inner ring, where the spokes start [m]."""
        return self.hub_radius + self.inner_ring_thickness

    @property
    def shear_band_inner_radius(self) -> float:
        """Inner radius of the shear band, where the spokes end [m]."""
        return self.outer_radius - self.tread_thickness - self.shear_band_thickness

    @property
    def shear_band_outer_radius(self) -> float:
        """Outer radius of the shear band, the tread's base [m]."""
        return self.outer_radius - self.tread_thickness

    @property
    def membrane_radii(self) -> tuple[float, float]:
        """Radii of the inner and outer reinforcement layers [m]."""
        middle = 0.5 * (self.shear_band_inner_radius + self.shear_band_outer_radius)
        return (middle - 0.5 * self.membrane_separation, middle + 0.5 * self.membrane_separation)

    @property
    def spoke_length(self) -> float:
        """Radial length of a spoke [m]."""
        return self.shear_band_inner_radius - self.spoke_root_radius

    @property
    def pitch(self) -> float:
        """Angle of a spoke pair [rad]."""
        return 2.0 * math.pi / self.spoke_pairs

    @property
    def spoke_gap(self) -> float:
        """Smallest clear distance between neighbouring spoke centre lines at mid-length [m].

        The two spokes of a pair bow apart, so each comes closer to the neighbouring pair's.
        """
        middle = 0.5 * (self.spoke_root_radius + self.shear_band_inner_radius)
        sagitta = self.spoke_bow * self.spoke_length
        inside = self.pair_spacing * self.pitch * middle + 2.0 * sagitta
        outside = (1.0 - self.pair_spacing) * self.pitch * middle - 2.0 * sagitta
        return min(inside, outside)

    def spoke_angles(self) -> tuple[FloatArray, FloatArray]:
        """Angle [rad] of every spoke's chord and its bow direction (+1: towards +angle)."""
        centres = BOTTOM + self.pitch * np.arange(self.spoke_pairs)
        half = 0.5 * self.pair_spacing * self.pitch
        angles = np.stack([centres - half, centres + half], axis=1).ravel()
        bows = np.tile([-1.0, 1.0], self.spoke_pairs)
        return angles, bows


@dataclass(frozen=True)
class NPTMeshDensity:
    """How finely the NPT is meshed.

    Attributes
    ----------
    band_spacing : float
        Circumferential node spacing on the tread surface [m].
    ring_spacing : float
        Circumferential node spacing on the inner ring [m].
    spoke_elements : int
        Elements along a spoke.
    spoke_layers : int
        Elements through a spoke's thickness (even: a node row on the mid-surface).
    ring_layers, band_layers, tread_layers : int
        Elements through the inner ring, each third of the shear band, the tread.
    """

    band_spacing: float
    ring_spacing: float
    spoke_elements: int
    spoke_layers: int = 2
    ring_layers: int = 1
    band_layers: int = 1
    tread_layers: int = 2

    def __post_init__(self) -> None:
        require_positive("band_spacing", self.band_spacing, "m")
        require_positive("ring_spacing", self.ring_spacing, "m")
        for name in ("spoke_elements", "ring_layers", "band_layers", "tread_layers"):
            require_count(name, getattr(self, name))
        layers = self.spoke_layers
        if isinstance(layers, bool) or not isinstance(layers, int) or layers < 2 or layers % 2:
            raise ValueError(f"spoke_layers = {layers!r} must be an even integer >= 2")


#: Named densities: ``coarse`` for tests and notebooks, ``medium`` for studies.
NPT_MESH_DENSITIES = {
    "coarse": NPTMeshDensity(band_spacing=0.010, ring_spacing=0.012, spoke_elements=10),
    "medium": NPTMeshDensity(band_spacing=0.005, ring_spacing=0.008, spoke_elements=16),
}


class NPTMesh(NamedTuple):
    """The NPT mesh and where its parts are.

    Blocks: ``"inner_ring"``, ``"spokes"``, ``"shear_band"``, ``"tread"`` (quad4);
    ``"membrane_inner"``, ``"membrane_outer"`` (line2 reinforcement layers, counter-clockwise),
    ``"tread_surface"`` (line2, counter-clockwise, the tire on its left). Node sets: ``"hub"``
    (bonded to the rigid hub), ``"tread_surface"`` (by increasing angle) and ``"spoke_<k>"``
    (the mid-surface nodes of spoke ``k`` from the inner ring to the shear band; spokes
    ``2 j`` and ``2 j + 1`` form pair ``j``, pair 0 at the bottom).
    """

    mesh: Mesh
    geometry: NPTGeometry
    density: NPTMeshDensity
    spoke_count: int

    def spoke_nodes(self, spoke: int) -> IntArray:
        """Mid-surface node ids of one spoke, inner ring to shear band."""
        return self.mesh.node_sets[f"spoke_{spoke}"]

    def spoke_point(self, spoke: int, fraction: float) -> int:
        """The mid-surface node of a spoke nearest ``fraction`` of its length from the hub."""
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction = {fraction} must be in [0, 1]")
        nodes = self.spoke_nodes(spoke)
        return int(nodes[round(fraction * (nodes.size - 1))])


def _cluster_angles(
    centres: FloatArray, offsets: FloatArray, spacing: float
) -> tuple[FloatArray, IntArray]:
    """Angles of a ring row holding every spoke end (``centres[k] + offsets``) and fill nodes.

    Returns the sorted angles in [0, 2 pi) and, per spoke and offset, the index of its node.
    """
    ends = np.mod(centres[:, None] + offsets[None, :], 2.0 * math.pi)  # (n_spokes, n_off)
    order = np.argsort(ends.ravel())
    sorted_ends = ends.ravel()[order]
    fills = []
    following = np.append(sorted_ends[1:], sorted_ends[0] + 2.0 * math.pi)
    for start, stop in zip(sorted_ends, following, strict=True):
        count = math.ceil((stop - start) / spacing - 1e-9) - 1
        if count > 0:
            fills.append(start + (stop - start) * np.arange(1, count + 1) / (count + 1))
    extra = np.mod(np.concatenate(fills), 2.0 * math.pi) if fills else np.zeros(0)
    angles = np.concatenate([ends.ravel(), extra])
    ranking = np.argsort(angles)
    position = np.empty(angles.size, dtype=np.int64)
    position[ranking] = np.arange(angles.size)
    return angles[ranking], position[: ends.size].reshape(ends.shape)


def _ring_nodes(radii: FloatArray, angles: FloatArray) -> FloatArray:
    rr, tt = np.meshgrid(radii, angles, indexing="ij")
    return np.stack([(rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel()], axis=1)


def _ring_quads(ids: IntArray) -> IntArray:
    """Counter-clockwise quads of a ring node grid ``ids[radius, angle]`` (periodic in angle)."""
    following = np.roll(ids, -1, axis=1)
    return np.stack(
        [ids[:-1].ravel(), ids[1:].ravel(), following[1:].ravel(), following[:-1].ravel()], axis=1
    )


def _counter_clockwise(quads: IntArray, nodes: FloatArray) -> IntArray:
    x = nodes[quads]
    area = 0.5 * np.sum(
        x[:, :, 0] * np.roll(x[:, :, 1], -1, axis=1) - np.roll(x[:, :, 0], -1, axis=1) * x[:, :, 1],
        axis=1,
    )
    result = quads.copy()
    result[area < 0] = result[area < 0][:, ::-1]
    return result


def build_npt_mesh(
    geometry: NPTGeometry | None = None, density: NPTMeshDensity | str = "coarse"
) -> NPTMesh:
    """The wheel-plane mesh of an NPT (see the module docstring for blocks and node sets).

    Raises
    ------
    ValueError
        For an unknown density name, or a density too coarse for the spoke spacing.
    """
    g = geometry or NPTGeometry()
    if isinstance(density, str):
        if density not in NPT_MESH_DENSITIES:
            raise ValueError(
                f"density = {density!r} must be one of {sorted(NPT_MESH_DENSITIES)} or an "
                "NPTMeshDensity"
            )
        density = NPT_MESH_DENSITIES[density]
    d = density
    angles, bows = g.spoke_angles()
    n_spokes = angles.size
    r_hub, r_root = g.hub_radius, g.spoke_root_radius
    r_band, r_top, r_out = g.shear_band_inner_radius, g.shear_band_outer_radius, g.outer_radius
    half = 0.5 * g.spoke_thickness
    across = np.linspace(-half, half, d.spoke_layers + 1)  # offsets through a spoke [m]

    # ring rows: every spoke end on its own nodes (along the ring, the spoke's thickness as arc)
    ring_angles, ring_slots = _cluster_angles(angles, across / r_root, d.ring_spacing / r_root)
    band_angles, band_slots = _cluster_angles(angles, across / r_band, d.band_spacing / r_out)

    ring_radii = np.linspace(r_hub, r_root, d.ring_layers + 1)
    m_in, m_out = g.membrane_radii
    band_radii = np.concatenate(
        [
            np.linspace(r_band, m_in, d.band_layers + 1)[:-1],
            np.linspace(m_in, m_out, d.band_layers + 1)[:-1],
            np.linspace(m_out, r_top, d.band_layers + 1),
        ]
    )
    tread_radii = np.linspace(r_top, r_out, d.tread_layers + 1)[1:]
    outer_radii = np.concatenate([band_radii, tread_radii])

    nodes = [_ring_nodes(ring_radii, ring_angles)]
    ring_ids = np.arange(nodes[0].shape[0]).reshape(ring_radii.size, ring_angles.size)
    offset = nodes[0].shape[0]
    nodes.append(_ring_nodes(outer_radii, band_angles))
    outer_ids = offset + np.arange(nodes[1].shape[0]).reshape(outer_radii.size, band_angles.size)
    offset += nodes[1].shape[0]

    spoke_quads, spoke_sets = [], {}
    n_along = d.spoke_elements
    s = np.linspace(0.0, 1.0, n_along + 1)
    for k in range(n_spokes):
        theta, bow = angles[k], bows[k]
        radial = np.array([math.cos(theta), math.sin(theta)])
        tangential = np.array([-math.sin(theta), math.cos(theta)])
        sagitta = bow * g.spoke_bow * g.spoke_length
        # centre line c(s) = chord + sagitta sin(pi s) t, its unit normal from the derivative
        radius = r_root + s * g.spoke_length
        centre = radius[:, None] * radial + (sagitta * np.sin(np.pi * s))[:, None] * tangential
        derivative = (
            g.spoke_length * radial
            + (sagitta * np.pi * np.cos(np.pi * s))[:, None] * tangential[None, :]
        )
        unit = derivative / np.linalg.norm(derivative, axis=1)[:, None]
        normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)  # left of the direction outwards
        grid = np.empty((n_along + 1, across.size), dtype=np.int64)
        grid[0] = ring_ids[-1, ring_slots[k]]
        grid[-1] = outer_ids[0, band_slots[k]]
        inner = centre[1:-1, None, :] + across[None, :, None] * normal[1:-1, None, :]
        count = inner.shape[0] * inner.shape[1]
        grid[1:-1] = offset + np.arange(count).reshape(inner.shape[:2])
        nodes.append(inner.reshape(-1, 2))
        offset += count
        quads = np.stack(
            [grid[:-1, :-1].ravel(), grid[1:, :-1].ravel(), grid[1:, 1:].ravel(),
             grid[:-1, 1:].ravel()],
            axis=1,
        )  # fmt: skip
        spoke_quads.append(quads)
        spoke_sets[f"spoke_{k}"] = grid[:, d.spoke_layers // 2]

    all_nodes = np.concatenate(nodes)
    band_rows = band_radii.size
    membrane_rows = (d.band_layers, 2 * d.band_layers)

    def loop(row: IntArray) -> IntArray:
        return np.stack([row, np.roll(row, -1)], axis=1)

    blocks = {
        "inner_ring": _ring_quads(ring_ids),
        "spokes": _counter_clockwise(np.concatenate(spoke_quads), all_nodes),
        "shear_band": _ring_quads(outer_ids[:band_rows]),
        "tread": _ring_quads(outer_ids[band_rows - 1 :]),
        "membrane_inner": loop(outer_ids[membrane_rows[0]]),
        "membrane_outer": loop(outer_ids[membrane_rows[1]]),
        "tread_surface": loop(outer_ids[-1]),
    }
    kinds = {name: "quad4" for name in ("inner_ring", "spokes", "shear_band", "tread")}
    kinds |= {name: "line2" for name in ("membrane_inner", "membrane_outer", "tread_surface")}
    node_sets = {"hub": ring_ids[0], "tread_surface": outer_ids[-1], **spoke_sets}
    mesh = Mesh(all_nodes, blocks, kinds, node_sets)
    return NPTMesh(mesh=mesh, geometry=g, density=d, spoke_count=n_spokes)
