"""The hyper-reduced FE tire: Galerkin projection on a mass-orthonormal basis, sampled elements.

The full equations of :class:`~tiremodels.fetire.system.TireSystem` are projected on

    u = u_0 + V_s q,        p = V_a q_a

(``u_0`` the free-rolling state the basis was trained about, ``V_s^T M V_s = I``,
``V_a^T M_a V_a = I``, :mod:`tiremodels.mor.basis`). Every constant operator (mass, Rayleigh
damping, the ALE matrices ``G``, ``K_Omega`` and the centrifugal load, the cavity and its coupling
``S``) is projected once when the reduced system is built. The nonlinear internal force is the
ECSW sum over the sampled elements only (:mod:`tiremodels.mor.ecsw`),

    f_r(q) = sum_{e sampled} xi_e V_e^T r_e(u_0 + V_s q),   K_r = sum xi_e V_e^T K_e V_e,

plus the exact projection of the linear part about ``u_0`` in the ``"remainder"`` form (the
default of training, :class:`ProjectedForces`), each group evaluated by the FE core's subset kernels
(:meth:`~tiremodels.fe.assembly.Assembler.element_arrays`). The penalty contact stays on every
potential contact node: it is evaluated on the contact window's nodes and their surface
neighbours only (``u_c = u_0,c + V_c q``) and projected with ``V_c``. The axle force is the
reaction on the rim as in the full model, from the elements touching the rim and the fixed rows
of the projected operators. Static and rolling states, modes and road runs use the same solvers
and integrator as the full model (:mod:`tiremodels.fe.solvers`), on dense matrices of the
reduced size. Equations: ``docs/theory/mem.md``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels.fe.assembly import Assembler
from tiremodels.fe.compiled import CompiledResiduals, compilable
from tiremodels.fe.contact import ContactState, RoadContact
from tiremodels.fe.lowrank import LowRankTangent
from tiremodels.fe.solvers import GeneralizedAlpha, load_stepping
from tiremodels.fetire.system import (
    RAYLEIGH_FREQUENCIES,
    LoadedState,
    RoadRunOutput,
    SteadyStates,
    TireSystem,
    _ScaledRoad,
    run_averaging,
)
from tiremodels.mor.compiled_step import CompiledStepSolver, attach_rim, build_step_solver
from tiremodels.road import Road

__all__ = ["ReducedState", "ReducedSystem", "Reduction"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Format tag of a saved reduction file.
FILE_FORMAT = "tiremodels-reduction-1"

#: What the sampled elements approximate: the force increments from ``u_0``, or their
#: nonlinear remainder about the exactly projected linear part (:class:`ProjectedForces`).
SamplingForm = Literal["increment", "remainder"]
SAMPLING_FORMS: tuple[SamplingForm, ...] = ("increment", "remainder")


@dataclass(frozen=True, eq=False)
class Reduction:
    """A trained reduction of one FE tire mesh: basis, offset and sampled elements.

    Attributes
    ----------
    offset : ndarray, shape (n_s,)
        ``u_0``, the displacement the basis is trained about [m] (the free-rolling state).
    structure_basis : ndarray, shape (n_s, k_s)
        ``V_s``, mass-orthonormal [1/sqrt(kg)].
    cavity_basis : ndarray, shape (n_a, k_a)
        ``V_a``, orthonormal in the acoustic mass (``k_a = 0`` without a cavity).
    sampled : Mapping[str, tuple[ndarray, ndarray]]
        Per element group: sampled element indices and their ECSW weights; a group not listed is
        evaluated on all its elements with weight 1.
    info : Mapping[str, Any]
        How it was trained (plan, tolerances, sizes, offline wall times), JSON-serialisable.
    form : {"increment", "remainder"}
        What the sampling weights were trained on (:class:`ProjectedForces`); files written
        before the remainder form existed load as ``"increment"``.
    """

    offset: FloatArray
    structure_basis: FloatArray
    cavity_basis: FloatArray
    sampled: Mapping[str, tuple[IntArray, FloatArray]]
    info: Mapping[str, Any] = field(default_factory=dict)
    form: SamplingForm = "increment"

    def __post_init__(self) -> None:
        if self.form not in SAMPLING_FORMS:
            raise ValueError(f"form = {self.form!r} must be one of {SAMPLING_FORMS}")
        n_s = np.shape(self.structure_basis)[0]
        if np.shape(self.offset) != (n_s,):
            raise ValueError(
                f"offset has shape {np.shape(self.offset)}, expected ({n_s},) like the basis"
            )
        for name, (elements, weights) in self.sampled.items():
            if np.shape(elements) != np.shape(weights):
                raise ValueError(f"sampled[{name!r}]: elements and weights differ in length")
            if np.any(np.asarray(weights) <= 0.0):
                raise ValueError(f"sampled[{name!r}]: weights must be > 0")

    @property
    def structure_size(self) -> int:
        """Reduced structural dofs ``k_s``."""
        return int(self.structure_basis.shape[1])

    @property
    def cavity_size(self) -> int:
        """Reduced cavity dofs ``k_a``."""
        return int(self.cavity_basis.shape[1]) if self.cavity_basis.size else 0

    @property
    def sampled_elements(self) -> int:
        """Number of sampled (evaluated) elements over all sampled groups."""
        return int(sum(np.size(e) for e, _ in self.sampled.values()))

    def save(self, path: str | os.PathLike[str], model_blob: bytes = b"") -> Path:
        """Write the reduction (and optionally a pickled model) to one ``.npz`` file, atomically.

        Returns
        -------
        Path
            The file written.
        """
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {
            "format": np.array(FILE_FORMAT),
            "offset": self.offset,
            "structure_basis": self.structure_basis,
            "cavity_basis": self.cavity_basis,
            "groups": np.array(list(self.sampled), dtype=str),
            "info": np.array(json.dumps(dict(self.info), default=str)),
            "form": np.array(self.form),
            "model": np.frombuffer(model_blob, dtype=np.uint8),
        }
        for name, (elements, weights) in self.sampled.items():
            arrays[f"elements__{name}"] = np.asarray(elements, dtype=np.int64)
            arrays[f"weights__{name}"] = np.asarray(weights, dtype=np.float64)
        partial = target.with_name(f".{target.stem}.partial.npz")
        np.savez(partial, **arrays)
        os.replace(partial, target)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> tuple[Reduction, bytes]:
        """Read a file written by :meth:`save`: the reduction and the model blob.

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        ValueError
            If it is not a reduction file of this format, or names an unknown sampling form.
        """
        source = Path(path)
        if not source.is_file():
            raise FileNotFoundError(f"reduction file {source} does not exist")
        with np.load(source, allow_pickle=False) as data:
            if "format" not in data or str(data["format"]) != FILE_FORMAT:
                raise ValueError(f"{source} is not a {FILE_FORMAT} file")
            sampled = {
                str(name): (data[f"elements__{name}"], data[f"weights__{name}"])
                for name in data["groups"]
            }
            form = str(data["form"]) if "form" in data else "increment"
            if form not in SAMPLING_FORMS:
                raise ValueError(
                    f"{source}: form = {form!r} must be one of {SAMPLING_FORMS} (a file written "
                    "by a newer tiremodels?)"
                )
            reduction = cls(
                offset=data["offset"],
                structure_basis=data["structure_basis"],
                cavity_basis=data["cavity_basis"],
                sampled=sampled,
                info=json.loads(str(data["info"])),
                form=form,
            )
            blob = data["model"].tobytes()
        return reduction, blob


@dataclass(frozen=True)
class ReducedState(LoadedState):
    """A converged reduced state; ``u`` is the reconstructed displacement, ``q`` its coordinates."""

    q: FloatArray | None = None


class _Part(NamedTuple):
    name: str
    elements: IntArray
    basis: FloatArray  # (ne, n_dof_e, k): V at the element dofs
    weighted: FloatArray  # (ne * n_dof_e, k): xi_e V_e, stacked


#: Element kinds whose force is linear in the displacement: projected exactly, never sampled.
LINEAR_KINDS = ("spring",)


class ProjectedForces:
    """The reduced internal force ``f_r(q)`` and tangent ``K_r(q)`` over the sampled elements.

    With ``u = u_ref + V q``, in the ``"increment"`` form

        f_r(q) = V^T r(u_ref) + sum_e xi_e V_e^T (r_e(u) - r_e(u_ref)) + K_lin q

    over the sampled elements of the nonlinear groups (ECSW weights ``xi`` trained on the force
    increments, :func:`~tiremodels.mor.ecsw.training_matrix` with ``reference``), and the exact
    projection ``K_lin = V^T K V`` of the linear groups (:data:`LINEAR_KINDS`). In the
    ``"remainder"`` form the linear part of every group about ``u_ref`` is projected exactly
    and the sampled elements carry only the nonlinear remainder (weights trained with
    ``linearised=True``):

        f_r(q) = V^T r(u_ref) + V^T K(u_ref) V q
                 + sum_e xi_e V_e^T (r_e(u) - r_e(u_ref) - K_e(u_ref) V_e q)

    The remainder vanishes where the tire deforms little from ``u_ref``, away from the contact
    patch, so far fewer elements are sampled; the tangent at ``u_ref`` is exact. Both forms
    evaluate ``sum_e xi_e V_e^T r_e(u)`` online, plus a constant vector and a constant
    ``(k, k)`` matrix: ``V^T r(u_ref)`` comes from one full residual, ``V^T K(u_ref) V`` from
    one full tangent.

    Parameters
    ----------
    assembler : Assembler
        The full model's element groups.
    basis : ndarray, shape (n_dofs, k)
        ``V``.
    sampled : Mapping[str, tuple[ndarray, ndarray]]
        Sampled elements and weights per nonlinear group; a nonlinear group not listed is
        evaluated on all its elements.
    reference : ndarray, shape (n_dofs,)
        ``u_ref`` [m].
    compiled : bool, optional
        Evaluate the residual without tangent (the Newton iterations that reuse a tangent) with
        the compiled kernels of :mod:`tiremodels.fe.compiled` for the groups they cover
        (default); False keeps the NumPy kernels throughout. Both give the same residual to
        round-off; the tangent always comes from the NumPy kernels.
    form : {"increment", "remainder"}, optional
        What the weights were trained on (:attr:`Reduction.form`).
    """

    def __init__(
        self,
        assembler: Assembler,
        basis: FloatArray,
        sampled: Mapping[str, tuple[IntArray, FloatArray]],
        reference: FloatArray,
        *,
        compiled: bool = True,
        form: SamplingForm = "increment",
    ) -> None:
        if form not in SAMPLING_FORMS:
            raise ValueError(f"form = {form!r} must be one of {SAMPLING_FORMS}")
        self.assembler = assembler
        self.compiled = compiled
        self.form = form
        self._fast: _CompiledPart | None = None
        self._pattern: _TangentPattern | None = None
        self.size = k = int(basis.shape[1])
        self.basis = basis
        self.reference = reference
        self.linear = np.zeros((k, k))
        self.sampled_weights: dict[str, FloatArray] = {}
        parts = []
        for name, group in assembler.groups.items():
            dofs = assembler.mesh.element_dofs(group.block)
            if group.kind in LINEAR_KINDS:
                arrays = assembler.element_arrays(name, reference)
                assert arrays.tangent is not None
                local = basis[dofs]
                self.linear += local.reshape(-1, k).T @ np.matmul(arrays.tangent, local).reshape(
                    -1, k
                )
                continue
            if name in sampled:
                elements = np.asarray(sampled[name][0], dtype=np.int64)
                weights = np.asarray(sampled[name][1], dtype=np.float64)
            else:
                elements = np.arange(assembler.n_elements(name), dtype=np.int64)
                weights = np.ones(elements.size)
            if elements.size == 0:
                continue
            local = basis[dofs[elements]]
            weighted = (weights[:, None, None] * local).reshape(-1, k)
            parts.append(_Part(name, elements, local, weighted))
            self.sampled_weights[name] = weights
        self.parts = tuple(parts)
        self._linear_groups = self.linear
        self.correction, self.linear = self._affine(assembler)
        # the constant and matrix of the last other assembler (a scaled inflation pressure),
        # kept while the caller hands the same object again (a full residual, and in the
        # remainder form a full tangent and V^T K V, per assembler, not per evaluation)
        self._other: tuple[Assembler, tuple[FloatArray, FloatArray]] | None = None

    def _affine(self, assembler: Assembler) -> tuple[FloatArray, FloatArray]:
        """The constant vector and matrix added to the sampled sum, for the given groups.

        ``c = V^T r(u_ref) - sum_e xi_e V_e^T r_e(u_ref)`` and, in the increment form,
        ``K_lin``; in the remainder form ``V^T K(u_ref) V - sum_e xi_e V_e^T K_e(u_ref) V_e``.
        """
        remainder = self.form == "remainder"
        full = assembler.assemble(self.reference, tangent=remainder)
        sampled, stiffness = self._sampled(self.reference, tangent=remainder, assembler=assembler)
        constant: FloatArray = self.basis.T @ full.residual - sampled
        if not remainder:
            return constant, self._linear_groups
        assert full.tangent is not None
        exact = self.basis.T @ np.asarray(full.tangent @ self.basis)
        linear: FloatArray = exact - stiffness
        return constant, linear

    @property
    def n_elements(self) -> int:
        """Elements evaluated online."""
        return int(sum(part.elements.size for part in self.parts))

    def __call__(
        self, q: FloatArray, *, tangent: bool = True, assembler: Assembler | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Reduced residual [N] and tangent [N/m] at the reduced coordinates ``q``.

        With another ``assembler`` (e.g. a scaled inflation pressure) the constant
        ``V^T r(u_ref) - sum_e xi_e V_e^T r_e(u_ref)`` is computed anew for it, and in the
        remainder form the matrix ``V^T K(u_ref) V - sum_e xi_e V_e^T K_e(u_ref) V_e`` too:
        once per assembler object, kept while the same one comes again.
        """
        if not tangent and assembler is None and self.compiled:
            return self._compiled_residual(q) + self.correction + self.linear @ q, self.linear
        u = self.reference + self.basis @ q
        residual, stiffness = self._sampled(u, tangent=tangent, assembler=assembler)
        if assembler is None:
            constant, linear = self.correction, self.linear
        else:
            if self._other is None or self._other[0] is not assembler:
                self._other = (assembler, self._affine(assembler))
            constant, linear = self._other[1]
        return residual + constant + linear @ q, stiffness + linear

    def _compiled_residual(self, q: FloatArray) -> FloatArray:
        """``sum_e xi_e V_e^T r_e(u_ref + V q)``: compiled groups in one call, the rest in NumPy."""
        if self._fast is None:
            self._fast = _CompiledPart.build(self)
        fast = self._fast
        u_rows = (fast.reference + fast.basis @ q)[fast.unique_of_row]
        weighted_rows = fast.weights * fast.kernels(u_rows)
        gathered = np.bincount(fast.unique_of_row, weighted_rows, fast.reference.size)
        residual: FloatArray = fast.basis.T @ gathered
        if fast.others:
            u = self.reference + self.basis @ q
            for part in fast.others:
                arrays = self.assembler.element_arrays(part.name, u, part.elements, tangent=False)
                residual = residual + part.weighted.T @ arrays.residual.ravel()
        return residual

    def _sampled(
        self, u: FloatArray, *, tangent: bool, assembler: Assembler | None
    ) -> tuple[FloatArray, FloatArray]:
        groups = self.assembler if assembler is None else assembler
        k = self.size
        residual = np.zeros(k)
        blocks = []
        for part in self.parts:
            arrays = groups.element_arrays(part.name, u, part.elements, tangent=tangent)
            residual += part.weighted.T @ arrays.residual.ravel()
            if tangent:
                assert arrays.tangent is not None
                blocks.append(self.sampled_weights[part.name][:, None, None] * arrays.tangent)
        if not tangent:
            return residual, np.zeros((k, k))
        return residual, self._projected_tangent(blocks)

    def _projected_tangent(self, blocks: list[FloatArray]) -> FloatArray:
        """``V_u^T K_w V_u``: the weighted element tangents assembled on the dofs they use.

        Assembling first (a sparse matrix on the used dofs, then two products) costs about
        ``2 k nnz + 2 k^2 n_used`` flops against ``2 k^2 n_dof,e`` per element element by
        element: several times less where neighbouring sampled elements share their nodes.
        """
        pattern = self._tangent_pattern()
        data = np.bincount(pattern.entry, np.concatenate([b.ravel() for b in blocks]), pattern.nnz)
        matrix = sp.csr_matrix((data, pattern.indices, pattern.indptr), shape=pattern.shape)
        stiffness: FloatArray = pattern.basis.T @ np.asarray(matrix @ pattern.basis)
        return stiffness

    def _tangent_pattern(self) -> _TangentPattern:
        if self._pattern is None:
            dofs = [
                self.assembler.mesh.element_dofs(self.assembler.groups[part.name].block)[
                    part.elements
                ]
                for part in self.parts
            ]
            used, local = np.unique(np.concatenate([d.ravel() for d in dofs]), return_inverse=True)
            n = used.size
            keys, start = [], 0
            for d in dofs:
                block = local[start : start + d.size].reshape(d.shape)
                start += d.size
                rows = np.repeat(block, d.shape[1], axis=1)
                cols = np.tile(block, (1, d.shape[1]))
                keys.append((rows * n + cols).ravel())
            unique, entry = np.unique(np.concatenate(keys), return_inverse=True)
            rows = unique // n
            indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))])
            self._pattern = _TangentPattern(
                entry.astype(np.int64),
                (unique % n).astype(np.int32),
                indptr.astype(np.int32),
                (n, n),
                int(unique.size),
                np.ascontiguousarray(self.basis[used]),
            )
        return self._pattern


