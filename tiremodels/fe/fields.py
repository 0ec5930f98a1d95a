"""From an FE model to exportable fields: its mesh, element stresses and nodal pressures.

The pieces :mod:`tiremodels.fields` writes to ParaView, computed from the FE core's objects:
:func:`field_mesh` (the blocks an :class:`~tiremodels.fe.assembly.Assembler` gives stiffness
to), :func:`cauchy_stress` (the Cauchy stress of every solid element at a displacement) and
:func:`nodal_pressure` (contact forces spread over tributary areas). Equations:
``docs/theory/fe.md``, section 14.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tiremodels.fe.assembly import Assembler
from tiremodels.fe.elements import Formulation, quad4_reference
from tiremodels.fe.materials import Material, NeoHookean, SaintVenantKirchhoff
from tiremodels.fields import CellBlock, FieldMesh, nan_tensors, plane_stress_tensor

__all__ = ["cauchy_stress", "field_mesh", "nodal_pressure", "quad4_cauchy_stress"]

FloatArray = NDArray[np.float64]

#: Group kinds whose blocks are exported as cells (the loaded boundaries of "pressure" groups
#: and contact surfaces are edges of the solids and are left out).
EXPORTED_KINDS = ("solid", "truss", "membrane", "spring")


def field_mesh(assembler: Assembler, name: str = "structure") -> FieldMesh:
    """The reference mesh of the blocks that carry stiffness (solids, cords, membranes, springs).

    Blocks come in the order of the assembler's groups, each block once (a block shared by two
    groups, like the FE tire's sidewall membrane and springs, is one block of cells).
    """
    mesh = assembler.mesh
    blocks: list[CellBlock] = []
    seen: set[str] = set()
    for group in assembler.groups.values():
        if group.kind not in EXPORTED_KINDS or group.block in seen:
            continue
        seen.add(group.block)
        kind = mesh.block_kinds[group.block]
        blocks.append(CellBlock(group.block, kind, np.asarray(mesh.blocks[group.block])))
    return FieldMesh(name, np.asarray(mesh.nodes), tuple(blocks))


def _out_of_plane(material: Material, F: FloatArray, J: FloatArray) -> FloatArray:
    """Cauchy ``s_yy`` [Pa] of plane strain (``F_yy = 1``), NaN for a law it does not know."""
    t = np.einsum("nij,nij->n", F, F)
    if isinstance(material, NeoHookean):
        # W(I1 = t + F_yy^2, J3 = J F_yy): s_yy = dW/dF_yy / J = (2 W_t + J W_J) / J
        mu, K = material.shear_modulus, material.bulk_modulus
        W_t = 0.5 * mu * J ** (-2.0 / 3.0)
        W_J = -mu / 3.0 * J ** (-5.0 / 3.0) * (t + 1.0) + K * (J - 1.0)
        result: FloatArray = (2.0 * W_t + J * W_J) / J
        return result
    if isinstance(material, SaintVenantKirchhoff):
        # S_yy = lambda tr E (E_yy = 0), s_yy = S_yy / J
        return np.asarray(material.lame_lambda * 0.5 * (t - 2.0) / J, dtype=np.float64)
    return np.full(F.shape[0], np.nan)


def quad4_cauchy_stress(
    coords: ArrayLike,
    displacement: ArrayLike,
    material: Material,
    formulation: Formulation = "fbar",
) -> FloatArray:
    """Cauchy stress of bilinear plane-strain quads, averaged over their 2 x 2 Gauss points.

    ``sigma = P F^T / J`` at each Gauss point with the deformation gradient the element uses
    (``Fbar = (J0 / J)^(1/2) F`` for ``"fbar"``, as :func:`~tiremodels.fe.elements.quad4_internal`),
    then the plain mean of the four points.

    Parameters
    ----------
    coords : array_like, shape (ne, 4, 2)
        Reference node coordinates [m].
    displacement : array_like, shape (ne, 4, 2)
        Nodal displacements [m].
    material : Material
        The plane-strain law.
    formulation : {"fbar", "full"}
        As the element.

    Returns
    -------
    ndarray, shape (ne, 3, 3)
        The stress [Pa] in (x, y, z), x forward, y the wheel axis, z up; ``yy`` is the
        out-of-plane stress of plane strain (NaN for a law other than neo-Hookean or
        Saint Venant-Kirchhoff).
    """
    X = np.asarray(coords, dtype=np.float64)
    u = np.asarray(displacement, dtype=np.float64)
    reference = quad4_reference(X)
    eye = np.eye(2)
    F = eye + np.einsum("eai,egaJ->egiJ", u, reference.gradients)  # (ne, 4, 2, 2)
    if formulation == "fbar":
        F0 = eye + np.einsum("eai,egaJ->egiJ", u, reference.centre)  # (ne, 1, 2, 2)
        J = np.linalg.det(F)
        J0 = np.linalg.det(F0)
        F = np.sqrt(J0 / J)[..., None, None] * F
    ne, n_g = F.shape[:2]
    flat = F.reshape(-1, 2, 2)
    J_eval = np.linalg.det(flat)
    P = material.evaluate(flat).stress
    sigma = np.einsum("nij,nkj->nik", P, flat) / J_eval[:, None, None]
    in_plane = sigma.reshape(ne, n_g, 2, 2).mean(axis=1)
    out_of_plane = _out_of_plane(material, flat, J_eval).reshape(ne, n_g).mean(axis=1)
    return plane_stress_tensor(in_plane, out_of_plane)


def cauchy_stress(assembler: Assembler, u: ArrayLike, mesh: FieldMesh) -> FloatArray:
    """The Cauchy stress of every cell of ``mesh`` (from :func:`field_mesh`) at ``u``.

    Parameters
    ----------
    assembler : Assembler
        The model's assembler (its solid groups give the materials).
    u : array_like, shape (n_dofs,)
        Displacement [m].
    mesh : FieldMesh
        The exported mesh of the same assembler.

    Returns
    -------
    ndarray, shape (n_cells, 3, 3)
        Stress [Pa] per cell, stacked block by block; NaN on line cells.
    """
    displacement = np.asarray(u, dtype=np.float64).reshape(-1, 2)
    nodes = assembler.mesh.nodes
    solids: Mapping[str, tuple[Material, Formulation]] = {
        g.block: (g.material, g.formulation)
        for g in assembler.groups.values()
        if g.kind == "solid" and g.material is not None
    }
    parts = []
    for block in mesh.blocks:
        if block.name in solids:
            material, formulation = solids[block.name]
            conn = block.connectivity
            parts.append(
                quad4_cauchy_stress(nodes[conn], displacement[conn], material, formulation)
            )
        else:
            parts.append(nan_tensors(block.size))
    return np.concatenate(parts) if parts else nan_tensors(0)


def nodal_pressure(
    n_nodes: int, nodes: ArrayLike, forces: ArrayLike, areas: ArrayLike
) -> FloatArray:
    """A pressure at every mesh node [Pa]: ``forces / areas`` at ``nodes``, 0 elsewhere.

    Parameters
    ----------
    n_nodes : int
        Nodes of the mesh.
    nodes : array_like of int, shape (n,)
        The loaded nodes (e.g. the contact candidates).
    forces : array_like, shape (n,)
        Their normal forces [N].
    areas : array_like, shape (n,)
        Their tributary areas [m^2] (tributary length x width).
    """
    pressure = np.zeros(n_nodes)
    pressure[np.asarray(nodes, dtype=np.int64)] = np.asarray(forces, dtype=np.float64) / np.asarray(
        areas, dtype=np.float64
    )
    return pressure
