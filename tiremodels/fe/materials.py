"""Hyperelastic materials in plane strain, vectorised over material points.

Every material maps in-plane deformation gradients ``F`` of shape ``(n, 2, 2)`` (with ``F33 = 1``,
plane strain) to the strain energy density ``W`` [J/m^3], the first Piola-Kirchhoff stress
``P = dW/dF`` [Pa] and the tangent ``A = dP/dF`` [Pa] of shape ``(n, 2, 2, 2, 2)``
(``A[n, i, J, k, L] = dP_iJ / dF_kL``).

All three laws here are isotropic and, in plane strain, functions of two in-plane invariants only:
``t = F : F = tr C`` and ``J = det F`` (the 3-D invariants are ``I1 = t + 1``, ``I2 = t + J^2``,
``I3 = J^2``). Each law supplies ``W(t, J)`` and its first and second partial derivatives; the chain
rule to ``P`` and ``A`` is shared (``docs/theory/fe_core.md``, section 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from tiremodels._validation import require_in_range, require_positive

__all__ = [
    "Material",
    "MaterialResponse",
    "MooneyRivlin",
    "NeoHookean",
    "SaintVenantKirchhoff",
]

FloatArray = NDArray[np.float64]


class MaterialResponse(NamedTuple):
    """Material response at ``n`` points.

    Attributes
    ----------
    energy : ndarray, shape (n,)
        Strain energy density per reference volume W [J/m^3].
    stress : ndarray, shape (n, 2, 2)
        First Piola-Kirchhoff stress P [Pa] (in-plane part).
    tangent : ndarray, shape (n, 2, 2, 2, 2)
        Material tangent dP/dF [Pa].
    """

    energy: FloatArray
    stress: FloatArray
    tangent: FloatArray


@runtime_checkable
class Material(Protocol):
    """A plane-strain hyperelastic material.

    Attributes
    ----------
    density : float
        Mass density in the reference configuration [kg/m^3].
    """

    @property
    def density(self) -> float:
        """Mass density in the reference configuration [kg/m^3]."""
        ...

    def evaluate(self, F: FloatArray) -> MaterialResponse:
        """Energy density [J/m^3], first Piola-Kirchhoff stress [Pa] and tangent dP/dF [Pa]."""
        ...


class _Partials(NamedTuple):
    W: FloatArray
    W_t: FloatArray
    W_J: FloatArray
    W_tt: FloatArray
    W_tJ: FloatArray
    W_JJ: FloatArray


_IDENTITY4 = np.einsum("ik,jl->ijkl", np.eye(2), np.eye(2))


def _check_deformation(F: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 3 or F.shape[1:] != (2, 2):
        raise ValueError(f"F has shape {F.shape}, expected (n, 2, 2)")
    J = F[:, 0, 0] * F[:, 1, 1] - F[:, 0, 1] * F[:, 1, 0]
    if np.any(J <= 0.0):
        raise ValueError(f"det F must be > 0 at every point (min {J.min():.6g})")
    t = np.einsum("nij,nij->n", F, F)
    return F, t, J


def _response(F: FloatArray, J: FloatArray, d: _Partials) -> MaterialResponse:
    """Chain rule from ``W(t, J)`` to ``P`` and ``A`` (``docs/theory/fe_core.md`` eq. 2.2-2.3)."""
    # G = F^{-T} = cof(F) / J for a 2x2 matrix
    G = np.empty_like(F)
    G[:, 0, 0] = F[:, 1, 1]
    G[:, 0, 1] = -F[:, 1, 0]
    G[:, 1, 0] = -F[:, 0, 1]
    G[:, 1, 1] = F[:, 0, 0]
    G /= J[:, None, None]
    JG = J[:, None, None] * G
    P = 2.0 * d.W_t[:, None, None] * F + d.W_J[:, None, None] * JG
    FF = np.einsum("nij,nkl->nijkl", F, F)
    FG = np.einsum("nij,nkl->nijkl", F, JG)
    GG = np.einsum("nij,nkl->nijkl", JG, JG)
    G_swap = np.einsum("nil,nkj->nijkl", G, G)
    A = (
        2.0 * d.W_t[:, None, None, None, None] * _IDENTITY4
        + 4.0 * d.W_tt[:, None, None, None, None] * FF
        + 2.0 * d.W_tJ[:, None, None, None, None] * (FG + FG.transpose(0, 3, 4, 1, 2))
        + d.W_JJ[:, None, None, None, None] * GG
        # d(J G)/dF = J (G x G - G_iL G_kJ)
        + (d.W_J * J)[:, None, None, None, None] * (np.einsum("nij,nkl->nijkl", G, G) - G_swap)
    )
    return MaterialResponse(d.W, P, A)


@dataclass(frozen=True)
class NeoHookean:
    """Compressible neo-Hookean solid in plane strain.

    ``W = mu/2 (I1bar - 3) + K/2 (J - 1)^2`` with ``I1bar = J^(-2/3) I1`` and ``I1 = tr C + 1`` the
    first invariant of the 3-D plane-strain right Cauchy-Green tensor.

    Parameters
    ----------
    shear_modulus : float
        Initial shear modulus mu [Pa], > 0.
    bulk_modulus : float
        Bulk modulus K [Pa], > 0. Near-incompressible rubber: ``K / mu ~ 1e3``.
    density : float
        Mass density [kg/m^3], > 0.

    Notes
    -----
    In the small-strain limit this is isotropic linear elasticity with shear modulus ``mu`` and
    Lame constant ``lambda = K - 2 mu / 3`` (plane strain).
    """

    shear_modulus: float
    bulk_modulus: float
    density: float

    def __post_init__(self) -> None:
        require_positive("shear_modulus", self.shear_modulus, "Pa")
        require_positive("bulk_modulus", self.bulk_modulus, "Pa")
        require_positive("density", self.density, "kg/m^3")

    def evaluate(self, F: FloatArray) -> MaterialResponse:
        """Energy density [J/m^3], first Piola-Kirchhoff stress [Pa] and tangent [Pa] at ``F``.

        Parameters
        ----------
        F : ndarray, shape (n, 2, 2)
            In-plane deformation gradients, ``det F > 0``.

        Returns
        -------
        MaterialResponse
            ``(W (n,), P (n, 2, 2), A (n, 2, 2, 2, 2))``.
        """
        F, t, J = _check_deformation(F)
        mu, K = self.shear_modulus, self.bulk_modulus
        I1 = t + 1.0
        j23 = J ** (-2.0 / 3.0)
        j53 = j23 / J
        j83 = j53 / J
        partials = _Partials(
            W=0.5 * mu * (j23 * I1 - 3.0) + 0.5 * K * (J - 1.0) ** 2,
            W_t=0.5 * mu * j23,
            W_J=-mu / 3.0 * j53 * I1 + K * (J - 1.0),
            W_tt=np.zeros_like(t),
            W_tJ=-mu / 3.0 * j53,
            W_JJ=5.0 * mu / 9.0 * j83 * I1 + K,
        )
        return _response(F, J, partials)


@dataclass(frozen=True)
class MooneyRivlin:
    """Compressible Mooney-Rivlin solid in plane strain.

    ``W = c10 (I1bar - 3) + c01 (I2bar - 3) + K/2 (J - 1)^2`` with ``I1bar = J^(-2/3) I1``,
    ``I2bar = J^(-4/3) I2`` of the 3-D plane-strain C (``I1 = tr C + 1``, ``I2 = tr C + J^2``).

    Parameters
    ----------
    c10, c01 : float
        Mooney-Rivlin constants [Pa]; ``c10 > 0``, ``c01 >= 0``. Initial shear modulus
        ``mu = 2 (c10 + c01)``.
    bulk_modulus : float
        Bulk modulus K [Pa], > 0.
    density : float
        Mass density [kg/m^3], > 0.
    """

    c10: float
    c01: float
    bulk_modulus: float
    density: float

    def __post_init__(self) -> None:
        require_positive("c10", self.c10, "Pa")
        require_in_range("c01", self.c01, 0.0, float("inf"), "Pa")
        require_positive("bulk_modulus", self.bulk_modulus, "Pa")
        require_positive("density", self.density, "kg/m^3")

    @property
    def shear_modulus(self) -> float:
        """Initial shear modulus ``2 (c10 + c01)`` [Pa]."""
        return 2.0 * (self.c10 + self.c01)

    def evaluate(self, F: FloatArray) -> MaterialResponse:
        """Energy density [J/m^3], first Piola-Kirchhoff stress [Pa] and tangent [Pa] at ``F``.

        Parameters
        ----------
        F : ndarray, shape (n, 2, 2)
            In-plane deformation gradients, ``det F > 0``.

        Returns
        -------
        MaterialResponse
            ``(W (n,), P (n, 2, 2), A (n, 2, 2, 2, 2))``.
        """
        F, t, J = _check_deformation(F)
        c10, c01, K = self.c10, self.c01, self.bulk_modulus
        I1 = t + 1.0
        j13 = J ** (-1.0 / 3.0)
        j23 = j13 * j13
        j43 = j23 * j23
        # c01 term: J^(-4/3) (t + J^2) = J^(-4/3) t + J^(2/3)
        partials = _Partials(
            W=c10 * (j23 * I1 - 3.0) + c01 * (j43 * t + 1.0 / j23 - 3.0) + 0.5 * K * (J - 1.0) ** 2,
            W_t=c10 * j23 + c01 * j43,
            W_J=-2.0 / 3.0 * c10 * j23 / J * I1
            + c01 * (-4.0 / 3.0 * j43 / J * t + 2.0 / 3.0 * j13)
            + K * (J - 1.0),
            W_tt=np.zeros_like(t),
            W_tJ=-2.0 / 3.0 * c10 * j23 / J - 4.0 / 3.0 * c01 * j43 / J,
            W_JJ=10.0 / 9.0 * c10 * j23 / J**2 * I1
            + c01 * (28.0 / 9.0 * j43 / J**2 * t - 2.0 / 9.0 * j43)
            + K,
        )
        return _response(F, J, partials)


@dataclass(frozen=True)
class SaintVenantKirchhoff:
    """Saint Venant-Kirchhoff solid: the geometrically nonlinear "linear elastic" material.

    ``S = lambda tr(E) I + 2 mu E`` with the Green strain ``E = (C - I) / 2`` and the 3-D Lame
    constants ``lambda = E nu / ((1 + nu)(1 - 2 nu))``, ``mu = E / (2 (1 + nu))``. In plane strain
    ``E33 = 0``, so the in-plane law keeps the 3-D ``lambda`` (not the plane-stress one). Energy
    ``W = lambda/2 tr(E)^2 + mu E : E``. Large rotations are exact; large strains are not physical
    (the law softens in compression), so use it for small strains with large rotations.

    Parameters
    ----------
    young_modulus : float
        Young's modulus [Pa], > 0.
    poisson_ratio : float
        Poisson's ratio [-], in (-1, 0.5).
    density : float
        Mass density [kg/m^3], > 0.
    """

    young_modulus: float
    poisson_ratio: float
    density: float

    def __post_init__(self) -> None:
        require_positive("young_modulus", self.young_modulus, "Pa")
        require_in_range(
            "poisson_ratio",
            self.poisson_ratio,
            -1.0,
            0.5,
            low_inclusive=False,
            high_inclusive=False,
        )
        require_positive("density", self.density, "kg/m^3")

    @property
    def lame_lambda(self) -> float:
        """First Lame constant lambda [Pa] (3-D value, used unchanged in plane strain)."""
        nu = self.poisson_ratio
        return self.young_modulus * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def shear_modulus(self) -> float:
        """Shear modulus mu [Pa]."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def evaluate(self, F: FloatArray) -> MaterialResponse:
        """Energy density [J/m^3], first Piola-Kirchhoff stress [Pa] and tangent [Pa] at ``F``.

        Parameters
        ----------
        F : ndarray, shape (n, 2, 2)
            In-plane deformation gradients, ``det F > 0``.

        Returns
        -------
        MaterialResponse
            ``(W (n,), P (n, 2, 2), A (n, 2, 2, 2, 2))``.
        """
        F, t, J = _check_deformation(F)
        lam, mu = self.lame_lambda, self.shear_modulus
        # tr E = (t - 2)/2, E : E = (t^2 - 2 J^2 - 2 t + 2)/4 (2x2: tr C^2 = t^2 - 2 det C)
        partials = _Partials(
            W=lam / 8.0 * (t - 2.0) ** 2 + mu / 4.0 * (t * t - 2.0 * J * J - 2.0 * t + 2.0),
            W_t=lam / 4.0 * (t - 2.0) + mu / 2.0 * (t - 1.0),
            W_J=-mu * J,
            W_tt=np.full_like(t, lam / 4.0 + mu / 2.0),
            W_tJ=np.zeros_like(t),
            W_JJ=np.full_like(t, -mu),
        )
        return _response(F, J, partials)
