"""NPT geometry and mesh: the paper's dimensions, chosen ones validated, parts connected."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiremodels.npt import NPTGeometry, NPTMeshDensity, build_npt_mesh


def test_defaults_are_the_x_tweel_utv_of_the_paper() -> None:
    g = NPTGeometry()
    # seeds/002 Table 1 (26 x 9N14) and the 15 deg spoke pair (REFERENCE section 5)
    assert g.outer_radius == pytest.approx(0.5 * 26 * 0.0254)
    assert g.width == pytest.approx(9 * 0.0254)
    assert math.degrees(g.pitch) == pytest.approx(15.0)
    assert g.membrane_radii[1] - g.membrane_radii[0] == pytest.approx(0.010)
    assert g.spoke_length == pytest.approx(g.shear_band_inner_radius - g.spoke_root_radius)
    assert g.spoke_gap > g.spoke_thickness


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"spoke_pairs": 2}, r"spoke_pairs = 2 must be an integer >= 3"),
        ({"spoke_bow": 0.5}, r"spoke_bow = 0.5 must be in \[0, 0.3\)"),
        ({"tread_coverage": 0.0}, r"tread_coverage = 0.0 must be in \(0, 1\]"),
        ({"spoke_thickness": -1.0}, r"spoke_thickness"),
        ({"membrane_separation": 0.02}, r"membrane_separation = 0.02 m must be less than"),
        ({"hub_radius": 0.29}, r"spokes would be .* mm long"),
        ({"spoke_bow": 0.25}, r"neighbouring bowed spokes would overlap"),
    ],
)
def test_bad_geometry_is_refused_with_the_field_named(changes: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NPTGeometry(**changes)


def test_bad_density_is_refused() -> None:
    with pytest.raises(ValueError, match=r"spoke_layers = 3 must be an even integer >= 2"):
        NPTMeshDensity(band_spacing=0.01, ring_spacing=0.01, spoke_elements=8, spoke_layers=3)
    with pytest.raises(ValueError, match=r"density = 'fine' must be one of"):
        build_npt_mesh(density="fine")


def test_the_mesh_connects_hub_ring_spokes_band_and_tread() -> None:
    npt = build_npt_mesh(density="coarse")
    g, d, mesh = npt.geometry, npt.density, npt.mesh
    radius = np.hypot(mesh.nodes[:, 0], mesh.nodes[:, 1])
    assert npt.spoke_count == 2 * g.spoke_pairs
    assert mesh.blocks["spokes"].shape[0] == npt.spoke_count * d.spoke_elements * d.spoke_layers
    np.testing.assert_allclose(radius[mesh.node_sets["hub"]], g.hub_radius, rtol=1e-12)
    np.testing.assert_allclose(radius[mesh.node_sets["tread_surface"]], g.outer_radius, rtol=1e-12)
    for layer, expected in zip(("membrane_inner", "membrane_outer"), g.membrane_radii, strict=True):
        np.testing.assert_allclose(radius[mesh.blocks[layer]], expected, rtol=1e-12)
    ring_nodes = set(mesh.blocks["inner_ring"].ravel())
    band_nodes = set(mesh.blocks["shear_band"].ravel())
    for k in range(npt.spoke_count):
        spoke = npt.spoke_nodes(k)
        assert spoke.size == d.spoke_elements + 1
        assert spoke[0] in ring_nodes and spoke[-1] in band_nodes  # shared nodes: bonded
        assert radius[spoke[0]] == pytest.approx(g.spoke_root_radius)
        assert radius[spoke[-1]] == pytest.approx(g.shear_band_inner_radius)
    # pair 0 is centred at the bottom, its spokes bowed apart
    first, second = (mesh.nodes[npt.spoke_point(k, 0.5)] for k in (0, 1))
    assert first[1] < 0 and second[1] < 0
    assert first[0] < 0 < second[0] and first[0] == pytest.approx(-second[0], abs=1e-12)
    chord = 0.5 * (mesh.nodes[npt.spoke_point(0, 0.0)] + mesh.nodes[npt.spoke_point(0, 1.0)])
    assert first[0] < chord[0] - 0.5 * g.spoke_bow * g.spoke_length


def test_the_parts_have_their_areas() -> None:
    npt = build_npt_mesh(density="medium")
    g, mesh = npt.geometry, npt.mesh

    def area(block: str) -> float:
        x = mesh.nodes[mesh.blocks[block]]
        return float(
            0.5
            * np.sum(
                x[:, :, 0] * np.roll(x[:, :, 1], -1, 1) - np.roll(x[:, :, 0], -1, 1) * x[:, :, 1]
            )
        )

    annulus = math.pi * (g.outer_radius**2 - g.shear_band_outer_radius**2)
    assert area("tread") == pytest.approx(annulus, rel=2e-3)  # polygon of the circle
    band = math.pi * (g.shear_band_outer_radius**2 - g.shear_band_inner_radius**2)
    assert area("shear_band") == pytest.approx(band, rel=2e-3)
    # spokes: thickness x arc length of the bowed centre line (longer than the chord)
    arc = g.spoke_length * (1.0 + (math.pi * g.spoke_bow) ** 2 / 4.0)  # small-sagitta length
    expected = npt.spoke_count * g.spoke_thickness * arc
    assert area("spokes") == pytest.approx(expected, rel=0.02)
