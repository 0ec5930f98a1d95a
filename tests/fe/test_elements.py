"""Element kernels: consistent tangents, energy gradients, rigid-body motion, patch test, loads."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.elements import (
    Formulation,
    line2_inflated_membrane,
    line2_pressure,
    line2_spring,
    line2_truss,
    quad4_internal,
    quad4_mass,
)
from tiremodels.fe.errors import InadmissibleStateError
from tiremodels.fe.materials import Material, NeoHookean, SaintVenantKirchhoff
from tiremodels.fe.mesh import Mesh, annulus, rectangle

RUBBER = NeoHookean(shear_modulus=1.0e6, bulk_modulus=2.0e8, density=1100.0)
STEEL = SaintVenantKirchhoff(young_modulus=2.0e11, poisson_ratio=0.3, density=7800.0)

# two distorted quads of about 1 cm, counter-clockwise
QUADS = 0.01 * np.array(
    [
        [[0.0, 0.0], [1.0, 0.1], [1.2, 1.1], [-0.1, 0.9]],
        [[1.0, 0.1], [2.1, -0.2], [2.0, 1.0], [1.2, 1.1]],
    ]
)
SEGMENTS = np.array([[[0.0, 0.0], [0.1, 0.02]], [[0.1, 0.02], [0.2, -0.01]]])


def _jacobian_fd(
    function: Callable[[np.ndarray], np.ndarray], u: np.ndarray, h: float
) -> np.ndarray:
    """Central-difference derivative of an element-wise function wrt the element dofs."""
    ne = u.shape[0]
    flat = u.reshape(ne, -1)
    columns = []
    for j in range(flat.shape[1]):
        step = np.zeros_like(flat)
        step[:, j] = h
        plus = function((flat + step).reshape(u.shape))
        minus = function((flat - step).reshape(u.shape))
        columns.append((plus - minus) / (2.0 * h))
    return np.stack(columns, axis=-1)


def _relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    return float(np.abs(value - reference).max() / np.abs(reference).max())


def _rotation(angle: float) -> np.ndarray:
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


@pytest.mark.parametrize("formulation", ["full", "fbar"])
@pytest.mark.parametrize("material", [RUBBER, STEEL], ids=["neo_hookean", "svk"])
@pytest.mark.parametrize("amplitude", [1.0e-4, 2.0e-3])
def test_quad4_tangent_and_residual_match_finite_differences(
    formulation: Formulation, material: Material, amplitude: float
) -> None:
    u = amplitude * np.random.default_rng(1).standard_normal(QUADS.shape)
    arrays = quad4_internal(QUADS, u, material, 0.2, formulation)
    h = 1.0e-8 * 0.01
    K_fd = _jacobian_fd(
        lambda v: quad4_internal(QUADS, v, material, 0.2, formulation).residual,
        u,
        h,
    )
    r_fd = _jacobian_fd(
        lambda v: quad4_internal(QUADS, v, material, 0.2, formulation).energy,
        u,
        h,
    )
    assert arrays.tangent is not None
    assert _relative_error(arrays.tangent, K_fd) < 1e-5
    assert _relative_error(arrays.residual, r_fd) < 1e-5
    # the variational F-bar has a symmetric tangent (it is the Hessian of the element energy)
    np.testing.assert_allclose(
        arrays.tangent, arrays.tangent.transpose(0, 2, 1), atol=1e-10 * np.abs(arrays.tangent).max()
    )


def test_truss_tangent_and_residual_match_finite_differences() -> None:
    u = 0.01 * np.random.default_rng(2).standard_normal(SEGMENTS.shape)
    EA = np.array([2.0e5, 5.0e5])
    arrays = line2_truss(SEGMENTS, u, EA, prestrain=0.01)
    K_fd = _jacobian_fd(lambda v: line2_truss(SEGMENTS, v, EA, 0.01).residual, u, 1e-7)
    r_fd = _jacobian_fd(lambda v: line2_truss(SEGMENTS, v, EA, 0.01).energy, u, 1e-7)
    assert arrays.tangent is not None
    assert _relative_error(arrays.tangent, K_fd) < 1e-5
    assert _relative_error(arrays.residual, r_fd) < 1e-5


def test_truss_prestrain_gives_its_axial_force_at_zero_displacement() -> None:
    arrays = line2_truss(SEGMENTS[:1], np.zeros((1, 2, 2)), 1.0e5, prestrain=0.02)
    direction = (SEGMENTS[0, 1] - SEGMENTS[0, 0]) / np.linalg.norm(SEGMENTS[0, 1] - SEGMENTS[0, 0])
    np.testing.assert_allclose(arrays.residual[0, 2:], 1.0e5 * 0.02 * direction, rtol=1e-12)


def test_pressure_load_stiffness_matches_finite_differences() -> None:
    u = 0.01 * np.random.default_rng(3).standard_normal(SEGMENTS.shape)
    _, K = line2_pressure(SEGMENTS, u, np.array([2.0e5, 2.5e5]), 0.2)
    K_fd = _jacobian_fd(
        lambda v: line2_pressure(SEGMENTS, v, np.array([2.0e5, 2.5e5]), 0.2)[0], u, 1e-7
    )
    assert _relative_error(K, K_fd) < 1e-5
    assert np.abs(K - K.transpose(0, 2, 1)).max() > 0.0  # a follower load is not conservative


@pytest.mark.parametrize("formulation", ["full", "fbar"])
def test_rigid_body_motion_gives_zero_residual_and_energy(formulation: Formulation) -> None:
    R = _rotation(1.2)
    motion = np.einsum("ij,eaj->eai", R - np.eye(2), QUADS) + np.array([0.3, -0.1])
    arrays = quad4_internal(QUADS, motion, RUBBER, 0.2, formulation)
    reference = quad4_internal(
        QUADS, 1e-3 * np.ones_like(QUADS) * [1.0, 0.0] + 1e-4 * QUADS, RUBBER
    )
    assert np.abs(arrays.residual).max() < 1e-9 * np.abs(reference.residual).max()
    assert np.abs(arrays.energy).max() < 1e-9
    truss_motion = np.einsum("ij,eaj->eai", R - np.eye(2), SEGMENTS) + np.array([0.3, -0.1])
    truss = line2_truss(SEGMENTS, truss_motion, 1.0e5)
    assert np.abs(truss.residual).max() < 1e-9


def test_consistent_mass_sums_to_element_mass_per_direction() -> None:
    M = quad4_mass(QUADS, 1100.0, 0.2)
    area = 0.5 * np.abs(
        np.sum(
            QUADS[:, :, 0] * np.roll(QUADS[:, :, 1], -1, 1)
            - np.roll(QUADS[:, :, 0], -1, 1) * QUADS[:, :, 1],
            axis=1,
        )
    )
    np.testing.assert_allclose(M[:, 0::2, 0::2].sum(axis=(1, 2)), 1100.0 * 0.2 * area, rtol=1e-12)
    assert np.abs(M[:, 0::2, 1::2]).max() == 0.0
    assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_pressure_on_a_closed_polygon_has_zero_resultant() -> None:
    angles = np.linspace(0.0, 2.0 * np.pi, 13)[:-1]
    points = np.stack([0.3 * np.cos(angles), 0.2 * np.sin(angles)], axis=1)
    coords = np.stack([points, np.roll(points, -1, axis=0)], axis=1)
    u = 0.01 * np.random.default_rng(4).standard_normal(points.shape)
    ue = np.stack([u, np.roll(u, -1, axis=0)], axis=1)
    residual, _ = line2_pressure(coords, ue, 2.0e5, 0.2)
    total = residual.reshape(-1, 2, 2).sum(axis=(0, 1))
    assert np.abs(total).max() < 1e-9 * np.abs(residual).max()


def test_pressure_on_a_semicircle_gives_pressure_times_chord_times_thickness() -> None:
    radius, p, thickness = 0.3, 2.0e5, 0.2
    angles = np.linspace(0.0, np.pi, 41)
    points = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    coords = np.stack([points[:-1], points[1:]], axis=1)
    residual, _ = line2_pressure(coords, np.zeros_like(coords), p, thickness)
    force = -residual.reshape(-1, 2, 2).sum(axis=(0, 1))
    # arc traversed counter-clockwise: its left normal points to the centre, so the load is -z
    np.testing.assert_allclose(force, [0.0, -p * 2.0 * radius * thickness], atol=1e-9 * p)


def _distorted_rectangle() -> tuple[Mesh, np.ndarray, np.ndarray]:
    mesh = rectangle(0.2, 0.1, 4, 4)
    nodes = mesh.nodes.copy()
    boundary = np.unique(
        np.concatenate([mesh.node_sets[s] for s in ("left", "right", "bottom", "top")])
    )
    interior = np.setdiff1d(np.arange(mesh.n_nodes), boundary)
    nodes[interior] += 0.008 * np.random.default_rng(5).uniform(-1.0, 1.0, (interior.size, 2))
    distorted = Mesh(nodes, mesh.blocks, mesh.block_kinds, mesh.node_sets)
    return distorted, boundary, interior


@pytest.mark.parametrize("formulation", ["full", "fbar"])
def test_patch_test_linear_solve_reproduces_homogeneous_strain(formulation: Formulation) -> None:
    mesh, boundary, _ = _distorted_rectangle()
    assembler = Assembler(
        mesh,
        [ElementGroup("body", "domain", "solid", material=STEEL, formulation=formulation)],
    )
    H = np.array([[1.0e-3, 4.0e-4], [-2.0e-4, 6.0e-4]])
    exact = (mesh.nodes @ H.T).reshape(-1)
    fixed = assembler.mesh.dofs(boundary)
    free = np.setdiff1d(np.arange(assembler.n_dofs), fixed)
    K = assembler.assemble(np.zeros(assembler.n_dofs)).tangent
    assert K is not None
    u = np.zeros(assembler.n_dofs)
    u[fixed] = exact[fixed]
    K = K.tocsr()
    u[free] = spla.spsolve(K[free][:, free].tocsc(), -K[free][:, fixed] @ u[fixed])
    np.testing.assert_allclose(u, exact, rtol=0.0, atol=1e-12 * np.abs(exact).max())


@pytest.mark.parametrize("formulation", ["full", "fbar"])
def test_nonlinear_patch_test_homogeneous_large_deformation_is_in_equilibrium(
    formulation: Formulation,
) -> None:
    mesh, _, interior = _distorted_rectangle()
    assembler = Assembler(
        mesh,
        [ElementGroup("body", "domain", "solid", material=RUBBER, formulation=formulation)],
    )
    H = np.array([[0.3, 0.2], [-0.1, -0.15]])
    u = (mesh.nodes @ H.T).reshape(-1)
    residual = assembler.assemble(u, tangent=False).residual
    free = assembler.mesh.dofs(interior)
    assert np.abs(residual[free]).max() < 1e-9 * np.abs(residual).max()


def _pressurised_cylinder_inner_displacement(formulation: Formulation) -> tuple[float, float]:
    """Radial displacement of the inner surface of a near-incompressible thick cylinder."""
    inner_radius, outer_radius, p, mu, K, n_theta = 0.1, 0.2, 1.0e3, 1.0e6, 1.0e9, 32
    mesh = annulus(inner_radius, outer_radius, n_theta, 4)
    material = NeoHookean(shear_modulus=mu, bulk_modulus=K, density=1100.0)
    assembler = Assembler(
        mesh,
        [
            ElementGroup("ring", "ring", "solid", material=material, formulation=formulation),
            ElementGroup("inflation", "inner_surface", "pressure", pressure=p),
        ],
    )
    # remove the rigid-body modes with symmetric supports (their reactions vanish)
    fixed = np.array([1, 2 * (n_theta // 2) + 1, 2 * (n_theta // 4)])
    free = np.setdiff1d(np.arange(mesh.n_dofs), fixed)
    u = np.zeros(mesh.n_dofs)
    for _ in range(3):
        state = assembler.assemble(u)
        assert state.tangent is not None
        u[free] -= spla.spsolve(state.tangent[free][:, free].tocsc(), state.residual[free])
    inner = mesh.node_sets["inner"]
    radial = np.einsum("ni,ni->n", u.reshape(-1, 2)[inner], mesh.nodes[inner]) / inner_radius
    # Lame solution, plane strain: u_r(a) = (1+nu) p a^2 / (E (b^2-a^2)) ((1-2nu) a + b^2/a)
    lam = K - 2.0 * mu / 3.0
    nu = lam / (2.0 * (lam + mu))
    E = 2.0 * mu * (1.0 + nu)
    a, b = inner_radius, outer_radius
    exact = (1.0 + nu) * p * a**2 / (E * (b**2 - a**2)) * ((1.0 - 2.0 * nu) * a + b**2 / a)
    return float(radial.mean()), exact


def test_fbar_removes_volumetric_locking_of_a_pressurised_thick_cylinder() -> None:
    fbar, exact = _pressurised_cylinder_inner_displacement("fbar")
    full, _ = _pressurised_cylinder_inner_displacement("full")
    assert fbar == pytest.approx(exact, rel=0.01)
    assert full < 0.5 * exact  # full integration locks for K / mu = 1000


# ------------------------------------------------------------------ springs and sidewall membranes

MEMBRANE_SEGMENTS = np.array([[[0.0, 0.22], [0.0, 0.30]], [[0.01, 0.22], [0.012, 0.305]]])


def test_spring_tangent_and_energy_gradient_match_finite_differences() -> None:
    rng = np.random.default_rng(4)
    u = 1e-3 * rng.standard_normal(SEGMENTS.shape)

    def residual(disp: np.ndarray) -> np.ndarray:
        return line2_spring(SEGMENTS, disp, [3e4, 5e4], [1e4, 2e3]).residual

    def energy(disp: np.ndarray) -> np.ndarray:
        return line2_spring(SEGMENTS, disp, [3e4, 5e4], [1e4, 2e3]).energy[:, None]

    out = line2_spring(SEGMENTS, u, [3e4, 5e4], [1e4, 2e3])
    assert _relative_error(out.tangent, _jacobian_fd(residual, u, 1e-7)) < 1e-8
    assert _relative_error(out.residual, _jacobian_fd(energy, u, 1e-7)[:, 0]) < 1e-7


def test_spring_has_its_rates_along_and_across_the_element() -> None:
    coords = np.array([[[0.0, 0.0], [0.0, 0.1]]])  # along z
    along = np.array([[[0.0, 0.0], [0.0, 1e-3]]])
    across = np.array([[[0.0, 0.0], [1e-3, 0.0]]])
    assert line2_spring(coords, along, 3e4, 1e4).residual[0, 3] == pytest.approx(30.0)
    assert line2_spring(coords, across, 3e4, 1e4).residual[0, 2] == pytest.approx(10.0)


def test_membrane_tangent_and_energy_gradient_match_finite_differences() -> None:
    rng = np.random.default_rng(5)
    u = 2e-3 * rng.standard_normal(MEMBRANE_SEGMENTS.shape)
    args = (2.0e5, [0.10, 0.11], [0.02, 0.015], [0.006, 0.0])

    def residual(disp: np.ndarray) -> np.ndarray:
        return line2_inflated_membrane(MEMBRANE_SEGMENTS, disp, *args).residual

    def energy(disp: np.ndarray) -> np.ndarray:
        return line2_inflated_membrane(MEMBRANE_SEGMENTS, disp, *args).energy[:, None]

    out = line2_inflated_membrane(MEMBRANE_SEGMENTS, u, *args)
    assert _relative_error(out.tangent, _jacobian_fd(residual, u, 1e-7)) < 1e-6
    assert _relative_error(out.residual, _jacobian_fd(energy, u, 1e-8)[:, 0]) < 1e-6
    assert np.allclose(out.tangent, out.tangent.transpose(0, 2, 1))


def test_membrane_over_a_half_circle_pulls_nothing_and_encloses_half_a_disc() -> None:
    # a semicircular meridian of length l over the chord 2 l / pi: tangents perpendicular to
    # the chord (no pull), area pi rho^2 / 2 with rho = l / pi
    length, p, depth = 0.1, 2.0e5, 0.01
    chord = 2.0 * length / math.pi
    coords = np.array([[[0.0, 0.0], [0.0, chord]]])
    out = line2_inflated_membrane(coords, np.zeros_like(coords), p, length, depth)
    rho = length / math.pi
    assert out.energy[0] == pytest.approx(-p * depth * math.pi * rho**2 / 2.0, rel=1e-10)
    assert np.max(np.abs(out.residual)) < 1e-9 * p * depth * length


def test_membrane_force_and_stiffness_are_proportional_to_the_pressure() -> None:
    coords = np.array([[[0.0, 0.22], [0.0, 0.30]]])
    low = line2_inflated_membrane(coords, np.zeros_like(coords), 2.0e5, 0.1, 0.01)
    high = line2_inflated_membrane(coords, np.zeros_like(coords), 2.5e5, 0.1, 0.01)
    assert np.allclose(high.residual, 1.25 * low.residual)
    assert np.allclose(high.tangent, 1.25 * low.tangent)
    assert low.residual[0, 3] > 0.0  # the chord pulls the belt node towards the bead


def test_a_membrane_pulled_straight_is_inadmissible() -> None:
    coords = np.array([[[0.0, 0.0], [0.0, 0.1]]])
    with pytest.raises(InadmissibleStateError, match="pulled straight"):
        line2_inflated_membrane(coords, np.zeros_like(coords), 2.0e5, 0.1, 0.01)
