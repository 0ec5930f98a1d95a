"""Specifications of the air-cavity model: rigid-walled and swirling annular cavity, coupling."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import brentq
from scipy.special import jvp, yvp

from tiremodels.fe.acoustics import (
    Air,
    Cavity,
    conforming_pairs,
    coupling_matrix,
    quad4_acoustic,
    quad4_acoustic_convection,
)
from tiremodels.fe.elements import line2_pressure
from tiremodels.fe.mesh import annulus, rectangle

AIR = Air(sound_speed=343.0, density=1.2)
WIDTH = 0.15  # cavity width = out-of-plane thickness [m]
N_THETA = 120


def annulus_root(n: int, inner: float, outer: float) -> float:
    """Exact wavenumber [1/m] of rigid-walled annulus mode n.

    Root of J_n'(k a) Y_n'(k b) = J_n'(k b) Y_n'(k a) near the thin-annulus value n / R_m.
    """

    def det(k: float) -> float:
        return float(jvp(n, k * inner) * yvp(n, k * outer) - jvp(n, k * outer) * yvp(n, k * inner))

    guess = 2.0 * n / (inner + outer)
    return float(brentq(det, 0.8 * guess, 1.2 * guess))


def cavity(inner: float, outer: float, n_radial: int = 4) -> Cavity:
    return Cavity(annulus(inner, outer, N_THETA, n_radial), "ring", AIR, WIDTH)


def polygon_area(points: NDArray[np.float64]) -> float:
    x, z = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))


# ------------------------------------------------------------------------------------------
# 3. matrices
# ------------------------------------------------------------------------------------------


def test_element_matrices_properties() -> None:
    rng = np.random.default_rng(3)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    coords = square[None] * [0.3, 0.2] + rng.uniform(-0.04, 0.04, (5, 4, 2)) + [0.1, 0.25]
    K, M = quad4_acoustic(coords, AIR, WIDTH)
    G, KG = quad4_acoustic_convection(coords, AIR, WIDTH, 40.0, centre=(0.02, -0.01))
    assert np.allclose(K, np.swapaxes(K, 1, 2))
    assert np.allclose(M, np.swapaxes(M, 1, 2))
    assert np.allclose(G, -np.swapaxes(G, 1, 2))
    assert np.allclose(KG, np.swapaxes(KG, 1, 2))
    assert np.allclose(K @ np.ones(4), 0.0, atol=1e-12)
    assert np.allclose(KG @ np.ones(4), 0.0, atol=1e-18)
    assert float(np.ones(4) @ G[0] @ np.ones(4)) == 0.0
    assert np.all(np.linalg.eigvalsh(K) > -1e-12)
    assert np.all(np.linalg.eigvalsh(M) > 0.0)
    assert np.all(np.linalg.eigvalsh(KG) < 1e-18)
    areas = np.array([polygon_area(c) for c in coords])
    assert np.allclose(M.sum(axis=(1, 2)), areas * WIDTH / AIR.sound_speed**2, rtol=1e-12)


def test_element_gradient_of_linear_field() -> None:
    """K_a reproduces int grad p . grad q for linear fields exactly (patch test)."""
    coords = np.array([[[0.0, 0.0], [0.3, 0.05], [0.35, 0.3], [-0.05, 0.2]]])
    K, _ = quad4_acoustic(coords, AIR, WIDTH)
    p = coords[0] @ np.array([2.0, -1.0])
    q = coords[0] @ np.array([0.5, 3.0])
    area = polygon_area(coords[0])
    assert float(q @ K[0] @ p) == pytest.approx((2.0 * 0.5 - 3.0) * area * WIDTH, rel=1e-12)


def test_convection_is_rate_of_angle() -> None:
    """v0.grad p = Omega dp/dtheta: for p = x (linear) G_a and K_Ga follow in closed form."""
    coords = np.array([[[0.2, 0.0], [0.3, 0.01], [0.31, 0.1], [0.19, 0.09]]])
    omega = 30.0
    _, KG = quad4_acoustic_convection(coords, AIR, WIDTH, omega)
    p = coords[0, :, 0]  # p = x, v0.grad p = -Omega z
    _, M = quad4_acoustic(coords, AIR, WIDTH)
    # -(1/c^2) int (Omega z)^2 dV, compared with the same quadrature of z^2 via M_a (z bilinear)
    z = coords[0, :, 1]
    assert float(p @ KG[0] @ p) == pytest.approx(-(omega**2) * float(z @ M[0] @ z), rel=1e-12)


def test_assembled_matrices_and_volume() -> None:
    inner, outer = 0.20, 0.30
    cav = cavity(inner, outer)
    K, M = cav.stiffness, cav.mass
    G, KG = cav.convection(50.0)
    assert isinstance(K, sp.csr_matrix) and K.shape == (cav.n_dofs, cav.n_dofs)
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()
    assert abs(M - M.T).max() < 1e-12 * abs(M).max()
    assert abs(G + G.T).max() < 1e-12 * abs(G).max()
    assert np.allclose(K @ np.ones(cav.n_dofs), 0.0, atol=1e-10)
    assert np.allclose(G @ np.ones(cav.n_dofs), 0.0, atol=1e-12)
    assert np.allclose(KG @ np.ones(cav.n_dofs), 0.0, atol=1e-12)
    assert np.linalg.eigvalsh(M.toarray()).min() > 0.0
    # polygonal annulus: regular N-gons of the two radii
    polygon = 0.5 * N_THETA * math.sin(2.0 * math.pi / N_THETA) * (outer**2 - inner**2)
    assert M.sum() == pytest.approx(polygon * WIDTH / AIR.sound_speed**2, rel=1e-12)
    assert cav.volume == pytest.approx(polygon * WIDTH, rel=1e-12)
    assert cav.volume == pytest.approx(math.pi * (outer**2 - inner**2) * WIDTH, rel=1e-3)


# ------------------------------------------------------------------------------------------
# 1. rigid-walled modes
# ------------------------------------------------------------------------------------------


def test_thin_annulus_modes_match_mean_radius_formula() -> None:
    """Thin annulus: f_n = n c / (2 pi R_m), R_m the mean radius, each a degenerate pair."""
    inner, outer = 0.24, 0.26
    frequencies, modes = cavity(inner, outer, n_radial=2).modes(7)
    mean_radius = 0.5 * (inner + outer)
    assert frequencies[0] == pytest.approx(0.0, abs=1e-3)
    assert np.ptp(modes[:, 0]) < 1e-8 * np.abs(modes[:, 0]).max()  # constant pressure
    for n in (1, 2, 3):
        expected = n * AIR.sound_speed / (2.0 * math.pi * mean_radius)
        pair = frequencies[2 * n - 1 : 2 * n + 1]
        assert pair == pytest.approx([expected, expected], rel=0.01)
        assert pair[1] - pair[0] < 1e-6 * expected


def test_thick_annulus_modes_match_bessel_roots() -> None:
    """R 0.20-0.30 m: FE vs the exact annulus roots (0.5 %) and vs the thin formula (1 %)."""
    inner, outer = 0.20, 0.30
    frequencies, _ = cavity(inner, outer).modes(7)
    for n in (1, 2, 3):
        exact = annulus_root(n, inner, outer) * AIR.sound_speed / (2.0 * math.pi)
        thin = n * AIR.sound_speed / (math.pi * (inner + outer))
        pair = frequencies[2 * n - 1 : 2 * n + 1]
        assert pair == pytest.approx([exact, exact], rel=0.005)
        assert pair == pytest.approx([thin, thin], rel=0.01)


def test_tire_cavity_first_mode_in_measured_band() -> None:
    """205/55R16-like cavity (rim 0.2032 m, belt 0.30 m): f_1 inside REFERENCE's 190-250 Hz."""
    frequencies, _ = cavity(0.2032, 0.30).modes(2)
    assert 215.0 <= frequencies[1] <= 220.0


