"""Plane-strain hyperelastic materials: derivatives, stress-free reference, limits, objectivity."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from tiremodels.fe.materials import (
    Material,
    MooneyRivlin,
    NeoHookean,
    SaintVenantKirchhoff,
)

MATERIALS: dict[str, Material] = {
    "neo_hookean": NeoHookean(shear_modulus=1.0e6, bulk_modulus=1.0e8, density=1100.0),
    "mooney_rivlin": MooneyRivlin(c10=3.0e5, c01=1.0e5, bulk_modulus=1.0e8, density=1100.0),
    "saint_venant_kirchhoff": SaintVenantKirchhoff(
        young_modulus=2.0e11, poisson_ratio=0.3, density=7800.0
    ),
}


def _deformations(amplitude: float, n: int = 6, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.eye(2) + amplitude * rng.uniform(-1.0, 1.0, size=(n, 2, 2))


def _central_difference(
    function: Callable[[np.ndarray], np.ndarray], F: np.ndarray, h: float
) -> np.ndarray:
    columns = []
    for k in range(2):
        for m in range(2):
            step = np.zeros((2, 2))
            step[k, m] = h
            columns.append((function(F + step) - function(F - step)) / (2.0 * h))
    stacked = np.stack(columns, axis=-1)
    return stacked.reshape(*stacked.shape[:-1], 2, 2)


@pytest.mark.parametrize("name", MATERIALS)
@pytest.mark.parametrize("amplitude", [0.01, 0.3])
def test_stress_and_tangent_are_the_derivatives_of_energy_and_stress(
    name: str, amplitude: float
) -> None:
    material = MATERIALS[name]
    F = _deformations(amplitude)
    _, P, A = material.evaluate(F)
    h = 1.0e-6
    P_fd = _central_difference(lambda G: material.evaluate(G).energy, F, h)
    A_fd = _central_difference(lambda G: material.evaluate(G).stress, F, h)
    assert np.abs(P - P_fd).max() <= 1e-6 * np.abs(P).max()
    assert np.abs(A - A_fd).max() <= 1e-6 * np.abs(A).max()


@pytest.mark.parametrize("name", MATERIALS)
def test_reference_configuration_is_stress_free(name: str) -> None:
    W, P, _ = MATERIALS[name].evaluate(np.eye(2)[None])
    assert W[0] == pytest.approx(0.0, abs=1e-6)
    assert np.abs(P).max() <= 1e-6


def _linear_elasticity(lam: float, mu: float) -> np.ndarray:
    d = np.eye(2)
    out: np.ndarray = lam * np.einsum("ij,kl->ijkl", d, d) + mu * (
        np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
    )
    return out


def test_neo_hookean_small_strain_limit_is_plane_strain_linear_elasticity() -> None:
    mu, K = 1.0e6, 5.0e7
    material = NeoHookean(shear_modulus=mu, bulk_modulus=K, density=1000.0)
    A = material.evaluate(np.eye(2)[None]).tangent[0]
    np.testing.assert_allclose(A, _linear_elasticity(K - 2.0 * mu / 3.0, mu), atol=1e-6 * K)
    # and a small symmetric strain gives sigma = lambda tr(eps) I + 2 mu eps to first order
    eps = 1.0e-7 * np.array([[1.0, 0.4], [0.4, -0.3]])
    P = material.evaluate((np.eye(2) + eps)[None]).stress[0]
    expected = (K - 2.0 * mu / 3.0) * np.trace(eps) * np.eye(2) + 2.0 * mu * eps
    np.testing.assert_allclose(P, expected, rtol=1e-5, atol=1e-9 * K)


def test_mooney_rivlin_initial_shear_modulus_is_twice_c10_plus_c01() -> None:
    material = MooneyRivlin(c10=3.0e5, c01=1.0e5, bulk_modulus=1.0e9, density=1000.0)
    gamma = 1.0e-6
    P = material.evaluate(np.array([[[1.0, gamma], [0.0, 1.0]]])).stress[0]
    assert P[0, 1] / gamma == pytest.approx(material.shear_modulus, rel=1e-5)
    assert material.shear_modulus == pytest.approx(8.0e5)


def test_saint_venant_kirchhoff_stress_is_lame_law_in_green_strain() -> None:
    material = SaintVenantKirchhoff(young_modulus=1.0e7, poisson_ratio=0.3, density=1000.0)
    F = _deformations(0.3, n=3, seed=4)
    P = material.evaluate(F).stress
    lam, mu = material.lame_lambda, material.shear_modulus
    E = 0.5 * (np.einsum("nki,nkj->nij", F, F) - np.eye(2))
    S = lam * np.trace(E, axis1=1, axis2=2)[:, None, None] * np.eye(2) + 2.0 * mu * E
    np.testing.assert_allclose(P, np.einsum("nik,nkj->nij", F, S), rtol=1e-10, atol=1e-6)
    assert lam == pytest.approx(1.0e7 * 0.3 / (1.3 * 0.4))


@pytest.mark.parametrize("name", MATERIALS)
def test_stress_is_objective_under_rotation(name: str) -> None:
    material = MATERIALS[name]
    F = _deformations(0.3, seed=2)
    angle = 1.1
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    W, P, _ = material.evaluate(F)
    W_rot, P_rot, _ = material.evaluate(np.einsum("ij,njk->nik", R, F))
    np.testing.assert_allclose(W_rot, W, rtol=1e-10, atol=1e-8 * np.abs(W).max())
    np.testing.assert_allclose(
        P_rot, np.einsum("ij,njk->nik", R, P), rtol=1e-9, atol=1e-9 * np.abs(P).max()
    )


def test_materials_satisfy_the_protocol_and_validate_inputs() -> None:
    for material in MATERIALS.values():
        assert isinstance(material, Material)
    with pytest.raises(ValueError, match="shear_modulus"):
        NeoHookean(shear_modulus=-1.0, bulk_modulus=1.0, density=1.0)
    with pytest.raises(ValueError, match="poisson_ratio"):
        SaintVenantKirchhoff(young_modulus=1.0, poisson_ratio=0.5, density=1.0)
    with pytest.raises(ValueError, match="det F"):
        MATERIALS["neo_hookean"].evaluate(np.array([[[1.0, 0.0], [0.0, -1.0]]]))
    with pytest.raises(ValueError, match="shape"):
        MATERIALS["neo_hookean"].evaluate(np.eye(3)[None])
