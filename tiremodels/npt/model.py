"""``NPTTire``: the non-pneumatic tire in the wheel plane as a :class:`~tiremodels.model.TireModel`.

A 2-D plane-strain FE model on the FE core (:mod:`tiremodels.fe`): geometrically nonlinear
polyurethane spokes, inner ring and shear band (compressible neo-Hookean with the small-strain
moduli of the paper's linear-elastic polyurethane), two nylon reinforcement layers as trusses,
the neo-Hookean tread as an equivalent layer, a rigid hub and penalty contact with a flat road.
The hub is displacement controlled: the road is raised by the deflection while the hub is held.

The model answers :class:`~tiremodels.rigs.StaticLoad` (force, radial stiffness, contact length,
area and pressure against deflection), :class:`~tiremodels.rigs.FreeRolling` and
:class:`~tiremodels.rigs.SlipSweep`. The static press is frictionless: with the hub centred
above a flat road and the mesh symmetric about the bottom, friction carries no load in a
vertical press. Rolling is quasi-static in the Lagrangian frame, with Coulomb friction and the
pitch-periodic steady cycle (:mod:`tiremodels.npt.rolling`); the deflection is held while the
wheel rolls, as in the paper. Theory: ``docs/theory/npt.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import multiprocessing
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from types import MappingProxyType
from typing import ClassVar, NamedTuple, Self

import numpy as np
import pandas as pd
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.contact import ContactState, RoadContact, contact_length, contact_window
from tiremodels.fe.fields import cauchy_stress, field_mesh, nodal_pressure
from tiremodels.fe.materials import NeoHookean
from tiremodels.fe.solvers import Ordering, load_stepping
from tiremodels.fetire.model import UnsupportedRigSettingError
from tiremodels.fields import FieldFrame, FieldHistory, FieldMesh, require_meshio
from tiremodels.model import TireModel, check_parameter_values, register_model
from tiremodels.npt.geometry import NPT_MESH_DENSITIES, NPTGeometry, NPTMesh, build_npt_mesh
from tiremodels.npt.rolling import RollingCycle, RollingProblem, RollingSettings, RollingState
from tiremodels.properties import Dimensions, TireProperties
from tiremodels.rigs import (
    FreeRolling,
    FreeRollingResult,
    Rig,
    RigResult,
    SlipSweep,
    SlipSweepResult,
    StaticLoad,
    StaticLoadResult,
)
from tiremodels.road import FlatRoad

__all__ = ["NPT_PARAMETER_UNITS", "NPTTire", "default_npt_parameters"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

#: Geometry fields that are parameters (floats; the spoke-pair count is a structural option).
GEOMETRY_PARAMETERS = tuple(
    f.name for f in dataclasses.fields(NPTGeometry) if f.name != "spoke_pairs"
)

#: Every parameter of :class:`NPTTire` with its unit.
NPT_PARAMETER_UNITS: Mapping[str, str] = MappingProxyType(
    {
        **{name: ("-" if name in ("spoke_bow", "pair_spacing", "tread_coverage") else "m")
           for name in GEOMETRY_PARAMETERS},
        "polyurethane_modulus": "Pa",
        "polyurethane_poisson_ratio": "-",
        "polyurethane_density": "kg/m^3",
        "shear_layer_modulus": "Pa",
        "tread_shear_modulus": "Pa",
        "tread_bulk_modulus": "Pa",
        "tread_density": "kg/m^3",
        "cord_modulus": "Pa",
        "cord_area": "m^2",
        "cord_spacing": "m",
        "friction": "-",
        "contact_penalty": "Pa/m",
        "tangential_penalty": "Pa/m",
    }
)  # fmt: skip

#: Sparse LU ordering of the NPT's Newton: on the spoked mesh COLAMD fills 6.5x less than the
#: minimum degree on A^T + A that suits the ring-shaped pneumatic meshes (0.03 s against 0.47 s
#: for one factorisation of the coarse tangent).
ORDERING: Ordering = "COLAMD"
#: Spokes whose markers a static press reports (``info["markers"]``): the left spoke of the
#: bottom pair and the next spoke forward (see :meth:`NPTTire.marker_displacements`).
MARKER_SPOKES = (0, 2)
#: Most rolling runs of the free-rolling secant after the first.
FREE_ROLLING_EVALUATIONS = 8
#: Tolerance factor of the first free-rolling point (its force only aims the secant).
FIRST_POINT_LOOSENING = 10.0
#: Slip stiffness [N per unit slip] per newton of load for the free-rolling search's second
#: point (the coarse wheel's is about 27 F_z at 20 mm).
INITIAL_SLIP_STIFFNESS = 30.0
#: Cap of a slip sweep's extrapolated force, in mu F_z (F_z grows by up to 40 % with slip).
SWEEP_GUESS_CAP = 1.3
#: Largest deflection increment of one load-stepping solve [m].
DEFLECTION_INCREMENT = 2.5e-3
#: What the NPT's field files show (their README notes).
NPT_FIELD_NOTES = (
    "The NPT's mesh is Lagrangian: the hub is held and the road raised by the deflection "
    "(the road sits at z = -outer radius + deflection).",
    "The tread is an equivalent layer over the full width (moduli x tread coverage): its "
    "stress is the smeared stress; the contact pressure is that on the blocks (x 1 / coverage).",
    "The nylon cord layers are line cells (no stress: NaN).",
)


def default_npt_parameters(geometry: NPTGeometry | None = None) -> dict[str, float]:
    """The X-Tweel UTV's parameters [SI]: the paper's Table 2 materials, chosen dimensions.

    Polyurethane E = 62 MPa, nu = 0.48 (the shear layer between the cords is the same
    polyurethane, with its own modulus ``shear_layer_modulus`` for studies); tread neo-Hookean
    C10 = 0.833 MPa (mu = 2 C10), D1 = 0.0437 1/MPa (K = 2 / D1 = 45.8 MPa); nylon E = 3500 MPa,
    1.5 mm^2 a cord every 1.33 mm; friction 0.8 (seeds/002, Table 2 and section 3; REFERENCE
    section 5).
    """
    g = geometry or NPTGeometry()
    values = {name: float(getattr(g, name)) for name in GEOMETRY_PARAMETERS}
    values |= {
        "polyurethane_modulus": 62.0e6,
        "polyurethane_poisson_ratio": 0.48,
        "polyurethane_density": 1200.0,  # chosen: a cast polyurethane
        "shear_layer_modulus": 62.0e6,  # the paper's polyurethane; a DOE factor of its own
        "tread_shear_modulus": 2.0 * 0.833e6,
        "tread_bulk_modulus": 2.0 / 0.0437e-6,
        "tread_density": 1100.0,  # chosen: a filled rubber
        "cord_modulus": 3.5e9,
        "cord_area": 1.5e-6,
        "cord_spacing": 1.33e-3,
        "friction": 0.8,
        "contact_penalty": 1.0e10,  # chosen: 0.06 mm of penetration at 0.65 MPa
        "tangential_penalty": 1.0e9,  # chosen: 0.5 mm of elastic slip at mu p = 0.52 MPa
    }
    return values


class PressedState(NamedTuple):
    """One static press: deflection [m], displacement [m] and the contact state."""

    deflection: float
    u: FloatArray
    contact: ContactState


class _NPTSystem:
    """Assembled NPT: element groups, contact window and the displacement-controlled press."""

    def __init__(self, npt: NPTMesh, values: Mapping[str, float]) -> None:
        self.npt = npt
        mesh = npt.mesh
        g = npt.geometry
        b = g.width
        E, nu = values["polyurethane_modulus"], values["polyurethane_poisson_ratio"]
        if not 0.0 <= nu < 0.5:
            raise ValueError(f"polyurethane_poisson_ratio = {nu} must be in [0, 0.5)")
        polyurethane = NeoHookean(
            E / (2.0 * (1.0 + nu)), E / (3.0 * (1.0 - 2.0 * nu)), values["polyurethane_density"]
        )
        c = g.tread_coverage
        tread = NeoHookean(
            c * values["tread_shear_modulus"], c * values["tread_bulk_modulus"],
            c * values["tread_density"],
        )  # fmt: skip
        G_layer = values["shear_layer_modulus"] / (2.0 * (1.0 + nu))
        shear_layer = NeoHookean(
            G_layer, values["shear_layer_modulus"] / (3.0 * (1.0 - 2.0 * nu)),
            values["polyurethane_density"],
        )  # fmt: skip
        cords = values["cord_modulus"] * values["cord_area"] / values["cord_spacing"] * b
        solids = {
            "inner_ring": polyurethane, "spokes": polyurethane, "shear_band": shear_layer,
            "tread": tread,
        }  # fmt: skip
        groups = [
            ElementGroup(name, name, "solid", material=material, thickness=b)
            for name, material in solids.items()
        ]
        groups += [
            ElementGroup(name, name, "truss", axial_stiffness=cords)
            for name in ("membrane_inner", "membrane_outer")
        ]
        self.assembler = Assembler(mesh, groups)
        R = g.outer_radius
        half = math.sqrt(2.0 * R * 0.06)  # the patch at 60 mm deflection
        self.window = contact_window(
            mesh.nodes, mesh.node_sets["tread_surface"], (-half, half), z_max=-0.5 * R
        )
        self.fixed = mesh.dofs(mesh.node_sets["hub"])
        self.penalty = values["contact_penalty"]
        self.friction = values["friction"]
        self.tangential_penalty = values["tangential_penalty"]
        self.width = b
        self.coverage = c

    def contact(self, deflection: float) -> RoadContact:
        """Contact with the flat road raised ``deflection`` [m] above the unloaded tread bottom."""
        return RoadContact(
            road=FlatRoad(),
            nodes=self.window,
            penalty=self.penalty,
            road_offset=-self.npt.geometry.outer_radius + deflection,
            thickness=self.width,
            penalty_smoothing=5.0e-5,
        )

    def press(self, deflection: float, start: PressedState | None = None) -> PressedState:
        """The static state at ``deflection`` [m], continued from ``start`` (or the unloaded)."""
        mesh = self.npt.mesh
        u0 = np.zeros(mesh.n_dofs) if start is None else start.u
        d0 = 0.0 if start is None else start.deflection
        nodes = mesh.nodes

        def system(u: FloatArray, factor: float) -> tuple[FloatArray, sp.csr_matrix]:
            out = self.assembler.assemble(u)
            state = self.contact(d0 + factor * (deflection - d0)).forces(u, nodes)
            assert out.tangent is not None
            return out.residual + state.residual, sp.csr_matrix(out.tangent + state.tangent)

        steps = max(1, math.ceil(abs(deflection - d0) / DEFLECTION_INCREMENT))
        u = load_stepping(
            system, u0, steps=steps, fixed=self.fixed, tolerance=1e-8, ordering=ORDERING
        )
        return PressedState(deflection, u, self.contact(deflection).forces(u, nodes))

    def rolling_problem(self, deflection: float, settings: RollingSettings) -> RollingProblem:
        """Quasi-static rolling at ``deflection`` [m] (a :class:`~.rolling.RollingProblem`)."""
        mesh = self.npt.mesh
        return RollingProblem(
            self.assembler,
            mesh.nodes,
            np.asarray(mesh.node_sets["tread_surface"]),
            np.asarray(mesh.node_sets["hub"]),
            self.contact(deflection),
            friction=self.friction,
            tangential_penalty=self.tangential_penalty,
            pitch=self.npt.geometry.pitch,
            settings=settings,
            ordering=ORDERING,
        )

    def radial_stiffness(self, state: PressedState) -> float:
        """Tangent ``dFz / d(deflection)`` [N/m] at a pressed state, from the linearised press.

        With ``s`` the contact stiffness on the vertical dofs of the touching nodes (the road's
        pull on them per metre it rises), ``K du = s`` gives the response to a unit raise and
        ``dFz/d delta = sum(s) - s . du``: one sparse solve instead of two more presses.
        """
        mesh = self.npt.mesh
        tangent = self.assembler.assemble(state.u).tangent
        assert tangent is not None
        matrix = sp.csr_matrix(tangent + state.contact.tangent)
        vertical = 2 * self.window + 1
        pull = np.zeros(mesh.n_dofs)
        pull[vertical] = state.contact.tangent.diagonal()[vertical]
        free = np.setdiff1d(np.arange(mesh.n_dofs), self.fixed)
        response = spla.splu(sp.csc_matrix(matrix[free][:, free]), permc_spec=ORDERING).solve(
            pull[free]
        )
        return float(pull.sum() - pull[free] @ response)


@register_model
class NPTTire(TireModel):
    """Non-pneumatic tire (X-Tweel UTV class) in the wheel plane (fidelity ``"npt"``).

    Parameters
    ----------
    parameters : Mapping[str, float], optional
        Values of :data:`NPT_PARAMETER_UNITS` [SI]; defaults :func:`default_npt_parameters`.
    spoke_pairs : int
        Number of spoke pairs (a structural option, not a parameter).
    mesh : str
        Mesh density: ``"coarse"`` or ``"medium"`` (:data:`~tiremodels.npt.NPT_MESH_DENSITIES`).
    rolling : RollingSettings or Mapping, optional
        Step size and convergence of the rolling rigs (default
        :class:`~tiremodels.npt.rolling.RollingSettings`; a mapping gives its fields).

    Examples
    --------
    >>> from tiremodels.npt.model import NPTTire
    >>> from tiremodels.rigs import StaticLoad
    >>> curve = NPTTire.example().run(StaticLoad(deflections=(0.01,))).curve
    >>> bool(curve["Fz"].iloc[0] > 0)
    True
    """

    fidelity: ClassVar[str] = "npt"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad, FreeRolling, SlipSweep)
    field_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad,)

    def __init__(
        self,
        parameters: Mapping[str, float] | None = None,
        *,
        spoke_pairs: int = 24,
        mesh: str = "coarse",
        rolling: RollingSettings | Mapping[str, float] | None = None,
    ) -> None:
        if mesh not in NPT_MESH_DENSITIES:
            raise ValueError(f"mesh = {mesh!r} must be one of {sorted(NPT_MESH_DENSITIES)}")
        defaults = default_npt_parameters()
        values = check_parameter_values(type(self).__name__, defaults, dict(parameters or {}))
        self.geometry = NPTGeometry(
            spoke_pairs=spoke_pairs, **{name: values[name] for name in GEOMETRY_PARAMETERS}
        )
        self.mesh_name = mesh
        if isinstance(rolling, Mapping):  # from a study file's [model] table
            known = {f.name for f in dataclasses.fields(RollingSettings)}
            unknown = sorted(set(rolling) - known)
            if unknown:
                raise ValueError(f"rolling: unknown setting(s) {unknown}; known: {sorted(known)}")
            rolling = RollingSettings(**rolling)  # type: ignore[arg-type]
        if rolling is not None and not isinstance(rolling, RollingSettings):
            raise ValueError(
                f"rolling = {rolling!r} must be a RollingSettings or a table of its fields"
            )
        self.rolling = rolling or RollingSettings()
        self._free_rolling_cache: dict[
            tuple[float | None, float | None],
            tuple[RollingCycle, PressedState, RollingProblem, float],
        ] = {}
        self._values = MappingProxyType(dict(values))
        g = self.geometry
        self.properties = TireProperties(
            name="X-Tweel UTV 26x9N14 (2-D NPT)",
            source="tiremodels.npt defaults (seeds/002 Table 1; chosen dimensions)",
            dimensions=Dimensions(
                unloaded_radius=g.outer_radius, width=g.width, rim_radius=g.hub_radius
            ),
        )

    @classmethod
    def example(cls) -> Self:
        """The default X-Tweel UTV on the coarse mesh, rolling to a loose steady tolerance.

        The rolling rigs stop when the longitudinal force is estimated within 2 % of the load of
        its steady limit (the default settings: 0.5 %), for quick checks.
        """
        return cls(rolling=RollingSettings(drift_tolerance=0.02))

    @property
    def parameters(self) -> Mapping[str, float]:
        """The physical parameters [SI], read-only (units in :data:`NPT_PARAMETER_UNITS`)."""
        return self._values

    def with_parameters(self, **values: float) -> Self:
        """A new model with some parameters changed (this one is unchanged)."""
        merged = check_parameter_values(type(self).__name__, self._values, values)
        return type(self)(
            merged, spoke_pairs=self.geometry.spoke_pairs, mesh=self.mesh_name, rolling=self.rolling
        )

    def describe(self) -> str:
        """One line: the model and its mesh."""
        return (
            f"NPTTire (npt, {self.mesh_name} mesh, {self.geometry.spoke_pairs} spoke pairs, "
            f"spokes {self.geometry.spoke_thickness * 1e3:.1f} mm)"
        )

    @functools.cached_property
    def system(self) -> _NPTSystem:
        """The assembled model (built on first use)."""
        return _NPTSystem(build_npt_mesh(self.geometry, self.mesh_name), self._values)

    def _run(self, rig: Rig) -> RigResult:
        if isinstance(rig, StaticLoad):
            return self._static_load(rig)
        if isinstance(rig, FreeRolling):
            return self._free_rolling(rig)
        if isinstance(rig, SlipSweep):
            return self._slip_sweep(rig)
        raise AssertionError("supports() guards this")

    # ------------------------------------------------------------------ static load

    def press(self, deflection: float, start: PressedState | None = None) -> PressedState:
        """The static press at ``deflection`` [m] (hub held, road raised), with its state."""
        return self.system.press(deflection, start)

    def marker_displacements(
        self,
        state: PressedState,
        spoke: int = 0,
        fractions: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0),
    ) -> pd.DataFrame:
        """Displacements of markers on a spoke's mid-surface, as a camera fixed to the road sees.

        The paper tracks five points (I-V) on one spoke by digital image correlation while the
        hub is lowered onto a fixed plate (seeds/002, section 3.3, Table 3). Here the hub is held
        and the road raised, so the road-fixed displacement is ``u - (0, deflection)``.

        Parameters
        ----------
        state : PressedState
            A press (:meth:`press`).
        spoke : int
            Spoke index; spokes 0 and 1 form the pair at the bottom.
        fractions : tuple of float
            Marker positions along the spoke, 0 at the inner ring (hub end), 1 at the shear band.

        Returns
        -------
        pandas.DataFrame
            ``marker`` (I, II, ...), ``fraction``, ``x``, ``z`` (reference position [m]),
            ``dX`` [m] (forward) and ``dY`` [m] (downward, as the hub moves).
        """
        npt = self.system.npt
        if not 0 <= spoke < npt.spoke_count:
            raise ValueError(f"spoke = {spoke} must be in [0, {npt.spoke_count - 1}]")
        numerals = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")
        if len(fractions) > len(numerals):
            raise ValueError(f"at most {len(numerals)} markers, got {len(fractions)}")
        rows = []
        for numeral, fraction in zip(numerals, fractions, strict=False):
            node = npt.spoke_point(spoke, fraction)
            x, z = npt.mesh.nodes[node]
            ux, uz = state.u[2 * node], state.u[2 * node + 1]
            rows.append(
                {
                    "marker": numeral, "fraction": fraction, "x": float(x), "z": float(z),
                    "dX": float(ux), "dY": float(state.deflection - uz),
                }
            )  # fmt: skip
        return pd.DataFrame(rows)

    def _shape(self, state: PressedState) -> pd.DataFrame:
        """The deformed outline of a press: tread surface and spoke mid-lines, in order.

        Columns ``line`` (``"tread_surface"`` or ``"spoke_<k>"``), ``x``, ``z`` [m] (deformed,
        axle at the origin, road at ``z = -R + deflection``) and ``x0``, ``z0`` (reference).
        """
        mesh = self.system.npt.mesh
        u = state.u.reshape(-1, 2)
        frames = []
        names = ["tread_surface"] + [f"spoke_{k}" for k in range(self.system.npt.spoke_count)]
        for name in names:
            nodes = np.asarray(mesh.node_sets[name])
            if name == "tread_surface":
                nodes = np.append(nodes, nodes[0])  # a closed line
            x0, z0 = mesh.nodes[nodes, 0], mesh.nodes[nodes, 1]
            frames.append(
                pd.DataFrame(
                    {"line": name, "x": x0 + u[nodes, 0], "z": z0 + u[nodes, 1], "x0": x0, "z0": z0}
                )
            )
        return pd.concat(frames, ignore_index=True)

    def _press_to_load(self, load: float, start: PressedState | None) -> PressedState:
        """Newton on the deflection for ``Fz = load`` [N], with the linearised stiffness."""
        system = self.system
        state = start if start is not None else self.press(0.005)
        for _ in range(30):
            force = _force(state)
            if abs(force - load) <= 1e-5 * load:
                return state
            stiffness = system.radial_stiffness(state)
            if not stiffness > 0:
                raise RuntimeError(
                    f"the NPT's radial stiffness is {stiffness:g} N/m at "
                    f"{state.deflection * 1e3:.2f} mm: no press to {load:g} N"
                )
            target = state.deflection + (load - force) / stiffness
            state = self.press(max(target, 0.5 * state.deflection), state)
        raise RuntimeError(f"the NPT press found no deflection for Fz = {load:g} N in 30 steps")

    def _static_load(self, rig: StaticLoad) -> StaticLoadResult:
        if rig.camber != 0.0:
            raise UnsupportedRigSettingError(
                type(self).__name__, type(rig).__name__, f"camber = {rig.camber:g} rad",
                "the model is in the wheel plane",
            )  # fmt: skip
        if rig.fields:
            require_meshio()  # fail before the presses, not when writing their fields
        system = self.system
        rows, pressure_rows, marker_rows = [], [], []
        state: PressedState | None = None
        tributary = system.contact(0.0).tributary(system.npt.mesh.nodes)  # reference lengths
        land = system.width * system.coverage
        frames: list[FieldFrame] = []
        for index, target in enumerate(rig.targets):
            if state is not None and (
                (rig.controlled == "deflection" and target < state.deflection)
                or (rig.controlled == "load" and target < _force(state))
            ):
                state = None  # unloading is a different path: start again from rest
            if rig.controlled == "load":
                state = self._press_to_load(target, state)
            else:
                state = self.press(target, state)
            stiffness = system.radial_stiffness(state)
            x = system.npt.mesh.nodes[system.window, 0] + state.u.reshape(-1, 2)[system.window, 0]
            forces = np.asarray(state.contact.normal_forces, dtype=np.float64)
            length = contact_length(x, forces)
            rows.append(
                {
                    "deflection": state.deflection,
                    "Fz": _force(state),
                    "radial_stiffness": stiffness,
                    "contact_length": length,
                    "contact_width": system.width,
                    "contact_area": length * system.width * system.coverage,
                    "camber": 0.0,
                }
            )
            for spoke in MARKER_SPOKES:
                markers = self.marker_displacements(state, spoke=spoke)
                marker_rows += [
                    {"point": index, "spoke": spoke, **row}
                    for row in markers.to_dict(orient="records")
                ]
            pressure_rows += [
                {"point": index, "x": float(xi), "pressure": float(fi / (ti * land))}
                for xi, fi, ti in zip(x, forces, tributary, strict=True)
            ]
            if rig.fields:
                label = f"Fz = {rows[-1]['Fz']:.6g} N, deflection = {state.deflection:.6g} m"
                frames.append(self._field_frame(float(index), label, state, tributary * land))
        fields = (
            FieldHistory({"structure": self._field_mesh}, tuple(frames), "step", NPT_FIELD_NOTES)
            if rig.fields
            else None
        )
        return StaticLoadResult(
            rig=rig,
            model=self.describe(),
            curve=pd.DataFrame(rows),
            pressure=pd.DataFrame(pressure_rows),
            fields=fields,
            info={
                "contact_length": "4 x the standard deviation of the contact force along x "
                "(fe.contact.contact_length)",
                "contact_area": "contact length x tread width x tread coverage (the land share "
                "of the blocks)",
                "pressure": "node force over tributary length x tread width x coverage: the "
                "pressure on the blocks",
                "shape_note": "info['shape']: the deformed tread surface and spoke mid-lines at "
                "the last point; info['markers']: spoke markers at every point",
                "deflection": "road raised above the unloaded tread bottom, hub held",
                "markers": pd.DataFrame(marker_rows),
                "shape": self._shape(state) if state is not None else None,
            },
        )

    @functools.cached_property
    def _field_mesh(self) -> FieldMesh:
        return field_mesh(self.system.assembler, "structure")

    def _field_frame(
        self, time: float, label: str, state: PressedState, areas: FloatArray
    ) -> FieldFrame:
        """The fields of a press: displacement, stress and contact pressure on the blocks."""
        system = self.system
        mesh = system.npt.mesh
        pressure = nodal_pressure(
            mesh.n_nodes, system.window, np.asarray(state.contact.normal_forces), areas
        )
        return FieldFrame(
            time,
            label,
            {"structure": {"displacement": state.u.reshape(-1, 2).copy(),
                           "contact_pressure": pressure}},
            {"structure": {"stress": cauchy_stress(system.assembler, state.u, self._field_mesh)}},
        )  # fmt: skip

    # ------------------------------------------------------------------ rolling

    def _rolling_start(
        self, load: float | None, deflection: float | None
    ) -> tuple[RollingProblem, RollingState, PressedState, float]:
        """The press the wheel rolls at, its rolling problem, start state and wind-up stiffness."""
        if load is not None:
            pressed = self._press_to_load(load, None)
        else:
            assert deflection is not None
            pressed = self.press(deflection)
        problem = self.system.rolling_problem(pressed.deflection, self.rolling)
        start = problem.start(pressed.u)
        return problem, start, pressed, problem.wind_stiffness(start)

    def free_rolling_cycle(
        self, load: float | None = None, deflection: float | None = None
    ) -> tuple[RollingCycle, PressedState, RollingProblem, float]:
        """The free-rolling cycle (``F_x = 0``) at a load [N] or a held deflection [m].

        A secant search on ``rho = V / Omega`` [m], started at ``R - delta / 3`` and, for the
        second point, the first one moved by ``F_x / (30 F_z)`` times ``rho`` (a slip stiffness
        of 30 ``F_z`` per unit slip, the order of the wheel's, measured), each rolling run
        continued from the last. Converged when ``|F_x|`` is below twice the steady tolerance
        (``rolling.drift_tolerance F_z``). The
        result is kept on the model (rolling is quasi-static, so it holds for every speed).

        Returns
        -------
        tuple
            The steady cycle, the static press, the rolling problem and the wind-up stiffness
            [N/rad].
        """
        key = (load, deflection)
        if key in self._free_rolling_cache:  # quasi-static: the same for every speed
            return self._free_rolling_cache[key]
        problem, state, pressed, wind = self._rolling_start(load, deflection)
        static_force = _force(pressed)
        tolerance = 2.0 * self.rolling.drift_tolerance * static_force
        rho = self.geometry.outer_radius - pressed.deflection / 3.0
        # the first point only steers the secant: a looser steady state will do
        cycle = problem.steady(state, rho, wind, static_force, loosen=FIRST_POINT_LOOSENING)
        points = [(rho, cycle.Fx)]
        for evaluation in range(FREE_ROLLING_EVALUATIONS + 1):
            if abs(cycle.Fx) <= tolerance:
                self._free_rolling_cache[key] = (cycle, pressed, problem, wind)
                return cycle, pressed, problem, wind
            if evaluation == FREE_ROLLING_EVALUATIONS:
                break
            if len(points) == 1:
                rho = rho * (1.0 + cycle.Fx / (INITIAL_SLIP_STIFFNESS * static_force))
            else:
                (r0, f0), (r1, f1) = points[-2], points[-1]
                rho = r1 - f1 * (r1 - r0) / (f1 - f0)
            cycle = problem.steady(cycle.state, rho, wind, static_force)
            points.append((rho, cycle.Fx))
            logger.info("free rolling: Fx %.1f N at rho %.3f mm", cycle.Fx, rho * 1e3)
        raise RuntimeError(
            f"free rolling not found in {FREE_ROLLING_EVALUATIONS} rolling runs: Fx = "
            f"{cycle.Fx:.1f} N at rho = {rho * 1e3:.3f} mm (tolerance {tolerance:.1f} N)"
        )

    def _free_rolling(self, rig: FreeRolling) -> FreeRollingResult:
        cycle, pressed, _, _ = self.free_rolling_cycle(rig.load, rig.deflection)
        rho = cycle.rolling_radius
        table = pd.DataFrame(
            [
                {
                    "speed": rig.speed,
                    "Fz": cycle.Fz,
                    "deflection": pressed.deflection,
                    "omega_free": rig.speed / rho,
                    "effective_rolling_radius": rho,
                    "Fx_residual": cycle.Fx,
                }
            ]
        )
        return FreeRollingResult(
            rig=rig,
            model=self.describe(),
            table=table,
            info={
                "method": "quasi-static Lagrangian rolling with Coulomb friction, pitch-averaged "
                "steady cycle; secant on rho = V / Omega until Fx = 0 (npt.rolling)",
                "held": "deflection held while rolling (the paper's imposed deflection)",
                "static_Fz": _force(pressed),
                "rolling_steps": len(cycle.history),
            },
        )

    def _slip_sweep(self, rig: SlipSweep) -> SlipSweepResult:
        free, pressed, problem, wind = self.free_rolling_cycle(rig.load, rig.deflection)
        effective = free.rolling_radius
        static_force = _force(pressed)
        ratios = np.asarray(rig.slip_ratios)
        # continue outwards from free rolling: driving upwards and braking downwards, two
        # independent branches (on two processes with rolling.branch_workers = 2)
        branches = [
            side[np.argsort(np.abs(ratios[side]))]
            for side in (np.flatnonzero(ratios > 0.0), np.flatnonzero(ratios < 0.0))
        ]
        branches = [branch for branch in branches if branch.size]
        jobs = [
            _Branch(dict(self._values), self.geometry.spoke_pairs, self.mesh_name, self.rolling,
                    pressed.deflection, free.state, effective,
                    tuple(float(ratios[i]) for i in branch), wind, static_force)
            for branch in branches
        ]  # fmt: skip
        if self.rolling.branch_workers >= 2 and len(jobs) == 2:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
                outcomes = list(pool.map(_sweep_branch, jobs))
        else:
            outcomes = [_run_branch(problem, job) for job in jobs]
        points: dict[int, _Point] = {}
        for branch, outcome in zip(branches, outcomes, strict=True):
            points.update({int(i): point for i, point in zip(branch, outcome, strict=True)})
        n = problem.settings.steps_per_pitch
        free_point = _Point.of(free, n)
        rows, remaining, sliding = [], [], []
        for index, ratio in enumerate(ratios):
            point = points.get(index, free_point)
            rows.append(
                {
                    "slip_ratio": float(ratio),
                    "Fx": point.Fx,
                    "Fz": point.Fz,
                    "My": point.My,
                    "omega": rig.speed * (1.0 + float(ratio)) / effective,
                    "deflection": pressed.deflection,
                }
            )
            remaining.append(point.remaining)
            sliding.append(point.sliding)
        return SlipSweepResult(
            rig=rig,
            model=self.describe(),
            table=pd.DataFrame(rows),
            info={
                "method": "quasi-static Lagrangian rolling with Coulomb friction; each slip "
                "ratio's steady cycle averaged over a spoke pitch (npt.rolling)",
                "effective_rolling_radius": effective,
                "static_Fz": static_force,
                "remaining": remaining,
                "sliding": sliding,
                "rolling_steps": int(len(free.history) + sum(p.steps for p in points.values())),
                "branch_workers": self.rolling.branch_workers,
            },
        )


@dataclasses.dataclass(frozen=True)
class _Point:
    """What a slip sweep keeps of one steady cycle."""

    Fx: float
    Fz: float
    My: float
    remaining: float
    sliding: float
    steps: int

    @classmethod
    def of(cls, cycle: RollingCycle, steps_per_pitch: int) -> _Point:
        sliding = float(cycle.history["sliding"].iloc[-steps_per_pitch:].mean())
        return cls(cycle.Fx, cycle.Fz, cycle.My, cycle.remaining, sliding, len(cycle.history))


@dataclasses.dataclass(frozen=True)
class _Branch:
    """One side of a slip sweep, picklable for a worker process."""

    parameters: dict[str, float]
    spoke_pairs: int
    mesh: str
    rolling: RollingSettings
    deflection: float
    start: RollingState
    effective: float
    ratios: tuple[float, ...]
    wind: float
    static_force: float


def _run_branch(problem: RollingProblem, job: _Branch) -> list[_Point]:
    """The steady cycles of one branch, each continued from the last.

    Each run starts wound towards the force extrapolated from the two before it (from free
    rolling with the slip stiffness ``INITIAL_SLIP_STIFFNESS F_z`` for the first), capped at
    ``SWEEP_GUESS_CAP mu F_z``: most of the slow wind-up is then done before the first pitch.
    """
    state, points = job.start, []
    known = [(0.0, 0.0)]  # (slip ratio, Fx): free rolling
    cap = SWEEP_GUESS_CAP * problem.friction * job.static_force
    for ratio in job.ratios:
        if len(known) == 1:
            guess = INITIAL_SLIP_STIFFNESS * job.static_force * ratio
        else:
            (k0, f0), (k1, f1) = known[-2], known[-1]
            guess = f1 + (f1 - f0) / (k1 - k0) * (ratio - k1)
        guess = min(max(guess, -cap), cap)
        cycle = problem.steady(
            state, job.effective / (1.0 + ratio), job.wind, job.static_force, guess=guess
        )
        points.append(_Point.of(cycle, problem.settings.steps_per_pitch))
        known.append((ratio, cycle.Fx))
        state = cycle.state
    return points


def _sweep_branch(job: _Branch) -> list[_Point]:
    """:func:`_run_branch` in a worker process: the model is rebuilt there."""
    model = NPTTire(job.parameters, spoke_pairs=job.spoke_pairs, mesh=job.mesh, rolling=job.rolling)
    return _run_branch(model.system.rolling_problem(job.deflection, job.rolling), job)


def _force(state: PressedState) -> float:
    return float(np.sum(state.contact.normal_forces))