# ------------------------------------------------------------------------------------------
# 2. swirl splits the pairs
# ------------------------------------------------------------------------------------------


def test_swirl_splits_pairs_by_n_omega() -> None:
    inner, outer, omega = 0.20, 0.30, 50.0
    cav = cavity(inner, outer)
    still, _ = cav.modes(7)
    frequencies, modes = cav.modes(7, omega=omega)
    assert frequencies[0] == pytest.approx(0.0, abs=1e-3)
    outer_nodes = cav.mesh.node_sets["outer"]
    theta = np.arctan2(cav.mesh.nodes[outer_nodes, 1], cav.mesh.nodes[outer_nodes, 0])
    for n in (1, 2, 3):
        split = n * omega / (2.0 * math.pi)
        low, high = frequencies[2 * n - 1 : 2 * n + 1]
        assert high - low == pytest.approx(2.0 * split, rel=0.02)
        assert low == pytest.approx(still[2 * n - 1] - split, abs=0.02 * split)
        assert high == pytest.approx(still[2 * n] + split, abs=0.02 * split)
        # p(t) = Re(phi e^{i w t}): the higher mode travels with the swirl (phi ~ e^{-i n theta})
        for index, sign in ((2 * n, -1.0), (2 * n - 1, 1.0)):
            phi = modes[outer_nodes, index]
            with_wave = abs(np.vdot(np.exp(1j * sign * n * theta), phi))
            against = abs(np.vdot(np.exp(-1j * sign * n * theta), phi))
            assert with_wave > 20.0 * against


