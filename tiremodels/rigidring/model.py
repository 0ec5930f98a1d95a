"""``RigidRingTire``: the 2-D, 5-DOF SWIFT-type rigid ring as a ``TireModel``.

Degrees of freedom: belt fore-aft and vertical position and rotation, rim rotation, axle height
(locked for a fixed axle), plus the relaxed contact slip. Equations: :mod:`.equations`;
parameters from ``.tir`` keys: :mod:`~tiremodels.rigidring.parameters`; road input:
:mod:`.envelope`. The theory page ``docs/theory/rigid_ring.md`` lists every equation and
interpretation.

Integration: CVODES (``integrator="cvodes"``, the default, error-controlled) or a fixed-step RK4
accumulated with CasADi ``mapaccum`` (``integrator="rk4"``, fast; its substep is set from the
largest eigenvalue of the linearised model so that it stays stable). Both use CasADi functions
built once per process and shared by every parameter set.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar, Literal, Self, TypeVar

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import brentq

from tiremodels.data import tire_file
from tiremodels.model import TireModel, check_parameter_values, register_model
from tiremodels.properties import MissingPropertyError, TireProperties
from tiremodels.rigidring.backend import NUMPY
from tiremodels.rigidring.contact_patch import contact_half_length, contact_half_width
from tiremodels.rigidring.envelope import CamShape, EffectiveRoad, TandemCams
from tiremodels.rigidring.equations import (
    OUTPUT_NAMES,
    STATE_NAMES,
    RingInputs,
    ring_derivatives,
)
from tiremodels.rigidring.magic_formula import (
    LongitudinalCoefficients,
    RollingCoefficients,
    RollingRadiusCoefficients,
    effective_rolling_radius,
    longitudinal_force,
    rolling_resistance_moment,
)
from tiremodels.rigidring.parameters import (
    PLAIN_PARAMETER_DEFAULTS,
    RingConstants,
    ring_constants,
    ring_parameters_from_properties,
)
from tiremodels.rigidring.symbolic import (
    CONSTANT_NAMES,
    cvodes_integrator,
    pack_parameters,
    ring_functions,
    rk4_integrate,
    stage_offsets,
)
from tiremodels.rigs import (
    FreeRolling,
    FreeRollingResult,
    Modal,
    ModalResult,
    Rig,
    RigResult,
    RoadRun,
    RoadRunResult,
    SlipSweep,
    SlipSweepResult,
    StaticLoad,
    StaticLoadResult,
)
from tiremodels.road import FlatRoad, Road

logger = logging.getLogger(__name__)

__all__ = ["PreparedRun", "RigidRingTire", "ShootingInputs", "Simulation", "SolverOptions"]

S, DX, VDX, ZA, VZA, ZB, VZB, PHI, WB, WA, KAPPA = range(len(STATE_NAMES))

#: Smallest relaxation length used [m] (the contact half-length goes to 0 off the road).
MIN_RELAXATION_LENGTH = 0.01
#: Height above the road of the axle of an unloaded tire [m] (no contact).
UNLOADED_CLEARANCE = 0.05
#: Largest road distance between RK4 stage samples, in effective-road table spacings [-].
RK4_ROAD_SAMPLES_PER_STAGE = 2

Integrator = Literal["cvodes", "rk4"]


@dataclass(frozen=True)
class SolverOptions:
    """How a :class:`RigidRingTire` integrates a road run.

    Parameters
    ----------
    integrator : {"cvodes", "rk4"}
        ``"cvodes"``: error-controlled BDF (SUNDIALS through CasADi), the reference.
        ``"rk4"``: fixed-step RK4 accumulated with ``mapaccum``; fast, substeps set for stability
        and road sampling.
    road_resolution : float
        Spacing of the road samples in each cam's search window [m], > 0.
    table_spacing : float
        Spacing of the effective-road table the integrators read [m], > 0 (the effective road
        is smooth on this scale: the cams filter the road over their contour).
    tolerance : float
        Relative tolerance of CVODES [-] (absolute: 1 % of it).
    """

    integrator: Integrator = "cvodes"
    road_resolution: float = 1e-3
    table_spacing: float = 2e-3
    tolerance: float = 1e-7

    def __post_init__(self) -> None:
        if self.integrator not in ("cvodes", "rk4"):
            raise ValueError(f"integrator = {self.integrator!r} must be 'cvodes' or 'rk4'")
        if not (self.road_resolution > 0 and math.isfinite(self.road_resolution)):
            raise ValueError(f"road_resolution = {self.road_resolution!r} m must be > 0")
        if not (self.table_spacing > 0 and math.isfinite(self.table_spacing)):
            raise ValueError(f"table_spacing = {self.table_spacing!r} m must be > 0")
        if not (0 < self.tolerance < 1):
            raise ValueError(f"tolerance = {self.tolerance!r} must lie in (0, 1)")


@dataclass(frozen=True)
class _Equilibrium:
    state: NDArray[np.float64]
    parameters: NDArray[np.float64]
    constants: RingConstants
    deflection: float
    load: float


@dataclass(frozen=True, eq=False)
class PreparedRun:
    """The inputs of one road-run integration (see :meth:`RigidRingTire.prepare_road_run`).

    Attributes
    ----------
    initial_state : ndarray
        The 11 states at t = 0 (steady rolling on the road before the feature).
    inputs : RingInputs
        The named numbers and coefficient sets of the equations.
    parameters : ndarray
        The same numbers packed for the CasADi functions.
    road_grid, road_channels : ndarray
        The effective-road table: positions [m] and (w [m], dw/dx [-], beta_y [rad]).
    times : ndarray
        Output times [s].
    effective_road : EffectiveRoad
        The enveloping result the table was made from.
    """

    initial_state: NDArray[np.float64]
    inputs: RingInputs
    parameters: NDArray[np.float64]
    road_grid: NDArray[np.float64]
    road_channels: NDArray[np.float64]
    times: NDArray[np.float64]
    effective_road: EffectiveRoad


@dataclass(frozen=True, eq=False)
class Simulation:
    """A time history of the ring: every state and output at the output times.

    Attributes
    ----------
    table : pandas.DataFrame
        Columns ``t`` [s], the states (:data:`~tiremodels.rigidring.equations.STATE_NAMES`) and
        the outputs (:data:`~tiremodels.rigidring.equations.OUTPUT_NAMES`), SI units.
    effective_road : EffectiveRoad or None
        The effective road the run used.
    """

    table: pd.DataFrame
    effective_road: EffectiveRoad | None


@dataclass(frozen=True, eq=False)
class ShootingInputs:
    """A road run cut into RK4 intervals, for optimisers that integrate the ring themselves.

    See :meth:`RigidRingTire.shooting_inputs`; ``tiremodels.calibrate`` builds its multiple
    shooting problem from these, with the interval map of
    :func:`~tiremodels.rigidring.symbolic.rk4_interval`.

    Attributes
    ----------
    prepared : PreparedRun
        The run (initial state, packed parameters, effective road, output times).
    road : ndarray
        The road at the belt for every output interval, sampled at the stage offsets of
        ``substeps`` RK4 steps: shape (3 (2 substeps + 1), intervals).
    interval : float
        Output interval [s].
    substeps : int
        RK4 steps per interval (stable, and following the road).
    """

    prepared: PreparedRun
    road: NDArray[np.float64]
    interval: float
    substeps: int

    @property
    def node_road(self) -> NDArray[np.float64]:
        """The road (w, dw/dx, beta_y) at the belt at every output time, shape (3, times)."""
        samples = self.road.shape[0] // 3
        first = self.road[:3, :]
        last = self.road[3 * (samples - 1) :, -1:]
        return np.hstack([first, last])


@register_model
class RigidRingTire(TireModel):
    """A 2-D SWIFT-type rigid-ring tire with tandem elliptical cam enveloping.

    Parameters
    ----------
    properties : TireProperties
        A ``.tir`` parameter set with the [STRUCTURAL], [CONTACT_PATCH], [INERTIA] and [VERTICAL]
        keys of MF-Swift (see ``parameters``).
    parameters : Mapping[str, float], optional
        Values that override those read from ``properties`` (``.tir`` keys or plain names).
    solver : SolverOptions, optional
        Integrator and road sampling (CVODES, 1 mm by default).
    """

    fidelity: ClassVar[str] = "rigid-ring"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (
        StaticLoad,
        FreeRolling,
        SlipSweep,
        RoadRun,
        Modal,
    )

    def __init__(
        self,
        properties: TireProperties,
        parameters: Mapping[str, float] | None = None,
        *,
        solver: SolverOptions | None = None,
    ) -> None:
        base = ring_parameters_from_properties(properties)
        merged = check_parameter_values(type(self).__name__, base, dict(parameters or {}))
        _check_plain_parameters(merged)
        self.properties = _properties_with(properties, merged)
        self._values = MappingProxyType(merged)
        self.solver = solver if solver is not None else SolverOptions()
        ring_constants(merged)  # checks the stiffness mapping now rather than at the first run
        self._longitudinal = _coefficients(LongitudinalCoefficients, merged)
        self._rolling = _coefficients(RollingCoefficients, merged)
        self._rolling_radius = _coefficients(RollingRadiusCoefficients, merged)

    # ------------------------------------------------------------------ contract

    @classmethod
    def example(cls) -> Self:
        """The TNO-valued 205/60 R15 (the bundled ``205_60R15.tir``), CVODES integration."""
        return cls.from_tir(tire_file("205/60R15"))

    @classmethod
    def from_tir(cls, path: str | os.PathLike[str], solver: SolverOptions | None = None) -> Self:
        """Build from a ``.tir`` file."""
        return cls(TireProperties.from_tir(path), solver=solver)

    @property
    def parameters(self) -> Mapping[str, float]:
        """Every ``.tir`` key the model uses, plus ``cam_count`` [-], ``rim_inertia`` [kg m^2],
        ``axle_mass`` [kg] and ``residual_damping_ratio`` [-] (read-only, SI)."""
        return self._values

    def with_parameters(self, **values: float) -> Self:
        """A new model with some parameters changed (this one is unchanged)."""
        merged = check_parameter_values(type(self).__name__, self._values, values)
        return type(self)(self.properties, merged, solver=self.solver)

    def with_solver(self, **options: object) -> Self:
        """The same tire with other solver options (see :class:`SolverOptions`)."""
        solver = dataclasses.replace(self.solver, **options)  # type: ignore[arg-type]
        return type(self)(self.properties, self._values, solver=solver)

    def describe(self) -> str:
        """One line: class, fidelity, tire and integrator."""
        return (
            f"RigidRingTire ({self.fidelity}, {self.solver.integrator}) "
            f"from {self.properties.source}"
        )

    def _run(self, rig: Rig) -> RigResult:
        if isinstance(rig, StaticLoad):
            return self._static_load(rig)
        if isinstance(rig, FreeRolling):
            return self._free_rolling(rig)
        if isinstance(rig, SlipSweep):
            return self._slip_sweep(rig)
        if isinstance(rig, RoadRun):
            return self._road_run(rig)
        if isinstance(rig, Modal):
            return self._modal(rig)
        raise AssertionError(f"supports() admitted {type(rig).__name__}")  # pragma: no cover

    # ------------------------------------------------------------------ derived quantities

    @property
    def vertical_stiffness(self) -> float:
        """Overall vertical stiffness C_z at the inflation pressure [N/m]."""
        return ring_constants(self._values).vertical_stiffness

    def constants(self, load: float = 0.0, speed: float = 0.0) -> RingConstants:
        """The ring's springs, dampers and inertias at an operating point."""
        return ring_constants(self._values, static_load=load, speed=speed)

    def contact_half_length(self, deflection: float) -> float:
        """Half contact length a [m] at a vertical deflection [m] (MF law, Q_RA1, Q_RA2)."""
        v = self._values
        return float(contact_half_length(deflection, v["UNLOADED_RADIUS"], v["Q_RA1"], v["Q_RA2"]))

    def cams(self) -> TandemCams:
        """The tandem cams of this tire (``ELLIPS_*``, ``cam_count``)."""
        v = self._values
        shape = CamShape.from_tir(
            v["UNLOADED_RADIUS"], v["ELLIPS_LENGTH"], v["ELLIPS_HEIGHT"], v["ELLIPS_ORDER"]
        )
        return TandemCams(
            shape, shift=v["ELLIPS_SHIFT"], max_step=v["ELLIPS_MAX_STEP"],
            cam_count=int(v["cam_count"]),
        )  # fmt: skip

    def effective_rolling_radius(self, deflection: float, spin: float) -> float:
        """MF effective rolling radius Re [m] at a deflection [m] and spin [rad/s]."""
        return float(
            effective_rolling_radius(
                deflection, spin, self._values["UNLOADED_RADIUS"], self._rolling_radius,
                inflation_pressure=self._values["INFLPRES"],
            )
        )  # fmt: skip

    def longitudinal_force(
        self, slip_ratio: float | NDArray[np.float64], load: float
    ) -> NDArray[np.float64]:
        """Steady-state Fx [N] of the MF pure-slip formula (ISO-W, kappa > 0 driving)."""
        return np.asarray(
            longitudinal_force(
                np.asarray(slip_ratio, dtype=np.float64), load, self._longitudinal,
                self._values["INFLPRES"],
            ),
            dtype=np.float64,
        )  # fmt: skip

    # ------------------------------------------------------------------ equilibrium

    def _constants_dict(
        self, constants: RingConstants, speed: float, load: float, axle_free: bool,
        relaxation_length: float,
    ) -> dict[str, float]:  # fmt: skip
        values = constants.as_dict()
        values.pop("vertical_stiffness")
        values.update(
            unloaded_radius=self._values["UNLOADED_RADIUS"],
            speed=speed,
            load=load,
            axle_free=1.0 if axle_free else 0.0,
            relaxation_length=relaxation_length,
            drive_torque=0.0,
            inflation_pressure=self._values["INFLPRES"],
            low_speed_damping=self._values["DAMP_VLOW"],
            low_speed_limit=self._values["VXLOW"],
        )
        return values

    def _operating_constants(
        self, speed: float, load: float, axle_free: bool, deflection: float
    ) -> dict[str, float]:
        """The named numbers of the equations at an operating point."""
        relaxation = max(self.contact_half_length(deflection), MIN_RELAXATION_LENGTH)
        constants = self.constants(load=load, speed=speed)
        return self._constants_dict(constants, speed, load, axle_free, relaxation)

    def _pack(self, constants: Mapping[str, float]) -> NDArray[np.float64]:
        return pack_parameters(constants, self._longitudinal, self._rolling, self._rolling_radius)

    def _parameter_vector(
        self, speed: float, load: float, axle_free: bool, deflection: float
    ) -> tuple[NDArray[np.float64], RingConstants]:
        constants = self._operating_constants(speed, load, axle_free, deflection)
        return self._pack(constants), self.constants(load=load, speed=speed)

    def _equilibrium(
        self,
        speed: float,
        load: float | None = None,
        axle_height: float | None = None,
        road_level: float = 0.0,
    ) -> _Equilibrium:
        """Steady rolling (or standing) state on a flat road at ``road_level``.

        Give the vertical ``load`` [N] (the axle height follows) or the ``axle_height`` [m] above
        the road (the load follows); with neither, the tire hangs free above the road.
        """
        radius = self._values["UNLOADED_RADIUS"]
        if load is None and axle_height is None:
            axle_height = radius + UNLOADED_CLEARANCE
        if load is not None:
            estimate = load
        else:
            assert axle_height is not None
            estimate = max((radius - axle_height) * self.vertical_stiffness, 0.0)
        # The stiffening laws and the relaxation length follow the load: with an imposed axle
        # height the load is known only after the solve, so repeat until it settles.
        for _ in range(10):
            equilibrium = self._solve_equilibrium(speed, estimate, load, axle_height, road_level)
            if load is not None or abs(equilibrium.load - estimate) <= 1e-9 * max(estimate, 1.0):
                return equilibrium
            estimate = equilibrium.load
        return equilibrium

    def _solve_equilibrium(
        self,
        speed: float,
        load_estimate: float,
        load: float | None,
        axle_height: float | None,
        road_level: float,
    ) -> _Equilibrium:
        radius = self._values["UNLOADED_RADIUS"]
        deflection_guess = load_estimate / self.vertical_stiffness
        parameters, constants = self._parameter_vector(
            speed, load_estimate, load is not None, deflection_guess
        )
        functions = ring_functions()
        flat = np.array([road_level, 0.0, 0.0])

        state = np.zeros(len(STATE_NAMES))
        spin = speed / self.effective_rolling_radius(deflection_guess, speed / radius)
        state[WB] = state[WA] = spin
        if load is not None:
            state[ZA] = road_level + radius - deflection_guess
        else:
            assert axle_height is not None
            state[ZA] = road_level + axle_height
        state[ZB] = state[ZA] + load_estimate / constants.c_bz
        # Unknowns and the equations that fix them. Standing still, the spin is 0 and the slip
        # state is the contact deformation, fixed by the moment balance; rolling, the spin is
        # unknown and the slip relaxation equation joins. A load-controlled axle adds its height.
        if speed == 0.0:
            unknown, equations = [DX, ZB, PHI, KAPPA], [VDX, VZB, WB, WA]
        else:
            unknown, equations = [DX, ZB, PHI, WB, KAPPA], [VDX, VZB, WB, WA, KAPPA]
        if load is not None:
            unknown, equations = [*unknown, ZA], [*equations, VZA]

        def assemble(values: NDArray[np.float64]) -> NDArray[np.float64]:
            trial = state.copy()
            trial[unknown] = values
            if WB in unknown:
                trial[WA] = trial[WB]
            return trial

        def residual(values: NDArray[np.float64]) -> NDArray[np.float64]:
            derivative = np.asarray(functions.derivatives(assemble(values), parameters, flat))
            derivative = derivative.ravel()
            return derivative[equations]

        def jacobian(values: NDArray[np.float64]) -> NDArray[np.float64]:
            full = np.asarray(functions.jacobian(assemble(values), parameters, flat))
            columns = full[:, unknown]
            if WB in unknown:  # the rim spins with the belt
                columns[:, unknown.index(WB)] += full[:, WA]
            return np.asarray(columns[equations, :])

        state = assemble(_newton(residual, jacobian, state[unknown], "static equilibrium"))
        outputs = np.asarray(functions.outputs(state, parameters, flat)).ravel()
        return _Equilibrium(
            state=state,
            parameters=parameters,
            constants=constants,
            deflection=float(road_level + radius - state[ZA]),
            load=float(outputs[OUTPUT_NAMES.index("Fz")]),
        )

    # ------------------------------------------------------------------ rigs

    def _static_load(self, rig: StaticLoad) -> StaticLoadResult:
        rows = []
        for target in rig.targets:
            if rig.controlled == "load":
                equilibrium = self._equilibrium(0.0, load=target)
            else:
                radius = self._values["UNLOADED_RADIUS"]
                equilibrium = self._equilibrium(0.0, axle_height=radius - target)
            deflection, load = equilibrium.deflection, equilibrium.load
            step = max(1e-3 * max(load, 100.0), 1.0)
            upper = self._equilibrium(0.0, load=load + step)
            lower = self._equilibrium(0.0, load=max(load - step, 1e-3))
            stiffness = (upper.load - lower.load) / (upper.deflection - lower.deflection)
            half_length = self.contact_half_length(deflection)
            v = self._values
            half_width = float(
                contact_half_width(
                    deflection, v["UNLOADED_RADIUS"], v["WIDTH"], v["Q_RB1"], v["Q_RB2"]
                )
            )
            rows.append(
                {
                    "deflection": deflection,
                    "Fz": load,
                    "radial_stiffness": stiffness,
                    "contact_length": 2.0 * half_length,
                    "contact_width": 2.0 * half_width,
                    "contact_area": math.pi * half_length * half_width,
                    "camber": rig.camber,
                }
            )
        return StaticLoadResult(
            rig=rig,
            model=self.describe(),
            curve=pd.DataFrame(rows),
            pressure=None,
            info={
                "contact_area": "ellipse pi a b from the MF contact length and width laws",
                "pressure": "the rigid ring has no contact pressure distribution",
            },
        )

    def _static_deflection(
        self, load: float | None, deflection: float | None
    ) -> tuple[float, float]:
        stiffness = self.vertical_stiffness
        if load is not None:
            return load, load / stiffness
        assert deflection is not None
        return deflection * stiffness, deflection

    def _free_rolling(self, rig: FreeRolling) -> FreeRollingResult:
        load, deflection = self._static_deflection(rig.load, rig.deflection)
        kappa0 = self._zero_force_slip(load)
        omega = rig.speed / self._values["UNLOADED_RADIUS"]
        for _ in range(50):  # Re depends weakly on the spin (Q_V1): fixed point
            radius = self.effective_rolling_radius(deflection, omega)
            updated = rig.speed * (1.0 + kappa0) / radius
            if abs(updated - omega) < 1e-12 * omega:
                break
            omega = updated
        residual = float(self.longitudinal_force(kappa0, load))
        table = pd.DataFrame(
            {
                "speed": [rig.speed],
                "Fz": [load],
                "deflection": [deflection],
                "omega_free": [omega],
                "effective_rolling_radius": [rig.speed / omega],
                "Fx_residual": [residual],
            }
        )
        return FreeRollingResult(
            rig=rig, model=self.describe(), table=table,
            info={"slip_at_zero_Fx": kappa0, "mf_effective_rolling_radius": radius},
        )  # fmt: skip

    def _zero_force_slip(self, load: float) -> float:
        """The slip ratio at which the MF Fx vanishes (shifts SHx, SVx), by bracketing."""

        def force(kappa: float) -> float:
            return float(self.longitudinal_force(kappa, load))

        return float(brentq(force, -0.05, 0.05, xtol=1e-14))

    def _slip_sweep(self, rig: SlipSweep) -> SlipSweepResult:
        load, deflection = self._static_deflection(rig.load, rig.deflection)
        kappa = np.asarray(rig.slip_ratios, dtype=float)
        fx = self.longitudinal_force(kappa, load)
        radius = self.effective_rolling_radius(
            deflection, rig.speed / self._values["UNLOADED_RADIUS"]
        )
        my = np.asarray(
            rolling_resistance_moment(
                load, rig.speed, fx, self._values["UNLOADED_RADIUS"], self._rolling,
                self._values["INFLPRES"],
            ),
            dtype=float,
        ) * np.ones_like(kappa)  # fmt: skip
        table = pd.DataFrame(
            {
                "slip_ratio": kappa,
                "Fx": fx,
                "Fz": np.full_like(kappa, load),
                "My": my,
                "omega": rig.speed * (1.0 + kappa) / radius,
                "deflection": np.full_like(kappa, deflection),
            }
        )
        return SlipSweepResult(
            rig=rig, model=self.describe(), table=table,
            info={"steady_state": "algebraic: ring at rest relative to the rim, Fx = MF(kappa)"},
        )  # fmt: skip

    def _modal(self, rig: Modal) -> ModalResult:
        equilibrium = (
            self._equilibrium(rig.speed, load=rig.load)
            if rig.load
            else self._equilibrium(rig.speed)
        )
        jac = np.asarray(
            ring_functions().jacobian(equilibrium.state, equilibrium.parameters, [0.0, 0.0, 0.0])
        )
        # axle locked; s only moves along the road; a fixed rim keeps its spin (w_a out)
        keep = [DX, VDX, ZB, VZB, PHI, WB, WA, KAPPA]
        if rig.rim == "fixed":
            keep.remove(WA)
        eigenvalues, eigenvectors = np.linalg.eig(jac[np.ix_(keep, keep)])
        constants = equilibrium.constants
        rows = []
        for value, vector in zip(eigenvalues, eigenvectors.T, strict=True):
            if value.imag <= 1e-9:
                continue
            natural = abs(value)
            frequency = natural / (2.0 * math.pi)
            if frequency > rig.max_frequency:
                continue
            rows.append(
                {
                    "frequency": frequency,
                    "damping_ratio": -value.real / natural,
                    "label": _mode_label(vector, keep, constants),
                }
            )
        rows.sort(key=lambda row: row["frequency"])
        modes = pd.DataFrame(
            [{"mode": i + 1, **row} for i, row in enumerate(rows)],
            columns=["mode", "frequency", "damping_ratio", "label"],
        )
        return ModalResult(
            rig=rig, model=self.describe(), modes=modes,
            info={"linearised_about": f"static (or steady rolling) state, axle locked, "
                  f"rim {rig.rim}",
                  "frequency": "undamped natural frequency |lambda| / 2 pi"},
        )  # fmt: skip

    def _road_run(self, rig: RoadRun) -> RoadRunResult:
        data, _ = self._simulate(rig)
        timeseries = pd.DataFrame(
            {
                "t": data["t"],
                "x": data["s"],
                "Fx": data["Fx"],
                "Fz": data["Fz"],
                "My": data["My"],
                "contact_normal_force": data["contact_normal_force"],
                "axle_z": data["axle_z"] - data["axle_z"][0],
                "omega": data["omega"],
                "effective_height": data["effective_height"],
                "effective_slope": data["effective_slope"],
            }
        )
        return RoadRunResult(
            rig=rig, model=self.describe(), timeseries=timeseries,
            info={"integrator": self.solver.integrator},
        )  # fmt: skip

    # ------------------------------------------------------------------ time integration

    def simulate_road(self, rig: RoadRun) -> Simulation:
        """Integrate a road run and return every state and output over time."""
        data, effective = self._simulate(rig)
        return Simulation(pd.DataFrame(data), effective)

    def free_vibration(
        self,
        offsets: Mapping[str, float],
        duration: float = 0.5,
        sample_rate: float = 4000.0,
        load: float | None = None,
    ) -> pd.DataFrame:
        """Free vibration of the standing tire after an initial disturbance, axle locked.

        Parameters
        ----------
        offsets : Mapping[str, float]
            Initial changes of states from :data:`~tiremodels.rigidring.equations.STATE_NAMES`
            (for example ``{"dx": 1e-3}``: the belt 1 mm ahead of the rim) [SI].
        duration : float
            Length of the record [s].
        sample_rate : float
            Output rate [Hz].
        load : float, optional
            Vertical load on a flat road [N]; None: the tire hangs free above the road.

        Returns
        -------
        pandas.DataFrame
            ``t`` [s], every state and every output, as :meth:`simulate_road`.
        """
        unknown = sorted(set(offsets) - set(STATE_NAMES))
        if unknown:
            raise KeyError(f"unknown state(s) {unknown}; the states are {list(STATE_NAMES)}")
        equilibrium = self._equilibrium(0.0, load=load) if load else self._equilibrium(0.0)
        initial = equilibrium.state.copy()
        for name, value in offsets.items():
            initial[STATE_NAMES.index(name)] += value
        count = int(np.floor(duration * sample_rate + 1e-9)) + 1
        times = np.arange(count) / sample_rate
        parameters, _ = self._parameter_vector(
            0.0, equilibrium.load, False, equilibrium.deflection
        )  # axle locked
        grid = np.array([-10.0, 10.0])
        channels = np.zeros((3, 2))
        states = self._integrate(initial, parameters, grid, channels, times)
        inputs = RingInputs(
            self._operating_constants(0.0, equilibrium.load, False, equilibrium.deflection),
            self._longitudinal, self._rolling, self._rolling_radius,
        )  # fmt: skip
        return pd.DataFrame(_state_table(times, states, inputs, grid, channels))

    def prepare_road_run(self, rig: RoadRun) -> PreparedRun:
        """Everything a road run integrates: initial state, numbers, effective road, times.

        Used by :meth:`run` and by ``benchmarks/rigid_ring.py``, which integrates the same
        equations with NumPy and SciPy from exactly these inputs.
        """
        if isinstance(rig.road, FlatRoad):
            level = rig.road.level
        else:
            level = float(rig.road.height(np.array([rig.start]))[0])
        if rig.load is not None:
            equilibrium = self._equilibrium(rig.speed, load=rig.load, road_level=level)
        else:
            assert rig.axle_height is not None
            equilibrium = self._equilibrium(
                rig.speed, axle_height=rig.axle_height, road_level=level
            )
        half_length = self.contact_half_length(equilibrium.deflection)
        travel = rig.speed * rig.run_duration
        cams = self.cams()
        reach = cams.search_window + cams.tandem_base(half_length).item() / 2.0 + 0.01
        effective, grid, channels = self._effective_road(
            rig.road, rig.start - reach, rig.start + travel + reach, half_length, reach
        )
        constants = self._operating_constants(
            rig.speed, equilibrium.load, rig.axle == "free", equilibrium.deflection
        )
        initial = equilibrium.state.copy()
        initial[S] = rig.start
        return PreparedRun(
            initial_state=initial,
            inputs=RingInputs(constants, self._longitudinal, self._rolling, self._rolling_radius),
            parameters=self._pack(constants),
            road_grid=grid,
            road_channels=channels,
            times=rig.times,
            effective_road=effective,
        )

    def shooting_inputs(self, rig: RoadRun) -> ShootingInputs:
        """The road run as uniform RK4 intervals (the fine substeps everywhere).

        The road samples are those of the ``"rk4"`` integrator at the stage times, referred to
        the axle position ``s``; the equations shift them to the belt to first order
        (``w + dw/dx dx``), as :func:`~tiremodels.rigidring.symbolic.rk4_integrate` does.
        """
        run = self.prepare_road_run(rig)
        times = run.times
        if len(times) < 2:
            raise ValueError(f"{rig.describe()}: needs at least two output times")
        interval = float(times[1] - times[0])
        speed = float(run.parameters[_PARAMETER_INDEX["speed"]])
        _, substeps = self._rk4_substeps(run.initial_state, run.parameters, interval, speed)
        offsets = stage_offsets(substeps)
        stage_times = times[:-1, None] + interval * offsets[None, :]
        positions = (run.initial_state[S] + speed * stage_times).ravel()
        road = _sample(run.road_grid, run.road_channels, positions)
        count, samples = len(times) - 1, len(offsets)
        stacked = road.reshape(3, count, samples).transpose(2, 0, 1).reshape(3 * samples, count)
        return ShootingInputs(prepared=run, road=stacked, interval=interval, substeps=substeps)

    def _simulate(self, rig: RoadRun) -> tuple[dict[str, NDArray[np.float64]], EffectiveRoad]:
        run = self.prepare_road_run(rig)
        parameters, grid, channels = run.parameters, run.road_grid, run.road_channels
        states = self._integrate(run.initial_state, parameters, grid, channels, run.times)
        data = _state_table(run.times, states, run.inputs, grid, channels)
        return data, run.effective_road

    def _effective_road(
        self, road: Road, begin: float, end: float, half_length: float, reach: float
    ) -> tuple[EffectiveRoad, NDArray[np.float64], NDArray[np.float64]]:
        """The effective road over [begin, end] and its look-up table (grid, 3 channels).

        A road that declares ``feature_extent`` (cleats, steps, flat) is constant outside it, so
        the cams are run only within ``reach`` of the feature and the table is extended flat.
        """
        low, high = begin, end
        extent = getattr(road, "feature_extent", None)
        if extent is not None:
            low = max(begin, min(extent[0] - reach, end))
            high = min(end, max(extent[1] + reach, begin))
        spacing = self.solver.table_spacing
        grid = np.arange(low, high + 0.5 * spacing, spacing)
        if len(grid) < 2:
            grid = np.array([low, low + spacing])
        effective = self.cams().effective_road(
            road, grid, half_length, resolution=self.solver.road_resolution
        )
        channels = np.vstack(
            [effective.height, np.gradient(effective.height, effective.x), effective.slope]
        )
        if extent is not None:  # constant beyond the computed window: flat table ends
            left = np.array([[channels[0, 0]], [0.0], [0.0]])
            right = np.array([[channels[0, -1]], [0.0], [0.0]])
            grid = np.concatenate([[begin - 1.0], grid, [end + 1.0]])
            channels = np.hstack([left, channels, right])
        return effective, grid, channels

    def _integrate(
        self,
        initial: NDArray[np.float64],
        parameters: NDArray[np.float64],
        grid: NDArray[np.float64],
        channels: NDArray[np.float64],
        times: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """States at ``times`` (the first is the initial state), shape (11, len(times))."""
        if self.solver.integrator == "cvodes":
            integrator = cvodes_integrator(grid, channels, times[1:], self.solver.tolerance)
            trajectory = np.asarray(integrator(x0=initial, p=parameters)["xf"])
        else:
            trajectory = self._integrate_rk4(initial, parameters, grid, channels, times)
        if not np.all(np.isfinite(trajectory)):
            raise FloatingPointError(
                f"the {self.solver.integrator} integration produced non-finite states; "
                "try integrator='cvodes' or a higher sample_rate"
            )
        return np.column_stack([initial, trajectory])

    def _integrate_rk4(
        self,
        initial: NDArray[np.float64],
        parameters: NDArray[np.float64],
        grid: NDArray[np.float64],
        channels: NDArray[np.float64],
        times: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Fixed-step RK4 in segments: fine substeps where the road changes, coarse elsewhere.

        Where the effective road is constant over an output interval only stability and the
        ringing need resolving; where it changes, the stage samples must also follow the road.
        Consecutive intervals of one kind form a segment, integrated by one ``mapaccum`` call.
        """
        steps = len(times) - 1
        interval = float(times[1] - times[0])
        speed = float(parameters[_PARAMETER_INDEX["speed"]])
        coarse, fine = self._rk4_substeps(initial, parameters, interval, speed)
        start = initial[S] + speed * times[:-1]
        active = _road_changes(grid, channels, start, start + speed * interval)
        trajectory = np.empty((len(initial), steps))
        state = initial
        for first, last, changing in _segments(active):
            substeps = fine if changing else coarse
            offsets = stage_offsets(substeps)
            stage_times = times[first:last, None] + interval * offsets[None, :]
            road = _sample(grid, channels, (initial[S] + speed * stage_times).ravel())
            count, samples = last - first, len(offsets)
            stacked = road.reshape(3, count, samples).transpose(2, 0, 1)
            block = rk4_integrate(
                state, stacked.reshape(3 * samples, count), parameters, interval, substeps
            )
            trajectory[:, first:last] = block
            state = block[:, -1]
        return trajectory

    def _rk4_substeps(
        self, state: NDArray[np.float64], parameters: NDArray[np.float64], interval: float,
        speed: float,
    ) -> tuple[int, int]:  # fmt: skip
        """RK4 substeps per output interval: (on a constant road, where the road changes).

        Both keep h |lambda_max| <= 0.8 (RK4 is stable to about 2.8; at 0.8 its numerical
        damping of a mode is below 0.3 % of critical); where the road changes, the stage samples
        are also at most ``RK4_ROAD_SAMPLES_PER_STAGE`` table spacings apart.
        """
        jac = np.asarray(ring_functions().jacobian(state, parameters, [0.0, 0.0, 0.0]))
        fastest = float(np.max(np.abs(np.linalg.eigvals(jac))))
        stability = interval * fastest / 0.8
        road = interval * speed / (2.0 * RK4_ROAD_SAMPLES_PER_STAGE * self.solver.table_spacing)
        choices = (1, 2, 4, 8, 16, 32, 64)
        coarse_needed = max(1, math.ceil(stability))
        fine_needed = max(coarse_needed, math.ceil(road))
        if fine_needed > choices[-1]:
            raise ValueError(
                f"the output interval {interval:g} s needs {fine_needed} RK4 substeps (more "
                f"than 64; fastest eigenvalue {fastest:.3g} 1/s); raise sample_rate or use "
                "'cvodes'"
            )
        coarse = next(n for n in choices if n >= coarse_needed)
        fine = next(n for n in choices if n >= fine_needed)
        return coarse, fine


# ---------------------------------------------------------------------- helpers


def _properties_with(properties: TireProperties, values: Mapping[str, float]) -> TireProperties:
    """The property set carrying the model's .tir values, so that it can be written back.

    A key the set cannot hold (an MF default such as LMY for a file without it, which the
    model uses but the file's coefficient tables lack) stays in the model's parameters only.
    """
    changed = {
        key: value
        for key, value in values.items()
        if key not in PLAIN_PARAMETER_DEFAULTS and properties.get(key) != value
    }
    for key, value in changed.items():
        try:
            properties = properties.replace(**{key: value})
        except MissingPropertyError:
            continue
    return properties


def _check_plain_parameters(values: Mapping[str, float]) -> None:
    cams = values["cam_count"]
    if cams < 2 or cams != int(cams):
        raise ValueError(f"cam_count = {cams:g} must be a whole number >= 2")
    for name in ("rim_inertia", "axle_mass"):
        if values[name] <= 0:
            raise ValueError(f"{name} = {values[name]:g} must be > 0")
    if values["residual_damping_ratio"] < 0:
        raise ValueError(
            f"residual_damping_ratio = {values['residual_damping_ratio']:g} must be >= 0"
        )
    for key in ("BELT_MASS", "BELT_IYY", "FREQ_LONG", "FREQ_WINDUP", "VERTICAL_STIFFNESS",
                "UNLOADED_RADIUS", "FNOMIN", "LONGVL", "VXLOW", "NOMPRES", "INFLPRES"):  # fmt: skip
        if values[key] <= 0:
            raise ValueError(f"{key} = {values[key]:g} must be > 0")
    for key in ("DAMP_LONG", "DAMP_WINDUP", "DAMP_RESIDUAL", "DAMP_VLOW", "Q_BVX", "Q_BVT"):
        if values[key] < 0:
            raise ValueError(f"{key} = {values[key]:g} must be >= 0")


CoefficientT = TypeVar("CoefficientT")


def _coefficients(cls: type[CoefficientT], values: Mapping[str, float]) -> CoefficientT:
    """A coefficient set from the model's parameters (field names are lower-case .tir keys)."""
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    return cls(**{spec.name: values[spec.name.upper()] for spec in fields})


def _sample(
    grid: NDArray[np.float64], channels: NDArray[np.float64], positions: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Linear interpolation of the (3, n) road channels at positions (held at the ends)."""
    return np.vstack([np.interp(positions, grid, channel) for channel in channels])


_PARAMETER_INDEX = {name: i for i, name in enumerate(CONSTANT_NAMES)}


def _road_changes(
    grid: NDArray[np.float64],
    channels: NDArray[np.float64],
    begin: NDArray[np.float64],
    end: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Per interval [begin_k, end_k]: does any road channel vary on it (table points inside)?"""
    varying = np.zeros(len(grid), dtype=bool)
    step = np.any(np.abs(np.diff(channels, axis=1)) > 1e-12, axis=0)
    varying[:-1] |= step
    varying[1:] |= step
    counts = np.concatenate([[0], np.cumsum(varying)])
    # a margin of one road resolution either side catches the segment that holds a kink
    low = np.searchsorted(grid, begin, side="left") - 1
    high = np.searchsorted(grid, end, side="right") + 1
    low = np.clip(low, 0, len(grid))
    high = np.clip(high, 0, len(grid))
    return np.asarray(counts[high] - counts[low] > 0)


def _state_table(
    times: NDArray[np.float64],
    states: NDArray[np.float64],
    inputs: RingInputs,
    grid: NDArray[np.float64],
    channels: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """Time, states and outputs by name; the outputs evaluated by the NumPy backend."""
    belt_road = _sample(grid, channels, states[S] + states[DX])

    def road(_: object) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        return belt_road[0], belt_road[1], belt_road[2]

    _, outputs = ring_derivatives(list(states), inputs, road, NUMPY)
    data = {"t": times}
    data.update({name: states[i] for i, name in enumerate(STATE_NAMES)})
    data.update(
        {name: np.broadcast_to(np.asarray(outputs[name], dtype=np.float64), times.shape).copy()
         for name in OUTPUT_NAMES}
    )  # fmt: skip
    return data


def _segments(flags: NDArray[np.bool_]) -> list[tuple[int, int, bool]]:
    """Runs of equal flags as (first, last exclusive, flag)."""
    if len(flags) == 0:
        return []
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [len(flags)]])
    return [(int(a), int(b), bool(flags[a])) for a, b in itertools.pairwise(bounds)]


def _newton(
    residual: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    jacobian: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    start: NDArray[np.float64],
    name: str,
    tolerance: float = 1e-9,
    iterations: int = 60,
) -> NDArray[np.float64]:
    """Damped Newton (least-squares steps, backtracking) on a small dense system."""
    values = np.array(start, dtype=float)
    history = []
    for _ in range(iterations):
        f = residual(values)
        history.append(float(np.max(np.abs(f))))
        if history[-1] < tolerance:
            return values
        step = np.linalg.lstsq(jacobian(values), -f, rcond=None)[0]
        scale = 1.0
        for _ in range(20):  # backtracking line search on the residual norm
            trial = values + scale * step
            if np.linalg.norm(residual(trial)) < np.linalg.norm(f):
                break
            scale /= 2.0
        values = trial
    raise RuntimeError(
        f"{name}: Newton did not converge in {iterations} iterations; "
        f"residual history {history[-5:]}"
    )


def _mode_label(vector: NDArray[np.complex128], keep: list[int], constants: RingConstants) -> str:
    """Name a mode by where its kinetic energy sits (velocity components of the eigenvector).

    Belt fore-aft, belt vertical, belt rotation or rim rotation, whichever holds most; a rotation
    is "in-phase rotation" when belt and rim turn together, "wind-up" when against each other
    (with the rim fixed, every rotation is a wind-up).
    """
    component = dict(zip(keep, vector, strict=True))
    energies = {
        "fore-aft": constants.belt_mass * abs(component[VDX]) ** 2,
        "vertical": constants.belt_mass * abs(component[VZB]) ** 2,
        "belt rotation": constants.belt_inertia * abs(component[WB]) ** 2,
        "rim rotation": constants.rim_inertia * abs(component.get(WA, 0.0)) ** 2,
    }
    kind = max(energies, key=energies.__getitem__)
    if kind in ("fore-aft", "vertical"):
        return kind
    in_phase = (component[WB] * np.conj(component.get(WA, 0.0))).real > 0  # fixed rim: none
    return "in-phase rotation" if in_phase else "wind-up"
