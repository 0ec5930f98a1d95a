"""MEM training data: static contact configurations, their modes, and the mass-orthonormal basis."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from tiremodels.doe.runner import RunStore
from tiremodels.fetire import FETire
from tiremodels.mor.basis import mass_orthonormal_basis
from tiremodels.mor.snapshots import SnapshotPlan, Snapshots, compute_snapshots

PLAN = SnapshotPlan(
    road="texture:length=20,seed=3",
    speed=22.22,
    load=4000.0,
    start=2.0,
    distance=0.3,
    count=3,
    modes=6,
    cavity_modes=4,
)


def test_basis_is_mass_orthonormal_and_spans_its_training_set() -> None:
    rng = np.random.default_rng(1)
    mass = sp.diags(rng.uniform(1.0, 3.0, 40)).tocsr()
    span = rng.standard_normal((40, 5))
    vectors = np.concatenate([span, span @ rng.standard_normal((5, 7))], axis=1)  # rank 5
    basis = mass_orthonormal_basis(vectors, mass, tolerance=1e-10)
    assert basis.size == 5
    assert np.allclose(basis.vectors.T @ (mass @ basis.vectors), np.eye(5), atol=1e-12)
    assert np.max(basis.projection_error(vectors, mass)) < 1e-10
    assert basis.projection_error(rng.standard_normal(40), mass)[0] > 0.1
    truncated = mass_orthonormal_basis(vectors, mass, tolerance=1e-10, max_size=3)
    assert truncated.size == 3


def test_basis_spans_exact_vectors_whatever_the_tolerance() -> None:
    rng = np.random.default_rng(2)
    mass = sp.diags(rng.uniform(1.0, 3.0, 40)).tocsr()
    dominant = rng.standard_normal((40, 3))
    # nearly parallel to the dominant span: their own directions fall below the cut-off
    near = dominant @ rng.standard_normal((3, 2)) + 1e-4 * rng.standard_normal((40, 2))
    vectors = np.concatenate([dominant, near], axis=1)
    plain = mass_orthonormal_basis(vectors, mass, tolerance=1e-2)
    assert plain.size == 3 and plain.projection_error(near, mass).min() > 1e-6
    with_exact = mass_orthonormal_basis(vectors, mass, tolerance=1e-2, exact=near)
    # the near vectors are spanned exactly, the rest of the training set to the tolerance
    assert with_exact.size == 3
    assert np.allclose(with_exact.vectors.T @ (mass @ with_exact.vectors), np.eye(3), atol=1e-10)
    assert np.max(with_exact.projection_error(near, mass)) < 1e-8
    assert np.max(with_exact.projection_error(dominant, mass)) < 1e-2
    # a direction outside the span of everything else still counts
    outside = rng.standard_normal((40, 1))
    bigger = mass_orthonormal_basis(
        np.concatenate([vectors, outside], axis=1), mass, 1e-2, exact=near
    )
    assert bigger.size == 4 and bigger.projection_error(outside, mass)[0] < 1e-8


def test_basis_refuses_bad_input() -> None:
    mass = sp.identity(4, format="csr")
    with pytest.raises(ValueError, match="tolerance"):
        mass_orthonormal_basis(np.ones((4, 2)), mass, tolerance=0.0)
    with pytest.raises(ValueError, match="shape"):
        mass_orthonormal_basis(np.ones(4), mass)
    with pytest.raises(ValueError, match="zero mass norm"):
        mass_orthonormal_basis(np.zeros((4, 2)), mass)


def test_plan_validates_its_fields() -> None:
    with pytest.raises(ValueError, match="count"):
        SnapshotPlan("flat", 20.0, 4000.0, 0.0, 1.0, count=0)
    with pytest.raises(ValueError, match="speed"):
        SnapshotPlan("flat", -1.0, 4000.0, 0.0, 1.0, count=2)


@pytest.fixture(scope="module")
def snapshots(tmp_path_factory: pytest.TempPathFactory) -> tuple[FETire, Snapshots, Path]:
    model = FETire.example()
    folder = tmp_path_factory.mktemp("snapshots")
    return model, compute_snapshots(model, PLAN, folder, progress=False), folder


def test_configurations_are_static_contact_states_over_the_road(
    snapshots: tuple[FETire, Snapshots, Path],
) -> None:
    model, data, _ = snapshots
    system = model.system
    assert data.displacements.shape == (system.n_structure, PLAN.count)
    assert np.allclose(data.positions, [2.0, 2.1, 2.2])
    # the axle is locked at the free-rolling deflection: the road makes the force vary
    assert np.all(np.abs(data.forces[:, 1] - PLAN.load) < 0.5 * PLAN.load)
    assert np.ptp(data.forces[:, 1]) > 1.0
    differences = data.displacements - data.reference[:, None]
    assert np.all(np.abs(differences).max(axis=0) > 1e-6)
    assert np.allclose(differences[system.fixed], 0.0)  # the rim does not move
    assert data.structural_modes.shape == (system.n_structure, PLAN.count * PLAN.modes)
    assert data.cavity_modes.shape[1] == PLAN.count * PLAN.cavity_modes


def test_a_rerun_reuses_every_configuration(snapshots: tuple[FETire, Snapshots, Path]) -> None:
    model, data, folder = snapshots
    before = {path.name: path.stat().st_mtime_ns for path in folder.glob("config_*.npz")}
    again = compute_snapshots(model, PLAN, folder, progress=False)
    after = {path.name: path.stat().st_mtime_ns for path in folder.glob("config_*.npz")}
    assert before == after
    assert np.array_equal(again.displacements, data.displacements)
    assert len(RunStore(folder / "runs").done()) == PLAN.count


def test_the_basis_of_the_snapshots_reproduces_them(
    snapshots: tuple[FETire, Snapshots, Path],
) -> None:
    model, data, _ = snapshots
    mass = model.system.mass
    training = np.concatenate(
        [data.reference[:, None], data.displacements - data.reference[:, None],
         data.structural_modes], axis=1,
    )  # fmt: skip
    basis = mass_orthonormal_basis(training, mass, tolerance=1e-8)
    assert basis.size <= training.shape[1]
    assert np.max(basis.projection_error(data.displacements, mass)) < 1e-6