def test_swirl_direction_reverses_with_omega() -> None:
    cav = cavity(0.20, 0.30, n_radial=2)
    forward, _ = cav.modes(3, omega=40.0)
    backward, _ = cav.modes(3, omega=-40.0)
    assert backward[1:] == pytest.approx(forward[1:], rel=1e-6)
    assert backward[0] == pytest.approx(0.0, abs=1e-3) and forward[0] == pytest.approx(
        0.0, abs=1e-3
    )


# ------------------------------------------------------------------------------------------
# 4. coupling
# ------------------------------------------------------------------------------------------


def belt_and_cavity() -> tuple[Cavity, NDArray[np.float64], NDArray[np.int64], float]:
    """Cavity 0.20-0.30 m and a belt 0.30-0.32 m sharing the circle r = 0.30 m."""
    cav = cavity(0.20, 0.30)
    belt = annulus(0.30, 0.32, N_THETA, 2)
    pairs = conforming_pairs(cav, "outer_surface", belt.nodes)
    return cav, belt.nodes, pairs, 0.30


def test_conforming_pairs_match_belt_inner_surface() -> None:
    cav, belt_nodes, pairs, _ = belt_and_cavity()
    belt = annulus(0.30, 0.32, N_THETA, 2)
    assert np.array_equal(np.sort(pairs[:, 1]), np.sort(belt.node_sets["inner"]))
    assert np.allclose(cav.mesh.nodes[pairs[:, 0]], belt_nodes[pairs[:, 1]])
    with pytest.raises(ValueError, match="conforming"):
        conforming_pairs(cav, "outer_surface", annulus(0.301, 0.32, N_THETA, 2).nodes)


def test_uniform_inward_displacement_gives_volume_loss() -> None:
    """1^T S u = int u.n dS: inward d on the outer wall removes P h d cos(pi/N) = dV exactly."""
    cav, belt_nodes, pairs, radius = belt_and_cavity()
    S = coupling_matrix(belt_nodes, pairs, cav, "outer_surface")
    assert S.shape == (cav.n_dofs, 2 * belt_nodes.shape[0])
    d = 1e-3
    u = np.zeros((belt_nodes.shape[0], 2))
    rim = pairs[:, 1]
    u[rim] = -d * belt_nodes[rim] / np.linalg.norm(belt_nodes[rim], axis=1)[:, None]
    load = S @ u.ravel()
    # only the boundary pressure dofs are loaded
    assert np.all(load[np.setdiff1d(np.arange(cav.n_dofs), pairs[:, 0])] == 0.0)
    # independent: linearised change of the polygon area under the radial node motion
    ring = cav.mesh.node_sets["outer"]
    eps = 1e-7
    d_area = (
        polygon_area(cav.mesh.nodes[ring] * (1.0 - eps / radius))
        - polygon_area(cav.mesh.nodes[ring])
    ) / eps
    assert load.sum() == pytest.approx(d_area * WIDTH * d, rel=1e-6)
    assert load.sum() == pytest.approx(-2.0 * math.pi * radius * WIDTH * d, rel=1e-3)
    # per node: the segment length times h d (uniform ring)
    segment = 2.0 * radius * math.sin(math.pi / N_THETA)
    expected = -segment * math.cos(math.pi / N_THETA) * WIDTH * d
    assert load[pairs[:, 0]] == pytest.approx(np.full(len(pairs), expected), rel=1e-9)


