"""Field output of the FE tire: structure and cavity meshes with their fields at a state.

:class:`TireFields` turns states of a :class:`~tiremodels.fetire.system.TireSystem` (a
:class:`~tiremodels.fetire.system.LoadedState` of a press, a
:class:`~tiremodels.fetire.system.RunSample` of a road run) into
:class:`~tiremodels.fields.FieldFrame` objects: on the structure the displacement [m], the Cauchy
stress of the tread, belt (and rim) quads [Pa] and the contact pressure at the tread nodes
[Pa]; on the cavity (when the model has one) the node displacement [m] and the gauge and acoustic
air pressure [Pa]. See ``docs/theory/fe.md``, section 14.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tiremodels.fe.fields import cauchy_stress, field_mesh, nodal_pressure
from tiremodels.fetire.system import TireSystem
from tiremodels.fields import CellBlock, FieldFrame, FieldHistory, FieldMesh

__all__ = ["SPATIAL_MESH_NOTE", "TireFields"]

FloatArray = NDArray[np.float64]

#: What the meshes of the FE tire show (its README note).
SPATIAL_MESH_NOTE = (
    "The FE tire's mesh is the spatial (ALE, non-rotating) mesh: it does not turn with the "
    "wheel; the rubber flows through it while rolling. A node's displacement is that of the "
    "material point passing its place, so the mesh shown stays put as the tire rolls and its "
    "deformation is the rolling deformation."
)


class TireFields:
    """Builds the field frames of one FE tire system.

    Parameters
    ----------
    system : TireSystem
        The full FE system (a reduced model passes its full system: its states carry the
        reconstructed displacement ``u = u_0 + V q``).
    cavity : bool
        Whether to output the cavity mesh and its pressure.
    """

    def __init__(self, system: TireSystem, cavity: bool) -> None:
        self.system = system
        self.structure = field_mesh(system.assembler, "structure")
        self.cavity = cavity
        width = system.section.tread_width
        self._areas = system.contact_tributary * width
        meshes = {"structure": self.structure}
        if cavity:
            air = system.tire_mesh.cavity
            meshes["cavity"] = FieldMesh(
                "cavity",
                np.asarray(air.nodes),
                (CellBlock("air", "quad4", np.asarray(air.blocks["air"])),),
            )
        self.meshes = meshes

    def frame(
        self,
        time: float,
        label: str,
        u: FloatArray,
        normal_forces: FloatArray,
        acoustic_pressure: FloatArray | None = None,
    ) -> FieldFrame:
        """The fields at one state.

        Parameters
        ----------
        time : float
            Output time [s] or load-step index.
        label : str
            What the output is.
        u : ndarray, shape (n_dofs,)
            Structural displacement [m].
        normal_forces : ndarray
            Normal contact force of every contact node [N] (``system.contact_nodes`` order).
        acoustic_pressure : ndarray, optional
            Acoustic pressure at the cavity nodes [Pa]; 0 when not given (a static state: the
            cavity holds the inflation pressure).
        """
        system = self.system
        displacement = u.reshape(-1, 2)
        contact = nodal_pressure(
            system.mesh.n_nodes, system.contact_nodes, normal_forces, self._areas
        )
        point_data = {
            "structure": {"displacement": displacement.copy(), "contact_pressure": contact}
        }
        cell_data = {"structure": {"stress": cauchy_stress(system.assembler, u, self.structure)}}
        if self.cavity:
            n_a = system.tire_mesh.cavity.n_nodes
            acoustic = np.zeros(n_a) if acoustic_pressure is None else acoustic_pressure
            point_data["cavity"] = {
                "displacement": system.cavity_displacement(u),
                "cavity_pressure": system.pressure + acoustic,
                "acoustic_pressure": np.asarray(acoustic, dtype=np.float64),
            }
        return FieldFrame(time, label, point_data, cell_data)

    def history(self, frames: list[FieldFrame], time_unit: str) -> FieldHistory:
        """The :class:`~tiremodels.fields.FieldHistory` of some frames."""
        notes = [
            SPATIAL_MESH_NOTE,
            "The tread and belt are plane-strain quads over the tread width "
            f"{self.system.section.tread_width:g} m; the cords and sidewall are line cells "
            "(no stress: NaN).",
        ]
        if self.system.options.structure == "linearised":
            notes.append(
                "Road runs of the linearised structure: the stress is the nonlinear law's at "
                "the displacement."
            )
        if self.cavity:
            notes.append(
                "The cavity mesh follows the inner liner (interpolated in radius towards the "
                "rim); a static press holds the inflation pressure (acoustic pressure 0)."
            )
        return FieldHistory(dict(self.meshes), tuple(frames), time_unit, tuple(notes))
