"""``NPTTire``: the non-pneumatic tire in the wheel plane as a :class:`~tiremodels.model.TireModel`.

A 2-D plane-strain FE model on the FE core (:mod:`tiremodels.fe`): geometrically nonlinear
polyurethane spokes, inner ring and shear band (compressible neo-Hookean with the small-strain
moduli of the paper's linear-elastic polyurethane), two nylon reinforcement layers as trusses,
the neo-Hookean tread as an equivalent layer, a rigid hub and penalty contact with a flat road.
The hub is displacement controlled: the road is raised by the deflection while the hub is held.

So far the model answers :class:`~tiremodels.rigs.StaticLoad` (force, radial stiffness, contact
length, area and pressure against deflection); the rolling rigs raise
:class:`~tiremodels.model.UnsupportedRigError` until the steady-rolling formulation lands
(issue 7). The static press is frictionless: with the hub centred above a flat road and the
mesh symmetric about the bottom, friction carries no load in a vertical press. Theory:
``docs/theory/npt.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar, NamedTuple, Self

import numpy as np
import pandas as pd
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.contact import ContactState, RoadContact, contact_length, contact_window
from tiremodels.fe.materials import NeoHookean
from tiremodels.fe.solvers import Ordering, load_stepping
from tiremodels.fetire.model import UnsupportedRigSettingError
from tiremodels.model import TireModel, check_parameter_values, register_model
from tiremodels.npt.geometry import NPT_MESH_DENSITIES, NPTGeometry, NPTMesh, build_npt_mesh
from tiremodels.properties import Dimensions, TireProperties
from tiremodels.rigs import Rig, RigResult, StaticLoad, StaticLoadResult
from tiremodels.road import FlatRoad

__all__ = ["NPT_PARAMETER_UNITS", "NPTTire", "default_npt_parameters"]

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
        "tread_shear_modulus": "Pa",
        "tread_bulk_modulus": "Pa",
        "tread_density": "kg/m^3",
        "cord_modulus": "Pa",
        "cord_area": "m^2",
        "cord_spacing": "m",
        "friction": "-",
        "contact_penalty": "Pa/m",
    }
)  # fmt: skip

#: Sparse LU ordering of the NPT's Newton: on the spoked mesh COLAMD fills 6.5x less than the
#: minimum degree on A^T + A that suits the ring-shaped pneumatic meshes (0.03 s against 0.47 s
#: for one factorisation of the coarse tangent).
ORDERING: Ordering = "COLAMD"
#: Largest deflection increment of one load-stepping solve [m].
DEFLECTION_INCREMENT = 2.5e-3


def default_npt_parameters(geometry: NPTGeometry | None = None) -> dict[str, float]:
    """The X-Tweel UTV's parameters [SI]: the paper's Table 2 materials, chosen dimensions.

    Polyurethane E = 62 MPa, nu = 0.48; tread neo-Hookean C10 = 0.833 MPa (mu = 2 C10),
    D1 = 0.0437 1/MPa (K = 2 / D1 = 45.8 MPa); nylon E = 3500 MPa, 1.5 mm^2 a cord every 1.33 mm;
    friction 0.8 (seeds/002, Table 2 and section 3; REFERENCE section 5).
    """
    g = geometry or NPTGeometry()
    values = {name: float(getattr(g, name)) for name in GEOMETRY_PARAMETERS}
    values |= {
        "polyurethane_modulus": 62.0e6,
        "polyurethane_poisson_ratio": 0.48,
        "polyurethane_density": 1200.0,  # chosen: a cast polyurethane
        "tread_shear_modulus": 2.0 * 0.833e6,
        "tread_bulk_modulus": 2.0 / 0.0437e-6,
        "tread_density": 1100.0,  # chosen: a filled rubber
        "cord_modulus": 3.5e9,
        "cord_area": 1.5e-6,
        "cord_spacing": 1.33e-3,
        "friction": 0.8,
        "contact_penalty": 1.0e10,  # chosen: 0.06 mm of penetration at 0.65 MPa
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
        cords = values["cord_modulus"] * values["cord_area"] / values["cord_spacing"] * b
        solids = {
            "inner_ring": polyurethane, "spokes": polyurethane, "shear_band": polyurethane,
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

    Examples
    --------
    >>> from tiremodels.npt.model import NPTTire
    >>> from tiremodels.rigs import StaticLoad
    >>> curve = NPTTire.example().run(StaticLoad(deflections=(0.01,))).curve
    >>> bool(curve["Fz"].iloc[0] > 0)
    True
    """

    fidelity: ClassVar[str] = "npt"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad,)

    def __init__(
        self,
        parameters: Mapping[str, float] | None = None,
        *,
        spoke_pairs: int = 24,
        mesh: str = "coarse",
    ) -> None:
        if mesh not in NPT_MESH_DENSITIES:
            raise ValueError(f"mesh = {mesh!r} must be one of {sorted(NPT_MESH_DENSITIES)}")
        defaults = default_npt_parameters()
        values = check_parameter_values(type(self).__name__, defaults, dict(parameters or {}))
        self.geometry = NPTGeometry(
            spoke_pairs=spoke_pairs, **{name: values[name] for name in GEOMETRY_PARAMETERS}
        )
        self.mesh_name = mesh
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
        """The default X-Tweel UTV on the coarse mesh."""
        return cls()

    @property
    def parameters(self) -> Mapping[str, float]:
        """The physical parameters [SI], read-only (units in :data:`NPT_PARAMETER_UNITS`)."""
        return self._values

    def with_parameters(self, **values: float) -> Self:
        """A new model with some parameters changed (this one is unchanged)."""
        merged = check_parameter_values(type(self).__name__, self._values, values)
        return type(self)(merged, spoke_pairs=self.geometry.spoke_pairs, mesh=self.mesh_name)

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
        system = self.system
        rows, pressure_rows = [], []
        state: PressedState | None = None
        tributary = system.contact(0.0).tributary(system.npt.mesh.nodes)  # reference lengths
        land = system.width * system.coverage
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
            pressure_rows += [
                {"point": index, "x": float(xi), "pressure": float(fi / (ti * land))}
                for xi, fi, ti in zip(x, forces, tributary, strict=True)
            ]
        return StaticLoadResult(
            rig=rig,
            model=self.describe(),
            curve=pd.DataFrame(rows),
            pressure=pd.DataFrame(pressure_rows),
            info={
                "contact_length": "4 x the standard deviation of the contact force along x "
                "(fe.contact.contact_length)",
                "contact_area": "contact length x tread width x tread coverage (the land share "
                "of the blocks)",
                "pressure": "node force over tributary length x tread width x coverage: the "
                "pressure on the blocks",
                "deflection": "road raised above the unloaded tread bottom, hub held",
            },
        )


def _force(state: PressedState) -> float:
    return float(np.sum(state.contact.normal_forces))