def test_uniform_pressure_force_on_structure() -> None:
    """S^T p: p n L h per node outward into the belt, zero net force, equal to line2_pressure."""
    cav, belt_nodes, pairs, radius = belt_and_cavity()
    S = coupling_matrix(belt_nodes, pairs, cav, "outer_surface")
    pressure = 2.0e3
    force = (S.T @ np.full(cav.n_dofs, pressure)).reshape(-1, 2)
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * pressure * radius * WIDTH
    rim = pairs[:, 1]
    radial = np.einsum("ni,ni->n", force[rim], belt_nodes[rim]) / radius
    segment = 2.0 * radius * math.sin(math.pi / N_THETA)
    assert radial == pytest.approx(
        np.full(len(rim), pressure * WIDTH * segment * math.cos(math.pi / N_THETA)), rel=1e-9
    )
    # the same as the inflation-pressure kernel on the belt's inner surface
    belt = annulus(0.30, 0.32, N_THETA, 2)
    segments = belt.blocks["inner_surface"]
    residual, _ = line2_pressure(
        belt.nodes[segments], np.zeros((len(segments), 2, 2)), pressure, WIDTH
    )
    reference = np.zeros(belt.n_dofs)
    np.add.at(reference, belt.element_dofs("inner_surface"), -residual)
    assert force.ravel() == pytest.approx(reference, rel=1e-9, abs=1e-12)


def test_rim_coupling_normal_points_into_rim() -> None:
    """On the inner wall n points towards the centre; uniform outward rim motion shrinks V."""
    cav = cavity(0.20, 0.30)
    rim = annulus(0.18, 0.20, N_THETA, 1)
    pairs = conforming_pairs(cav, "inner_surface", rim.nodes)
    S = coupling_matrix(rim.nodes, pairs, cav, "inner_surface")
    u = np.zeros((rim.n_nodes, 2))
    ids = pairs[:, 1]
    u[ids] = 1e-3 * rim.nodes[ids] / 0.20
    assert (S @ u.ravel()).sum() == pytest.approx(-2.0 * math.pi * 0.20 * WIDTH * 1e-3, rel=1e-3)


def test_coupling_rejects_bad_inputs() -> None:
    cav, belt_nodes, pairs, _ = belt_and_cavity()
    with pytest.raises(ValueError, match="line2"):
        coupling_matrix(belt_nodes, pairs, cav, "ring")
    with pytest.raises(ValueError, match="no partner"):
        coupling_matrix(belt_nodes, pairs[1:], cav, "outer_surface")
    shifted = pairs.copy()
    shifted[:, 1] = np.roll(shifted[:, 1], 1)
    with pytest.raises(ValueError, match="conforming"):
        coupling_matrix(belt_nodes, shifted, cav, "outer_surface")


def test_input_validation() -> None:
    with pytest.raises(ValueError):
        Air(sound_speed=0.0)
    mesh = annulus(0.2, 0.3, 12, 1)
    with pytest.raises(ValueError, match="quad4"):
        Cavity(mesh, "outer_surface", AIR, WIDTH)
    with pytest.raises(ValueError):
        Cavity(mesh, "ring", AIR, 0.0)
    with pytest.raises(ValueError, match="count"):
        Cavity(mesh, "ring", AIR, WIDTH).modes(0)
    with pytest.raises(ValueError, match="coords"):
        quad4_acoustic(np.zeros((2, 3, 2)), AIR, WIDTH)


def test_rectangle_duct_modes() -> None:
    """Rigid rectangular box: f = (c / 2) sqrt((i/a)^2 + (j/b)^2), a rectangle mesh too."""
    a, b = 0.6, 0.25
    cav = Cavity(rectangle(a, b, 48, 20), "domain", AIR, WIDTH)
    frequencies, _ = cav.modes(4)
    expected = sorted(
        0.5 * AIR.sound_speed * math.hypot(i / a, j / b) for i in range(4) for j in range(3)
    )[:4]
    assert frequencies == pytest.approx(expected, rel=0.005, abs=1e-3)
