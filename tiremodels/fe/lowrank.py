"""Step matrices with a low-rank part, solved by the Woodbury identity with kept factors.

A reduced model's penalty contact acts through the basis rows of the nodes that touch the road,
a few dozen of the contact window's candidates. Its tangent is ``L R``: ``L = W[:, s]`` selects
columns of a fixed matrix ``W`` (the window's basis rows, transposed), ``R`` is (m, n) with
``m`` two rows per touching node. While the rest ``A`` of a time step's matrix stays the same
(mass, damping and a kept structural tangent), the solve is

    (A + L R)^{-1} b = y - Z (I + R Z)^{-1} R y,    y = A^{-1} b,    Z = (A^{-1} W)[:, s]

with ``A``'s LU factors and ``A^{-1} W`` for *every* candidate column formed once, when ``A``
changes. A solve is then one back substitution, the product ``R Z`` (m x n x m) and a dense
solve of m unknowns, where the dense path forms ``L R`` (n x m x n), adds it to ``A`` and
factors all n unknowns (``docs/theory/fe_solvers.md``, section 5; decision 0020).

:class:`LowRankTangent` is what a state force returns; :func:`~tiremodels.fe.solvers.integrate`
keeps the sum and hands Newton an :class:`UpdatedMatrix`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = ["KeptFactors", "LowRankTangent", "UpdatedMatrix", "low_rank_sum"]

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class LowRankTangent:
    """A tangent ``columns[:, selected] @ right`` (n, n), kept as its factors.

    Parameters
    ----------
    columns : ndarray, shape (n, p)
        Candidate columns, the same array object from call to call (its product with the
        inverse of the step matrix's rest is kept by :class:`KeptFactors` under its identity).
        Must not be changed in place.
    selected : ndarray of int, shape (m,)
        The columns that take part (e.g. the touching nodes' rows); may be empty.
    right : ndarray, shape (m, n)
        The right factor, in the units of the tangent per unit of ``columns``.
    """

    columns: FloatArray
    selected: IndexArray
    right: FloatArray

    def __post_init__(self) -> None:
        n = self.columns.shape[0]
        if self.right.shape != (self.selected.size, n):
            raise ValueError(
                f"right has shape {self.right.shape}, expected ({self.selected.size}, {n}): a row "
                "per selected column and a column per row of columns"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, n)``."""
        return (int(self.columns.shape[0]), int(self.right.shape[1]))

    @property
    def rank(self) -> int:
        """Number of selected columns (an upper bound of the rank)."""
        return int(self.selected.size)

    def toarray(self) -> FloatArray:
        """The dense matrix (n, n)."""
        product: FloatArray = self.columns[:, self.selected] @ self.right
        return product


def low_rank_sum(terms: list[tuple[float, LowRankTangent]]) -> LowRankTangent:
    """``sum(c * T)`` over tangents with the same ``columns`` object, still as factors.

    Terms with the same selection add their right factors; otherwise the selections are
    concatenated.

    Raises
    ------
    ValueError
        If the terms do not share one ``columns`` array.
    """
    first = terms[0][1]
    if any(term.columns is not first.columns for _, term in terms):
        raise ValueError("low-rank tangents can only be added when they share one columns array")
    if all(
        term.selected is first.selected or np.array_equal(term.selected, first.selected)
        for _, term in terms
    ):
        right = terms[0][0] * first.right
        for coefficient, term in terms[1:]:
            right += coefficient * term.right
        return LowRankTangent(first.columns, first.selected, right)
    return LowRankTangent(
        first.columns,
        np.concatenate([term.selected for _, term in terms]),
        np.concatenate([coefficient * term.right for coefficient, term in terms]),
    )


class KeptFactors:
    """The LU factors of the last step matrix's rest ``A``, and ``A^{-1} W``, by identity.

    One object per integration: the first solve with a new ``A`` is dense (after a failed
    step every Newton iteration has a new exact tangent, which would be factored for a single
    solve); from the second on, ``A`` is factored and kept until another object comes.
    Holds the last ``A`` itself, so its identity cannot be taken by another array.
    """

    def __init__(self) -> None:
        self._base: FloatArray | None = None
        self._uses = 0
        self._lu: tuple[Any, Any] | None = None
        self._columns: FloatArray | None = None
        self._inverse_columns: FloatArray | None = None  # (A^{-1} W)^T, shape (p, n)
        #: Solves done by the Woodbury identity and densely (a count for tests and logs).
        self.woodbury_solves = 0
        self.dense_solves = 0

    def solve(self, base: FloatArray, update: LowRankTangent, rhs: FloatArray) -> FloatArray:
        """``(base + update)^{-1} rhs``.

        Raises
        ------
        ArithmeticError
            If a matrix is singular (an exactly zero pivot).
        """
        if base is not self._base:
            self._base, self._uses = base, 0
            self._lu = self._columns = self._inverse_columns = None
        self._uses += 1
        if self._uses == 1:
            self.dense_solves += 1
            try:
                return np.asarray(np.linalg.solve(base + update.toarray(), rhs), dtype=np.float64)
            except np.linalg.LinAlgError as error:
                raise ArithmeticError(f"singular tangent ({error})") from error
        if self._lu is None:
            with warnings.catch_warnings():  # a zero pivot is raised below, not warned of
                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                lu, pivots = scipy.linalg.lu_factor(base, check_finite=False)
            if not np.all(np.abs(np.diag(lu)) > 0.0):
                raise ArithmeticError("singular tangent (a zero pivot of the step matrix)")
            self._lu = (lu, pivots)
        factors = self._lu
        if update.columns is not self._columns:
            self._columns = update.columns
            # (A^{-1} W)^T, C-contiguous: a selection of its rows is a fast gather
            self._inverse_columns = np.ascontiguousarray(
                scipy.linalg.lu_solve(factors, update.columns, check_finite=False).T
            )
        assert self._inverse_columns is not None
        self.woodbury_solves += 1
        y: FloatArray = scipy.linalg.lu_solve(factors, rhs, check_finite=False)
        if update.rank == 0:
            return y
        inverse_selected = self._inverse_columns[update.selected]  # Z^T, (m, n)
        capacitance = update.right @ inverse_selected.T
        capacitance.flat[:: capacitance.shape[0] + 1] += 1.0  # its diagonal (a new C array)
        try:
            weights = np.linalg.solve(capacitance, update.right @ y)
        except np.linalg.LinAlgError as error:
            raise ArithmeticError(f"singular tangent ({error})") from error
        solution: FloatArray = y - weights @ inverse_selected
        return solution


@dataclass(frozen=True, eq=False)
class UpdatedMatrix:
    """A dense step matrix ``base + update`` whose low-rank part is kept as factors.

    Parameters
    ----------
    base : ndarray, shape (n, n)
        The part that stays the same object between Newton iterations and steps.
    update : LowRankTangent
        The part that changes (contact).
    factors : KeptFactors
        The integration's cache of ``base``'s factors.
    """

    base: FloatArray
    update: LowRankTangent
    factors: KeptFactors = field(repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, n)``."""
        return (int(self.base.shape[0]), int(self.base.shape[1]))

    def toarray(self) -> FloatArray:
        """The dense matrix (n, n)."""
        dense: FloatArray = self.base + self.update.toarray()
        return dense

    def solve(self, rhs: FloatArray) -> FloatArray:
        """``matrix^{-1} rhs`` (see :meth:`KeptFactors.solve`)."""
        return self.factors.solve(self.base, self.update, rhs)