class _TangentPattern(NamedTuple):
    """Where every weighted element-tangent entry lands in the CSR matrix on the used dofs."""

    entry: IntArray  # (sum ne n_dof_e^2,): position in the CSR data of every entry
    indices: NDArray[np.int32]
    indptr: NDArray[np.int32]
    shape: tuple[int, int]
    nnz: int
    basis: FloatArray  # (n_used, k): V on the used dofs


@dataclass(frozen=True, eq=False)
class _CompiledPart:
    """The sampled elements of the compiled groups, with ``V``, ``u_ref`` and ``xi`` per row."""

    kernels: CompiledResiduals
    basis: FloatArray  # (n_used, k): V at the dofs the sampled elements use
    reference: FloatArray  # (n_used,): u_ref there
    unique_of_row: IntArray  # (n_rows,): used-dof index of every stacked element dof
    weights: FloatArray  # (n_rows,): xi_e of every stacked element dof
    others: tuple[_Part, ...]  # parts without a compiled kernel (NumPy)

    @classmethod
    def build(cls, forces: ProjectedForces) -> _CompiledPart:
        groups = forces.assembler.groups
        fast = [part for part in forces.parts if compilable(groups[part.name])]
        others = tuple(part for part in forces.parts if not compilable(groups[part.name]))
        kernels = CompiledResiduals(forces.assembler, {part.name: part.elements for part in fast})
        logger.debug(
            "reduced force: %d sampled elements through the %s kernels, %d groups in NumPy",
            sum(part.elements.size for part in fast), kernels.backend, len(others),
        )  # fmt: skip
        weights = [
            np.repeat(forces.sampled_weights[part.name], part.basis.shape[1]) for part in fast
        ]
        used, unique_of_row = np.unique(kernels.dofs, return_inverse=True)
        return cls(
            kernels,
            np.ascontiguousarray(forces.basis[used]),
            forces.reference[used],
            unique_of_row.astype(np.int64),
            np.concatenate(weights) if weights else np.zeros(0),
            others,
        )


