"""ECSW element sampling: greedy NNLS and L1 / LP weights, on a random problem and an FE ring."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from numpy.typing import NDArray

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.materials import NeoHookean
from tiremodels.fe.mesh import Mesh, annulus
from tiremodels.fe.solvers import Matrix, load_stepping
from tiremodels.mor import (
    SamplingError,
    SamplingResult,
    ecsw_lp,
    ecsw_nnls,
    tangent_training_matrix,
    training_matrix,
)
from tiremodels.mor.ecsw import ecsw_per_group

FloatArray = NDArray[np.float64]
Subset = tuple[dict[str, NDArray[np.int64]], dict[str, FloatArray]]

TOLERANCE = 1e-3


def _subset(result: SamplingResult, layout: dict[str, int]) -> Subset:
    split = result.per_group(layout)
    return (
        {group: indices for group, (indices, _) in split.items()},
        {group: weights for group, (_, weights) in split.items()},
    )


# --------------------------------------------------------------------------------------------
# a random non-negative problem with a sparse exact solution
# --------------------------------------------------------------------------------------------

N_ROWS, N_COLUMNS, SUPPORT = 40, 300, 8


@pytest.fixture(scope="module")
def sparse_problem() -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(0)
    G = rng.uniform(0.0, 1.0, (N_ROWS, N_COLUMNS))
    xi_true = np.zeros(N_COLUMNS)
    xi_true[rng.choice(N_COLUMNS, SUPPORT, replace=False)] = rng.uniform(0.5, 2.0, SUPPORT)
    return G, G @ xi_true


@pytest.mark.parametrize("tolerance", [1e-2, 1e-6])
def test_greedy_nnls_reaches_the_tolerance_with_a_small_set(
    sparse_problem: tuple[FloatArray, FloatArray], tolerance: float
) -> None:
    G, b = sparse_problem
    result = ecsw_nnls(G, b, tolerance)
    assert result.method == "nnls"
    assert result.relative_residual <= tolerance
    assert result.n_elements <= 3 * SUPPORT
    assert np.all(result.weights > 0) and np.all(np.diff(result.elements) > 0)
    achieved = np.linalg.norm(G[:, result.elements] @ result.weights - b) / np.linalg.norm(b)
    assert achieved == pytest.approx(result.relative_residual, abs=1e-12)


@pytest.mark.parametrize("tolerance", [0.0, 1e-2, 1e-6])
def test_lp_vertex_has_at_most_as_many_elements_as_rows(
    sparse_problem: tuple[FloatArray, FloatArray], tolerance: float
) -> None:
    G, b = sparse_problem
    result = ecsw_lp(G, b, tolerance)
    assert result.method == "lp"
    assert result.relative_residual <= tolerance * (1.0 + 1e-6) + 1e-9
    assert 1 <= result.n_elements <= N_ROWS
    assert np.all(result.weights > 0)
    residual = np.abs(G[:, result.elements] @ result.weights - b)
    assert np.all(residual <= tolerance * np.abs(b) + 1e-8 * np.abs(b).max())


def test_nnls_raises_naming_the_accuracy_when_max_elements_is_too_small(
    sparse_problem: tuple[FloatArray, FloatArray],
) -> None:
    G, b = sparse_problem
    with pytest.raises(SamplingError, match=r"max_elements = 3 .*relative residual") as caught:
        ecsw_nnls(G, b, 1e-6, max_elements=3)
    assert caught.value.best is not None and caught.value.best.n_elements == 3
    assert 1e-6 < caught.value.relative_residual < 1.0


def test_nnls_stalls_when_no_element_points_towards_the_target() -> None:
    with pytest.raises(SamplingError, match="stalled"):
        ecsw_nnls(np.eye(3), -np.ones(3), 1e-3)


def test_lp_reports_an_infeasible_target() -> None:
    with pytest.raises(SamplingError, match="linprog status"):
        ecsw_lp(np.eye(3), -np.ones(3), 0.0)


def test_zero_target_needs_no_element() -> None:
    assert ecsw_nnls(np.eye(3), np.zeros(3), 1e-3).n_elements == 0
    assert ecsw_lp(np.eye(3), np.zeros(3), 1e-3).n_elements == 0


def test_per_group_splits_global_columns_into_group_indices() -> None:
    result = SamplingResult(
        elements=np.array([6, 0, 3, 2]),
        weights=np.array([4.0, 1.0, 3.0, 2.0]),
        relative_residual=0.0,
        tolerance=1e-3,
        iterations=4,
        method="nnls",
        wall_time=0.0,
        n_columns=7,
    )
    split = result.per_group({"a": 3, "b": 0, "c": 4})
    np.testing.assert_array_equal(split["a"][0], [0, 2])
    np.testing.assert_array_equal(split["a"][1], [1.0, 2.0])
    assert split["b"][0].size == 0 and split["b"][1].size == 0
    np.testing.assert_array_equal(split["c"][0], [0, 3])
    np.testing.assert_array_equal(split["c"][1], [3.0, 4.0])
    with pytest.raises(ValueError, match="n_columns = 7"):
        result.per_group({"a": 3, "c": 3})


@pytest.mark.parametrize(
    ("G", "b", "tolerance", "message"),
    [
        (np.ones(4), np.ones(4), 1e-3, "G has shape"),
        (np.ones((4, 3)), np.ones(3), 1e-3, "b has shape"),
        (np.full((4, 3), np.nan), np.ones(4), 1e-3, "G must hold finite"),
        (np.ones((4, 3)), np.ones(4), -1e-3, "tolerance"),
        (np.ones((4, 3)), np.ones(4), float("nan"), "tolerance"),
    ],
)
def test_bad_sampling_inputs_raise_naming_the_argument(
    G: FloatArray, b: FloatArray, tolerance: float, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        ecsw_nnls(G, b, tolerance)
    with pytest.raises(ValueError, match=message):
        ecsw_lp(G, b, tolerance)


def test_nnls_needs_a_positive_tolerance_and_max_elements() -> None:
    with pytest.raises(ValueError, match="tolerance = 0 must be > 0"):
        ecsw_nnls(np.ones((4, 3)), np.ones(4), 0.0)
    with pytest.raises(ValueError, match="max_elements = 0"):
        ecsw_nnls(np.ones((4, 3)), np.ones(4), 1e-3, max_elements=0)


# --------------------------------------------------------------------------------------------
# an inflated NeoHookean ring under point loads
# --------------------------------------------------------------------------------------------

N_THETA = 64
PRESSURE = 2.0e4  # Pa
WIDTH = 0.2  # m, out of plane


def point_load(mesh: Mesh, node: int, radial: float, tangential: float) -> FloatArray:
    """Point load [N] on outer node ``node`` (at angle 2 pi node / N_THETA), polar components."""
    theta = 2.0 * np.pi * node / N_THETA
    force = np.zeros(mesh.n_dofs)
    force[mesh.dofs([mesh.node_sets["outer"][node]])] = [
        radial * np.cos(theta) - tangential * np.sin(theta),
        radial * np.sin(theta) + tangential * np.cos(theta),
    ]
    return force


@dataclass(frozen=True)
class Ring:
    assembler: Assembler
    basis: FloatArray
    states: list[FloatArray]
    loads: list[FloatArray]

    @property
    def n_rows(self) -> int:
        """Rows of the training matrix: basis size times number of states."""
        return int(self.basis.shape[1]) * len(self.states)

    def reduced_equilibrium(self, load: FloatArray, subset: Subset | None = None) -> FloatArray:
        """Reduced coordinates of the Galerkin ROM (or the hyper-reduced one) under load."""
        V = self.basis
        elements, weights = subset if subset is not None else (None, None)

        def system(q: FloatArray, factor: float) -> tuple[FloatArray, Matrix]:
            assembler = self.assembler.with_group("inflation", pressure=factor * PRESSURE)
            out = assembler.assemble(V @ q, elements, weights)
            assert out.tangent is not None
            return V.T @ (out.residual - factor * load), V.T @ (out.tangent @ V)

        return load_stepping(system, np.zeros(V.shape[1]), steps=2)


@pytest.fixture(scope="module")
def ring() -> Ring:
    """Ring 0.25-0.30 m (64 x 2 quads + 64 pressure segments) held at four inner nodes.

    Training states: static solutions under inflation and six point loads on the upper half;
    basis: the left singular vectors of the states (all six, so the states lie in its span).
    """
    mesh = annulus(0.25, 0.30, N_THETA, 2)
    rubber = NeoHookean(shear_modulus=1.0e6, bulk_modulus=5.0e7, density=1100.0)
    assembler = Assembler(
        mesh,
        [
            ElementGroup("rubber", "ring", "solid", material=rubber, thickness=WIDTH),
            ElementGroup(
                "inflation", "inner_surface", "pressure", pressure=PRESSURE, thickness=WIDTH
            ),
        ],
    )
    fixed = mesh.dofs(mesh.node_sets["inner"][:: N_THETA // 4])
    cases = [(0, -15.0, 5.0), (6, -8.0, -10.0), (13, -18.0, 3.0)]
    cases += [(19, -10.0, 9.0), (26, -16.0, -6.0), (32, -12.0, 8.0)]
    loads = [point_load(mesh, *case) for case in cases]

    def solve(load: FloatArray) -> FloatArray:
        def system(u: FloatArray, factor: float) -> tuple[FloatArray, Matrix]:
            out = assembler.with_group("inflation", pressure=factor * PRESSURE).assemble(u)
            assert out.tangent is not None
            return out.residual - factor * load, out.tangent

        return load_stepping(system, np.zeros(mesh.n_dofs), steps=2, fixed=fixed)

    states = [solve(load) for load in loads]
    basis = np.linalg.svd(np.array(states).T, full_matrices=False)[0]
    return Ring(assembler, basis, states, loads)


@pytest.fixture(scope="module")
def sampled(ring: Ring) -> tuple[dict[str, int], dict[str, SamplingResult]]:
    G, b, layout = training_matrix(ring.assembler, ring.basis, ring.states)
    return layout, {"nnls": ecsw_nnls(G, b, TOLERANCE), "lp": ecsw_lp(G, b, TOLERANCE)}


def test_training_matrix_has_one_column_per_element_and_sums_to_the_full_forces(
    ring: Ring,
) -> None:
    G, b, layout = training_matrix(ring.assembler, ring.basis, ring.states)
    k, n_states = ring.basis.shape[1], len(ring.states)
    assert layout == {"rubber": 2 * N_THETA, "inflation": N_THETA}
    assert G.shape == (k * n_states, 3 * N_THETA)
    full = np.concatenate(
        [ring.basis.T @ ring.assembler.assemble(u, tangent=False).residual for u in ring.states]
    )
    np.testing.assert_allclose(b, full, atol=1e-10 * np.abs(full).max())
    # at equilibrium the reduced internal-minus-pressure force is the reduced point load
    np.testing.assert_allclose(b, np.concatenate([ring.basis.T @ f for f in ring.loads]), atol=1e-6)
    rubber_only, _, rubber_layout = training_matrix(
        ring.assembler, ring.basis, ring.states, groups=["rubber"]
    )
    np.testing.assert_array_equal(rubber_only, G[:, : 2 * N_THETA])
    assert rubber_layout == {"rubber": 2 * N_THETA}


def test_normalised_training_weighs_every_state_equally(ring: Ring) -> None:
    _, b, _ = training_matrix(ring.assembler, ring.basis, ring.states, normalize=True)
    per_state = b.reshape(len(ring.states), -1)
    np.testing.assert_allclose(np.linalg.norm(per_state, axis=1), 1.0)
    with pytest.raises(ValueError, match=r"states \[0\] have reduced forces that cancel"):
        training_matrix(
            ring.assembler,
            ring.basis,
            [np.zeros(ring.assembler.n_dofs)],
            ["rubber"],
            normalize=True,
        )


@pytest.mark.parametrize("method", ["nnls", "lp"])
def test_sampled_reduced_forces_match_the_full_ones_on_the_training_states(
    ring: Ring, sampled: tuple[dict[str, int], dict[str, SamplingResult]], method: str
) -> None:
    layout, results = sampled
    result = results[method]
    elements, weights = _subset(result, layout)
    full = np.concatenate(
        [ring.basis.T @ ring.assembler.assemble(u, tangent=False).residual for u in ring.states]
    )
    reduced = np.concatenate(
        [
            ring.basis.T @ ring.assembler.assemble(u, elements, weights, tangent=False).residual
            for u in ring.states
        ]
    )
    error = np.linalg.norm(reduced - full) / np.linalg.norm(full)
    assert error == pytest.approx(result.relative_residual, rel=1e-6)
    assert error <= TOLERANCE * (1.0 + 1e-6)
    # at most one element per row of G, and well below the 3 N_THETA elements of the ring
    assert result.n_elements <= ring.n_rows < 3 * N_THETA // 4


@pytest.mark.parametrize("method", ["nnls", "lp"])
def test_sampled_model_is_close_to_the_galerkin_model_under_a_new_load(
    ring: Ring, sampled: tuple[dict[str, int], dict[str, SamplingResult]], method: str
) -> None:
    layout, results = sampled
    subset = _subset(results[method], layout)
    new_load = 0.6 * ring.loads[1] + 0.5 * ring.loads[2]
    q = ring.reduced_equilibrium(new_load)
    u = ring.basis @ q
    full = ring.basis.T @ ring.assembler.assemble(u, tangent=False).residual
    reduced = ring.basis.T @ ring.assembler.assemble(u, *subset, tangent=False).residual
    assert np.linalg.norm(reduced - full) < 0.03 * np.linalg.norm(full)
    # the hyper-reduced equilibrium: error relative to the load-induced displacement
    q_hyper = ring.reduced_equilibrium(new_load, subset)
    inflated = ring.reduced_equilibrium(np.zeros_like(new_load))
    assert np.linalg.norm(q_hyper - q) < 0.05 * np.linalg.norm(q - inflated)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"basis": np.ones((5, 2))}, "basis has shape"),
        ({"states": [np.zeros(7)]}, "states has shape"),
        ({"states": []}, "states has shape"),
        ({"groups": ["tread"]}, "groups"),
        ({"groups": ["rubber", "rubber"]}, "groups"),
    ],
)
def test_bad_training_inputs_raise_naming_the_argument(
    ring: Ring, change: dict[str, object], message: str
) -> None:
    arguments: dict[str, object] = {
        "basis": ring.basis,
        "states": ring.states[:1],
        "groups": None,
        **change,
    }
    with pytest.raises(ValueError, match=message):
        training_matrix(ring.assembler, **arguments)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# the nonlinear remainder about a reference state (training_matrix(..., linearised=True))
# --------------------------------------------------------------------------------------------


def test_the_remainder_is_second_order_in_the_step_from_the_reference(ring: Ring) -> None:
    reference = ring.states[0]
    step = ring.states[1] - reference
    sizes = []
    for scale in (1e-2, 5e-3):
        G, b, layout = training_matrix(
            ring.assembler,
            ring.basis,
            [reference + scale * step],
            reference=reference,
            linearised=True,
        )
        increment, _, _ = training_matrix(
            ring.assembler, ring.basis, [reference + scale * step], reference=reference
        )
        # the follower pressure is linear in u: its remainder is round-off
        pressure = G[:, layout["rubber"] :]
        assert np.abs(pressure).max() < 1e-9 * np.abs(increment).max()
        sizes.append(np.linalg.norm(b) / np.linalg.norm(increment.sum(axis=1)))
    # half the step, a quarter of the remainder against half the increment: the ratio halves
    assert sizes[1] == pytest.approx(0.5 * sizes[0], rel=0.05)
    assert sizes[0] < 0.05


def test_normalised_remainders_are_scaled_by_their_increments(ring: Ring) -> None:
    reference = ring.states[0]
    arguments = {"reference": reference, "normalize": True}
    _, b_increment, _ = training_matrix(ring.assembler, ring.basis, ring.states[1:], **arguments)
    _, b, _ = training_matrix(
        ring.assembler, ring.basis, ring.states[1:], linearised=True, **arguments
    )
    n_states = len(ring.states) - 1
    np.testing.assert_allclose(
        np.linalg.norm(b_increment.reshape(n_states, -1), axis=1), 1.0, rtol=1e-12
    )
    # the same divisor: the remainder is smaller than the increment in every state
    remainders = np.linalg.norm(b.reshape(n_states, -1), axis=1)
    assert np.all(remainders < 1.0) and np.all(remainders > 0.0)
    with pytest.raises(ValueError, match="linearised=True needs the reference"):
        training_matrix(ring.assembler, ring.basis, ring.states, linearised=True)


def test_per_group_sampling_relative_to_a_scale_skips_a_linear_group() -> None:
    rng = np.random.default_rng(5)
    nonlinear = rng.normal(size=(30, 3)) @ rng.uniform(0.5, 1.5, size=(3, 40))
    linear = 1e-14 * rng.normal(size=(30, 40))  # a linear group's remainder: round-off
    G = np.hstack([nonlinear, linear])
    b = G.sum(axis=1)
    scale = 10.0 * float(np.linalg.norm(b))
    result = ecsw_per_group(G, b, {"nonlinear": 40, "linear": 40}, 1e-6, scale=scale)
    split = result.per_group({"nonlinear": 40, "linear": 40})
    assert split["linear"][0].size == 0 and split["nonlinear"][0].size >= 1
    residual = np.linalg.norm(G[:, result.elements] @ result.weights - b)
    assert result.relative_residual == pytest.approx(residual / scale)
    assert result.relative_residual <= 1e-6
    with pytest.raises(ValueError, match="scale"):
        ecsw_per_group(G, b, {"nonlinear": 40, "linear": 40}, 1e-6, scale=0.0)


def test_tangent_rows_are_the_normalised_modal_stiffness_of_the_directions(ring: Ring) -> None:
    state, reference = ring.states[2], ring.states[0]
    directions = ring.basis[:, :3]
    K = ring.assembler.assemble(state).tangent
    K_ref = ring.assembler.assemble(reference).tangent
    assert K is not None and K_ref is not None
    stiffness = directions.T @ (K @ directions)  # column i: D^T K d_i
    sizes = np.linalg.norm(stiffness, axis=0)
    remainder = stiffness - directions.T @ (K_ref @ directions)
    for base, expected in ((None, stiffness), (reference, remainder)):
        G, b, layout = tangent_training_matrix(
            ring.assembler, [state], [directions], reference=base
        )
        assert G.shape == (9, 3 * N_THETA)
        assert layout == {"rubber": 2 * N_THETA, "inflation": N_THETA}
        np.testing.assert_allclose(
            b.reshape(3, 3), (expected / sizes).T, atol=1e-9 * np.abs(stiffness / sizes).max()
        )
    with pytest.raises(ValueError, match="one per state"):
        tangent_training_matrix(ring.assembler, ring.states[:2], [directions])
    with pytest.raises(ValueError, match="no stiffness"):
        tangent_training_matrix(ring.assembler, [state], [np.zeros_like(directions)])
    with pytest.raises(ValueError, match=r"directions\[0\] has shape"):
        tangent_training_matrix(ring.assembler, [state], [directions[:5]])
