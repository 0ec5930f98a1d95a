"""The assembled FE tire: structure, ALE rolling terms, inflation, road contact and air cavity.

:class:`TireSystem` turns parameters into the discrete equation of motion on the non-rotating
mesh (REFERENCE section 4, ``docs/theory/fe.md``)

    M u'' + (C + G) u' + f_int(u, p_a) - K_Omega u - f_cf + f_c(u, u', t) - S^T p = 0
    (1/rho) (M_a p'' + G_a p' + (K_a + K_Ga) p) + S u'' = 0

with the inflation pressure ``p_a`` as a follower load on the inner liner and as the tension of
the sidewall membranes, the penalty contact ``f_c`` of the tread with the road flowing through
the mesh, and the acoustic pressure ``p`` of the cavity coupled both ways. It solves the static
and steady-rolling states (Newton with load stepping) and integrates road runs in time
(generalized-alpha). Wheel plane: x forward, z up, axle at the origin; ``Omega > 0`` rolls
forward. Forces on the axle follow the rig convention: ``Fz > 0`` pressing, ``Fx > 0`` forward.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels._validation import require_choice, require_positive
from tiremodels.fe.acoustics import Air, Cavity, conforming_pairs, coupling_matrix
from tiremodels.fe.ale import AleTerms
from tiremodels.fe.assembly import Assembler, ElementGroup
from tiremodels.fe.contact import ContactState, RoadContact, tributary_lengths
from tiremodels.fe.materials import NeoHookean, SaintVenantKirchhoff
from tiremodels.fe.mesh import Mesh
from tiremodels.fe.solvers import (
    ConvergenceError,
    GeneralizedAlpha,
    StepSolver,
    TangentReuse,
    integrate,
    load_stepping,
)
from tiremodels.fetire.mesh import BOTTOM, MESH_DENSITIES, MeshDensity, TireMesh, build_tire_mesh
from tiremodels.fetire.parameters import CrossSection, air_density, cross_section
from tiremodels.properties import TireProperties
from tiremodels.road import AveragedRoad, FlatRoad, Road

__all__ = [
    "CavityCoupling",
    "FETireOptions",
    "LeadInRoad",
    "LoadedState",
    "RoadRunOutput",
    "RunSample",
    "RunSchedule",
    "SteadyStates",
    "TireSystem",
]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Frequencies [Hz] at which the Rayleigh damping has the ``damping_ratio``.
RAYLEIGH_FREQUENCIES = (50.0, 300.0)
#: Relative accuracy of the vertical force when pressing to a load [-].
LOAD_TOLERANCE = 1e-4


@dataclass(frozen=True)
class FETireOptions:
    """How the FE tire is built and solved (choices, not physical parameters).

    Attributes
    ----------
    mesh : str or MeshDensity
        ``"coarse"`` (tests, notebooks), ``"medium"`` or ``"fine"`` (the paper study), or a
        :class:`~tiremodels.fetire.mesh.MeshDensity`.
    rim : {"rigid", "flexible"}
        Rigid rim (the beads held by the axle) or a flexible alloy rim on a wheel disc.
    structure : {"nonlinear", "linearised"}
        Road runs with the full nonlinear structure, or with the structure linearised about the
        steady rolling state (only the contact stays nonlinear).
    cavity : bool
        Couple the air cavity (convected Helmholtz) to the structure.
    spectral_radius : float
        Generalized-alpha ``rho_inf`` of road runs (numerical damping of the highest modes).
    substeps : int
        Time steps per output sample of a road run.
    tolerance : float
        Newton relative tolerance.
    lead_in : float
        Seconds of rolling simulated before the recorded road run, from a flat lead-in onto the
        road (:meth:`TireSystem.road_run`).
    gap : {"vertical", "normal"}
        Contact gap: vertical distance to the road, or the normal distance by closest-point
        projection (:class:`~tiremodels.fe.contact.RoadContact`).
    progress : bool
        Show progress bars in road runs.
    """

    mesh: str | MeshDensity = "coarse"
    rim: Literal["rigid", "flexible"] = "rigid"
    structure: Literal["nonlinear", "linearised"] = "nonlinear"
    cavity: bool = True
    spectral_radius: float = 0.8
    substeps: int = 1
    tolerance: float = 1e-7
    lead_in: float = 0.05
    gap: Literal["vertical", "normal"] = "vertical"
    progress: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.mesh, str):
            require_choice("mesh", self.mesh, tuple(MESH_DENSITIES))
        elif not isinstance(self.mesh, MeshDensity):
            raise ValueError(f"mesh = {self.mesh!r} must be a name or a MeshDensity")
        require_choice("rim", self.rim, ("rigid", "flexible"))
        require_choice("structure", self.structure, ("nonlinear", "linearised"))
        if not isinstance(self.cavity, bool):
            raise ValueError(f"cavity = {self.cavity!r} must be True or False")
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ValueError(f"spectral_radius = {self.spectral_radius} must be in [0, 1]")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int):
            raise ValueError(f"substeps = {self.substeps!r} must be an integer >= 1")
        if self.substeps < 1:
            raise ValueError(f"substeps = {self.substeps} must be >= 1")
        require_positive("tolerance", self.tolerance)
        require_positive("lead_in", self.lead_in, "s")
        require_choice("gap", self.gap, ("vertical", "normal"))

    @property
    def density(self) -> MeshDensity:
        """The mesh density."""
        return MESH_DENSITIES[self.mesh] if isinstance(self.mesh, str) else self.mesh


@dataclass(frozen=True)
class LoadedState:
    """A converged static or steady-rolling state on a road.

    Attributes
    ----------
    u : ndarray
        Displacement on the spatial mesh [m].
    deflection : float
        Road raised above the inflated tread bottom [m], > 0 pressed.
    omega : float
        Spin [rad/s], > 0 rolling forward.
    speed : float
        Road speed [m/s].
    contact : ContactState
        Contact forces at the state.
    force : tuple of float
        Axle force of the road on the tire ``(Fx, Fz)`` [N].
    road_contact : RoadContact or None
        The contact the state was solved with (for its tangent).
    """

    u: FloatArray
    deflection: float
    omega: float
    speed: float
    contact: ContactState
    force: tuple[float, float]
    road_contact: RoadContact | None = None


@dataclass(frozen=True)
class RoadRunOutput:
    """Time series of a road run, one value per output sample."""

    t: FloatArray
    x: FloatArray
    Fx: FloatArray
    Fz: FloatArray
    My: FloatArray
    contact_normal_force: FloatArray
    iterations: IntArray
    state: LoadedState


class RunSample(NamedTuple):
    """The state of a road run at one output sample (what field output needs).

    Attributes
    ----------
    t : float
        Recorded time [s] (0 when the axle is over the road position ``start``).
    u : ndarray
        Displacement on the spatial mesh [m].
    normal_forces : ndarray
        Normal contact force of every contact node [N] (``TireSystem.contact_nodes`` order).
    acoustic_pressure : ndarray or None
        Acoustic pressure at the cavity nodes [Pa] (None without the cavity).
    """

    t: float
    u: FloatArray
    normal_forces: FloatArray
    acoustic_pressure: FloatArray | None


@dataclass(frozen=True)
class LeadInRoad:
    """A road that is flat at ``level`` up to ``flat_until`` and blends into ``road`` by
    ``road_from`` (cosine taper of the difference), so a run can start from a steady state.

    Parameters
    ----------
    road : Road
        The road proper.
    level : float
        Height of the flat lead-in [m].
    flat_until, road_from : float
        Road coordinates [m] where the taper starts and ends, ``flat_until < road_from``.
    """

    road: Road
    level: float
    flat_until: float
    road_from: float

    def __post_init__(self) -> None:
        if not self.road_from > self.flat_until:
            raise ValueError(
                f"road_from = {self.road_from:.6g} m must be > flat_until = {self.flat_until:.6g} m"
            )

    def height(self, x: Any) -> FloatArray:
        """Height [m] at road coordinate ``x`` [m]."""
        s = np.asarray(x, dtype=np.float64)
        if s.size and float(s.min()) >= self.road_from:  # past the taper: the road proper
            return np.asarray(self.road.height(s), dtype=np.float64)
        heights = np.full(s.shape, self.level)
        past = s >= self.road_from
        if np.any(past):
            heights[past] = self.road.height(s[past])
        blending = (s > self.flat_until) & ~past
        if np.any(blending):
            share = (s[blending] - self.flat_until) / (self.road_from - self.flat_until)
            taper = 0.5 - 0.5 * np.cos(np.pi * share)
            heights[blending] += taper * (self.road.height(s[blending]) - self.level)
        return heights

    @property
    def x_range(self) -> tuple[float, float]:
        """``(-inf, end of the road)`` [m]."""
        return (-math.inf, self.road.x_range[1])

    def describe(self) -> str:
        """One-line description."""
        return f"{self.road.describe()} with a flat lead-in to {self.flat_until:.3g} m"


def road_level(road: Road, start: float) -> float:
    """The road's level around ``start`` [m]: the median height within +/- 0.5 m.

    The median ignores a cleat or a pothole there; road runs press the tire onto this level
    and the snapshots of hyper-reduction start from it.
    """
    probe = np.linspace(start - 0.5, start + 0.5, 1001)
    return float(np.median(road.height(probe)))


def run_averaging(speed: float, step: float) -> float:
    """Road averaging length of a road run [m]: twice the road travel per time step."""
    return 2.0 * speed * step


def _blocks(rows: list[list[Any]]) -> sp.csr_matrix:
    """A CSR matrix from sparse blocks (None for zero blocks)."""
    return sp.csr_matrix(cast(Any, sp.bmat(rows, format="csr")))


def _padded(matrix: sp.csr_matrix, size: int) -> sp.csr_matrix:
    """A square CSR matrix padded with zero rows and columns to ``size`` (no data copy)."""
    rows = matrix.shape[0]
    indptr = np.concatenate([matrix.indptr, np.full(size - rows, matrix.indptr[-1])])
    return sp.csr_matrix((matrix.data, matrix.indices, indptr), shape=(size, size), copy=False)


class CavityCoupling(NamedTuple):
    """The cavity of a state and how it couples to the structure (see ``TireSystem.cavity``)."""

    cavity: Cavity
    coupling: sp.csr_matrix
    rim_force: FloatArray | None


class RunSchedule(NamedTuple):
    """When and where a road run steps (:meth:`TireSystem.run_schedule`).

    Attributes
    ----------
    step : float
        Time step [s].
    lead_steps : int
        Steps of the lead-in before the recorded ``t = 0``.
    times : ndarray
        Time of every step since the start of the lead-in [s].
    samples : ndarray of int
        Indices into ``times`` of the output samples.
    level : float
        Flat level of the road around the start [m].
    first : float
        Road coordinate under the axle at the start of the lead-in [m].
    road : LeadInRoad
        The road with its flat lead-in.
    """

    step: float
    lead_steps: int
    times: FloatArray
    samples: IntArray
    level: float
    first: float
    road: LeadInRoad
    substeps: int

    def integrate(
        self,
        mass: Any,
        damping: Any,
        internal: Callable[[FloatArray], tuple[FloatArray, Any]],
        state_force: Callable[[FloatArray, FloatArray, float], tuple[FloatArray, Any, Any]],
        start: FloatArray,
        sample: Callable[[float, FloatArray, FloatArray, FloatArray], tuple[float, ...]],
        options: FETireOptions,
        fixed: IntArray | None = None,
        tangent_reuse: TangentReuse | None = None,
        step_solver: StepSolver | None = None,
    ) -> tuple[FloatArray, IntArray]:
        """Integrate a road run from rest at ``start`` and sample it at the output times.

        ``sample(time, z, rate, acceleration)`` returns the outputs of one sample
        ``(Fx, Fz, My, normal force)``; the result is those outputs, shape (n_samples, 4), and
        the Newton iterations of every sample. The full and the reduced model share it;
        ``tangent_reuse`` is :func:`~tiremodels.fe.solvers.integrate`'s.
        """
        values = np.zeros((self.samples.size, 4))

        def record(
            index: int, time: float, z: FloatArray, rate: FloatArray, acc: FloatArray
        ) -> None:
            offset = index - self.lead_steps
            if offset >= 0 and offset % self.substeps == 0:
                values[offset // self.substeps] = sample(time, z, rate, acc)

        history = integrate(
            mass,
            damping,
            internal,
            lambda _t: np.zeros(start.size),
            start,
            np.zeros(start.size),
            self.times,
            scheme=GeneralizedAlpha(options.spectral_radius),
            fixed=fixed,
            tolerance=options.tolerance,
            progress=options.progress,
            state_force=state_force,
            max_cutbacks=5,
            callback=record,
            store=False,
            tangent_reuse=tangent_reuse,
            step_solver=step_solver,
        )
        return values, np.asarray(history.iterations[self.samples], dtype=np.int64)

    def output(
        self,
        start: float,
        speed: float,
        values: FloatArray,
        iterations: IntArray,
        state: LoadedState,
    ) -> RoadRunOutput:
        """The :class:`RoadRunOutput` of sampled ``values`` (from :meth:`integrate`)."""
        t_out = self.times[self.samples] - self.times[self.lead_steps]
        return RoadRunOutput(
            t=t_out,
            x=start + speed * t_out,
            Fx=values[:, 0],
            Fz=values[:, 1],
            My=values[:, 2],
            contact_normal_force=values[:, 3],
            iterations=iterations,
            state=state,
        )  # fmt: skip


def _boundary_force(cavity: Cavity, boundary: str, width: float) -> FloatArray:
    """``R`` (2, n_a) [m^2]: ``R p`` is the resultant of the pressure on a cavity boundary.

    The pressure pushes out of the cavity, along the right normal of the boundary segments
    (traversed with the cavity on their left); linear pressure along each segment.
    """
    segments = cavity.mesh.blocks[boundary]
    X = cavity.mesh.nodes[segments]
    tangent = X[:, 1] - X[:, 0]
    normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # right normal, length L
    force = np.zeros((2, cavity.n_dofs))
    for end in range(2):
        np.add.at(force.T, segments[:, end], 0.5 * width * normal)
    return force


@dataclass(frozen=True)
class _ScaledRoad:
    """``level + factor (h - level)``: a road flattened towards a level (homotopy)."""

    road: Road
    level: float
    factor: float

    def height(self, x: Any) -> FloatArray:
        """Height [m]."""
        return self.level + self.factor * (np.asarray(self.road.height(x)) - self.level)

    @property
    def x_range(self) -> tuple[float, float]:
        """As the road."""
        return self.road.x_range

    def describe(self) -> str:
        """One-line description."""
        return f"{self.road.describe()} scaled by {self.factor:g}"


class _Structure:
    """Internal force of the structure with its tangent: nonlinear, or linearised about ``u0``."""

    def __init__(
        self,
        assembler: Assembler,
        linear_about: FloatArray | None = None,
    ) -> None:
        self.assembler = assembler
        self.u0 = linear_about
        if linear_about is not None:
            out = assembler.assemble(linear_about)
            assert out.tangent is not None
            self.r0 = out.residual
            self.K0 = out.tangent

    def __call__(self, u: FloatArray, tangent: bool = True) -> tuple[FloatArray, sp.csr_matrix]:
        if self.u0 is None:
            out = self.assembler.assemble(u, tangent=tangent)
            return out.residual, cast(sp.csr_matrix, out.tangent)
        return self.r0 + self.K0 @ (u - self.u0), self.K0


class SteadyStates(ABC):
    """Pressing to a load and the free-rolling spin, for any system with ``solve_state``.

    Shared by the full :class:`TireSystem` and the reduced model
    (:class:`~tiremodels.mor.reduced.ReducedSystem`): both search the deflection and the spin
    by secants over their own :meth:`solve_state`.
    """

    _free: dict[tuple[float, float], LoadedState]

    @abstractmethod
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
        """Static or steady-rolling state at a deflection (see :meth:`TireSystem.solve_state`)."""

    @abstractmethod
    def inflated_radius(self) -> float:
        """Radius of the inflated tread surface at the bottom [m]."""

    def press_to_load(
        self,
        road: Road,
        load: float,
        *,
        omega: float = 0.0,
        speed: float = 0.0,
        start: float = 0.0,
        reference_height: float = 0.0,
        guess: LoadedState | None = None,
        stiffness_guess: float = 2.0e5,
    ) -> LoadedState:
        """The state whose vertical contact force equals ``load`` [N] (secant on deflection).

        Raises
        ------
        ConvergenceError
            If the load is not reached within 20 secant steps.
        """
        require_positive("load", load, "N")
        options: dict[str, Any] = dict(
            omega=omega, speed=speed, start=start, reference_height=reference_height
        )
        state = (
            guess
            if guess is not None
            else self.solve_state(road, load / stiffness_guess, **options)
        )
        if guess is not None:
            state = self.solve_state(road, guess.deflection, guess=guess, **options)
        previous: LoadedState | None = None
        for _ in range(20):
            fz = state.contact.total_force[1]
            if abs(fz - load) <= LOAD_TOLERANCE * load:
                return state
            if previous is None:
                slope = stiffness_guess
            else:
                dfz = fz - previous.contact.total_force[1]
                dd = state.deflection - previous.deflection
                slope = dfz / dd if abs(dd) > 0 and dfz > 0 else stiffness_guess
            step = float(np.clip((load - fz) / slope, -0.5 * state.deflection, 0.02))
            previous = state
            state = self.solve_state(
                road,
                state.deflection + step,
                guess=state,
                **options,
            )
        raise ConvergenceError(
            f"vertical force {state.contact.total_force[1]:.6g} N did not reach {load:.6g} N",
            step=state.deflection,
        )

    def free_rolling(self, load: float, speed: float, road: Road | None = None) -> LoadedState:
        """Steady rolling at ``speed`` [m/s] and ``load`` [N] with the spin where ``Fx = 0``."""
        require_positive("speed", speed, "m/s")
        key = (float(load), float(speed))
        if road is None and key in self._free:
            return self._free[key]
        flat = FlatRoad() if road is None else road
        static = self.press_to_load(flat, load)
        radius = self.inflated_radius() - static.deflection / 3.0
        omegas = [speed / radius, speed / radius * 1.001]
        states = []
        state = static
        for omega in omegas:
            state = self.press_to_load(flat, load, omega=omega, speed=speed, guess=state)
            states.append(state)
        for _ in range(15):
            f0, f1 = states[-2].force[0], states[-1].force[0]
            if abs(f1) <= 1e-3 * load:
                if road is None:
                    self._free[key] = states[-1]
                return states[-1]
            w0, w1 = states[-2].omega, states[-1].omega
            omega = w1 - f1 * (w1 - w0) / (f1 - f0) if f1 != f0 else w1 * 1.001
            state = self.press_to_load(flat, load, omega=omega, speed=speed, guess=states[-1])
            states.append(state)
        raise ConvergenceError(
            f"free rolling: Fx = {states[-1].force[0]:.4g} N at omega = {states[-1].omega:.6g}"
        )


class TireSystem(SteadyStates):
    """The discrete FE tire of given parameters and options.

    Parameters
    ----------
    properties : TireProperties
        Dimensions (``UNLOADED_RADIUS``, ``WIDTH``, ``RIM_RADIUS``, ``RIM_WIDTH``).
    values : Mapping[str, float]
        Every parameter of :data:`~tiremodels.fetire.parameters.PARAMETER_UNITS` [SI].
    options : FETireOptions
        Mesh, rim, structure and solver choices.
    """

    def __init__(
        self, properties: TireProperties, values: Mapping[str, float], options: FETireOptions
    ) -> None:
        self.values = dict(values)
        self.options = options
        v = self.values
        self.section: CrossSection = cross_section(
            properties, v["tread_thickness"], v["belt_thickness"], v["sidewall_arc_length"]
        )
        self.tire_mesh: TireMesh = build_tire_mesh(
            self.section, options.density, options.rim, v["rim_thickness"]
        )
        mesh = self.tire_mesh.structure
        self.mesh: Mesh = mesh
        self.X: FloatArray = mesh.nodes
        self.pressure = v["inflation_pressure"]
        self.assembler = Assembler(mesh, self._groups())
        self.ale = AleTerms(mesh, self._mass_blocks())
        self.mass = self.assembler.mass_matrix()
        fixed_nodes = mesh.node_sets["bead"] if options.rim == "rigid" else mesh.node_sets["hub"]
        self.fixed_nodes: IntArray = np.asarray(fixed_nodes, dtype=np.int64)
        self.fixed: IntArray = mesh.dofs(self.fixed_nodes)
        self.contact_nodes: IntArray = self._window_nodes()
        self._convective = self._surface_convective_operator()
        self._convective_rows = np.repeat(
            np.arange(self.mesh.n_dofs), np.diff(self._convective.indptr)
        )
        #: Tributary length of each contact node along the tread surface [m].
        self.contact_tributary: FloatArray = tributary_lengths(
            self.X, self.contact_nodes, mesh.blocks["tread_surface"]
        )
        self._touching = self._elements_touching(self.fixed_nodes)
        self.road_averaging = options.density.window_spacing
        self._inflated: FloatArray | None = None
        self._damping: sp.csr_matrix | None = None
        self._cavity: CavityCoupling | None = None
        self._free: dict[tuple[float, float], LoadedState] = {}
        self._unit_translations: tuple[FloatArray, FloatArray] | None = None

    # ------------------------------------------------------------------ model pieces

    def _groups(self) -> list[ElementGroup]:
        v, section, tm = self.values, self.section, self.tire_mesh
        b = section.tread_width
        tread = NeoHookean(
            shear_modulus=v["tread_shear_modulus"],
            bulk_modulus=v["tread_bulk_modulus"],
            density=v["tread_density"],
        )
        belt = NeoHookean(
            shear_modulus=v["belt_shear_modulus"],
            bulk_modulus=100.0 * v["belt_shear_modulus"],
            density=v["belt_density"],
        )
        ply = 0.5 * v["belt_membrane_stiffness"] * b
        liner = tm.ring_tributary(section.inner_radius)
        groups = [
            ElementGroup("tread", "tread", "solid", material=tread, thickness=b),
            ElementGroup("belt", "belt", "solid", material=belt, thickness=b),
            ElementGroup("belt_inner_ply", "belt_inner_ply", "truss", axial_stiffness=ply),
            ElementGroup("belt_outer_ply", "belt_outer_ply", "truss", axial_stiffness=ply),
            ElementGroup(
                "inflation", "inner_liner", "pressure", pressure=self.pressure, thickness=b
            ),
            ElementGroup(
                "sidewall_membrane",
                "sidewall",
                "membrane",
                pressure=self.pressure,
                arc_length=v["sidewall_arc_length"],
                depth=2.0 * liner,
                offset=section.sidewall_offset,
            ),
            ElementGroup(
                "sidewall_structure",
                "sidewall",
                "spring",
                axial_stiffness=v["sidewall_radial_stiffness"] * liner,
                transverse_stiffness=v["sidewall_tangential_stiffness"] * liner,
            ),
        ]
        if self.options.rim == "flexible":
            alloy = SaintVenantKirchhoff(
                young_modulus=v["rim_modulus"], poisson_ratio=0.33, density=v["rim_density"]
            )
            disc = v["rim_disc_stiffness"] * tm.ring_tributary(
                section.rim_radius - v["rim_thickness"]
            )
            groups += [
                ElementGroup(
                    "rim_well", "rim_well", "solid", material=alloy, thickness=section.rim_width
                ),
                ElementGroup(
                    "rim_flange",
                    "rim_flange",
                    "solid",
                    material=alloy,
                    thickness=2.0 * v["rim_thickness"],
                ),
                ElementGroup(
                    "disc", "disc", "spring", axial_stiffness=disc, transverse_stiffness=disc
                ),
                ElementGroup(
                    "rim_inflation",
                    "rim_surface",
                    "pressure",
                    pressure=self.pressure,
                    thickness=section.rim_width,
                ),
            ]
        return groups

    def _mass_blocks(self) -> dict[str, tuple[float, float]]:
        v, b = self.values, self.section.tread_width
        blocks = {"tread": (v["tread_density"], b), "belt": (v["belt_density"], b)}
        if self.options.rim == "flexible":
            blocks["rim_well"] = (v["rim_density"], self.section.rim_width)
            blocks["rim_flange"] = (v["rim_density"], 2.0 * v["rim_thickness"])
        return blocks

    def _window_nodes(self) -> IntArray:
        surface = self.mesh.node_sets["tread_surface"]
        angles = self.tire_mesh.angles
        half = 1.15 * self.options.density.window_half_angle
        inside = np.abs(angles - BOTTOM) <= half
        return np.asarray(surface[inside], dtype=np.int64)  # ordered by angle = by x at bottom

    def _surface_convective_operator(self) -> sp.csr_matrix:
        """``D`` with ``(D u)_x = du_x/dphi`` at the contact nodes (phi clockwise), sparse."""
        surface = self.mesh.node_sets["tread_surface"]
        theta = self.tire_mesh.angles
        n = theta.size
        position = {int(node): i for i, node in enumerate(surface)}
        rows, cols, data = [], [], []
        for node in self.contact_nodes:
            i = position[int(node)]
            before, after = (i - 1) % n, (i + 1) % n
            h_minus = (theta[i] - theta[before]) % (2.0 * math.pi)
            h_plus = (theta[after] - theta[i]) % (2.0 * math.pi)
            scale = h_plus * h_minus * (h_plus + h_minus)
            weights = {
                after: h_minus**2 / scale,
                before: -(h_plus**2) / scale,
                i: (h_plus**2 - h_minus**2) / scale,
            }
            for j, weight in weights.items():
                rows.append(2 * int(node))
                cols.append(2 * int(surface[j]))
                data.append(-weight)  # d/dphi = -d/dtheta
        size = self.mesh.n_dofs
        return sp.csr_matrix((data, (rows, cols)), shape=(size, size))

    def _elements_touching(self, nodes: IntArray) -> dict[str, IntArray]:
        marked = np.zeros(self.mesh.n_nodes, dtype=bool)
        marked[nodes] = True
        touching = {}
        for name, group in self.assembler.groups.items():
            connectivity = self.mesh.blocks[group.block]
            touching[name] = np.flatnonzero(marked[connectivity].any(axis=1))
        return touching

    # ------------------------------------------------------------------ derived matrices

    def ale_terms(self, omega: float) -> tuple[sp.csr_matrix, sp.csr_matrix, FloatArray]:
        """``G``, ``K_Omega`` and the balanced centrifugal load ``f_cf`` at the spin ``omega``.

        A mesh graded towards the contact window puts its mass centre a fraction of a
        millimetre off the axle (the polygonal elements cut the circle by different amounts),
        which would shake the axle with a spurious centrifugal force. Like a balanced wheel, the
        resultant of ``f_cf`` in the reference state is removed as a uniform translational
        inertia load ``M t`` (``t`` a unit translation per direction), so only deformation
        creates a net centrifugal force.
        """
        G, K_omega, f_cf = self.ale.matrices(omega)
        if self._unit_translations is None:
            unit = np.zeros((self.n_structure, 2))
            unit[0::2, 0] = 1.0
            unit[1::2, 1] = 1.0
            inertia = self.mass @ unit  # (n, 2): M t_x, M t_z
            self._unit_translations = (inertia, unit.T @ inertia)
        inertia, total = self._unit_translations
        resultant = np.array([f_cf[0::2].sum(), f_cf[1::2].sum()])
        balanced = f_cf - inertia @ np.linalg.solve(total, resultant)
        return G, K_omega, balanced

    @property
    def n_structure(self) -> int:
        """Structural dofs."""
        return self.mesh.n_dofs

    def with_pressure(self, factor: float) -> Assembler:
        """The assembler with the inflation pressure scaled by ``factor`` (load stepping)."""
        p = factor * self.pressure
        scaled = self.assembler.with_group("inflation", pressure=p).with_group(
            "sidewall_membrane", pressure=p
        )
        if "rim_inflation" in scaled.groups:
            scaled = scaled.with_group("rim_inflation", pressure=p)
        return scaled

    def inflated(self) -> FloatArray:
        """Displacement of the inflated, unloaded tire at rest [m] (cached)."""
        if self._inflated is None:

            def system(u: FloatArray, factor: float) -> tuple[FloatArray, sp.csr_matrix]:
                out = self.with_pressure(factor).assemble(u)
                return out.residual, cast(sp.csr_matrix, out.tangent)

            self._inflated = load_stepping(
                system,
                np.zeros(self.n_structure),
                steps=2,
                fixed=self.fixed,
                tolerance=self.options.tolerance,
            )
        return self._inflated

    def inflated_radius(self) -> float:
        """Radius of the inflated tread surface at the bottom [m]."""
        u = self.inflated()
        bottom = self.contact_nodes[np.argmin(self.X[self.contact_nodes, 1])]
        return float(-(self.X[bottom, 1] + u[2 * bottom + 1]))

    def damping(self) -> sp.csr_matrix:
        """Rayleigh damping ``alpha M + beta K`` with ``K`` the inflated tangent [N s/m]."""
        if self._damping is None:
            out = self.assembler.assemble(self.inflated())
            assert out.tangent is not None
            zeta = self.values["damping_ratio"]
            w1, w2 = (2.0 * math.pi * f for f in RAYLEIGH_FREQUENCIES)
            alpha = 2.0 * zeta * w1 * w2 / (w1 + w2)
            beta = 2.0 * zeta / (w1 + w2)
            self._damping = sp.csr_matrix(alpha * self.mass + beta * out.tangent)
            self.rayleigh = (alpha, beta)
        return self._damping

    def damping_ratio_at(self, frequency: float) -> float:
        """Rayleigh damping ratio at a frequency [Hz] (-)."""
        self.damping()
        alpha, beta = self.rayleigh
        w = 2.0 * math.pi * max(frequency, 1e-9)
        return 0.5 * (alpha / w + beta * w)

    def air(self) -> Air:
        """Cavity air at the inflation pressure."""
        v = self.values
        return Air(
            sound_speed=v["air_sound_speed"],
            density=air_density(self.pressure, v["air_temperature"]),
        )

    def cavity(self, u: FloatArray | None = None) -> CavityCoupling:
        """The cavity, its coupling to the structure and the air force on a rigid rim.

        With ``u`` the cavity nodes follow the structure: every cavity ring moves by the
        displacement of the inner liner interpolated linearly in radius towards the rim (which
        moves with the rim nodes, or not at all for a rigid rim), so a loaded tire has a
        flattened cavity. Without ``u`` the reference (undeformed) cavity is returned (cached).

        The coupling ``S`` (n_a, n_s) [m^2] makes ``S u`` the change of the cavity volume and
        ``S^T p`` the forces of the acoustic pressure on the structure, along the same paths as
        the inflation pressure: on the inner liner over the belt width (not the cavity width),
        on the sidewall membranes (``S_m = -d r_m / d p``: stretching a sidewall flattens its
        arc and takes volume from the cavity) and, for a flexible rim, on the rim well over the
        rim width. For a rigid rim ``rim_force`` (2, n_a) [m^2] gives the resultant
        ``(F_x, F_z)`` of the acoustic pressure on the rim, which the hub carries.
        """
        if u is None and self._cavity is not None:
            return self._cavity
        tm = self.tire_mesh
        section = self.section
        cavity_mesh = tm.cavity
        if u is not None:
            moved = cavity_mesh.nodes + self.cavity_displacement(u)
            cavity_mesh = dataclasses.replace(cavity_mesh, nodes=moved)
        cavity = Cavity(cavity_mesh, "air", self.air(), section.cavity_width)
        displacement = np.zeros(self.n_structure) if u is None else u
        positions = self.X + displacement.reshape(-1, 2)
        width_share = section.tread_width / section.cavity_width
        pairs = conforming_pairs(cavity, "outer_surface", positions, tolerance=1e-7)
        coupling = width_share * coupling_matrix(
            positions, pairs, cavity, "outer_surface", tolerance=1e-7
        )
        coupling = coupling + self._membrane_coupling(cavity, pairs, displacement)
        rim_force: FloatArray | None = None
        if tm.rim == "flexible":
            rim_pairs = conforming_pairs(cavity, "inner_surface", positions, tolerance=1e-7)
            coupling = coupling + (section.rim_width / section.cavity_width) * coupling_matrix(
                positions, rim_pairs, cavity, "inner_surface", tolerance=1e-7
            )
        else:
            rim_force = _boundary_force(cavity, "inner_surface", section.rim_width)
        result = CavityCoupling(cavity, sp.csr_matrix(coupling), rim_force)
        if u is None:
            self._cavity = result
        return result

    def cavity_displacement(self, u: FloatArray) -> FloatArray:
        """Displacement (n_a, 2) [m] of the cavity nodes when the structure is at ``u``.

        Every cavity ring moves by the inner liner's displacement interpolated linearly in
        radius towards the rim (the rim nodes' displacement, or none for a rigid rim).
        """
        tm = self.tire_mesh
        reference = tm.cavity.nodes
        disp = u.reshape(-1, 2)
        n = tm.angles.size
        outer = disp[self.mesh.node_sets["inner_liner"]]
        inner = (
            disp[self.mesh.node_sets["rim_surface"]] if tm.rim == "flexible" else np.zeros((n, 2))
        )
        radii = np.hypot(reference[:, 0], reference[:, 1]).reshape(-1, n)
        share = (radii - radii[0]) / (radii[-1] - radii[0])
        moved = share[..., None] * outer[None] + (1.0 - share[..., None]) * inner[None]
        return np.asarray(moved.reshape(-1, 2), dtype=np.float64)

    def _membrane_coupling(
        self, cavity: Cavity, liner_pairs: IntArray, u: FloatArray
    ) -> sp.csr_matrix:
        """``S_m``: the volume the sidewall membranes add per displacement, at ``u`` [m^2]."""
        unit = self.assembler.with_group("sidewall_membrane", pressure=1.0)
        residual = unit.element_arrays("sidewall_membrane", u).residual  # -depth dA/du
        cavity_of = {int(structure): int(node) for node, structure in liner_pairs}
        liner = self.mesh.blocks["sidewall"][:, 1]
        rows = np.repeat([cavity_of[int(node)] for node in liner], 4)
        cols = self.mesh.element_dofs("sidewall").ravel()
        return sp.csr_matrix(
            (-residual.ravel(), (rows, cols)), shape=(cavity.n_dofs, self.n_structure)
        )

    # ------------------------------------------------------------------ contact

    def road_contact(
        self,
        road: Road,
        deflection: float,
        *,
        speed: float = 0.0,
        start: float = 0.0,
        reference_height: float = 0.0,
        averaging: float | None = None,
        inflated_radius: float | None = None,
    ) -> RoadContact:
        """Contact of the tread window with ``road``, raised ``deflection`` above the tread.

        The road's height ``reference_height`` [m] sits at the inflated tread bottom when
        ``deflection = 0``. The contact sees the road averaged over the window node spacing
        (:class:`~tiremodels.road.AveragedRoad`): features shorter than the spacing cannot be
        resolved, and the average has the continuous slope the contact tangent needs. A road
        run passes ``averaging`` = twice the road travel per time step: road content the time
        step cannot resolve is filtered out the same way (above ``1 / (2 h)`` Hz). A run's
        :class:`LeadInRoad` keeps its flat part and taper and averages the road behind them.
        A reduced model passes its own ``inflated_radius`` [m] (default: this system's).
        """
        radius = self.inflated_radius() if inflated_radius is None else inflated_radius
        offset = -radius - reference_height + deflection
        width = max(self.road_averaging, 0.0 if averaging is None else averaging)
        seen: Any
        if isinstance(road, FlatRoad):
            seen = road
        elif isinstance(road, LeadInRoad):
            # the lead-in's flat part and its taper (0.1 m or more) are smooth already; the
            # road behind it is averaged, exactly when it is linear between samples
            seen = dataclasses.replace(road, road=AveragedRoad(road.road, width))
        else:
            seen = AveragedRoad(road, width)
        return RoadContact(
            road=seen,
            nodes=self.contact_nodes,
            penalty=self.values["contact_penalty"],
            road_offset=offset,
            speed=speed,
            start=start,
            friction=self.values["friction"],
            slip_regularisation=self.values["friction_slip_velocity"],
            thickness=self.section.tread_width,
            segments=self.mesh.blocks["tread_surface"],
            gap=self.options.gap,
            penalty_smoothing=self.values["contact_smoothing"],
        )

    def material_velocity(self, u: FloatArray, rate: FloatArray, omega: float) -> FloatArray:
        """Material velocity at the contact nodes in the spatial frame [m/s].

        ``v = u_t + w(X) + Omega du/dphi`` with ``w = Omega (z, -x)``; only the x components of
        the contact nodes are filled (what friction needs).
        """
        velocity = np.zeros(self.n_structure)
        ids = self.contact_nodes
        velocity[2 * ids] = rate[2 * ids] + omega * self.X[ids, 1]
        velocity += omega * (self._convective @ u)
        return velocity

    def contact_forces(
        self,
        contact: RoadContact,
        u: FloatArray,
        rate: FloatArray,
        omega: float,
        time: float,
    ) -> tuple[ContactState, sp.csr_matrix, sp.csr_matrix | None]:
        """Contact state with the tangents wrt ``u`` (incl. the convective slip) and ``u_t``."""
        state = contact.forces(u, self.X, time, velocity=self.material_velocity(u, rate, omega))
        tangent = state.tangent
        velocity = state.velocity_tangent
        if velocity is not None and omega != 0.0:
            if contact.gap == "vertical":
                # the friction velocity tangent is diagonal (x rows of the contact nodes): the
                # product with the convective operator is a row scaling of D's fixed pattern
                slip = sp.csr_matrix(
                    (
                        omega * self._convective.data * velocity.diagonal()[self._convective_rows],
                        self._convective.indices,
                        self._convective.indptr,
                    ),
                    shape=self._convective.shape,
                )
            else:
                slip = sp.csr_matrix(omega * (velocity @ self._convective))
            tangent = sp.csr_matrix(tangent + slip)
        return state, tangent, velocity

    # ------------------------------------------------------------------ steady states

    def _steady_system(
        self,
        structure: _Structure,
        omega: float,
        contact: RoadContact | None,
    ) -> Callable[[FloatArray], tuple[FloatArray, sp.csr_matrix]]:
        _, K_omega, f_cf = self.ale_terms(omega)
        zero = np.zeros(self.n_structure)

        def system(u: FloatArray) -> tuple[FloatArray, sp.csr_matrix]:
            residual, tangent = structure(u)
            residual = residual - K_omega @ u - f_cf
            tangent = tangent - K_omega
            if contact is not None:
                state, contact_tangent, _ = self.contact_forces(contact, u, zero, omega, 0.0)
                residual = residual + state.residual
                tangent = tangent + contact_tangent
            return residual, sp.csr_matrix(tangent)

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
        """Static (``omega = speed = 0``) or steady-rolling state at a given deflection.

        The road is raised (and the spin ramped) from ``guess`` to ``deflection`` [m] and
        ``omega`` [rad/s] by load stepping with cutbacks; without a guess from the inflated tire
        just touching the road at rest.
        """
        structure = _Structure(self.assembler)
        final = self.road_contact(
            road, deflection, speed=speed, start=start, reference_height=reference_height
        )
        start_u = self.inflated() if guess is None else guess.u
        start_deflection = 0.0 if guess is None else guess.deflection
        start_omega = 0.0 if guess is None else guess.omega

        def ramp(u: FloatArray, factor: float) -> tuple[FloatArray, sp.csr_matrix]:
            contact = dataclasses.replace(
                final,
                road_offset=final.road_offset - (1.0 - factor) * (deflection - start_deflection),
            )
            spin = start_omega + factor * (omega - start_omega)
            return self._steady_system(structure, spin, contact)(u)

        u = load_stepping(
            ramp,
            start_u,
            steps=3 if guess is None else 1,
            fixed=self.fixed,
            tolerance=self.options.tolerance,
        )
        return self._loaded_state(final, u, deflection, omega, speed)

    def _loaded_state(
        self, contact: RoadContact, u: FloatArray, deflection: float, omega: float, speed: float
    ) -> LoadedState:
        """The :class:`LoadedState` of a converged displacement (at rest: zero rates)."""
        zero = np.zeros(self.n_structure)
        state, _, _ = self.contact_forces(contact, u, zero, omega, 0.0)
        force = self.axle_force(u, zero, zero, omega)
        return LoadedState(u, deflection, omega, speed, state, force, contact)

    def time_step(self, sample_rate: float) -> float:
        """Time step of a road run at ``sample_rate`` [Hz]: ``1 / (sample_rate substeps)`` [s]."""
        return 1.0 / (sample_rate * self.options.substeps)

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
        """The steady (static ALE) state with the axle at ``deflection`` over a rough road.

        A homotopy from the flat road at ``reference_height`` (where ``guess`` holds, e.g. the
        free-rolling state) to ``road``: the road's deviation from that level is scaled by a
        load factor ramped from 0 to 1 with cutbacks. Used for the static contact
        configurations at successive road positions (the snapshots of hyper-reduction).

        Parameters
        ----------
        road : Road
            The road.
        deflection : float
            Axle position as a deflection from the inflated tire [m] (the locked axle).
        guess : LoadedState
            A converged state on the flat level, at the same ``omega`` and ``speed``.
        omega, speed : float
            Spin [rad/s] and road speed [m/s].
        start : float
            Road coordinate under the axle [m].
        reference_height : float
            The flat level [m].
        averaging : float, optional
            Road averaging length [m] (as :meth:`road_contact`).
        """
        structure = _Structure(self.assembler)
        final = self.road_contact(
            road,
            deflection,
            speed=speed,
            start=start,
            reference_height=reference_height,
            averaging=averaging,
        )

        def ramp(u: FloatArray, factor: float) -> tuple[FloatArray, sp.csr_matrix]:
            scaled = _ScaledRoad(final.road, reference_height, factor)
            contact = dataclasses.replace(final, road=scaled)
            return self._steady_system(structure, omega, contact)(u)

        u = load_stepping(
            ramp, guess.u, steps=2, fixed=self.fixed, tolerance=self.options.tolerance
        )
        return self._loaded_state(final, u, deflection, omega, speed)

    # ------------------------------------------------------------------ axle reaction

    def axle_force(
        self,
        u: FloatArray,
        rate: FloatArray,
        acceleration: FloatArray,
        omega: float,
        structure: _Structure | None = None,
    ) -> tuple[float, float]:
        """Axle force of the road on the tire ``(Fx, Fz)`` [N] from the reaction at the axle.

        The rim (or the hub) holds the fixed dofs; its force on the tire is the residual there,
        ``R = M a + (C + G) v + f_int - K_Omega u - f_cf`` on the fixed rows, and the axle force
        of the rig convention is ``-sum R``.
        """
        return self._reaction(u, rate, acceleration, omega, structure)[:2]

    def _reaction(
        self,
        u: FloatArray,
        rate: FloatArray,
        acceleration: FloatArray,
        omega: float,
        structure: _Structure | None = None,
        pressure: FloatArray | None = None,
        coupling: CavityCoupling | None = None,
    ) -> tuple[float, float, float]:
        if structure is None or structure.u0 is None:
            internal = self.assembler.assemble(u, elements=self._touching, tangent=False).residual
        else:
            internal = structure(u, tangent=False)[0]
        G, K_omega, f_cf = self.ale_terms(omega)
        fixed = self.fixed
        rows = (
            internal[fixed]
            + (self.mass @ acceleration)[fixed]
            + ((self.damping() + G) @ rate)[fixed]
            - (K_omega @ u)[fixed]
            - f_cf[fixed]
        )
        air = np.zeros(2)
        if pressure is not None and coupling is not None:
            rows = rows - (coupling.coupling.T @ pressure)[fixed]  # acoustic pull on the beads
            if coupling.rim_force is not None:
                air = coupling.rim_force @ pressure  # acoustic push on the rigid rim well
        reaction = rows.reshape(-1, 2)
        position = self.X[self.fixed_nodes] + u.reshape(-1, 2)[self.fixed_nodes]
        fx = -float(reaction[:, 0].sum()) + float(air[0])
        fz = -float(reaction[:, 1].sum()) + float(air[1])
        my = -float(np.sum(position[:, 1] * reaction[:, 0] - position[:, 0] * reaction[:, 1]))
        return fx, fz, my

    # ------------------------------------------------------------------ road run

    def run_schedule(
        self, road: Road, speed: float, duration: float, sample_rate: float, start: float
    ) -> RunSchedule:
        """Time steps, lead-in and road of a road run (see :meth:`road_run`).

        Raises
        ------
        ValueError
            If the duration holds fewer than two time steps.
        """
        h = self.time_step(sample_rate)
        steps = round(duration / h)
        if steps < 2:
            raise ValueError(
                f"duration = {duration:.6g} s at {sample_rate:.6g} Hz gives {steps} steps (>= 2)"
            )
        substeps = self.options.substeps
        lead_steps = math.ceil(self.options.lead_in / h / substeps) * substeps
        window = float(np.max(np.abs(self.X[self.contact_nodes, 0])))
        lead = speed * lead_steps * h  # a whole number of samples: t = 0 sits at `start`
        first = start - lead
        level = road_level(road, start)
        blended = LeadInRoad(
            road,
            level=level,
            flat_until=first + window,
            road_from=max(first + window + 0.1, start - lead / 3.0),
        )
        times: FloatArray = h * np.arange(steps + lead_steps + 1, dtype=np.float64)  # since lead-in
        samples = np.arange(lead_steps, steps + lead_steps + 1, substeps)
        return RunSchedule(h, lead_steps, times, samples, level, first, blended, substeps)

    def road_run(
        self,
        road: Road,
        speed: float,
        load: float,
        duration: float,
        sample_rate: float,
        start: float = 0.0,
        observe: Callable[[RunSample], None] | None = None,
    ) -> RoadRunOutput:
        """Roll at ``speed`` over ``road`` with the axle locked after pressing to ``load``.

        The steady free-rolling state at ``load`` is found on a flat road at the local mean
        level of ``road`` around ``start``; the axle is locked there and the spin held. The run
        begins ``lead_in`` seconds early on a lead-in that blends from that flat level into the
        road (cosine taper), so the tire rolls onto the road from an exact steady state; the
        recorded time ``t = 0`` has the road coordinate ``start`` under the axle. The equations
        of motion are integrated with ``substeps`` generalized-alpha steps per output sample.
        ``observe``, when given, is called with the :class:`RunSample` of every output sample
        (field output), in order; nothing of the states is kept otherwise.
        """
        schedule = self.run_schedule(road, speed, duration, sample_rate, start)
        t_zero = float(schedule.times[schedule.lead_steps])
        h = schedule.step
        free = self.free_rolling(load, speed)
        omega = free.omega
        contact = self.road_contact(
            schedule.road,
            free.deflection,
            speed=speed,
            start=schedule.first,
            reference_height=schedule.level,
            averaging=run_averaging(speed, h),
        )
        state = free
        structure = _Structure(
            self.assembler, state.u if self.options.structure == "linearised" else None
        )
        n_s = self.n_structure
        G, K_omega, f_cf = self.ale_terms(omega)
        C = self.damping()
        coupled: CavityCoupling | None = None
        if self.options.cavity:
            coupled = self.cavity(state.u)
            cavity, S = coupled.cavity, coupled.coupling
            rho = cavity.air.density
            G_a, K_ga = cavity.convection(-omega)  # the air swirls with the tire (clockwise)
            n_a = cavity.n_dofs
            mass = _blocks([[self.mass, None], [S, cavity.mass / rho]])
            damping = _blocks([[C + G, None], [None, G_a / rho]])
            acoustic = sp.csr_matrix((cavity.stiffness + K_ga) / rho)
        else:
            n_a = 0
            S = sp.csr_matrix((0, n_s))
            mass = self.mass
            damping = sp.csr_matrix(C + G)
            acoustic = sp.csr_matrix((0, 0))
        size = n_s + n_a
        minus_coupling_t = sp.csr_matrix(-S.T)
        # the constant part of the tangent, built once: [[-K_Omega, -S^T], [0, K_a']]
        constant = (
            _blocks([[-K_omega, minus_coupling_t], [None, acoustic]])
            if n_a
            else sp.csr_matrix(-K_omega)
        )

        def internal(z: FloatArray) -> tuple[FloatArray, sp.csr_matrix]:
            u = z[:n_s]
            residual, tangent = structure(u)
            top = residual - K_omega @ u - f_cf
            if n_a == 0:
                return top, sp.csr_matrix(tangent + constant)
            p = z[n_s:]
            return (
                np.concatenate([top + minus_coupling_t @ p, acoustic @ p]),
                sp.csr_matrix(_padded(tangent, size) + constant),
            )

        def contact_force(
            z: FloatArray, rate: FloatArray, time: float
        ) -> tuple[FloatArray, sp.csr_matrix, sp.csr_matrix | None]:
            state_c, tangent, velocity_tangent = self.contact_forces(
                contact, z[:n_s], rate[:n_s], omega, time
            )
            if n_a == 0:
                return state_c.residual, tangent, velocity_tangent
            return (
                np.concatenate([state_c.residual, np.zeros(n_a)]),
                _padded(tangent, size),
                None if velocity_tangent is None else _padded(velocity_tangent, size),
            )

        def sample(
            time: float, z: FloatArray, rate: FloatArray, acc: FloatArray
        ) -> tuple[float, ...]:
            u = z[:n_s]
            fx, fz, my = self._reaction(
                u, rate[:n_s], acc[:n_s], omega, structure, z[n_s:] if n_a else None, coupled
            )
            normal_forces = contact.forces(u, self.X, time).normal_forces
            if observe is not None:
                acoustic = np.array(z[n_s:]) if n_a else None
                observe(RunSample(time - t_zero, np.array(u), np.array(normal_forces), acoustic))
            return fx, fz, my, float(normal_forces.sum())

        values, iterations = schedule.integrate(
            mass,
            damping,
            internal,
            contact_force,
            np.concatenate([state.u, np.zeros(n_a)]),
            sample,
            self.options,
            fixed=self.fixed,
        )
        return schedule.output(start, speed, values, iterations, state)

    # ------------------------------------------------------------------ modes

    def structural_tangent(self, state: LoadedState | None) -> sp.csr_matrix:
        """Tangent stiffness at a state [N/m]: structure, ``-K_Omega`` and the contact.

        The contact tangent is the one the state was solved with: the normal penalty and, when
        rolling, the friction terms including the convective slip rate ``Omega dR/dv D`` (the
        friction velocity tangent, a damping, is not part of a stiffness).
        """
        if state is None:
            out = self.assembler.assemble(self.inflated())
            assert out.tangent is not None
            return sp.csr_matrix(out.tangent)
        out = self.assembler.assemble(state.u)
        assert out.tangent is not None
        _, K_omega, _ = self.ale_terms(state.omega)
        contact = state.contact.tangent
        if state.road_contact is not None:
            zero = np.zeros(self.n_structure)
            _, contact, _ = self.contact_forces(state.road_contact, state.u, zero, state.omega, 0.0)
        return sp.csr_matrix(out.tangent - K_omega + contact)