class _ReusedTangent:
    """The reduced structural force with its tangent kept between evaluations (modified Newton).

    The first evaluation of a road run computes the hyper-reduced tangent at the free-rolling
    state; the others compute the residual only (the compiled kernels) and return the kept
    tangent. The step matrix of a road run is dominated by the mass and by the contact and ALE
    terms, which stay exact, so a kept structural tangent costs a few iterations more and saves
    the element tangents and their projection in each. A step that fails is retried with exact
    tangents in every iteration until it is accepted (the
    :class:`~tiremodels.fe.solvers.TangentReuse` protocol of the integrator), so that cutbacks,
    which would change the time discretisation, happen only where full Newton needs them too;
    the last exact tangent of the retry is kept from then on (keeping the free-rolling one
    instead measured the same). Computing the kept tangent anew after slow steps was tried and
    made the runs slower (decision 0018).
    """

    def __init__(self, forces: ProjectedForces) -> None:
        self.forces = forces
        self.tangent: FloatArray | None = None
        self.evaluations = 0
        self.exact = False  # after a failed step: exact tangents until a step is accepted

    def accepted(self, iterations: int) -> None:
        """A step converged: back to the kept tangent."""
        self.exact = False

    def __call__(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        if self.exact or self.tangent is None:
            residual, self.tangent = self.forces(q)
            self.evaluations += 1
            return residual, self.tangent
        residual, _ = self.forces(q, tangent=False)
        return residual, self.tangent

    def refresh(self) -> bool:
        """A step failed: exact tangents until the next accepted step (True if not already)."""
        retry = not self.exact
        self.exact = True
        return retry


class _RimForce:
    """Internal force [N] on the rim dofs at ``u = u_0 + V q``: the elements touching the rim.

    The axle reaction of every output sample needs it. The touching elements of the groups with
    a compiled kernel are evaluated in one compiled call (``compiled``), the others with the
    NumPy kernels; both give the full model's rim rows to round-off.
    """

    def __init__(self, system: ReducedSystem, *, compiled: bool) -> None:
        full = system.full
        groups = full.assembler.groups
        touching = {name: elements for name, elements in full._touching.items() if elements.size}
        fast = {
            name: elements
            for name, elements in touching.items()
            if compiled and compilable(groups[name])
        }
        linear = {name: e for name, e in touching.items() if groups[name].kind in LINEAR_KINDS}
        # every group named: a group left out of ``Assembler.assemble``'s mapping means all of it
        none = np.zeros(0, dtype=np.int64)
        self.others = {
            name: touching.get(name, none) if name not in fast and name not in linear else none
            for name in groups
        }
        self.any_others = any(elements.size for elements in self.others.values())
        # linear groups (springs): r(u) = r(u_0) + K (u - u_0) exactly, on the rim rows
        self.linear_constant = np.zeros(full.fixed.size)
        self.linear_rows = np.zeros((full.fixed.size, system.V.shape[1]))
        if linear:
            only = {name: linear.get(name, none) for name in groups}
            springs = full.assembler.assemble(system.offset, elements=only)
            assert springs.tangent is not None
            self.linear_constant = springs.residual[full.fixed]
            self.linear_rows = np.asarray(springs.tangent[full.fixed] @ system.V)
        self.system = system
        self.fixed = full.fixed
        self.kernels = CompiledResiduals(full.assembler, fast) if fast else None
        if self.kernels is not None:
            used, self.unique_of_row = np.unique(self.kernels.dofs, return_inverse=True)
            self.basis = np.ascontiguousarray(system.V[used])
            self.reference = system.offset[used]
            position = {int(dof): index for index, dof in enumerate(used)}
            self.fixed_used = np.array([position.get(int(dof), -1) for dof in self.fixed])

    def __call__(self, q: FloatArray) -> FloatArray:
        internal = self.linear_constant + self.linear_rows @ q
        if self.kernels is not None:
            u_rows = (self.reference + self.basis @ q)[self.unique_of_row]
            summed = np.bincount(self.unique_of_row, self.kernels(u_rows), self.reference.size)
            inside = self.fixed_used >= 0
            internal[inside] += summed[self.fixed_used[inside]]
        if self.any_others:
            assembler = self.system.full.assembler
            u = self.system.displacement(q)
            internal += assembler.assemble(u, elements=self.others, tangent=False).residual[
                self.fixed
            ]
        return internal


class _RimRows(NamedTuple):
    """What the axle reaction reads of the rim dofs, kept (not indexed out on every sample)."""

    mass: FloatArray  # (n_fixed, k): (M V)[fixed]
    basis: FloatArray  # (n_fixed, k): V[fixed]
    position: FloatArray  # (n_rim, 2): rim nodes at q = 0 [m]


class _ReducedAle:
    """Projected ALE terms, exact in the spin: ``G ~ Omega``, ``K_Omega, f_cf ~ Omega^2``."""

    def __init__(self, system: TireSystem, basis: FloatArray, offset: FloatArray) -> None:
        G, K, f = system.ale_terms(1.0)
        self.gyroscopic = basis.T @ (G @ basis)
        self.softening = basis.T @ (K @ basis)
        self.load = basis.T @ (K @ offset + f)  # V^T (K_Omega u_0 + f_cf) at Omega = 1
        fixed = system.fixed
        self.fixed_gyroscopic = (G @ basis)[fixed]
        self.fixed_softening = (K @ basis)[fixed]
        self.fixed_load = (K @ offset + f)[fixed]

    def matrices(self, omega: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``V^T G V``, ``V^T K_Omega V`` and ``V^T (K_Omega u_0 + f_cf)`` at ``omega``."""
        return omega * self.gyroscopic, omega**2 * self.softening, omega**2 * self.load


class _ReducedCavity(NamedTuple):
    mass: FloatArray
    stiffness: FloatArray
    coupling: FloatArray  # V_a^T S V_s
    fixed_coupling: FloatArray  # (S^T V_a)[fixed]
    rim_force: FloatArray | None  # R V_a
    density: float
    cavity: Any


class ReducedSystem(SteadyStates):
    """The reduced equations of a :class:`~tiremodels.fetire.system.TireSystem`.

    It offers what the FE tire's rigs use of the full system (``solve_state``,
    ``press_to_load``, ``free_rolling``, ``road_run``, ``structural_tangent``, the contact
    nodes), on the reduced coordinates ``q``; states carry the reconstructed displacement.

    Parameters
    ----------
    full : TireSystem
        The full system of the same mesh and options (its parameters may differ from the
        training ones: the basis and the sampled elements are kept, the operators re-projected).
    reduction : Reduction
        Basis, offset and sampled elements.
    compiled : bool, optional
        Residuals without tangent through the compiled kernels (:class:`ProjectedForces`).
    reuse_tangent : bool, optional
        Road runs keep the hyper-reduced structural tangent between Newton iterations and
        steps, and retry a failed step with exact tangents (:class:`_ReusedTangent`).
    compiled_step : bool, optional
        With ``reuse_tangent``, ``compiled`` and the vertical gap: solve a road run's steps in
        one compiled Newton loop each when Numba is installed
        (:mod:`tiremodels.mor.compiled_step`); steps it cannot take, and runs without Numba,
        go through the Python path.
    """

    def __init__(
        self,
        full: TireSystem,
        reduction: Reduction,
        *,
        compiled: bool = True,
        reuse_tangent: bool = True,
        compiled_step: bool = True,
    ) -> None:
        if reduction.structure_basis.shape[0] != full.n_structure:
            raise ValueError(
                f"the reduction has {reduction.structure_basis.shape[0]} structural dofs, the "
                f"model's mesh {full.n_structure}: it was trained on another mesh or rim"
            )
        if full.options.cavity and reduction.cavity_size == 0:
            raise ValueError("the model has a cavity but the reduction has no cavity basis")
        self.full = full
        self.reduction = reduction
        self.options = full.options
        self.values = full.values
        self.section = full.section
        self.mesh = full.mesh
        self.tire_mesh = full.tire_mesh
        self.X = full.X
        self.contact_nodes = full.contact_nodes
        self.contact_tributary = full.contact_tributary
        self.pressure = full.pressure
        V = reduction.structure_basis
        self.V = V
        self.offset = reduction.offset
        self.n_structure = reduction.structure_size
        self.fixed: IntArray = np.zeros(0, dtype=np.int64)
        self._mass_basis = full.mass @ V
        self.mass: FloatArray = V.T @ self._mass_basis
        self.forces = ProjectedForces(
            full.assembler,
            V,
            reduction.sampled,
            reduction.offset,
            compiled=compiled,
            form=reduction.form,
        )
        self.reuse_tangent = reuse_tangent
        self.compiled_step = compiled_step
        #: The last road run's compiled step solver (None: the Python path throughout).
        self.step_solver: CompiledStepSolver | None = None
        self.ale = _ReducedAle(full, V, self.offset)
        self._build_contact_window()
        self._free: dict[tuple[float, float], LoadedState] = {}
        self._inflated: FloatArray | None = None
        self._damping: tuple[FloatArray, FloatArray] | None = None
        self._rim: _RimForce | None = None
        self._rim_rows_kept: _RimRows | None = None

    # ------------------------------------------------------------------ coordinates

    def displacement(self, q: FloatArray) -> FloatArray:
        """Full displacement ``u_0 + V q`` [m]."""
        return self.offset + self.V @ q

    def coordinates(self, u: FloatArray) -> FloatArray:
        """Reduced coordinates of ``u``: the mass-orthogonal projection ``V^T M (u - u_0)``."""
        return np.asarray(self._mass_basis.T @ (u - self.offset), dtype=np.float64)

    # ------------------------------------------------------------------ contact window

    def _build_contact_window(self) -> None:
        """The window nodes with their surface neighbours as a compact node set."""
        window = self.contact_nodes
        segments = np.asarray(self.mesh.blocks["tread_surface"], dtype=np.int64)
        touching = segments[np.isin(segments, window).any(axis=1)]
        nodes = np.unique(np.concatenate([window, touching.ravel()]))
        local = {int(node): i for i, node in enumerate(nodes)}
        self._window_local = np.array([local[int(n)] for n in window], dtype=np.int64)
        self._segments_local = np.vectorize(local.__getitem__)(touching).astype(np.int64)
        dofs = np.stack([2 * nodes, 2 * nodes + 1], axis=1).ravel()
        self._compact_X = self.X[nodes]
        self._compact_V = self.V[dofs]
        self._compact_offset = self.offset[dofs]
        self._x_rows = 2 * self._window_local  # x rows of the window nodes in the compact dofs
        convective = self.full._convective  # (D u)_x at the window nodes: d u_x / d phi
        rows = 2 * window
        self._window_convective = (convective @ self.V)[rows]  # (D V)_x of the window nodes
        self._convective_basis = np.zeros((dofs.size, self.n_structure))
        self._convective_basis[self._x_rows] = self._window_convective
        self._convective_offset = (convective @ self.offset)[rows]
        self._window_z = self.X[window, 1]
        self._window_Vx = self.V[rows]
        self._window_V = np.concatenate([self._window_Vx, self.V[rows + 1]])  # (2 n_window, k)
        self._window_position = self.X[window] + self.offset.reshape(-1, 2)[window]
        # candidate columns of the factored contact tangent: [V_x; V_z] of the window, transposed
        self._window_columns = np.ascontiguousarray(self._window_V.T)

    def road_contact(
        self,
        road: Road,
        deflection: float,
        *,
        speed: float = 0.0,
        start: float = 0.0,
        reference_height: float = 0.0,
        averaging: float | None = None,
    ) -> RoadContact:
        """The full model's road contact on the compact window node set (reduced radius)."""
        contact = self.full.road_contact(
            road,
            deflection,
            speed=speed,
            start=start,
            reference_height=reference_height,
            averaging=averaging,
            inflated_radius=self.inflated_radius(),
        )
        return dataclasses.replace(contact, nodes=self._window_local, segments=self._segments_local)

    def contact_forces(
        self,
        contact: RoadContact,
        q: FloatArray,
        rate: FloatArray,
        omega: float,
        time: float,
    ) -> tuple[ContactState, FloatArray, FloatArray, FloatArray | None]:
        """Contact state and the reduced force, tangent and velocity tangent (``q``, ``q'``)."""
        u_c = self._compact_offset + self._compact_V @ q
        velocity = np.zeros(u_c.size)
        velocity[self._x_rows] = (
            self._window_Vx @ rate
            + omega * self._window_z
            + omega * (self._window_convective @ q + self._convective_offset)
        )
        state = contact.forces(u_c, self._compact_X, time, velocity=velocity)
        Vc = self._compact_V
        force = Vc.T @ state.residual
        tangent = Vc.T @ np.asarray(state.tangent @ Vc)
        velocity_tangent: FloatArray | None = None
        if state.velocity_tangent is not None:
            velocity_tangent = Vc.T @ np.asarray(state.velocity_tangent @ Vc)
            if omega != 0.0:  # convective slip rate Omega dR/dv D
                tangent = tangent + omega * (
                    Vc.T @ np.asarray(state.velocity_tangent @ self._convective_basis)
                )
        return state, force, tangent, velocity_tangent

    def vertical_contact(
        self,
        contact: RoadContact,
        stiffness: FloatArray,
        q: FloatArray,
        rate: FloatArray,
        omega: float,
        time: float,
        *,
        factored: bool = False,
        columns: FloatArray | None = None,
    ) -> tuple[
        FloatArray, FloatArray | LowRankTangent, FloatArray | LowRankTangent | None, FloatArray
    ]:
        """Reduced vertical-gap contact without sparse matrices (the road-run hot path).

        Projects the per-node terms of :meth:`~tiremodels.fe.contact.RoadContact.vertical_terms`
        with the basis rows of the window nodes: the same force and tangents as
        :meth:`contact_forces`. Returns the force, tangent, velocity tangent and the normal
        forces [N]. With ``factored`` the tangents are
        :class:`~tiremodels.fe.lowrank.LowRankTangent` s ``[V_x; V_z]_on^T R`` (the touching
        nodes' basis rows and a right factor): the integrator then solves its step by the
        Woodbury identity instead of forming the (k, k) products. Their candidate columns are
        ``columns`` (default the window's basis rows transposed, (k, 2 n_window)); a taller
        ``columns`` (an integrator's state with more unknowns after the k coordinates, such as
        the cavity's, on zero rows) gets right factors of its height, zero beyond k.
        """
        n_window = self._window_z.size
        k = q.size
        if columns is not None and not (
            factored
            and columns.shape[0] >= k
            and columns.shape[1:] == self._window_columns.shape[1:]
        ):
            raise ValueError(
                f"columns of shape {columns.shape} need factored=True and a shape (n >= {k}, "
                f"{self._window_columns.shape[1]}): the window's basis rows, then zero rows"
            )
        current = self._window_current(q)
        velocity: FloatArray | None = None
        if contact.friction > 0.0:
            velocity = np.zeros_like(current)
            velocity[:, 0] = (
                self._window_Vx @ rate
                + omega * self._window_z
                + omega * (self._window_convective @ q + self._convective_offset)
            )
        terms = contact.vertical_terms(current, time, stiffness, velocity)
        # nodes off the road carry no force and no tangent: project the touching ones only
        on = np.flatnonzero((terms.normal != 0.0) | (terms.k_zz != 0.0))
        rows = np.concatenate([on, on + n_window])  # the touching nodes' x rows, then z rows
        stacked = self._window_V[rows]  # (2 n_on, k)
        Vx, Vz = stacked[: on.size], stacked[on.size :]
        force = stacked.T @ np.concatenate([terms.r_x[on], terms.r_z[on]])
        # sum_i V_i^T k_i V_i as one product: [Vx; Vz]^T [k_xx Vx + k_xz Vz; k_zx Vx + k_zz Vz]
        width = k if columns is None else columns.shape[0]
        blocks = np.zeros((rows.size, width))  # the right factor, zero beyond the k columns
        x_block, z_block = blocks[: on.size, :k], blocks[on.size :, :k]
        np.multiply(terms.k_xx[on, None], Vx, out=x_block)
        x_block += terms.k_xz[on, None] * Vz
        np.multiply(terms.k_zx[on, None], Vx, out=z_block)
        z_block += terms.k_zz[on, None] * Vz
        velocity_tangent: FloatArray | LowRankTangent | None = None
        damped: FloatArray | None = None
        if terms.slip_damping is not None:
            damped = terms.slip_damping[on, None] * Vx
            if omega != 0.0:  # convective slip rate Omega dR/dv D
                x_block += omega * (terms.slip_damping[on, None] * self._window_convective[on])
        if factored:
            candidates = self._window_columns if columns is None else columns
            factors = LowRankTangent(candidates, rows, blocks)
            if damped is not None:  # on the x rows: the z rows of the right factor are zero
                right = np.zeros((rows.size, width))
                right[: on.size, :k] = damped
                velocity_tangent = LowRankTangent(candidates, rows, right)
            return force, factors, velocity_tangent, terms.normal
        if damped is not None:
            velocity_tangent = Vx.T @ damped
        tangent = stacked.T @ blocks
        return force, tangent, velocity_tangent, terms.normal

    def vertical_normal_forces(
        self, contact: RoadContact, stiffness: FloatArray, q: FloatArray, time: float
    ) -> FloatArray:
        """Normal forces of the window nodes, those of :meth:`vertical_contact` alone.

        Parameters
        ----------
        contact : RoadContact
            The road contact on the window nodes (:meth:`road_contact`).
        stiffness : ndarray, shape (n_window,)
            Node penalty stiffness [N/m].
        q : ndarray, shape (k,)
            Reduced coordinates.
        time : float
            Time [s].

        Returns
        -------
        ndarray, shape (n_window,)
            Normal force of every window node [N], >= 0.
        """
        return contact.vertical_normal_forces(self._window_current(q), time, stiffness)

    def _window_current(self, q: FloatArray) -> FloatArray:
        """``(x, z)`` [m] of the window nodes, one product with the basis rows [V_x; V_z]."""
        n_window = self._window_z.size
        current: FloatArray = self._window_position + (self._window_V @ q).reshape(2, n_window).T
        return current

    # ------------------------------------------------------------------ inflation, damping

    def inflated(self) -> FloatArray:
        """Reduced coordinates of the inflated, unloaded tire at rest (cached)."""
        if self._inflated is None:
            # one assembler per load factor: the forces keep its constant terms by identity
            assemblers: dict[float, Assembler] = {}

            def system(q: FloatArray, factor: float) -> tuple[FloatArray, FloatArray]:
                if factor not in assemblers:
                    assemblers[factor] = self.full.with_pressure(factor)
                return self.forces(q, assembler=assemblers[factor])

            start = self.coordinates(np.zeros(self.full.n_structure))
            self._inflated = load_stepping(system, start, steps=2, tolerance=self.options.tolerance)
        return self._inflated

    def inflated_radius(self) -> float:
        """Radius of the inflated tread surface at the bottom [m]."""
        u = self.displacement(self.inflated())
        nodes = self.contact_nodes
        bottom = nodes[np.argmin(self.X[nodes, 1])]
        return float(-(self.X[bottom, 1] + u[2 * bottom + 1]))

    def damping(self) -> tuple[FloatArray, FloatArray]:
        """Reduced Rayleigh damping ``V^T (alpha M + beta K) V`` and its rows on the rim dofs.

        ``K`` is the tangent at the (reduced) inflated state: hyper-reduced for the projected
        matrix, and from the elements touching the rim for the rim rows (the axle reaction).
        """
        if self._damping is None:
            q = self.inflated()
            _, stiffness = self.forces(q)
            zeta = self.values["damping_ratio"]
            w1, w2 = (2.0 * math.pi * f for f in RAYLEIGH_FREQUENCIES)
            alpha = 2.0 * zeta * w1 * w2 / (w1 + w2)
            beta = 2.0 * zeta / (w1 + w2)
            self.rayleigh = (alpha, beta)
            full = self.full
            touching = full.assembler.assemble(
                self.displacement(q), elements=full._touching, tangent=True
            ).tangent
            assert touching is not None
            fixed_rows = alpha * self._mass_basis[full.fixed] + beta * np.asarray(
                touching[full.fixed] @ self.V
            )
            self._damping = (alpha * self.mass + beta * stiffness, fixed_rows)
        return self._damping

    def damping_ratio_at(self, frequency: float) -> float:
        """Rayleigh damping ratio at a frequency [Hz] (-)."""
        self.damping()
        alpha, beta = self.rayleigh
        w = 2.0 * math.pi * max(frequency, 1e-9)
        return 0.5 * (alpha / w + beta * w)

    def cavity(self, q: FloatArray) -> _ReducedCavity:
        """The cavity on the shape of ``q``, projected on ``V_a`` (with its coupling)."""
        coupled = self.full.cavity(self.displacement(q))
        cavity = coupled.cavity
        Va = self.reduction.cavity_basis
        S = coupled.coupling
        return _ReducedCavity(
            mass=Va.T @ (cavity.mass @ Va),
            stiffness=Va.T @ (cavity.stiffness @ Va),
            coupling=Va.T @ np.asarray(S @ self.V),
            fixed_coupling=np.asarray(S.T @ Va)[self.full.fixed],
            rim_force=None if coupled.rim_force is None else coupled.rim_force @ Va,
            density=cavity.air.density,
            cavity=cavity,
        )

    # ------------------------------------------------------------------ steady states

    def _steady_system(
        self, omega: float, contact: RoadContact | None
    ) -> Callable[[FloatArray], tuple[FloatArray, FloatArray]]:
        _, softening, load = self.ale.matrices(omega)
        zero = np.zeros(self.n_structure)
        vertical = contact is not None and contact.gap == "vertical"
        stiffness = None if contact is None else contact.node_stiffness(self._compact_X)

        def system(q: FloatArray) -> tuple[FloatArray, FloatArray]:
            residual, tangent = self.forces(q)
            residual = residual - softening @ q - load
            tangent = tangent - softening
            if contact is not None:
                if vertical:  # the road run's path: the touching nodes, no sparse matrices
                    assert stiffness is not None
                    force, contact_tangent, _, _ = self.vertical_contact(
                        contact, stiffness, q, zero, omega, 0.0
                    )
                    assert isinstance(contact_tangent, np.ndarray)  # not factored
                else:
                    _, force, contact_tangent, _ = self.contact_forces(contact, q, zero, omega, 0.0)
                residual = residual + force
                tangent = tangent + contact_tangent
            return residual, tangent

        return system

    def solve_state(
        self,
        road: Road,
        deflection: float,
        *,
        omega: float = 0.0,
        speed: float = 0.0,
        start: float = 0.0,
        reference_height: float = 0.0,
        guess: LoadedState | None = None,
    ) -> LoadedState:
        """Static or steady-rolling reduced state (as :meth:`TireSystem.solve_state`)."""
        final = self.road_contact(
            road, deflection, speed=speed, start=start, reference_height=reference_height
        )
        start_q = self.inflated() if guess is None else self._q(guess)
        start_deflection = 0.0 if guess is None else guess.deflection
        start_omega = 0.0 if guess is None else guess.omega

        def ramp(q: FloatArray, factor: float) -> tuple[FloatArray, FloatArray]:
            contact = dataclasses.replace(
                final,
                road_offset=final.road_offset - (1.0 - factor) * (deflection - start_deflection),
            )
            spin = start_omega + factor * (omega - start_omega)
            return self._steady_system(spin, contact)(q)

        q = load_stepping(
            ramp, start_q, steps=3 if guess is None else 1, tolerance=self.options.tolerance
        )
        return self._loaded_state(final, q, deflection, omega, speed)

    def solve_on_road(
        self,
        road: Road,
        deflection: float,
        guess: LoadedState,
        *,
        omega: float,
        speed: float,
        start: float,
        reference_height: float,
        averaging: float | None = None,
    ) -> LoadedState:
        """The steady state over a rough road by a homotopy (as the full model's)."""
        final = self.road_contact(
            road,
            deflection,
            speed=speed,
            start=start,
            reference_height=reference_height,
            averaging=averaging,
        )

        def ramp(q: FloatArray, factor: float) -> tuple[FloatArray, FloatArray]:
            scaled = _ScaledRoad(final.road, reference_height, factor)
            return self._steady_system(omega, dataclasses.replace(final, road=scaled))(q)

        q = load_stepping(ramp, self._q(guess), steps=2, tolerance=self.options.tolerance)
        return self._loaded_state(final, q, deflection, omega, speed)

    def _q(self, state: LoadedState) -> FloatArray:
        if isinstance(state, ReducedState) and state.q is not None:
            return state.q
        return self.coordinates(state.u)

    def _loaded_state(
        self, contact: RoadContact, q: FloatArray, deflection: float, omega: float, speed: float
    ) -> ReducedState:
        zero = np.zeros(self.n_structure)
        state, _, _, _ = self.contact_forces(contact, q, zero, omega, 0.0)
        fx, fz, _ = self._reaction(q, zero, zero, omega)
        return ReducedState(
            self.displacement(q), deflection, omega, speed, state, (fx, fz), contact, q=q
        )

    def time_step(self, sample_rate: float) -> float:
        """As :meth:`TireSystem.time_step`."""
        return self.full.time_step(sample_rate)

    # ------------------------------------------------------------------ axle reaction

    def _reaction(
        self,
        q: FloatArray,
        rate: FloatArray,
        acceleration: FloatArray,
        omega: float,
        pressure: FloatArray | None = None,
        cavity: _ReducedCavity | None = None,
        linear: tuple[FloatArray, FloatArray, sp.csr_matrix] | None = None,
    ) -> tuple[float, float, float]:
        """Axle force ``(Fx, Fz, My)`` from the rim reaction, as the full model's ``_reaction``.

        ``linear = (u_lin, r_rows, K_rows)``: for the linearised structure the internal force on
        the rim rows is ``r_rows + K_rows (u - u_lin)`` (the touching elements at ``u_lin``).
        """
        if linear is None:
            if self._rim is None:
                self._rim = _RimForce(self, compiled=self.forces.compiled)
            internal = self._rim(q)
        else:
            u_lin, r_rows, K_rows = linear
            internal = r_rows + K_rows @ (self.displacement(q) - u_lin)
        _, fixed_damping = self.damping()
        ale = self.ale
        rim = self._rim_rows()
        rows = (
            internal
            + rim.mass @ acceleration
            + fixed_damping @ rate
            + omega * (ale.fixed_gyroscopic @ rate)
            - omega**2 * (ale.fixed_softening @ q + ale.fixed_load)
        )
        air = np.zeros(2)
        if pressure is not None and cavity is not None:
            rows = rows - cavity.fixed_coupling @ pressure
            if cavity.rim_force is not None:
                air = cavity.rim_force @ pressure
        reaction = rows.reshape(-1, 2)
        position = rim.position + (rim.basis @ q).reshape(-1, 2)
        fx = -float(reaction[:, 0].sum()) + float(air[0])
        fz = -float(reaction[:, 1].sum()) + float(air[1])
        my = -float(np.sum(position[:, 1] * reaction[:, 0] - position[:, 0] * reaction[:, 1]))
        return fx, fz, my

    def _rim_rows(self) -> _RimRows:
        """The mass and basis rows of the rim dofs and their reference positions (kept)."""
        if self._rim_rows_kept is None:
            fixed = self.full.fixed
            self._rim_rows_kept = _RimRows(
                np.ascontiguousarray(self._mass_basis[fixed]),
                np.ascontiguousarray(self.V[fixed]),
                self.X[self.full.fixed_nodes] + self.offset[fixed].reshape(-1, 2),
            )
        return self._rim_rows_kept

    # ------------------------------------------------------------------ road run

    def road_run(
        self,
        road: Road,
        speed: float,
        load: float,
        duration: float,
        sample_rate: float,
        start: float = 0.0,
    ) -> RoadRunOutput:
        """The reduced road run (as :meth:`TireSystem.road_run`, same schedule and integrator)."""
        schedule = self.full.run_schedule(road, speed, duration, sample_rate, start)
        h = schedule.step
        free = self.free_rolling(load, speed)
        omega = free.omega
        q_free = self._q(free)
        contact = self.road_contact(
            schedule.road,
            free.deflection,
            speed=speed,
            start=schedule.first,
            reference_height=schedule.level,
            averaging=run_averaging(speed, h),
        )
        k = self.n_structure
        gyroscopic, softening, ale_load = self.ale.matrices(omega)
        damping, _ = self.damping()
        linearised = self.options.structure == "linearised"
        linear: tuple[FloatArray, FloatArray, sp.csr_matrix] | None = None
        if linearised:
            r_lin, K_lin = self.forces(q_free)
            u_lin = self.displacement(q_free)
            rim = self.full.assembler.assemble(u_lin, elements=self.full._touching)
            assert rim.tangent is not None
            fixed = self.full.fixed
            linear = (u_lin, rim.residual[fixed], sp.csr_matrix(rim.tangent[fixed]))

        reused = _ReusedTangent(self.forces) if self.reuse_tangent and not linearised else None

        def structure(q: FloatArray) -> tuple[FloatArray, FloatArray]:
            if linearised:
                return r_lin + K_lin @ (q - q_free), K_lin
            if reused is not None:
                return reused(q)
            return self.forces(q)

        cavity: _ReducedCavity | None = None
        if self.options.cavity:
            cavity = self.cavity(q_free)
            rho = cavity.density
            G_a, K_ga = cavity.cavity.convection(-omega)  # the air swirls with the tire
            Va = self.reduction.cavity_basis
            k_a = Va.shape[1]
            acoustic = (cavity.stiffness + Va.T @ (K_ga @ Va)) / rho
            S = cavity.coupling
            mass = np.block([[self.mass, np.zeros((k, k_a))], [S, cavity.mass / rho]])
            viscous = np.block(
                [
                    [damping + gyroscopic, np.zeros((k, k_a))],
                    [np.zeros((k_a, k)), Va.T @ (G_a @ Va) / rho],
                ]
            )
        else:
            k_a = 0
            S = np.zeros((0, k))
            acoustic = np.zeros((0, 0))
            mass = self.mass
            viscous = damping + gyroscopic
        size = k + k_a
        # the last structural tangent and its step-matrix block: a kept tangent gives the same
        # object again, which lets the integrator form the step matrix's fixed part once
        last: list[Any] = [None, None]

        def internal_matrix(tangent: FloatArray) -> FloatArray:
            """The internal force's tangent on all unknowns, for a structural ``tangent``."""
            matrix = np.zeros((size, size))
            matrix[:k, :k] = tangent
            matrix[:k, :k] -= softening
            if k_a:
                matrix[:k, k:] = -S.T
                matrix[k:, k:] = acoustic
            return matrix

        def internal(z: FloatArray) -> tuple[FloatArray, FloatArray]:
            q = z[:k]
            residual, tangent = structure(q)
            top = residual - softening @ q - ale_load
            if tangent is not last[0]:
                last[:] = [tangent, internal_matrix(tangent)]
            if k_a == 0:
                return top, last[1]
            p = z[k:]
            return np.concatenate([top - S.T @ p, acoustic @ p]), last[1]

        vertical = contact.gap == "vertical"
        node_stiffness = contact.node_stiffness(self._compact_X)
        # the factored tangents' candidate columns, with the cavity's zero rows
        columns = self._window_columns
        if k_a:
            columns = np.zeros((size, self._window_columns.shape[1]))
            columns[:k] = self._window_columns

        def contact_terms(
            q: FloatArray, rate: FloatArray, time: float
        ) -> tuple[FloatArray, Any, Any]:
            if vertical:  # factors on the step's columns (with the cavity's zero rows)
                force, tangent, velocity_tangent, _ = self.vertical_contact(
                    contact, node_stiffness, q, rate, omega, time, factored=True,
                    columns=columns,
                )  # fmt: skip
            else:
                _, force, tangent, velocity_tangent = self.contact_forces(
                    contact, q, rate, omega, time
                )
            return force, tangent, velocity_tangent

        def contact_force(
            z: FloatArray, rate: FloatArray, time: float
        ) -> tuple[FloatArray, Any, Any]:
            force, tangent, velocity_tangent = contact_terms(z[:k], rate[:k], time)
            if k_a == 0:
                return force, tangent, velocity_tangent
            if isinstance(tangent, LowRankTangent):  # already on the padded columns
                return np.concatenate([force, np.zeros(k_a)]), tangent, velocity_tangent
            padded = np.zeros((size, size))
            padded[:k, :k] = tangent
            padded_velocity = None
            if velocity_tangent is not None:
                padded_velocity = np.zeros((size, size))
                padded_velocity[:k, :k] = velocity_tangent
            return np.concatenate([force, np.zeros(k_a)]), padded, padded_velocity

        zero = np.zeros(k)

        def sample(
            time: float, z: FloatArray, rate: FloatArray, acc: FloatArray
        ) -> tuple[float, ...]:
            if step_solver is not None:
                compiled = step_solver.sample(time, z, rate, acc)
                if compiled is not None:
                    return compiled
            q = z[:k]
            fx, fz, my = self._reaction(
                q, rate[:k], acc[:k], omega, z[k:] if k_a else None, cavity, linear
            )
            if vertical:
                normal = self.vertical_normal_forces(contact, node_stiffness, q, time)
            else:
                normal = self.contact_forces(contact, q, zero, 0.0, time)[0].normal_forces
            return fx, fz, my, float(normal.sum())

        step_solver = None
        if vertical and reused is not None and self.compiled_step:
            step_solver = self._step_solver(
                contact, node_stiffness, omega, mass, viscous, internal_matrix, ale_load, h,
                float(schedule.times[-1]), reused,
            )  # fmt: skip
            if step_solver is not None:
                self._attach_rim(step_solver, cavity)
        self.step_solver = step_solver
        values, iterations = schedule.integrate(
            mass,
            viscous,
            internal,
            contact_force,
            np.concatenate([q_free, np.zeros(k_a)]),
            sample,
            self.options,
            tangent_reuse=reused,
            step_solver=step_solver,
        )
        if reused is not None:
            logger.debug("reduced road run: %d structural tangents", reused.evaluations)
        if step_solver is not None:
            logger.debug(
                "reduced road run: %d steps compiled, %d in Python",
                step_solver.steps, step_solver.fallbacks,
            )  # fmt: skip
        return schedule.output(start, speed, values, iterations, free)

    def _step_solver(
        self,
        contact: RoadContact,
        stiffness: FloatArray,
        omega: float,
        mass: FloatArray,
        viscous: FloatArray,
        internal_matrix: Callable[[FloatArray], FloatArray],
        ale_load: FloatArray,
        h: float,
        duration: float,
        kept: _ReusedTangent,
    ) -> CompiledStepSolver | None:
        """The compiled Newton loop of a road run's steps, or None where it does not apply.

        ``internal_matrix(K_s)`` is the road run's tangent of the internal force on all
        unknowns for a structural tangent ``K_s``: with the projected linear part it gives the
        balance's linear matrix, with the kept tangent the step matrix's kept part.
        """
        forces = self.forces
        if not forces.compiled:
            return None
        if forces._fast is None:
            forces._fast = _CompiledPart.build(forces)
        fast = forces._fast
        entry = fast.kernels.c_entry()
        if entry is None or fast.others:
            return None
        k = self.n_structure
        linear = internal_matrix(forces.linear)
        constant = np.zeros(mass.shape[0])
        constant[:k] = forces.correction - ale_load
        alpha_m, alpha_f, beta, gamma = GeneralizedAlpha(self.options.spectral_radius).parameters()
        c_u, c_v = (1.0 - alpha_f) * beta * h * h, (1.0 - alpha_f) * gamma * h
        fixed_part = (1.0 - alpha_m) * mass + c_v * viscous

        def base(tangent: FloatArray) -> FloatArray:
            return fixed_part + c_u * internal_matrix(tangent)

        rows = np.concatenate([self._window_V, self._window_convective])
        return build_step_solver(
            entry=entry, basis_used=fast.basis, reference_used=fast.reference,
            unique_of_row=fast.unique_of_row, weights=fast.weights, mass=mass,
            viscous=viscous, linear=linear, constant=constant, contact=contact,
            stiffness=stiffness, position=self._window_position, rows=rows,
            window_z=self._window_z, convective_offset=self._convective_offset, omega=omega,
            scheme=(alpha_m, alpha_f, beta, gamma), h=h, duration=duration,
            tolerance=self.options.tolerance, kept=kept, base=base,
        )  # fmt: skip

    def _attach_rim(self, solver: CompiledStepSolver, cavity: _ReducedCavity | None) -> None:
        """Compiled output samples for ``solver`` when the rim elements all have a C kernel."""
        if self._rim is None:
            self._rim = _RimForce(self, compiled=self.forces.compiled)
        rim = self._rim
        entry = None if rim.kernels is None else rim.kernels.c_entry()
        if entry is None or rim.any_others:
            return
        rows = self._rim_rows()
        n_fixed = self.full.fixed.size
        k_a = 0 if cavity is None else cavity.mass.shape[0]
        coupling = np.zeros((n_fixed, k_a)) if cavity is None else cavity.fixed_coupling
        air = np.zeros((2, k_a))
        if cavity is not None and cavity.rim_force is not None:
            air = cavity.rim_force
        attach_rim(
            solver, entry=entry, basis_used=rim.basis, reference_used=rim.reference,
            unique_of_row=rim.unique_of_row, fixed_used=rim.fixed_used,
            linear_constant=rim.linear_constant, linear_rows=rim.linear_rows,
            mass_rows=rows.mass, damping_rows=self.damping()[1],
            gyroscopic_rows=self.ale.fixed_gyroscopic, softening_rows=self.ale.fixed_softening,
            load=self.ale.fixed_load, coupling_rows=coupling, air=air, basis_rows=rows.basis,
            position=rows.position,
        )  # fmt: skip

    # ------------------------------------------------------------------ modes

    def structural_tangent(self, state: LoadedState | None) -> FloatArray:
        """Reduced tangent at a state [N/m]: structure, ``-K_Omega`` and the contact."""
        if state is None:
            return self.forces(self.inflated())[1]
        q = self._q(state)
        _, tangent = self.forces(q)
        _, softening, _ = self.ale.matrices(state.omega)
        contact = np.zeros_like(tangent)
        if state.road_contact is not None:
            zero = np.zeros(self.n_structure)
            _, _, contact, _ = self.contact_forces(state.road_contact, q, zero, state.omega, 0.0)
        result: FloatArray = tangent - softening + contact
        return result

    def mode_shapes(self, shapes: NDArray[Any]) -> NDArray[Any]:
        """Reduced mode shapes as full displacements (``V phi``)."""
        return cast(NDArray[Any], self.V @ shapes)
