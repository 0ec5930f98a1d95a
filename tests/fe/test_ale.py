"""Specifications of the ALE rolling terms: kernels, spinning-ring growth, whirl splitting."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels.fe import mesh as fe_mesh
from tiremodels.fe.ale import (
    AleTerms,
    quad4_ale_matrices,
    quad4_convective_gradient,
    steady_rolling,
)
from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.elements import GAUSS_POINTS, SHAPE_AT_GAUSS, quad4_mass
from tiremodels.fe.materials import SaintVenantKirchhoff
from tiremodels.fe.solvers import eigenmodes, gyroscopic_modes

Vector = NDArray[np.float64]

# thin ring: mean radius 0.3 m, wall 0.01 m (t/R = 1/30), unit slab thickness
RADIUS = 0.3
WALL = 0.01
YOUNG = 1.0e7
DENSITY = 1000.0


def distorted_quads(seed: int = 3, count: int = 5) -> Vector:
    """Convex counter-clockwise quads away from the origin, shape (count, 4, 2) [m]."""
    rng = np.random.default_rng(seed)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * 0.05
    shift = rng.uniform(-0.3, 0.3, size=(count, 1, 2))
    noise = rng.uniform(-0.01, 0.01, size=(count, 4, 2))
    return np.asarray(square[None] + shift + noise)


def shape_and_gradient(xi: float, eta: float, X: Vector) -> tuple[Vector, Vector]:
    """Bilinear N (4,) and dN/dX (4, 2) at one reference point, written out by hand."""
    N = 0.25 * np.array(
        [(1 - xi) * (1 - eta), (1 + xi) * (1 - eta), (1 + xi) * (1 + eta), (1 - xi) * (1 + eta)]
    )
    dxi = 0.25 * np.array([-(1 - eta), (1 - eta), (1 + eta), -(1 + eta)])
    deta = 0.25 * np.array([-(1 - xi), -(1 + xi), (1 + xi), (1 - xi)])
    jac = np.array([[dxi @ X[:, 0], deta @ X[:, 0]], [dxi @ X[:, 1], deta @ X[:, 1]]])
    grad = np.stack([dxi, deta], axis=1) @ np.linalg.inv(jac)
    return N, grad


def brute_force(
    X: Vector, rho: float, h: float, omega: float, centre: tuple[float, float]
) -> tuple[Vector, Vector, Vector]:
    """G, K_Omega, f_cf of one element by an explicit loop over the 2x2 Gauss points."""
    G = np.zeros((8, 8))
    K = np.zeros((8, 8))
    f = np.zeros(8)
    c = np.asarray(centre)
    for xi, eta in GAUSS_POINTS:
        N, grad = shape_and_gradient(xi, eta, X)
        dxi = 0.25 * np.array([-(1 - eta), (1 - eta), (1 + eta), -(1 + eta)])
        deta = 0.25 * np.array([-(1 - xi), -(1 + xi), (1 + xi), (1 - xi)])
        det = (dxi @ X[:, 0]) * (deta @ X[:, 1]) - (deta @ X[:, 0]) * (dxi @ X[:, 1])
        dm = rho * h * det  # Gauss weight 1
        x, z = N @ X - c
        w = omega * np.array([z, -x])  # clockwise for omega > 0
        conv = grad @ w  # (w.grad) N_a
        Nmat = np.zeros((2, 8))
        Cmat = np.zeros((2, 8))
        Nmat[0, 0::2] = N
        Nmat[1, 1::2] = N
        Cmat[0, 0::2] = conv
        Cmat[1, 1::2] = conv
        G += dm * (Nmat.T @ Cmat - Cmat.T @ Nmat)
        K += dm * Cmat.T @ Cmat
        f += dm * omega**2 * Nmat.T @ np.array([x, z])
    return G, K, f


def thin_ring(n_theta: int = 96, n_radial: int = 2) -> tuple[fe_mesh.Mesh, Assembler, AleTerms]:
    mesh = fe_mesh.annulus(RADIUS - WALL / 2, RADIUS + WALL / 2, n_theta, n_radial)
    material = SaintVenantKirchhoff(YOUNG, 0.0, DENSITY)
    group = ElementGroup("ring", "ring", "solid", material=material, formulation="full")
    return mesh, Assembler(mesh, [group]), AleTerms(mesh, {"ring": (DENSITY, 1.0)})


# ------------------------------------------------------------------------------------------
# 1. kernels
# ------------------------------------------------------------------------------------------


def test_convective_gradient_is_exact_for_linear_fields() -> None:
    coords = distorted_quads()
    centre = (0.02, -0.01)
    a = np.array([0.3, -0.2])
    B = np.array([[0.7, -1.1], [0.4, 2.0]])
    nodal = a + np.einsum("ij,eaj->eai", B, coords)  # (ne, 4, 2)
    dphi = quad4_convective_gradient(coords, centre)
    got = np.einsum("ega,eai->egi", dphi, nodal)
    # Gauss point positions and d/dphi X = (z - cz, -(x - cx)) (clockwise angle)
    points = np.einsum("ga,eai->egi", SHAPE_AT_GAUSS, coords) - np.asarray(centre)
    tangent = np.stack([points[..., 1], -points[..., 0]], axis=-1)
    expected = np.einsum("ij,egj->egi", B, tangent)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_element_matrices_match_a_brute_force_loop() -> None:
    coords = distorted_quads(seed=7, count=3)
    rho = np.array([900.0, 1100.0, 1500.0])
    h, omega, centre = 0.2, 7.5, (0.01, 0.03)
    arrays = quad4_ale_matrices(coords, rho, h, omega, centre)
    for e in range(coords.shape[0]):
        G, K, f = brute_force(coords[e], float(rho[e]), h, omega, centre)
        np.testing.assert_allclose(arrays.gyroscopic[e], G, rtol=1e-12, atol=1e-14 * abs(G).max())
        np.testing.assert_allclose(arrays.convective[e], K, rtol=1e-12, atol=1e-14 * abs(K).max())
        np.testing.assert_allclose(arrays.centrifugal[e], f, rtol=1e-12, atol=1e-14 * abs(f).max())


def test_element_matrices_symmetry_definiteness_and_spin_scaling() -> None:
    coords = distorted_quads(seed=11, count=6)
    arrays = quad4_ale_matrices(coords, 1200.0, 0.1, 3.0)
    reverse = quad4_ale_matrices(coords, 1200.0, 0.1, -6.0)
    G, K = arrays.gyroscopic, arrays.convective
    np.testing.assert_array_equal(G, -G.transpose(0, 2, 1))
    np.testing.assert_array_equal(K, K.transpose(0, 2, 1))
    assert np.linalg.eigvalsh(K).min() >= -1e-12 * np.abs(K).max()
    # G odd and linear in the spin, K_Omega and f_cf even and quadratic
    np.testing.assert_allclose(reverse.gyroscopic, -2.0 * G, rtol=1e-12)
    np.testing.assert_allclose(reverse.convective, 4.0 * K, rtol=1e-12)
    np.testing.assert_allclose(reverse.centrifugal, 4.0 * arrays.centrifugal, rtol=1e-12)
    # a rigid translation does not convect: K_Omega t = 0 exactly
    translation = np.tile([0.4, -0.9], 4)
    np.testing.assert_allclose(K @ translation, 0.0, atol=1e-12 * np.abs(K).max())
    # total centrifugal force = Omega^2 int rho (X - c) dV (first moment of the mass)
    mass = quad4_mass(coords, 1200.0, 0.1)
    moment = np.einsum("eab,eb->ea", mass, coords.reshape(-1, 8))
    np.testing.assert_allclose(arrays.centrifugal, 9.0 * moment, rtol=1e-12)


def test_assembled_terms_on_the_ring() -> None:
    mesh, _, ale = thin_ring(48, 1)
    omega = 4.0
    G, K, f_cf = ale.matrices(omega)
    assert isinstance(G, sp.csr_matrix) and isinstance(K, sp.csr_matrix)
    assert abs(G + G.T).max() == 0.0
    assert abs(K - K.T).max() == 0.0
    assert np.linalg.eigvalsh(K.toarray()).min() >= -1e-10 * abs(K).max()
    # K_Omega applied to the position field is the centrifugal load (integration by parts,
    # the closed annulus has no inflow boundary)
    X = mesh.nodes.reshape(-1)
    np.testing.assert_allclose(K @ X, f_cf, rtol=0, atol=1e-10 * np.abs(f_cf).max())
    # f_cf is outward and sums to zero on the full ring; radial size rho Omega^2 r dV
    radial = np.sum(f_cf.reshape(-1, 2) * mesh.nodes, axis=1)
    assert radial.min() > 0.0
    np.testing.assert_allclose(f_cf.reshape(-1, 2).sum(axis=0), 0.0, atol=1e-12)
    # element subsets and weights
    ne = mesh.blocks["ring"].shape[0]
    half = np.arange(0, ne, 2)
    G_half, _, f_half = ale.matrices(omega, {"ring": half}, {"ring": np.full(half.size, 2.0)})
    _, K_rest, f_rest = ale.matrices(omega, {"ring": np.arange(1, ne, 2)})
    G_each, K_each, f_each = ale.matrices(omega, {"ring": half})
    np.testing.assert_allclose((G_half - 2.0 * G_each).toarray(), 0.0, atol=1e-15)
    np.testing.assert_allclose((K_each + K_rest - K).toarray(), 0.0, atol=1e-12 * abs(K).max())
    np.testing.assert_allclose(f_half, 2.0 * f_each, rtol=1e-14)
    np.testing.assert_allclose(f_each + f_rest, f_cf, rtol=1e-12, atol=1e-12)
    G_none, _, f_none = ale.matrices(omega, {"ring": []})
    assert G_none.nnz == 0 and not f_none.any()


def test_invalid_input_is_rejected() -> None:
    mesh, _, _ = thin_ring(12, 1)
    with pytest.raises(ValueError, match="quad4"):
        AleTerms(mesh, {"outer_surface": (1000.0, 1.0)})
    with pytest.raises(ValueError, match="not in mesh"):
        AleTerms(mesh, {"tread": (1000.0, 1.0)})
    with pytest.raises(ValueError, match="density"):
        AleTerms(mesh, {"ring": (-1.0, 1.0)})
    with pytest.raises(ValueError, match="centre"):
        quad4_convective_gradient(distorted_quads(), centre=(0.0, math.nan))
    with pytest.raises(ValueError, match="coords"):
        quad4_convective_gradient(np.zeros((2, 3, 2)))


# ------------------------------------------------------------------------------------------
# 2. centrifugal growth of a free spinning thin ring
# ------------------------------------------------------------------------------------------


def radial_growth(omega: float, steps: int = 1) -> float:
    mesh, assembler, ale = thin_ring()
    n_theta = 96
    ids = np.arange(mesh.n_nodes).reshape(-1, n_theta)
    # tangential dofs at 0, 90, 180, 270 deg: no rigid translation or rotation, no preload
    fixed = np.concatenate(
        [
            2 * ids[:, n_theta // 4],
            2 * ids[:, 3 * n_theta // 4],
            2 * ids[:, 0] + 1,
            2 * ids[:, n_theta // 2] + 1,
        ]
    )
    u = steady_rolling(assembler, ale, omega, np.zeros(mesh.n_dofs), fixed, steps=steps)
    nodal = u.reshape(-1, 2)
    radius = np.linalg.norm(mesh.nodes, axis=1)
    u_r = np.sum(nodal * mesh.nodes, axis=1) / radius
    u_t = (nodal[:, 1] * mesh.nodes[:, 0] - nodal[:, 0] * mesh.nodes[:, 1]) / radius
    assert np.abs(u_t).max() < 1e-9 * np.abs(u_r).max()  # pure expansion
    assert np.ptp(u_r[ids[1]]) < 1e-9 * np.abs(u_r).max()  # axisymmetric
    return float(u_r[ids[1]].mean())  # mid-surface nodes


def test_spinning_thin_ring_grows_like_the_one_dimensional_ring() -> None:
    omega = 20.0  # hoop strain rho Omega^2 R^2 / E = 3.6e-3
    linear = DENSITY * omega**2 * RADIUS**3 / YOUNG
    assert radial_growth(omega) == pytest.approx(linear, rel=0.02)


def test_spinning_ring_large_growth_follows_the_nonlinear_ring_with_softening() -> None:
    # SVK thin ring, stretch lam: P = E lam (lam^2 - 1)/2 against the centrifugal load on the
    # *current* radius rho Omega^2 R^2 lam  =>  lam = sqrt(1 + 2 s), s = rho Omega^2 R^2 / E.
    # Without -K_Omega u the load would stay on the reference radius (about 2.3 % less growth).
    omega = 50.0
    s = DENSITY * omega**2 * RADIUS**2 / YOUNG
    exact = RADIUS * (math.sqrt(1.0 + 2.0 * s) - 1.0)
    assert radial_growth(omega, steps=2) == pytest.approx(exact, rel=3e-3)


# ------------------------------------------------------------------------------------------
# 3. forward/backward whirl of the spinning ring
# ------------------------------------------------------------------------------------------


def whirl_pairs(
    fractions: tuple[float, ...],
) -> tuple[dict[int, float], dict[tuple[int, float], Vector], dict[tuple[int, float], float]]:
    """Non-rotating omega_n, split frequencies (rad/s) and travel sense of the upper one."""
    n_theta = 144
    mesh, assembler, ale = thin_ring(n_theta, 1)
    K0 = assembler.assemble(np.zeros(mesh.n_dofs)).tangent
    assert K0 is not None
    M = assembler.mass_matrix()
    f0, _ = eigenmodes(K0, M, 7, shift=-1.0)
    # three rigid modes, then the n = 2 and n = 3 flexural pairs
    assert f0[:3].max() < 1e-3 * f0[3]
    omega_n = {2: 2 * math.pi * f0[3:5].mean(), 3: 2 * math.pi * f0[5:7].mean()}
    assert f0[4] - f0[3] < 1e-8 * f0[3] and f0[6] - f0[5] < 1e-8 * f0[5]
    theta = 2 * math.pi * np.arange(n_theta) / n_theta  # inner nodes, counter-clockwise
    pairs: dict[tuple[int, float], Vector] = {}
    winding: dict[tuple[int, float], float] = {}
    for n, w0 in omega_n.items():
        for fraction in fractions:
            spin = fraction * w0
            G, K_omega, _ = ale.matrices(spin)
            f, modes = gyroscopic_modes(K0 - K_omega, G, M, 2, shift=w0)
            pairs[n, fraction] = 2 * math.pi * f
            # radial amplitude of the upper mode on the inner nodes: x ~ exp(i k theta)
            x = modes[: 2 * n_theta, 1].reshape(-1, 2)
            radial = x[:, 0] * np.cos(theta) + x[:, 1] * np.sin(theta)
            phase = np.unwrap(np.angle(radial))
            winding[n, fraction] = float((phase[-1] - phase[0]) / (theta[-1] - theta[0]))
    return omega_n, pairs, winding


def test_whirl_split_matches_bryan_and_is_symmetric_to_first_order() -> None:
    fractions = (0.01, 0.02)
    omega_n, pairs, winding = whirl_pairs(fractions)
    for n in (2, 3):
        # space-fixed (ALE) split of the thin ring: 2 n Omega (n^2 - 1)/(n^2 + 1)
        bryan = 2 * n * (n**2 - 1) / (n**2 + 1)
        splits = []
        shifts = []
        for fraction in fractions:
            spin = fraction * omega_n[n]
            low, high = pairs[n, fraction]
            splits.append((high - low) / spin)
            shifts.append((0.5 * (low + high) - omega_n[n]) / omega_n[n])
            assert splits[-1] / bryan == pytest.approx(1.0, abs=0.05)
            # the upper (forward) wave travels with the spin: clockwise, phase ~ exp(+i n theta)
            assert winding[n, fraction] == pytest.approx(n, abs=0.05)
        # split linear in Omega; mean frequency off f_0 only to second order
        assert splits[1] == pytest.approx(splits[0], rel=1e-3)
        assert abs(shifts[0]) < 1e-3
        assert shifts[1] / shifts[0] == pytest.approx(4.0, rel=0.05)
