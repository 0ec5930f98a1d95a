"""Global assembly of element kernels, optionally over an element subset with weights.

The full model calls :meth:`Assembler.assemble` with no subset; a hyper-reduced model (ECSW, MEM)
passes the sampled elements of every group and their non-negative weights. Both call the same
kernels of :mod:`tiremodels.fe.elements`, so the reduced residual is exactly
``sum_e w_e r_e(u)`` over the sampled elements. Scatter indices into a fixed CSR pattern are
computed once per :class:`Assembler`. Equations: ``docs/theory/fe_core.md``, section 5.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, Literal, NamedTuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from tiremodels._validation import require_choice, require_positive
from tiremodels.fe.elements import (
    ElementArrays,
    Formulation,
    Quad4Reference,
    line2_inflated_membrane,
    line2_pressure,
    line2_spring,
    line2_truss,
    quad4_internal,
    quad4_mass,
    quad4_reference,
)
from tiremodels.fe.materials import Material
from tiremodels.fe.mesh import Mesh

__all__ = ["Assembled", "Assembler", "ElementGroup", "GroupKind", "select_elements"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
GroupKind = Literal["solid", "truss", "pressure", "spring", "membrane"]

_BLOCK_KIND_OF_GROUP = {
    "solid": "quad4",
    "truss": "line2",
    "pressure": "line2",
    "spring": "line2",
    "membrane": "line2",
}


@dataclasses.dataclass(frozen=True)
class ElementGroup:
    """One kernel applied to one mesh block, with its parameters.

    Parameters
    ----------
    name : str
        Group name, the key of ``elements`` and ``weights`` in :meth:`Assembler.assemble`.
    block : str
        Mesh block the group acts on.
    kind : {"solid", "truss", "pressure", "spring", "membrane"}
        ``"solid"``: :func:`~tiremodels.fe.elements.quad4_internal` on a quad4 block (needs
        ``material``); ``"truss"``: :func:`~tiremodels.fe.elements.line2_truss` on a line2 block
        (needs ``axial_stiffness``); ``"pressure"``: follower
        :func:`~tiremodels.fe.elements.line2_pressure` on a line2 block (needs ``pressure``);
        ``"spring"``: linear :func:`~tiremodels.fe.elements.line2_spring` (needs
        ``axial_stiffness`` and ``transverse_stiffness``); ``"membrane"``: inflated sidewall
        strips :func:`~tiremodels.fe.elements.line2_inflated_membrane` (needs ``pressure``,
        ``arc_length`` and ``depth``; ``offset`` optional).
    material : Material, optional
        Solid material.
    thickness : float
        Out-of-plane thickness [m] (solid and pressure groups).
    axial_stiffness : float or array_like, optional
        Truss EA [N], scalar or one per block element.
    prestrain : float or array_like
        Truss prestrain (Green strain, > 0 pretension) [-].
    pressure : float or array_like, optional
        Pressure [Pa], scalar or one per block element; > 0 pushes along the left normal of each
        segment.
    formulation : {"fbar", "full"}
        Solid formulation.
    transverse_stiffness : float or array_like, optional
        Spring rate across the element [N/m] (spring groups; ``axial_stiffness`` is along it).
    arc_length : float or array_like, optional
        Membrane meridian length [m] (membrane groups).
    depth : float or array_like, optional
        Circumferential membrane length per element [m] (membrane groups).
    offset : float or array_like
        Out-of-plane offset of the membrane ends [m] (membrane groups).
    """

    name: str
    block: str
    kind: GroupKind
    material: Material | None = None
    thickness: float = 1.0
    axial_stiffness: float | FloatArray | None = None
    prestrain: float | FloatArray = 0.0
    pressure: float | FloatArray | None = None
    formulation: Formulation = "fbar"
    transverse_stiffness: float | FloatArray | None = None
    arc_length: float | FloatArray | None = None
    depth: float | FloatArray | None = None
    offset: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        require_choice("kind", self.kind, _BLOCK_KIND_OF_GROUP)
        require_choice("formulation", self.formulation, ("full", "fbar"))
        require_positive("thickness", self.thickness, "m")
        needed = {
            "solid": ("material",),
            "truss": ("axial_stiffness",),
            "pressure": ("pressure",),
            "spring": ("axial_stiffness", "transverse_stiffness"),
            "membrane": ("pressure", "arc_length", "depth"),
        }[self.kind]
        for name in needed:
            if getattr(self, name) is None:
                raise ValueError(f"group {self.name!r} of kind {self.kind!r} needs {name}")


class Assembled(NamedTuple):
    """Global residual, tangent and energy.

    Attributes
    ----------
    residual : ndarray, shape (n_dofs,)
        Internal minus external force [N].
    tangent : scipy.sparse.csr_matrix or None
        d residual / d u [N/m] on the fixed pattern of all groups (unselected entries are 0).
    energy : float
        Weighted stored energy of the solid, truss, spring and membrane groups [J] (follower
        pressure has none; the membrane energy is minus the pressure work).
    """

    residual: FloatArray
    tangent: sp.csr_matrix | None
    energy: float


def select_elements(
    name: str,
    count: int,
    elements: Mapping[str, ArrayLike] | None,
    weights: Mapping[str, ArrayLike] | None,
) -> tuple[IntArray, FloatArray]:
    """The selected element indices of a group and their weights (all, weight 1, by default).

    Parameters
    ----------
    name : str
        Group (or block) name, the key into ``elements`` and ``weights``.
    count : int
        Number of elements of the group.
    elements, weights : Mapping, optional
        Element subsets and their weights by name (hyper-reduction).

    Raises
    ------
    ValueError
        If an index is out of range or the weights do not match the selection.
    """
    if elements is not None and name in elements:
        selected = np.asarray(elements[name], dtype=np.int64).reshape(-1)
        if selected.size and (selected.min() < 0 or selected.max() >= count):
            raise ValueError(f"elements[{name!r}] must lie in [0, {count - 1}]")
    else:
        selected = np.arange(count, dtype=np.int64)
    if weights is not None and name in weights:
        w = np.asarray(weights[name], dtype=np.float64).reshape(-1)
        if w.shape != selected.shape:
            raise ValueError(
                f"weights[{name!r}] has {w.size} entries, the selection has {selected.size}"
            )
    else:
        w = np.ones(selected.size)
    return selected, w


class Assembler:
    """Assemble element groups of a mesh into global vectors and sparse matrices.

    Parameters
    ----------
    mesh : Mesh
        The mesh; node ``i`` has dofs ``2 i`` (x) and ``2 i + 1`` (z).
    groups : Sequence[ElementGroup]
        Kernels and the blocks they act on; names must be unique.

    Raises
    ------
    ValueError
        If a group names an unknown block, a block of the wrong kind, repeats a name or has
        per-element parameters of the wrong length.
    """

    def __init__(self, mesh: Mesh, groups: Sequence[ElementGroup]) -> None:
        self.mesh = mesh
        self.groups: Mapping[str, ElementGroup] = {}
        groups_by_name: dict[str, ElementGroup] = {}
        for group in groups:
            if group.name in groups_by_name:
                raise ValueError(f"group name {group.name!r} is used twice")
            _check_group(mesh, group)
            groups_by_name[group.name] = group
        self.groups = groups_by_name
        self._dofs: dict[str, IntArray] = {
            name: mesh.element_dofs(g.block) for name, g in groups_by_name.items()
        }
        self._coords: dict[str, FloatArray] = {
            name: mesh.nodes[mesh.blocks[g.block]] for name, g in groups_by_name.items()
        }
        # reference gradients of each solid group, made on first use: they depend on the mesh
        # only (a fifth of a quad evaluation's cost); copies made by with_group share them
        self._quad_reference: dict[str, Quad4Reference] = {}
        self._build_pattern()

    def with_group(self, name: str, **changes: Any) -> Assembler:
        """A copy with one group's parameters changed, sharing the precomputed scatter indices.

        Parameters
        ----------
        name : str
            Group to change.
        **changes
            Fields of :class:`ElementGroup` to replace (for example ``pressure=2.5e5`` [Pa] or
            ``material=...``); ``name``, ``block`` and ``kind`` cannot change.

        Returns
        -------
        Assembler
            The new assembler; ``self`` is unchanged.
        """
        if name not in self.groups:
            raise ValueError(f"group {name!r} not in {sorted(self.groups)}")
        fixed = {"name", "block", "kind"} & set(changes)
        if fixed:
            raise ValueError(f"with_group cannot change {sorted(fixed)} (build a new Assembler)")
        group = dataclasses.replace(self.groups[name], **changes)
        _check_group(self.mesh, group)
        new = copy.copy(self)
        new.groups = {**self.groups, name: group}
        return new

    def _build_pattern(self) -> None:
        """CSR pattern of all groups and, per group, each element entry's position in it."""
        n = self.mesh.n_dofs
        keys = []
        for dofs in self._dofs.values():
            rows = np.repeat(dofs, dofs.shape[1], axis=1)
            cols = np.tile(dofs, (1, dofs.shape[1]))
            keys.append((rows * n + cols).reshape(-1))
        all_keys = np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64)
        unique, inverse = np.unique(all_keys, return_inverse=True)
        rows = unique // n
        self._indices = (unique % n).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(
            np.int32
        )
        self._positions: dict[str, IntArray] = {}
        start = 0
        for name, dofs in self._dofs.items():
            size = dofs.shape[0] * dofs.shape[1] ** 2
            self._positions[name] = inverse[start : start + size].reshape(dofs.shape[0], -1)
            start += size

    @property
    def n_dofs(self) -> int:
        """Number of global dofs."""
        return self.mesh.n_dofs

    @property
    def nnz(self) -> int:
        """Number of stored entries of the global tangent pattern."""
        return int(self._indices.size)

    def n_elements(self, group: str) -> int:
        """Number of elements of a group."""
        return int(self._dofs[group].shape[0])

    def _selection(
        self,
        name: str,
        elements: Mapping[str, ArrayLike] | None,
        weights: Mapping[str, ArrayLike] | None,
    ) -> tuple[IntArray, FloatArray]:
        return select_elements(name, self.n_elements(name), elements, weights)

    def element_arrays(
        self,
        group: str,
        u: ArrayLike,
        elements: ArrayLike | None = None,
        *,
        tangent: bool = True,
    ) -> ElementArrays:
        """Unweighted kernel output of one group for the given elements (all by default).

        Parameters
        ----------
        group : str
            Group name.
        u : array_like, shape (n_dofs,)
            Global displacement [m].
        elements : array_like of int, optional
            Element indices within the group's block.
        tangent : bool, optional
            Compute element tangents.

        Returns
        -------
        ElementArrays
            Residuals [N], tangents [N/m] and energies [J] of the selected elements, in order
            (hyper-reduction training uses these per-element contributions).
        """
        g = self.groups[group]
        displacement = np.asarray(u, dtype=np.float64)
        if displacement.shape != (self.n_dofs,):
            raise ValueError(f"u has shape {displacement.shape}, expected ({self.n_dofs},)")
        selected = np.arange(self.n_elements(group)) if elements is None else np.asarray(elements)
        dofs = self._dofs[group][selected]
        coords = self._coords[group][selected]
        ue = displacement[dofs].reshape(coords.shape)
        if g.kind == "solid":
            assert g.material is not None
            reference = self._quad_reference.get(group)
            if reference is None:
                reference = quad4_reference(self._coords[group])
                self._quad_reference[group] = reference
            return quad4_internal(
                coords, ue, g.material, g.thickness, g.formulation, tangent=tangent,
                reference=reference if elements is None else reference.take(selected),
            )  # fmt: skip
        if g.kind == "truss":
            assert g.axial_stiffness is not None
            return line2_truss(
                coords,
                ue,
                _take(g.axial_stiffness, selected),
                _take(g.prestrain, selected),
                tangent=tangent,
            )
        if g.kind == "spring":
            assert g.axial_stiffness is not None and g.transverse_stiffness is not None
            return line2_spring(
                coords,
                ue,
                _take(g.axial_stiffness, selected),
                _take(g.transverse_stiffness, selected),
                tangent=tangent,
            )
        assert g.pressure is not None
        if g.kind == "membrane":
            assert g.arc_length is not None and g.depth is not None
            return line2_inflated_membrane(
                coords,
                ue,
                _take(g.pressure, selected),
                _take(g.arc_length, selected),
                _take(g.depth, selected),
                _take(g.offset, selected),
                tangent=tangent,
            )
        residual, K = line2_pressure(coords, ue, _take(g.pressure, selected), g.thickness)
        return ElementArrays(residual, K if tangent else None, np.zeros(selected.size))

    def assemble(
        self,
        u: ArrayLike,
        elements: Mapping[str, ArrayLike] | None = None,
        weights: Mapping[str, ArrayLike] | None = None,
        tangent: bool = True,
    ) -> Assembled:
        """Residual, tangent and energy, summed over the selected elements with weights.

        Parameters
        ----------
        u : array_like, shape (n_dofs,)
            Global displacement [m].
        elements : Mapping[str, array_like of int], optional
            Element indices per group name; a group not in the mapping uses all its elements
            (pass an empty array to skip a group). Default: every element of every group.
        weights : Mapping[str, array_like of float], optional
            Weight per selected element, aligned with ``elements[name]``; default 1.
        tangent : bool, optional
            Assemble the sparse tangent.

        Returns
        -------
        Assembled
            ``residual = sum_e w_e r_e(u)`` [N], its tangent [N/m] (CSR on the full pattern) and
            ``energy = sum_e w_e Pi_e(u)`` [J].
        """
        residual = np.zeros(self.n_dofs)
        data = np.zeros(self.nnz) if tangent else None
        energy = 0.0
        for name in self.groups:
            selected, w = self._selection(name, elements, weights)
            if selected.size == 0:
                continue
            arrays = self.element_arrays(name, u, selected, tangent=tangent)
            dofs = self._dofs[name][selected]
            residual += np.bincount(
                dofs.ravel(), weights=(w[:, None] * arrays.residual).ravel(), minlength=self.n_dofs
            )
            energy += float(w @ arrays.energy)
            if data is not None and arrays.tangent is not None:
                data += np.bincount(
                    self._positions[name][selected].ravel(),
                    weights=(w[:, None, None] * arrays.tangent).ravel(),
                    minlength=self.nnz,
                )
        return Assembled(residual, None if data is None else self._csr(data), energy)

    def mass_matrix(
        self,
        elements: Mapping[str, ArrayLike] | None = None,
        weights: Mapping[str, ArrayLike] | None = None,
    ) -> sp.csr_matrix:
        """Consistent mass matrix of the solid groups [kg], with the same subset rules.

        Line groups (truss, pressure, spring, membrane) carry no mass (rebar mass belongs in the
        rubber density).

        Parameters
        ----------
        elements, weights : Mapping, optional
            As in :meth:`assemble`.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (n_dofs, n_dofs)
            Mass matrix on the tangent pattern.
        """
        data = np.zeros(self.nnz)
        for name, g in self.groups.items():
            if g.kind != "solid":
                continue
            assert g.material is not None
            selected, w = self._selection(name, elements, weights)
            if selected.size == 0:
                continue
            mass = quad4_mass(self._coords[name][selected], g.material.density, g.thickness)
            data += np.bincount(
                self._positions[name][selected].ravel(),
                weights=(w[:, None, None] * mass).ravel(),
                minlength=self.nnz,
            )
        return self._csr(data)

    def _csr(self, data: FloatArray) -> sp.csr_matrix:
        return sp.csr_matrix(
            (data, self._indices.copy(), self._indptr.copy()), shape=(self.n_dofs, self.n_dofs)
        )


def _check_group(mesh: Mesh, group: ElementGroup) -> None:
    if group.block not in mesh.blocks:
        raise ValueError(
            f"group {group.name!r}: block {group.block!r} not in mesh "
            f"(blocks {sorted(mesh.blocks)})"
        )
    wanted = _BLOCK_KIND_OF_GROUP[group.kind]
    if mesh.block_kinds[group.block] != wanted:
        raise ValueError(
            f"group {group.name!r} of kind {group.kind!r} needs a {wanted} block, "
            f"block {group.block!r} is {mesh.block_kinds[group.block]}"
        )
    ne = mesh.blocks[group.block].shape[0]
    fields = ("axial_stiffness", "prestrain", "pressure", "transverse_stiffness")
    for field in (*fields, "arc_length", "depth", "offset"):
        value = getattr(group, field)
        if value is not None and np.ndim(value) != 0 and np.shape(value) != (ne,):
            raise ValueError(
                f"group {group.name!r}: {field} has shape {np.shape(value)}, "
                f"expected a scalar or ({ne},)"
            )


def _take(value: float | FloatArray, selected: IntArray) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    return array if array.ndim == 0 else array[selected]
