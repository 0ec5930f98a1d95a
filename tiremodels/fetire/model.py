"""``FETire``: the nonlinear ALE finite-element tire as a :class:`~tiremodels.model.TireModel`.

The high-fidelity level of the FE-tire paper (``seeds/000``, REFERENCE section 4) in the wheel
plane: tread and steel-belt ring of quads with rebar layers, inflated sidewall membranes, beads
on a rigid or flexible alloy rim, the air cavity (convected Helmholtz) coupled both ways,
inflation as a follower load, penalty contact with the road flowing through the non-rotating
mesh, refined in the contact window. Rigs: :class:`~tiremodels.rigs.StaticLoad`,
:class:`~tiremodels.rigs.FreeRolling`, :class:`~tiremodels.rigs.Modal` and
:class:`~tiremodels.rigs.RoadRun`. Theory: ``docs/theory/fe.md``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar, Self

import numpy as np
import pandas as pd
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels.data import tire_file
from tiremodels.fe.contact import contact_length
from tiremodels.fe.solvers import eigenmodes, gyroscopic_modes
from tiremodels.fetire.fields import TireFields
from tiremodels.fetire.mesh import MeshDensity
from tiremodels.fetire.parameters import PARAMETER_UNITS, default_parameters
from tiremodels.fetire.system import FETireOptions, LoadedState, RunSample, TireSystem
from tiremodels.fields import FieldFrame, require_meshio
from tiremodels.model import TireModel, UnsupportedRigError, check_parameter_values, register_model
from tiremodels.properties import TireProperties
from tiremodels.rigs import (
    FieldsUnavailableError,
    FreeRolling,
    FreeRollingResult,
    Modal,
    ModalResult,
    Rig,
    RigResult,
    RoadRun,
    RoadRunResult,
    StaticLoad,
    StaticLoadResult,
)
from tiremodels.road import FlatRoad

__all__ = ["FETire", "UnsupportedFieldsError", "UnsupportedRigSettingError"]

FloatArray = NDArray[np.float64]

#: Parameters that may be zero (all others must be > 0).
_MAY_BE_ZERO = ("friction", "damping_ratio", "contact_smoothing", "sidewall_radial_stiffness",
                "sidewall_tangential_stiffness")  # fmt: skip
#: Deflection step [m] of the central difference that gives the radial stiffness.
STIFFNESS_STEP = 2.5e-4
#: Number of structural modes computed by the Modal rig before filtering by frequency.
MODE_COUNT = 30


class UnsupportedRigSettingError(UnsupportedRigError):
    """The model runs this rig, but not with one of the settings asked for (e.g. camber)."""

    def __init__(self, model: str, rig: str, setting: str, reason: str) -> None:
        self.setting = setting
        TypeError.__init__(self, f"{model} cannot run {rig} with {setting}: {reason}")
        self.model, self.rig, self.supported = model, rig, ()


class UnsupportedFieldsError(UnsupportedRigSettingError, FieldsUnavailableError):
    """The model runs this rig, but cannot return its fields (``fields=True``).

    Both an :class:`UnsupportedRigSettingError` (the setting ``fields = True``) and the
    contract's :class:`~tiremodels.rigs.FieldsUnavailableError`, raised before running.
    """


@register_model
class FETire(TireModel):
    """Nonlinear ALE finite-element tire in the wheel plane (fidelity ``"fe"``).

    Parameters
    ----------
    properties : TireProperties
        The tire (dimensions, ``BELT_MASS``, ``INFLPRES``); 205/55R16 by default.
    parameters : Mapping[str, float], optional
        Changes to the defaults of :func:`~tiremodels.fetire.parameters.default_parameters`
        (names and units: :data:`~tiremodels.fetire.parameters.PARAMETER_UNITS`).
    options : FETireOptions, optional
        Mesh density, rim, linearised or nonlinear structure, cavity, solver settings.

    Examples
    --------
    >>> from tiremodels.fetire import FETire
    >>> from tiremodels.rigs import StaticLoad
    >>> tire = FETire.example()                     # coarse mesh, 205/55R16, 2.0 bar
    >>> curve = tire.run(StaticLoad(loads=(4000.0,))).curve
    >>> 150e3 < curve["radial_stiffness"].iloc[0] < 350e3
    True
    """

    fidelity: ClassVar[str] = "fe"
    supported_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad, FreeRolling, Modal, RoadRun)
    field_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad, RoadRun)

    def __init__(
        self,
        properties: TireProperties,
        parameters: Mapping[str, float] | None = None,
        *,
        options: FETireOptions | None = None,
    ) -> None:
        base = default_parameters(properties)
        merged = check_parameter_values(type(self).__name__, base, dict(parameters or {}))
        for name, value in merged.items():
            if value < 0.0 or (value == 0.0 and name not in _MAY_BE_ZERO):
                rule = ">= 0" if name in _MAY_BE_ZERO else "> 0"
                raise ValueError(
                    f"{type(self).__name__}: {name} = {value:g} {PARAMETER_UNITS[name]} must be "
                    f"{rule}"
                )
        if merged["damping_ratio"] >= 1.0:
            raise ValueError(f"damping_ratio = {merged['damping_ratio']:g} must be < 1")
        self.properties = properties
        self.options = options if options is not None else FETireOptions()
        self._values = MappingProxyType(merged)
        self._system: TireSystem | None = None

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        # pickled without the assembled system (rebuilt on first use in the other process)
        return (_rebuild, (self.properties, dict(self._values), self.options))

    # ------------------------------------------------------------------ contract

    @classmethod
    def example(cls) -> Self:
        """The bundled 205/55R16 on a coarse mesh with a rigid rim (quick: tests, notebooks)."""
        return cls.from_tir(tire_file("205/55R16"))

    @classmethod
    def from_tir(
        cls,
        path: str | os.PathLike[str],
        *,
        mesh: str | MeshDensity = "coarse",
        rim: str = "rigid",
        structure: str = "nonlinear",
        cavity: bool = True,
        spectral_radius: float = 0.8,
        substeps: int = 1,
        gap: str = "vertical",
        lead_in: float = 0.05,
        progress: bool = False,
    ) -> Self:
        """Build from a ``.tir`` file with the given options (see :class:`FETireOptions`)."""
        options = FETireOptions(
            mesh=mesh, rim=rim, structure=structure, cavity=cavity,  # type: ignore[arg-type]
            spectral_radius=spectral_radius, substeps=substeps, gap=gap,  # type: ignore[arg-type]
            lead_in=lead_in, progress=progress,
        )  # fmt: skip
        return cls(TireProperties.from_tir(path), options=options)

    @property
    def parameters(self) -> Mapping[str, float]:
        """The physical parameters [SI], read-only (units in ``PARAMETER_UNITS``)."""
        return self._values

    def with_parameters(self, **values: float) -> Self:
        """A new model with some parameters changed (this one is unchanged)."""
        merged = check_parameter_values(type(self).__name__, self._values, values)
        return type(self)(self.properties, merged, options=self.options)

    def with_options(self, **options: Any) -> Self:
        """A new model with other options (fields of :class:`FETireOptions`)."""
        valid = {f.name for f in dataclasses.fields(FETireOptions)}
        unknown = sorted(set(options) - valid)
        if unknown:
            raise ValueError(
                f"FETire options {unknown} are unknown; valid options are {sorted(valid)}"
            )
        return type(self)(
            self.properties, self._values, options=dataclasses.replace(self.options, **options)
        )

    def describe(self) -> str:
        """One line: class, fidelity, tire, mesh, rim and structure."""
        o = self.options
        mesh = o.mesh if isinstance(o.mesh, str) else "custom"
        return (
            f"FETire (fe, {mesh} mesh, {o.rim} rim, {o.structure}"
            f"{', cavity' if o.cavity else ''}) from {self.properties.source}"
        )

    @property
    def system(self) -> TireSystem:
        """The assembled FE system (built on first use)."""
        if self._system is None:
            self._system = TireSystem(self.properties, self._values, self.options)
        return self._system

    def _run(self, rig: Rig) -> RigResult:
        if getattr(rig, "fields", False):
            require_meshio()  # fail before the run, not when writing its fields
        if isinstance(rig, StaticLoad):
            return self._static_load(rig)
        if isinstance(rig, FreeRolling):
            return self._free_rolling(rig)
        if isinstance(rig, Modal):
            return self._modal(rig)
        assert isinstance(rig, RoadRun)
        return self._road_run(rig)

    def _unsupported(self, rig: Rig, setting: str, reason: str) -> UnsupportedRigSettingError:
        return UnsupportedRigSettingError(type(self).__name__, type(rig).__name__, setting, reason)

    def _field_output(self) -> TireFields:
        """The field builder on the full system (a reduced model's states carry the full u)."""
        system = self.system
        full = system if isinstance(system, TireSystem) else getattr(system, "full", None)
        if not isinstance(full, TireSystem):
            raise UnsupportedFieldsError(
                type(self).__name__, "rig", "fields = True", "the model has no full FE system"
            )
        return TireFields(full, self.options.cavity)

    # ------------------------------------------------------------------ rigs

    def _state_at(
        self, load: float | None, deflection: float | None, omega: float = 0.0, speed: float = 0.0
    ) -> LoadedState:
        system = self.system
        if load is not None:
            return system.press_to_load(
                FlatRoad(), load, omega=omega, speed=speed, stiffness_guess=self._stiffness_guess
            )
        assert deflection is not None
        return system.solve_state(FlatRoad(), deflection, omega=omega, speed=speed)

    @property
    def _stiffness_guess(self) -> float:
        return float(self.properties.get("VERTICAL_STIFFNESS") or 2.0e5)

    def _static_load(self, rig: StaticLoad) -> StaticLoadResult:
        if rig.camber != 0.0:
            raise self._unsupported(rig, f"camber = {rig.camber:g} rad", "the model is in-plane")
        system = self.system
        rows, pressure_rows = [], []
        state: LoadedState | None = None
        width = system.section.tread_width
        output = self._field_output() if rig.fields else None
        frames: list[FieldFrame] = []
        for index, target in enumerate(rig.targets):
            if rig.controlled == "load":
                state = system.press_to_load(
                    FlatRoad(), target, guess=state, stiffness_guess=self._stiffness_guess
                )
            else:
                state = system.solve_state(FlatRoad(), target, guess=state)
            upper = system.solve_state(FlatRoad(), state.deflection + STIFFNESS_STEP, guess=state)
            lower = system.solve_state(FlatRoad(), state.deflection - STIFFNESS_STEP, guess=state)
            stiffness = (upper.contact.total_force[1] - lower.contact.total_force[1]) / (
                2.0 * STIFFNESS_STEP
            )
            x, p = self._pressure(state)
            length = contact_length(x, p)
            rows.append(
                {
                    "deflection": state.deflection,
                    "Fz": float(state.contact.total_force[1]),
                    "radial_stiffness": stiffness,
                    "contact_length": length,
                    "contact_width": width,
                    "contact_area": length * width,
                    "camber": 0.0,
                }
            )
            pressure_rows += [
                {"point": index, "x": float(xi), "pressure": float(pi)}
                for xi, pi in zip(x, p / (system.contact_tributary * width), strict=True)
            ]
            if output is not None:
                label = f"Fz = {rows[-1]['Fz']:.6g} N, deflection = {state.deflection:.6g} m"
                frames.append(output.frame(float(index), label, state.u, p))
        return StaticLoadResult(
            rig=rig,
            model=self.describe(),
            curve=pd.DataFrame(rows),
            pressure=pd.DataFrame(pressure_rows),
            fields=None if output is None else output.history(frames, "step"),
            info={
                "contact_length": "4 x the standard deviation of the contact force along x "
                "(fe.contact.contact_length): converges with the mesh",
                "contact_width": "the tread slab width of the in-plane model",
                "deflection": "road raised above the inflated tread bottom",
            },
        )

    def _pressure(self, state: LoadedState) -> tuple[FloatArray, FloatArray]:
        system = self.system
        ids = system.contact_nodes
        x = system.X[ids, 0] + state.u[2 * ids]
        return x, np.asarray(state.contact.normal_forces, dtype=np.float64)

    def _free_rolling(self, rig: FreeRolling) -> FreeRollingResult:
        system = self.system
        if rig.load is not None:
            state = system.free_rolling(rig.load, rig.speed)
        else:
            assert rig.deflection is not None
            static = system.solve_state(FlatRoad(), rig.deflection)
            state = system.free_rolling(float(static.contact.total_force[1]), rig.speed)
        table = pd.DataFrame(
            [
                {
                    "speed": rig.speed,
                    "Fz": float(state.contact.total_force[1]),
                    "deflection": state.deflection,
                    "omega_free": state.omega,
                    "effective_rolling_radius": rig.speed / state.omega,
                    "Fx_residual": state.force[0],
                }
            ]
        )
        return FreeRollingResult(
            rig=rig, model=self.describe(), table=table,
            info={"method": "steady ALE rolling, secant on the spin until the axle Fx = 0",
                  "load": "controlled to the vertical contact force"},
        )  # fmt: skip

    def _modal(self, rig: Modal) -> ModalResult:
        if rig.rim != "fixed":
            raise self._unsupported(
                rig, f"rim = {rig.rim!r}", "the FE tire's rim is clamped (rim = 'fixed')"
            )
        system = self.system
        omega = 0.0
        state: LoadedState | None = None
        if rig.load is not None or rig.speed > 0.0:
            if rig.load is not None and rig.speed > 0.0:
                state = system.free_rolling(rig.load, rig.speed)
                omega = state.omega
            elif rig.load is not None:
                state = self._state_at(rig.load, None)
            else:
                omega = rig.speed / system.inflated_radius()
        stiffness = system.structural_tangent(state)
        if state is None and omega > 0.0:
            _, K_omega, _ = system.ale.matrices(omega)
            stiffness = sp.csr_matrix(stiffness - K_omega)
        count = min(MODE_COUNT, system.n_structure - system.fixed.size - 2)
        if omega > 0.0:
            G, _, _ = system.ale.matrices(omega)
            frequencies, complex_modes = gyroscopic_modes(
                stiffness, G, system.mass, count, shift=0.0, fixed=system.fixed
            )
            # a complex mode has an arbitrary phase: turn its largest component real first
            peak = np.argmax(np.abs(complex_modes), axis=0)
            phase = complex_modes[peak, np.arange(complex_modes.shape[1])]
            shapes = np.real(complex_modes * np.exp(-1j * np.angle(phase))[None, :])
        else:
            frequencies, shapes = eigenmodes(
                stiffness, system.mass, count, shift=-1.0, fixed=system.fixed
            )
        shapes = self._displacement_shapes(shapes)
        rows: list[dict[str, Any]] = []
        for k, frequency in enumerate(frequencies):
            if frequency > rig.max_frequency or frequency <= 0.0:
                continue
            rows.append(
                {
                    "frequency": float(frequency),
                    "damping_ratio": system.damping_ratio_at(float(frequency)),
                    "label": structural_label(system, shapes[:, k]),
                }
            )
        if self.options.cavity:
            rows += self._cavity_modes(state, omega, rig.max_frequency)
        rows.sort(key=lambda row: row["frequency"])
        modes = pd.DataFrame(
            [{"mode": i + 1, **row} for i, row in enumerate(rows)],
            columns=["mode", "frequency", "damping_ratio", "label"],
        )
        return ModalResult(
            rig=rig, model=self.describe(), modes=modes,
            info={"structure": "rim fixed, tangent at the inflated (loaded, rolling) state; "
                  "loaded: the contact tangent of the state (rolling: with its friction terms)",
                  "cavity": "rigid-walled cavity on the deformed shape, air swirling with the "
                  "tire when rolling; structure and cavity modes are computed uncoupled",
                  "damping_ratio": "Rayleigh damping of the structure; NaN for the cavity"},
        )  # fmt: skip

    def _displacement_shapes(self, shapes: FloatArray) -> FloatArray:
        """Mode shapes as displacements of the mesh (a reduced model expands its coordinates)."""
        return shapes

    def _cavity_modes(
        self, state: LoadedState | None, omega: float, max_frequency: float
    ) -> list[dict[str, Any]]:
        system = self.system
        cavity = system.cavity(None if state is None else state.u).cavity
        frequencies, modes = cavity.modes(7, omega=-omega)
        rows = []
        for k, frequency in enumerate(frequencies):
            if frequency < 1.0 or frequency > max_frequency:  # skip the constant-pressure mode
                continue
            rows.append(
                {
                    "frequency": float(frequency),
                    "damping_ratio": math.nan,
                    "label": cavity_label(cavity.mesh.nodes, modes[:, k], omega),
                }
            )
        return rows

    def _road_run(self, rig: RoadRun) -> RoadRunResult:
        if rig.axle != "fixed":
            raise self._unsupported(rig, f"axle = {rig.axle!r}", "the FE tire locks its axle")
        if rig.load is None:
            raise self._unsupported(
                rig, "axle_height", "the FE tire is pressed to a load, then its axle is locked"
            )
        observe = None
        frames: list[FieldFrame] = []
        fields: TireFields | None = None
        if rig.fields:
            if not isinstance(self.system, TireSystem):
                raise UnsupportedFieldsError(
                    type(self).__name__, type(rig).__name__, "fields = True",
                    "the reduced road run lives in the reduced coordinates and keeps no full "
                    "states; run the full FETire (StaticLoad fields are available)",
                )  # fmt: skip
            fields = recorder = self._field_output()
            count = [0]

            def observe(sample: RunSample) -> None:
                if count[0] % rig.field_stride == 0:
                    label = f"t = {sample.t:.6g} s"
                    frames.append(
                        recorder.frame(
                            sample.t,
                            label,
                            sample.u,
                            sample.normal_forces,
                            sample.acoustic_pressure,
                        )
                    )
                count[0] += 1

        output = self.system.road_run(
            rig.road,
            rig.speed,
            rig.load,
            rig.run_duration,
            rig.sample_rate,
            start=rig.start,
            **({} if observe is None else {"observe": observe}),  # reduced: no observer
        )
        timeseries = pd.DataFrame(
            {
                "t": output.t,
                "x": output.x,
                "Fx": output.Fx,
                "Fz": output.Fz,
                "My": output.My,
                "contact_normal_force": output.contact_normal_force,
                "axle_z": np.zeros(output.t.size),
                "omega": np.full(output.t.size, output.state.omega),
            }
        )
        return RoadRunResult(
            rig=rig, model=self.describe(), timeseries=timeseries,
            fields=None if fields is None else fields.history(frames, "s"),
            info={"axle": "pressed to the load on the free-rolling state, then locked",
                  "spin": f"held at the free-rolling spin {output.state.omega:.6g} rad/s",
                  "newton_iterations": int(output.iterations.sum()),
                  "structure": self.options.structure, "rim": self.options.rim},
        )  # fmt: skip


def _rebuild(
    properties: TireProperties, values: Mapping[str, float], options: FETireOptions
) -> FETire:
    """Unpickle an :class:`FETire`."""
    return FETire(properties, values, options=options)


def _fourier_order(angles: FloatArray, radial: FloatArray, tangential: FloatArray) -> int:
    """Dominant circumferential order of a ring displacement sampled at (non-uniform) angles."""
    weights = np.gradient(np.unwrap(angles))
    powers = []
    for n in range(24):
        phase = np.exp(-1j * n * angles) * weights
        powers.append(abs(np.sum(radial * phase)) ** 2 + abs(np.sum(tangential * phase)) ** 2)
    return int(np.argmax(powers))


def structural_label(system: TireSystem, shape: FloatArray) -> str:
    """Name a structural mode by its dominant belt shape (order n, direction for n = 1)."""
    liner = system.mesh.node_sets["inner_liner"]
    theta = system.tire_mesh.angles
    d = shape.reshape(-1, 2)[liner]
    radial = d[:, 0] * np.cos(theta) + d[:, 1] * np.sin(theta)
    tangential = -d[:, 0] * np.sin(theta) + d[:, 1] * np.cos(theta)
    n = _fourier_order(theta, radial, tangential)
    if n == 0:
        return "rotational" if np.abs(tangential).mean() > np.abs(radial).mean() else "breathing"
    if n == 1:
        mean = d.mean(axis=0)
        return "vertical" if abs(mean[1]) > abs(mean[0]) else "fore-aft"
    return f"belt n={n}"


def cavity_label(nodes: FloatArray, mode: NDArray[Any], omega: float) -> str:
    """Name a cavity mode: order n, and for n = 1 at rest its direction (pressure extremes)."""
    theta = np.arctan2(nodes[:, 1], nodes[:, 0])
    values = np.real(mode)
    powers = [abs(np.sum(values * np.exp(-1j * n * theta))) for n in range(12)]
    n = int(np.argmax(powers))
    if n == 1 and omega == 0.0:
        peak = theta[np.argmax(np.abs(values))]
        return (
            "cavity n=1 vertical"
            if abs(np.sin(peak)) > abs(np.cos(peak))
            else ("cavity n=1 fore-aft")
        )
    return f"cavity n={n}"
