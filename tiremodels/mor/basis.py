"""Mass-orthonormal reduced bases from snapshots, truncated by a stated tolerance.

``V_s`` spans the structural training vectors (the static contact configurations relative to
the free-rolling reference, and the eigenmodes about them), orthonormal in the mass inner
product, ``V_s^T M V_s = I``; ``V_a`` spans the cavity modes, orthonormal in the acoustic mass,
``V_a^T M_a V_a = I``. The truncation keeps the directions whose singular value in the mass
norm is above ``tolerance`` times the largest, after scaling every training vector to unit
mass norm (so a mode and a configuration weigh the same). Equations: ``docs/theory/mem.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from tiremodels.fe.solvers import Matrix

__all__ = ["ReducedBasis", "mass_orthonormal_basis"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReducedBasis:
    """A mass-orthonormal basis and how it was truncated.

    Attributes
    ----------
    vectors : ndarray, shape (n, k)
        The basis, ``V^T M V = I``.
    singular_values : ndarray
        Singular values [sqrt(kg) m per unit vector] of the scaled training set in the mass norm,
        all of them, descending (the first ``k`` kept).
    tolerance : float
        Relative truncation tolerance used.
    """

    vectors: FloatArray
    singular_values: FloatArray
    tolerance: float

    @property
    def size(self) -> int:
        """Number of basis vectors ``k``."""
        return int(self.vectors.shape[1])

    def projection_error(self, vectors: ArrayLike, mass: Matrix) -> FloatArray:
        """Relative mass-norm error of projecting each column of ``vectors`` on the basis [-]."""
        x = np.asarray(vectors, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        m = cast(Any, mass)
        mx = np.asarray(m @ x)
        coefficients = self.vectors.T @ mx
        residual = x - self.vectors @ coefficients
        norms = np.sqrt(np.einsum("ij,ij->j", x, mx))
        errors = np.sqrt(np.maximum(np.einsum("ij,ij->j", residual, np.asarray(m @ residual)), 0))
        result: FloatArray = errors / np.maximum(norms, 1e-300)
        return result


def mass_orthonormal_basis(
    vectors: ArrayLike,
    mass: Matrix,
    tolerance: float = 1e-8,
    *,
    max_size: int | None = None,
    exact: ArrayLike | None = None,
) -> ReducedBasis:
    """A basis spanning ``vectors`` to ``tolerance``, orthonormal in the ``mass`` inner product.

    The training vectors are scaled to unit mass norm; with ``X = Q R`` and
    ``Q^T M Q = P diag(lam) P^T`` the mass-norm SVD is that of ``diag(sqrt(lam)) P^T R =
    U S W^T`` and the basis is ``V = Q P diag(lam^(-1/2)) U_k`` for the singular values
    ``s_k > tolerance s_1`` (at most ``max_size``). It never forms ``M^(1/2)`` of the full
    system and keeps the accuracy of a plain SVD.

    Parameters
    ----------
    vectors : array_like, shape (n, m)
        Training vectors (columns), e.g. displacements [m] or mode shapes.
    mass : sparse or dense matrix, shape (n, n)
        Symmetric positive (semi-)definite mass [kg]; zero on constrained dofs is fine.
    tolerance : float
        Relative singular-value cut-off, in (0, 1).
    max_size : int, optional
        Largest number of basis vectors (not counting ``exact``).
    exact : array_like, shape (n, e), optional
        Vectors the basis spans exactly, whatever the tolerance (e.g. the modes of the state a
        modal rig analyses: Rayleigh-Ritz then returns their frequencies). They come first;
        the training vectors are projected off them in the mass inner product before the
        truncated SVD, whose cut-off stays ``tolerance`` times the largest singular value of
        the unprojected training set.

    Returns
    -------
    ReducedBasis

    Raises
    ------
    ValueError
        If the vectors are empty, not finite, of the wrong shape, or all of zero mass norm.
    """
    x = np.asarray(vectors, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] == 0:
        raise ValueError(f"vectors has shape {x.shape}, expected (n, m >= 1)")
    if not np.all(np.isfinite(x)):
        raise ValueError("vectors must be finite")
    if not 0.0 < tolerance < 1.0:
        raise ValueError(f"tolerance = {tolerance} must be in (0, 1)")
    m = cast(Any, mass)
    mx = np.asarray(m @ x)
    if mx.shape != x.shape:
        raise ValueError(f"mass @ vectors has shape {mx.shape}, vectors {x.shape}")
    norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", x, mx), 0.0))
    keep = norms > 1e-300
    if not np.any(keep):
        raise ValueError("every training vector has zero mass norm")
    x = x[:, keep] / norms[keep]
    left, u, singular = _mass_svd(x, mass)
    cut = tolerance * singular[0]
    if exact is None:
        basis = left @ u[:, : _count(singular, cut, max_size)]
        return ReducedBasis(vectors=basis, singular_values=singular, tolerance=float(tolerance))
    kept = mass_orthonormal_basis(exact, mass, 1e-10).vectors
    rest = x - kept @ (kept.T @ np.asarray(m @ x))
    basis = kept
    if np.any(np.abs(rest) > 0):
        rest_left, rest_u, rest_singular = _mass_svd(rest, mass)
        projected = rest_left @ rest_u[:, : _count(rest_singular, cut, max_size)]
        if projected.size:
            # re-orthonormalise against the exact part (round-off of the projection)
            projected = projected - kept @ (kept.T @ np.asarray(m @ projected))
            basis = np.concatenate([kept, projected], axis=1)
            basis = mass_orthonormal_basis(basis, mass, 1e-12).vectors
    return ReducedBasis(vectors=basis, singular_values=singular, tolerance=float(tolerance))


def _count(singular: FloatArray, cut: float, max_size: int | None) -> int:
    """Number of singular values above ``cut``, at most ``max_size``."""
    count = int(np.sum(singular > cut))
    return count if max_size is None else min(count, int(max_size))


def _mass_svd(x: FloatArray, mass: Matrix) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The SVD of ``x`` in the mass norm: ``(Q P lam^(-1/2), U, S)``; directions ``Q P lam^-1/2 U``.

    X = Q R (Euclidean, accurate); B = Q^T M Q = P diag(lam) P^T gives the mass-norm factor
    C = diag(sqrt(lam)) P^T, and the SVD of C R = U S W^T the basis Q P lam^(-1/2) U: the
    singular values come without squaring the condition number (a Gram-matrix route would lose
    everything below sqrt(machine epsilon) of the largest).
    """
    q, r = np.linalg.qr(x)
    b = q.T @ np.asarray(cast(Any, mass) @ q)
    lam, p = scipy.linalg.eigh(0.5 * (b + b.T))
    positive = lam > 1e-14 * max(float(lam.max()), 1e-300)
    lam, p = lam[positive], p[:, positive]
    if lam.size == 0:
        return np.zeros((x.shape[0], 0)), np.zeros((0, 0)), np.zeros(0)
    factor = np.sqrt(lam)[:, None] * p.T
    u, singular, _ = np.linalg.svd(factor @ r, full_matrices=False)
    return q @ (p / np.sqrt(lam)), u, singular
