"""Low-rank tangents and the Woodbury solve with kept factors (``tiremodels.fe.lowrank``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from tiremodels.fe import lowrank
from tiremodels.fe.lowrank import KeptFactors, LowRankTangent, UpdatedMatrix, low_rank_sum
from tiremodels.fe.solvers import GeneralizedAlpha, StateForce, integrate

Vector = NDArray[np.float64]

RNG = np.random.default_rng(7)
SIZE, CANDIDATES = 8, 12
COLUMNS = RNG.standard_normal((SIZE, CANDIDATES))  # the candidate directions W (n, p)
BASE = np.eye(SIZE) * 5.0 + 0.1 * RNG.standard_normal((SIZE, SIZE))


def _tangent(selected: list[int], scale: float = 1.0) -> LowRankTangent:
    chosen = np.array(selected, dtype=np.intp)
    return LowRankTangent(COLUMNS, chosen, scale * COLUMNS[:, chosen].T)


def test_a_low_rank_tangent_is_its_product_and_sums_keep_the_factors() -> None:
    first, second = _tangent([1, 4, 7]), _tangent([1, 4, 7], scale=2.0)
    np.testing.assert_allclose(first.toarray(), COLUMNS[:, [1, 4, 7]] @ COLUMNS[:, [1, 4, 7]].T)
    assert first.shape == (SIZE, SIZE) and first.rank == 3
    same = low_rank_sum([(0.5, first), (3.0, second)])
    assert same.rank == 3  # one selection: the right factors add
    np.testing.assert_allclose(same.toarray(), 0.5 * first.toarray() + 3.0 * second.toarray())
    other = _tangent([0, 4])
    mixed = low_rank_sum([(2.0, first), (-1.0, other)])
    assert mixed.rank == 5  # the selections are concatenated
    np.testing.assert_allclose(mixed.toarray(), 2.0 * first.toarray() - other.toarray())
    foreign = LowRankTangent(COLUMNS.copy(), first.selected, first.right)
    with pytest.raises(ValueError, match="share one columns array"):
        low_rank_sum([(1.0, first), (1.0, foreign)])
    # a right factor needs a row per selected column and a column per row of the columns
    for right in (first.right[:2], first.right[:, :-1]):
        with pytest.raises(ValueError, match="right has shape"):
            LowRankTangent(COLUMNS, first.selected, right)


def test_kept_factors_solve_densely_once_then_by_woodbury_to_the_same_solution() -> None:
    factors = KeptFactors()
    rhs = RNG.standard_normal(SIZE)
    for selected in ([2, 3, 9], [2, 3, 9], [0, 5, 6, 10, 11], []):
        update = _tangent(selected, scale=40.0)  # stiff, like a penalty
        solution = UpdatedMatrix(BASE, update, factors).solve(rhs)
        expected = np.linalg.solve(BASE + update.toarray(), rhs)
        np.testing.assert_allclose(solution, expected, rtol=1e-10, atol=1e-12)
    assert (factors.dense_solves, factors.woodbury_solves) == (1, 3)
    # a new base object starts again with one dense solve
    UpdatedMatrix(BASE.copy(), _tangent([1]), factors).solve(rhs)
    assert factors.dense_solves == 2


def test_a_singular_step_matrix_is_an_arithmetic_error() -> None:
    factors = KeptFactors()
    singular = np.zeros((SIZE, SIZE))
    update = LowRankTangent(COLUMNS, np.array([0]), np.zeros((1, SIZE)))
    with pytest.raises(ArithmeticError, match="singular"):
        factors.solve(singular, update, np.ones(SIZE))  # dense
    with pytest.raises(ArithmeticError, match="singular"):
        factors.solve(singular, update, np.ones(SIZE))  # the kept LU has a zero pivot


# --------------------------------------------------------------------------------------------
# in the integrator
# --------------------------------------------------------------------------------------------

STIFFNESS = 200.0 * (np.eye(SIZE) - 0.3 * np.eye(SIZE, k=1) - 0.3 * np.eye(SIZE, k=-1))
PENALTY, DAMPER = 5e6, 2e3  # of the candidates' smooth penalty law [N/m^2], [N s/m^2]
HEIGHTS = np.linspace(-0.02, 0.02, CANDIDATES)  # candidate positions at u = 0 [m]


def _contact(factored: bool) -> StateForce:
    """A floor rising under the candidates ``W^T u``: ``phi = -k d^2 + c d d'`` at depth d."""

    def force(u: Vector, v: Vector, t: float) -> tuple[Vector, Any, Any]:
        gaps = HEIGHTS + COLUMNS.T @ u - 0.01 * np.sin(20.0 * t)
        on = np.flatnonzero(gaps < 0.0)
        depth = -gaps[on]
        rate = COLUMNS[:, on].T @ v
        value = COLUMNS[:, on] @ (-PENALTY * depth**2 + DAMPER * depth * rate)
        slope = 2.0 * PENALTY * depth - DAMPER * rate  # d phi / d d; d d / d u = -W^T
        stiffness = LowRankTangent(COLUMNS, on, slope[:, None] * COLUMNS[:, on].T)
        damping = LowRankTangent(COLUMNS, on, (DAMPER * depth)[:, None] * COLUMNS[:, on].T)
        if not factored:
            return value, stiffness.toarray(), damping.toarray()
        return value, stiffness, damping

    return force


def _springs(u: Vector) -> tuple[Vector, Vector]:
    return STIFFNESS @ u, STIFFNESS  # the same tangent object every call: a kept base


@pytest.mark.parametrize("fixed", [None, np.array([0])])
def test_integrate_with_factored_contact_tangents_follows_the_dense_one(
    fixed: NDArray[np.intp] | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    times = np.linspace(0.0, 0.3, 61)
    start = np.zeros(SIZE)
    scheme = GeneralizedAlpha(0.8)
    dense = integrate(
        np.eye(SIZE), None, _springs, lambda t: np.zeros(SIZE), start, start, times,
        scheme=scheme, fixed=fixed, tolerance=1e-10, state_force=_contact(False),
    )  # fmt: skip
    counts = {"woodbury": 0}
    solve = KeptFactors.solve

    def counted(self: KeptFactors, *args: Any) -> Vector:
        result = solve(self, *args)
        counts["woodbury"] = self.woodbury_solves
        return result

    monkeypatch.setattr(lowrank.KeptFactors, "solve", counted)
    factored = integrate(
        np.eye(SIZE), None, _springs, lambda t: np.zeros(SIZE), start, start, times,
        scheme=scheme, fixed=fixed, tolerance=1e-10, state_force=_contact(True),
    )  # fmt: skip
    assert np.ptp(dense.displacement) > 1e-3  # the floor moves the masses
    np.testing.assert_allclose(factored.displacement, dense.displacement, rtol=0, atol=1e-9)
    if fixed is None:
        assert counts["woodbury"] > 50  # nearly every solve kept the base's factors
    else:
        assert counts["woodbury"] == 0  # restricted to the free dofs: the dense path
