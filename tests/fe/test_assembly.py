"""Meshes and global assembly: subsets and weights, consistent tangent, convergence rate."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.elements import (
    SHAPE_AT_GAUSS,
    quad4_body_load,
    quad4_gauss_points,
)
from tiremodels.fe.materials import NeoHookean, SaintVenantKirchhoff
from tiremodels.fe.mesh import Mesh, annulus, rectangle

RUBBER = NeoHookean(shear_modulus=1.0e6, bulk_modulus=1.0e8, density=1100.0)


def _rubber_with_rebar_and_pressure(nx: int = 4, nz: int = 3) -> Assembler:
    """A rubber block with a cord layer along its top and a follower pressure on its bottom."""
    base = rectangle(0.2, 0.05, nx, nz)
    top, bottom = base.node_sets["top"], base.node_sets["bottom"]
    mesh = Mesh(
        base.nodes,
        {
            **base.blocks,
            "belt": np.stack([top[:-1], top[1:]], 1),
            "base": np.stack([bottom[1:], bottom[:-1]], 1),
        },
        {**base.block_kinds, "belt": "line2", "base": "line2"},
        base.node_sets,
    )
    return Assembler(
        mesh,
        [
            ElementGroup("rubber", "domain", "solid", material=RUBBER, thickness=0.15),
            ElementGroup("belt", "belt", "truss", axial_stiffness=2.0e6, prestrain=0.001),
            ElementGroup("inflation", "base", "pressure", pressure=2.0e5, thickness=0.15),
        ],
    )


def _state(assembler: Assembler, scale: float = 2.0e-3, seed: int = 0) -> np.ndarray:
    return scale * np.random.default_rng(seed).standard_normal(assembler.n_dofs)


def test_rectangle_numbering_node_sets_and_dofs() -> None:
    mesh = rectangle(2.0, 1.0, 4, 2, origin=(1.0, -1.0))
    assert mesh.n_nodes == 15 and mesh.n_dofs == 30
    assert mesh.blocks["domain"].shape == (8, 4)
    np.testing.assert_allclose(mesh.nodes[mesh.node_sets["right"], 0], 3.0)
    np.testing.assert_allclose(mesh.nodes[mesh.node_sets["bottom"], 1], -1.0)
    np.testing.assert_array_equal(mesh.dofs([0, 3]), [0, 1, 6, 7])
    with pytest.raises(ValueError, match="width"):
        rectangle(-1.0, 1.0, 2, 2)
    with pytest.raises(ValueError, match="nx"):
        rectangle(1.0, 1.0, 0, 2)


def test_annulus_is_a_periodic_ring_with_oriented_surfaces() -> None:
    mesh = annulus(0.2, 0.3, 24, 3)
    assert mesh.n_nodes == 24 * 4 and mesh.blocks["ring"].shape == (72, 4)
    np.testing.assert_allclose(np.hypot(*mesh.nodes[mesh.node_sets["outer"]].T), 0.3)
    # the ring area approaches pi (R^2 - r^2); 2x2 Gauss integrates the bilinear map exactly
    _, weights = quad4_gauss_points(mesh.nodes[mesh.blocks["ring"]])
    polygon = 0.5 * 24 * np.sin(2 * np.pi / 24) * (0.3**2 - 0.2**2)
    assert weights.sum() == pytest.approx(polygon, rel=1e-12)
    # a positive pressure on the outer surface pushes inwards, on the inner surface outwards
    outer = mesh.nodes[mesh.blocks["outer_surface"]]
    inner = mesh.nodes[mesh.blocks["inner_surface"]]
    for coords, sign in ((outer, -1.0), (inner, 1.0)):
        t = coords[:, 1] - coords[:, 0]
        normal = np.stack([-t[:, 1], t[:, 0]], 1)
        middle = coords.mean(axis=1)
        assert np.all(sign * np.einsum("ei,ei->e", normal, middle) > 0.0)
    with pytest.raises(ValueError, match="outer_radius"):
        annulus(0.3, 0.2, 8, 1)


def test_mesh_rejects_clockwise_elements_and_bad_indices() -> None:
    nodes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="counter-clockwise"):
        Mesh(nodes, {"b": np.array([[0, 3, 2, 1]])}, {"b": "quad4"})
    with pytest.raises(ValueError, match="outside"):
        Mesh(nodes, {"b": np.array([[0, 1, 2, 4]])}, {"b": "quad4"})
    with pytest.raises(ValueError, match="kind"):
        Mesh(nodes, {"b": np.array([[0, 1]])}, {"b": "tri3"})


def test_full_assembly_is_the_sum_of_two_disjoint_subsets() -> None:
    assembler = _rubber_with_rebar_and_pressure()
    u = _state(assembler)
    full = assembler.assemble(u)
    first = {name: np.arange(0, assembler.n_elements(name), 2) for name in assembler.groups}
    second = {name: np.arange(1, assembler.n_elements(name), 2) for name in assembler.groups}
    a, b = assembler.assemble(u, elements=first), assembler.assemble(u, elements=second)
    assert full.tangent is not None and a.tangent is not None and b.tangent is not None
    np.testing.assert_allclose(a.residual + b.residual, full.residual, rtol=1e-12, atol=1e-9)
    assert abs(a.tangent + b.tangent - full.tangent).max() < 1e-12 * abs(full.tangent).max()
    assert a.energy + b.energy == pytest.approx(full.energy, rel=1e-12)


def test_weights_scale_the_assembly_linearly() -> None:
    assembler = _rubber_with_rebar_and_pressure()
    u = _state(assembler)
    full = assembler.assemble(u)
    weights = {name: np.full(assembler.n_elements(name), 2.5) for name in assembler.groups}
    scaled = assembler.assemble(u, weights=weights)
    assert full.tangent is not None and scaled.tangent is not None
    np.testing.assert_allclose(scaled.residual, 2.5 * full.residual, rtol=1e-12, atol=1e-9)
    assert abs(scaled.tangent - 2.5 * full.tangent).max() < 1e-12 * abs(full.tangent).max()
    assert scaled.energy == pytest.approx(2.5 * full.energy, rel=1e-12)


def test_weighted_subset_reproduces_the_weighted_sum_of_element_contributions() -> None:
    assembler = _rubber_with_rebar_and_pressure()
    u = _state(assembler)
    chosen = {"rubber": np.array([1, 5, 7]), "belt": np.array([2]), "inflation": np.array([], int)}
    weights = {"rubber": np.array([0.5, 3.0, 1.25]), "belt": np.array([4.0])}
    reduced = assembler.assemble(u, elements=chosen, weights=weights)
    expected = np.zeros(assembler.n_dofs)
    energy = 0.0
    for name in ("rubber", "belt"):
        arrays = assembler.element_arrays(name, u, chosen[name])
        dofs = assembler.mesh.element_dofs(assembler.groups[name].block)[chosen[name]]
        np.add.at(expected, dofs, weights[name][:, None] * arrays.residual)
        energy += float(weights[name] @ arrays.energy)
    np.testing.assert_allclose(reduced.residual, expected, rtol=1e-12, atol=1e-9)
    assert reduced.energy == pytest.approx(energy, rel=1e-12)
    # groups absent from `elements` use all their elements
    partial = assembler.assemble(u, elements={"belt": np.array([], int)})
    no_belt = Assembler(assembler.mesh, [assembler.groups["rubber"], assembler.groups["inflation"]])
    np.testing.assert_allclose(
        partial.residual, no_belt.assemble(u).residual, rtol=1e-12, atol=1e-9
    )
    with pytest.raises(ValueError, match="weights"):
        assembler.assemble(u, elements=chosen, weights={"rubber": np.ones(2)})


def test_assembled_tangent_is_the_jacobian_of_the_assembled_residual() -> None:
    assembler = _rubber_with_rebar_and_pressure(nx=3, nz=2)
    u = _state(assembler, seed=3)
    tangent = assembler.assemble(u).tangent
    assert tangent is not None
    h = 1.0e-9
    columns = []
    for j in range(assembler.n_dofs):
        step = np.zeros(assembler.n_dofs)
        step[j] = h
        plus = assembler.assemble(u + step, tangent=False).residual
        minus = assembler.assemble(u - step, tangent=False).residual
        columns.append((plus - minus) / (2.0 * h))
    jacobian = np.stack(columns, axis=1)
    dense = tangent.toarray()
    assert np.abs(dense - jacobian).max() < 1e-5 * np.abs(dense).max()


def test_mass_matrix_carries_the_total_mass_in_each_direction() -> None:
    assembler = _rubber_with_rebar_and_pressure()
    M = assembler.mass_matrix()
    ones_x = np.zeros(assembler.n_dofs)
    ones_x[0::2] = 1.0
    assert ones_x @ (M @ ones_x) == pytest.approx(1100.0 * 0.2 * 0.05 * 0.15, rel=1e-12)
    assert abs(M - M.T).max() == 0.0


def _manufactured_error(n: int) -> float:
    """L2 displacement error of small-strain SVK for u = a sin(pi x) sin(pi z) (1, 1)."""
    material = SaintVenantKirchhoff(young_modulus=1.0e6, poisson_ratio=0.3, density=1000.0)
    lam, mu, a = material.lame_lambda, material.shear_modulus, 1.0e-6
    mesh = rectangle(1.0, 1.0, n, n)
    assembler = Assembler(mesh, [ElementGroup("body", "domain", "solid", material=material)])
    coords = mesh.nodes[mesh.blocks["domain"]]
    points, weights = quad4_gauss_points(coords)
    x, z = points[..., 0], points[..., 1]
    s, c = np.sin(np.pi * x) * np.sin(np.pi * z), np.cos(np.pi * x) * np.cos(np.pi * z)
    # b = -div(sigma) for sigma = lam tr(eps) I + 2 mu eps and u_x = u_z = a s
    b = -a * np.pi**2 * ((lam + mu) * (c - s) - 2.0 * mu * s)
    load = np.zeros(mesh.n_dofs)
    np.add.at(load, mesh.element_dofs("domain"), quad4_body_load(coords, np.stack([b, b], -1)))
    boundary = np.unique(
        np.concatenate([mesh.node_sets[k] for k in ("left", "right", "bottom", "top")])
    )
    free = np.setdiff1d(np.arange(mesh.n_dofs), mesh.dofs(boundary))
    u = np.zeros(mesh.n_dofs)
    for _ in range(2):  # Newton on the nonlinear residual; the second step is a tiny correction
        state = assembler.assemble(u)
        assert state.tangent is not None
        K = state.tangent[free][:, free].tocsc()
        u[free] -= spla.spsolve(K, state.residual[free] - load[free])
    ue = u[mesh.element_dofs("domain")].reshape(-1, 4, 2)
    u_h = np.einsum("ga,eai->egi", SHAPE_AT_GAUSS, ue)
    error = np.einsum("egi,egi,eg->", u_h - a * s[..., None], u_h - a * s[..., None], weights)
    return float(np.sqrt(error) / a)


def test_manufactured_solution_converges_at_second_order_in_l2() -> None:
    sizes = np.array([2, 4, 8, 16])
    errors = np.array([_manufactured_error(n) for n in sizes])
    rates = np.log(errors[:-1] / errors[1:]) / np.log(2.0)
    assert np.all(np.diff(errors) < 0.0)
    assert rates[-1] > 1.8
    assert np.polyfit(np.log(1.0 / sizes[1:]), np.log(errors[1:]), 1)[0] > 1.8


def test_with_group_changes_a_parameter_without_touching_the_original() -> None:
    assembler = _rubber_with_rebar_and_pressure()
    u = _state(assembler)
    doubled = assembler.with_group("inflation", pressure=4.0e5)
    only_pressure = {"rubber": np.array([], int), "belt": np.array([], int)}
    base = assembler.assemble(u, elements=only_pressure).residual
    np.testing.assert_allclose(doubled.assemble(u, elements=only_pressure).residual, 2.0 * base)
    assert assembler.groups["inflation"].pressure == 2.0e5
    with pytest.raises(ValueError, match="cannot change"):
        assembler.with_group("inflation", block="domain")


def test_groups_are_validated_against_the_mesh() -> None:
    mesh = rectangle(1.0, 1.0, 2, 2)
    with pytest.raises(ValueError, match="needs material"):
        ElementGroup("rubber", "domain", "solid")
    with pytest.raises(ValueError, match="needs a line2 block"):
        Assembler(mesh, [ElementGroup("cord", "domain", "truss", axial_stiffness=1.0)])
    with pytest.raises(ValueError, match="not in mesh"):
        Assembler(mesh, [ElementGroup("rubber", "tread", "solid", material=RUBBER)])
