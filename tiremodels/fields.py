"""Field histories of FE rigs and their export to ParaView (VTK ``.vtu`` files via ``meshio``).

A rig that asks for fields (``StaticLoad(..., fields=True)``, ``RoadRun(..., fields=True)``)
gets a :class:`FieldHistory` in its result (``result.fields``): one or more meshes of the wheel
plane (the tire structure and, for the FE tire with its cavity, the air cavity) and one
:class:`FieldFrame` per output (a load step or an output time) with point and cell data on each.
:meth:`FieldHistory.write` writes one ``.vtu`` file per mesh and output, a ParaView collection
(``.pvd``) per mesh listing the files with their times, and a ``README.txt`` with the units.

Axes and units (``docs/decisions/0003-units-and-axes.md``; ``docs/theory/fe.md``, section 14):
SI; the files hold 3-D ISO-W coordinates, x forward, y the wheel axis (0: every point lies in
the wheel plane), z up, the axle at the origin. In-plane vectors ``(v_x, v_z)`` are written as
``(v_x, 0, v_z)``; stress tensors as 3 x 3 tensors in the same axes, 9 components row by row.
``meshio`` is an optional dependency (the ``fields`` extra): only writing needs it.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import NDArray

logger = logging.getLogger(__name__)

__all__ = [
    "FIELD_UNITS",
    "CellBlock",
    "FieldFrame",
    "FieldHistory",
    "FieldMesh",
    "nan_tensors",
    "plane_stress_tensor",
    "require_meshio",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: meshio's cell type of each FE element kind.
MESHIO_CELL_TYPES: Mapping[str, str] = {"quad4": "quad", "line2": "line"}

#: The fields the models write: name -> (unit, meaning).
FIELD_UNITS: Mapping[str, tuple[str, str]] = {
    "displacement": ("m", "displacement of the node from the reference (unloaded) mesh"),
    "stress": (
        "Pa",
        "Cauchy (true) stress, element average over the 2 x 2 Gauss points, 3 x 3 tensor in "
        "(x, y, z) written row by row (xx, xy, xz, yx, ..., zz); yy is the out-of-plane stress "
        "of plane strain; NaN on line cells (membranes, cords, springs)",
    ),
    "contact_pressure": (
        "Pa",
        "contact pressure of the road on the tread: node normal force over its tributary "
        "length x tread width (x land share for the NPT); 0 off the contact window",
    ),
    "cavity_pressure": ("Pa", "gauge air pressure in the cavity: inflation + acoustic"),
    "acoustic_pressure": ("Pa", "acoustic pressure in the cavity (the part above inflation)"),
    "block_id": ("-", "index of the mesh block of the cell (names in this README)"),
}


def require_meshio() -> ModuleType:
    """Import ``meshio`` or say how to install it.

    Raises
    ------
    ImportError
        When ``meshio`` is not installed; the message names the extra ``tiremodels[fields]``.
    """
    try:
        import meshio
    except ImportError as error:
        raise ImportError(
            "writing fields needs meshio: pip install 'tiremodels[fields]' "
            "(or pip install 'meshio>=5.3,<6')"
        ) from error
    module: ModuleType = meshio
    return module


@dataclass(frozen=True, eq=False)
class CellBlock:
    """One block of cells of a :class:`FieldMesh`.

    Attributes
    ----------
    name : str
        Block name (the FE mesh block, e.g. ``"tread"``, ``"sidewall"``).
    kind : {"quad4", "line2"}
        Element kind.
    connectivity : ndarray of int, shape (n_cells, 4) or (n_cells, 2)
        Node indices into :attr:`FieldMesh.nodes` (quads counter-clockwise).
    """

    name: str
    kind: str
    connectivity: IntArray

    def __post_init__(self) -> None:
        if self.kind not in MESHIO_CELL_TYPES:
            raise ValueError(f"kind = {self.kind!r} must be one of {sorted(MESHIO_CELL_TYPES)}")
        conn = np.asarray(self.connectivity, dtype=np.int64)
        width = 4 if self.kind == "quad4" else 2
        if conn.ndim != 2 or conn.shape[1] != width:
            raise ValueError(
                f"block {self.name!r} ({self.kind}) has shape {conn.shape}, expected (n, {width})"
            )
        object.__setattr__(self, "connectivity", conn)

    @property
    def size(self) -> int:
        """Number of cells."""
        return int(self.connectivity.shape[0])


@dataclass(frozen=True, eq=False)
class FieldMesh:
    """A reference mesh of the wheel plane: nodes and blocks of cells.

    Attributes
    ----------
    name : str
        Mesh name, the stem of its files (``"structure"``, ``"cavity"``).
    nodes : ndarray, shape (n_nodes, 2)
        Reference coordinates (x, z) [m] (the FE tire's spatial, non-rotating mesh).
    blocks : tuple of CellBlock
        The cells, block by block; cell data are stacked in this order.
    """

    name: str
    nodes: FloatArray
    blocks: tuple[CellBlock, ...]

    def __post_init__(self) -> None:
        nodes = np.asarray(self.nodes, dtype=np.float64)
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise ValueError(f"nodes has shape {nodes.shape}, expected (n_nodes, 2)")
        for block in self.blocks:
            if block.size and block.connectivity.max() >= nodes.shape[0]:
                raise ValueError(f"block {block.name!r} refers to nodes outside the mesh")
        object.__setattr__(self, "nodes", nodes)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def n_cells(self) -> int:
        """Number of cells over all blocks."""
        return sum(block.size for block in self.blocks)


@dataclass(frozen=True, eq=False)
class FieldFrame:
    """The fields at one output (a load step or an output time).

    Attributes
    ----------
    time : float
        Output time [s] of a road run, or the index of the load step of a static press.
    label : str
        What the output is (``"Fz = 3000 N, deflection = 12.2 mm"``, ``"t = 0.010 s"``).
    point_data : Mapping[str, Mapping[str, ndarray]]
        Per mesh name, per field name: ``(n_nodes,)`` scalars or ``(n_nodes, 2)`` in-plane
        vectors (x, z). Every mesh has ``"displacement"`` [m].
    cell_data : Mapping[str, Mapping[str, ndarray]]
        Per mesh name, per field name: values of every cell, stacked block by block,
        ``(n_cells,)`` scalars or ``(n_cells, 3, 3)`` tensors in (x, y, z).
    """

    time: float
    label: str
    point_data: Mapping[str, Mapping[str, FloatArray]]
    cell_data: Mapping[str, Mapping[str, FloatArray]] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class FieldHistory:
    """Meshes and their fields at every output of a rig, written to ParaView by :meth:`write`.

    Attributes
    ----------
    meshes : Mapping[str, FieldMesh]
        The meshes by name (``"structure"``; ``"cavity"`` for the FE tire with its cavity).
    frames : tuple of FieldFrame
        One per output, in order.
    time_unit : str
        ``"s"`` for road runs, ``"step"`` for the load steps of a static press.
    notes : tuple of str
        Model facts for the README (e.g. that the FE tire's mesh is the spatial mesh).
    """

    meshes: Mapping[str, FieldMesh]
    frames: tuple[FieldFrame, ...]
    time_unit: str = "s"
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for index, frame in enumerate(self.frames):
            for name, mesh in self.meshes.items():
                points = frame.point_data.get(name, {})
                if "displacement" not in points:
                    raise ValueError(f"frame {index} has no displacement on mesh {name!r}")
                for key, values in points.items():
                    if np.shape(values)[0] != mesh.n_nodes:
                        raise ValueError(
                            f"frame {index}: point data {key!r} on {name!r} has "
                            f"{np.shape(values)[0]} rows, the mesh {mesh.n_nodes} nodes"
                        )
                for key, values in frame.cell_data.get(name, {}).items():
                    if np.shape(values)[0] != mesh.n_cells:
                        raise ValueError(
                            f"frame {index}: cell data {key!r} on {name!r} has "
                            f"{np.shape(values)[0]} rows, the mesh {mesh.n_cells} cells"
                        )

    @property
    def times(self) -> FloatArray:
        """Output times [s] (or load-step indices), one per frame."""
        return np.array([frame.time for frame in self.frames], dtype=np.float64)

    def __len__(self) -> int:
        return len(self.frames)

    def displacement(self, index: int, mesh: str = "structure") -> FloatArray:
        """Displacement (n_nodes, 2) [m] (x, z) of a mesh at one frame."""
        return np.asarray(self.frames[index].point_data[mesh]["displacement"], dtype=np.float64)

    def to_meshio(self, index: int, mesh: str = "structure") -> Any:
        """One frame of one mesh as a ``meshio.Mesh`` (3-D ISO-W points, deformed).

        Raises
        ------
        ImportError
            Without ``meshio`` (install ``tiremodels[fields]``).
        """
        meshio = require_meshio()
        reference = self.meshes[mesh]
        frame = self.frames[index]
        points_data = frame.point_data[mesh]
        positions = reference.nodes + np.asarray(points_data["displacement"])
        cells = [
            meshio.CellBlock(MESHIO_CELL_TYPES[block.kind], block.connectivity)
            for block in reference.blocks
        ]
        point_data = {name: _to_file(values) for name, values in points_data.items()}
        bounds = np.cumsum([0] + [block.size for block in reference.blocks])
        cell_data: dict[str, list[FloatArray | IntArray]] = {
            name: [
                _to_file(np.asarray(values)[bounds[k] : bounds[k + 1]])
                for k in range(len(reference.blocks))
            ]
            for name, values in frame.cell_data.get(mesh, {}).items()
        }
        cell_data["block_id"] = [
            np.full(block.size, k, dtype=np.int64) for k, block in enumerate(reference.blocks)
        ]
        return meshio.Mesh(_to_file(positions), cells, point_data=point_data, cell_data=cell_data)

    def file_name(self, index: int, mesh: str = "structure") -> str:
        """Name of the ``.vtu`` file of one frame of one mesh (``structure_0003.vtu``)."""
        digits = max(4, len(str(len(self.frames) - 1)))
        return f"{mesh}_{index:0{digits}d}.vtu"

    def write(self, folder: str | Path) -> list[Path]:
        """Write every frame of every mesh as a ``.vtu`` file into ``folder``.

        Besides the ``.vtu`` files (one per mesh and output, ``structure_0000.vtu``, ...), one
        ParaView collection per mesh (``structure.pvd``: the files with their times; open it
        in ParaView for the time series) and ``README.txt`` (fields, units, blocks, outputs).
        The folder is created if needed. Each file is written under a temporary name and moved
        into place, so no reader sees a half-written file; ``.vtu`` files of the same meshes
        left from an earlier, longer output are removed, other files are left alone.

        Returns
        -------
        list of Path
            The ``.vtu`` files written, frame by frame, mesh by mesh.

        Raises
        ------
        ImportError
            Without ``meshio`` (install ``tiremodels[fields]``).
        """
        meshio = require_meshio()
        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        written: list[Path] = []
        for index in range(len(self.frames)):
            for name in self.meshes:
                path = out / self.file_name(index, name)
                staging = path.with_name(f".{path.name}.tmp")
                try:
                    meshio.write(staging, self.to_meshio(index, name), file_format="vtu")
                    os.replace(staging, path)
                finally:
                    staging.unlink(missing_ok=True)
                written.append(path)
        kept = set(written)
        for name in self.meshes:  # frames of an earlier, longer output of the same mesh
            for stale in out.glob(f"{name}_*.vtu"):
                if stale not in kept and stale.stem.removeprefix(f"{name}_").isdigit():
                    stale.unlink()
        texts = {f"{name}.pvd": self._collection(name) for name in self.meshes}
        texts["README.txt"] = self._readme()
        for file_name, text in texts.items():
            staging = out / f".{file_name}.tmp"
            staging.write_text(text, encoding="utf-8")
            os.replace(staging, out / file_name)
        logger.info("wrote %d field files to %s", len(written), out)
        return written

    def _collection(self, mesh: str) -> str:
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
        ]
        for index, frame in enumerate(self.frames):
            lines.append(
                f'    <DataSet timestep="{frame.time:.12g}" group="" part="0" '
                f"file={quoteattr(self.file_name(index, mesh))}/>"
            )
        lines += ["  </Collection>", "</VTKFile>", ""]
        return "\n".join(lines)

    def _readme(self) -> str:
        lines = [
            "Fields written by tiremodels (open the .pvd files in ParaView for the time series).",
            "",
            "Coordinates: SI [m], ISO-W axes: x forward, y the wheel axis (every point has",
            "y = 0: the model is the wheel plane), z up, the axle at the origin. The points are",
            "the deformed positions (reference + displacement). In-plane vectors are written as",
            "(v_x, 0, v_z).",
            "",
            "Fields (name [unit]: meaning):",
        ]
        present = sorted(
            {key for frame in self.frames for data in frame.point_data.values() for key in data}
            | {key for frame in self.frames for data in frame.cell_data.values() for key in data}
            | {"block_id"}
        )
        for key in present:
            unit, meaning = FIELD_UNITS.get(key, ("?", ""))
            lines.append(f"  {key} [{unit}]: {meaning}")
        lines += ["", "Meshes and their blocks (block_id: name, element kind, cells):"]
        for name, mesh in self.meshes.items():
            lines.append(f"  {name} ({mesh.n_nodes} nodes, files {name}_*.vtu):")
            for k, block in enumerate(mesh.blocks):
                lines.append(f"    {k}: {block.name}, {block.kind}, {block.size}")
        unit = "load step" if self.time_unit == "step" else "time [s]"
        lines += ["", f"Outputs ({unit}: what):"]
        for index, frame in enumerate(self.frames):
            lines.append(f"  {index}: {frame.time:.9g}: {frame.label}")
        if self.notes:
            lines += ["", "Notes:", *(f"  - {note}" for note in self.notes)]
        return "\n".join(lines) + "\n"


def _to_file(values: NDArray[Any]) -> NDArray[Any]:
    """An array in the file's layout: (n, 2) -> (n, 3) as (x, 0, z); (n, 3, 3) -> (n, 9)."""
    array = np.asarray(values)
    if array.ndim == 2 and array.shape[1] == 2:
        out = np.zeros((array.shape[0], 3), dtype=np.float64)
        out[:, 0] = array[:, 0]
        out[:, 2] = array[:, 1]
        return out
    if array.ndim == 3 and array.shape[1:] == (3, 3):
        return np.ascontiguousarray(array.reshape(array.shape[0], 9), dtype=np.float64)
    if array.dtype.kind in "iu":
        return np.ascontiguousarray(array, dtype=np.int64)
    return np.ascontiguousarray(array, dtype=np.float64)


def plane_stress_tensor(in_plane: FloatArray, out_of_plane: FloatArray) -> FloatArray:
    """3 x 3 tensors in (x, y, z) from in-plane (n, 2, 2) tensors in (x, z) and their yy part.

    Parameters
    ----------
    in_plane : ndarray, shape (n, 2, 2)
        ``[[s_xx, s_xz], [s_zx, s_zz]]`` [Pa].
    out_of_plane : ndarray, shape (n,)
        ``s_yy`` [Pa] (NaN when unknown).

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Zero ``xy``, ``yz`` components (the wheel plane is a plane of symmetry).
    """
    s = np.asarray(in_plane, dtype=np.float64)
    tensor = np.zeros((s.shape[0], 3, 3))
    tensor[:, 0, 0] = s[:, 0, 0]
    tensor[:, 0, 2] = s[:, 0, 1]
    tensor[:, 2, 0] = s[:, 1, 0]
    tensor[:, 2, 2] = s[:, 1, 1]
    tensor[:, 1, 1] = out_of_plane
    return tensor


def nan_tensors(count: int) -> FloatArray:
    """``count`` 3 x 3 tensors of NaN (cells without a stress, e.g. line cells)."""
    return np.full((count, 3, 3), math.nan)
