"""Training data for the MEM reduced FE tire, without dynamic runs.

The road is known before the run, and the ALE mesh does not rotate, so the gross nonlinear
deformation of a rolling tire is a sequence of static contact configurations: the tire with its
axle locked at the free-rolling deflection and spin, over the road shifted by equidistant steps
(REFERENCE section 4; the FE-tire paper, section 3). Each configuration is a steady ALE solve
(a homotopy from the flat road, :meth:`~tiremodels.fetire.system.TireSystem.solve_on_road`);
about each one the lowest structural eigenmodes (rim fixed, symmetric part of the tangent) and
the cavity modes on the deformed shape describe the dynamics. The configurations are
independent: they run through the DOE runner's executors (serial, processes, Dask), one
``.npz`` file per configuration, so an interrupted computation resumes where it stopped.
Equations: ``docs/theory/mem.md``.
"""

from __future__ import annotations

import functools
import logging
import os
import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels._validation import require_count, require_positive
from tiremodels.doe.runner import RunStore, Task, run_tasks
from tiremodels.fe.solvers import ConvergenceError, eigenmodes
from tiremodels.fetire.model import FETire
from tiremodels.fetire.system import road_level, run_averaging
from tiremodels.road import parse_road_spec

__all__ = [
    "SnapshotPlan",
    "Snapshots",
    "compute_snapshots",
    "configuration_positions",
    "stack",
]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SnapshotPlan:
    """Where and how many static contact configurations to compute.

    Attributes
    ----------
    road : str
        Road spec (:func:`tiremodels.road.parse_road_spec`), the road of the runs to reproduce.
    speed : float
        Road speed [m/s].
    load : float
        Vertical load the axle is locked at [N] (free-rolling state on the flat level).
    start : float
        Road coordinate of the first configuration [m].
    distance : float
        Road length the configurations cover [m], > 0.
    count : int
        Number of equidistant configurations, >= 1.
    modes : int
        Structural eigenmodes per configuration.
    cavity_modes : int
        Cavity modes per configuration (the constant-pressure mode included).
    sample_rate : float
        Output rate of the runs to reproduce [Hz]: it sets the road averaging of the contact
        (``2 V h``), which the configurations must share with the runs.
    """

    road: str
    speed: float
    load: float
    start: float
    distance: float
    count: int
    modes: int = 20
    cavity_modes: int = 8
    sample_rate: float = 2000.0

    def __post_init__(self) -> None:
        parse_road_spec(self.road)
        require_positive("speed", self.speed, "m/s")
        require_positive("load", self.load, "N")
        require_positive("distance", self.distance, "m")
        require_positive("sample_rate", self.sample_rate, "Hz")
        for name in ("count", "modes", "cavity_modes"):
            require_count(name, getattr(self, name))


#: Road shifts [m] tried in turn for a configuration whose homotopy fails: the load-stepping
#: Newton can stall where a node sits on a kink of the sampled road; a millimetre further on the
#: road (a fraction of the configuration spacing) the same deformation pattern solves.
RETRY_SHIFTS = (0.0, 1.0e-3, -1.0e-3)

#: Largest share of failed configurations a training may do without (they are left out, with a
#: warning); more failures raise.
MAX_FAILED_SHARE = 0.25


def configuration_positions(plan: SnapshotPlan) -> FloatArray:
    """Road coordinates [m] of the configurations: ``start + distance k / count``."""
    return plan.start + plan.distance * np.arange(plan.count) / plan.count


@dataclass(frozen=True)
class _Job:
    """One configuration: everything a worker needs (picklable)."""

    model: bytes  # the pickled FETire (without its assembled system)
    plan: SnapshotPlan
    index: int
    folder: str


@functools.lru_cache(maxsize=4)
def _model(blob: bytes) -> FETire:
    model = pickle.loads(blob)
    assert isinstance(model, FETire)
    return model


def _configuration(job: _Job) -> dict[str, float]:
    """Solve one static contact configuration and its modes; write ``config_<k>.npz``."""
    plan = job.plan
    system = _model(job.model).system
    road = parse_road_spec(plan.road)
    level = road_level(road, plan.start)
    free = system.free_rolling(plan.load, plan.speed)
    planned = float(configuration_positions(plan)[job.index])
    averaging = run_averaging(plan.speed, system.time_step(plan.sample_rate))
    for attempt, shift in enumerate(RETRY_SHIFTS):
        position = planned + shift
        try:
            state = system.solve_on_road(
                road, free.deflection, free, omega=free.omega, speed=plan.speed,
                start=position, reference_height=level, averaging=averaging,
            )  # fmt: skip
            break
        except ConvergenceError as error:
            if attempt == len(RETRY_SHIFTS) - 1:
                raise
            logger.info(
                "configuration %d at %.4f m failed (%s); retrying %.1f mm further",
                job.index, position, error, 1e3 * (RETRY_SHIFTS[attempt + 1] - shift),
            )  # fmt: skip
    stiffness = system.structural_tangent(state)
    symmetric = sp.csr_matrix(0.5 * (stiffness + stiffness.T))
    _, structural = eigenmodes(
        symmetric, system.mass, plan.modes, shift=-1.0, fixed=system.fixed, warn_unstable=False
    )
    cavity_modes: FloatArray = np.zeros((0, 0))
    if system.options.cavity:
        cavity = system.cavity(state.u).cavity
        _, vectors = cavity.modes(plan.cavity_modes)
        cavity_modes = np.asarray(vectors, dtype=np.float64)
    folder = Path(job.folder)
    target = folder / f"config_{job.index:04d}.npz"
    partial = folder / f".config_{job.index:04d}.partial.npz"
    np.savez(
        partial,
        u=state.u,
        structural_modes=structural,
        cavity_modes=cavity_modes,
        position=position,
        force=np.asarray(state.force),
    )
    os.replace(partial, target)  # a configuration file appears whole or not at all
    return {"position": position, "Fx": state.force[0], "Fz": state.force[1]}


@dataclass(frozen=True)
class Snapshots:
    """The training data of a reduced model, read from a snapshot folder.

    Attributes
    ----------
    positions : ndarray, shape (n_conf,)
        Road coordinates of the configurations [m].
    displacements : ndarray, shape (n_s, n_conf)
        Static contact configurations [m].
    reference : ndarray, shape (n_s,)
        The free-rolling state on the flat level [m] (the run's initial state).
    structural_modes : ndarray, shape (n_s, n_conf * modes)
        Mass-normalised structural modes about every configuration.
    cavity_modes : ndarray, shape (n_a, n_conf * cavity_modes)
        Cavity modes on every deformed shape (empty without a cavity).
    forces : ndarray, shape (n_conf, 2)
        Axle force ``(Fx, Fz)`` of each configuration [N].
    """

    positions: FloatArray
    displacements: FloatArray
    reference: FloatArray
    structural_modes: FloatArray
    cavity_modes: FloatArray
    forces: FloatArray

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> Snapshots:
        """Read every configuration of a snapshot folder, by index.

        Raises
        ------
        FileNotFoundError
            If the folder holds no configuration or no reference state.
        """
        root = Path(folder)
        files = sorted(root.glob("config_*.npz"))
        if not files:
            raise FileNotFoundError(f"{root} holds no config_*.npz snapshot files")
        reference_file = root / "reference.npz"
        if not reference_file.is_file():
            raise FileNotFoundError(f"{reference_file} is missing (run compute_snapshots)")
        data = [np.load(path) for path in files]
        cavity = [d["cavity_modes"] for d in data if d["cavity_modes"].size]
        return cls(
            positions=np.array([float(d["position"]) for d in data]),
            displacements=np.stack([d["u"] for d in data], axis=1),
            reference=np.load(reference_file)["u"],
            structural_modes=np.concatenate([d["structural_modes"] for d in data], axis=1),
            cavity_modes=np.concatenate(cavity, axis=1) if cavity else np.zeros((0, 0)),
            forces=np.stack([d["force"] for d in data]),
        )


def compute_snapshots(
    model: FETire,
    plan: SnapshotPlan,
    folder: str | os.PathLike[str],
    *,
    executor: Literal["serial", "processes", "dask"] = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> Snapshots:
    """Compute (or complete) the static contact configurations of a plan in ``folder``.

    Parameters
    ----------
    model : FETire
        The full model to reduce (its parameters and options).
    plan : SnapshotPlan
        Road, speed, load, positions, mode counts.
    folder : path
        Output folder: ``reference.npz``, ``config_<k>.npz`` and the run store ``runs/``;
        finished configurations are kept when the computation is rerun.
    executor, workers, scheduler, progress
        As :func:`tiremodels.doe.runner.run_tasks`.

    Returns
    -------
    Snapshots
        The training data.

    Raises
    ------
    RuntimeError
        If a configuration failed (its error is in the run store).
    """
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    free = model.system.free_rolling(plan.load, plan.speed)
    reference = root / "reference.npz"
    if not reference.is_file():
        partial = root / ".reference.partial.npz"
        np.savez(partial, u=free.u, omega=free.omega, deflection=free.deflection)
        os.replace(partial, reference)
    blob = pickle.dumps(model)  # FETire pickles without its assembled system
    tasks = [
        Task(
            key=f"config_{index:04d}",
            payload=_Job(blob, plan, index, str(root)),
            labels={"index": index},
        )
        for index in range(plan.count)
    ]
    table = run_tasks(
        tasks,
        _configuration,
        RunStore(root / "runs"),
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        description="snapshots",
        retry_failed=True,  # a failed configuration is tried again (the others are kept)
    )
    failed = table[table["status"] != "ok"] if "status" in table else table.iloc[0:0]
    if len(failed) > MAX_FAILED_SHARE * plan.count or len(failed) == plan.count:
        raise RuntimeError(
            f"{len(failed)} of {plan.count} configurations failed (at most "
            f"{MAX_FAILED_SHARE:.0%} may); see {root / 'runs'}"
        )
    if len(failed):
        logger.warning(
            "snapshots: training without %d of %d configurations (%s); see %s",
            len(failed), plan.count, ", ".join(map(str, failed["key"])), root / "runs",
        )  # fmt: skip
    return Snapshots.load(root)


def stack(snapshots: Sequence[Snapshots]) -> Snapshots:
    """Several snapshot sets (e.g. two roads or loads) as one."""
    if not snapshots:
        raise ValueError("stack needs at least one Snapshots")
    cavity = [s.cavity_modes for s in snapshots if s.cavity_modes.size]
    return Snapshots(
        positions=np.concatenate([s.positions for s in snapshots]),
        displacements=np.concatenate([s.displacements for s in snapshots], axis=1),
        reference=snapshots[0].reference,
        structural_modes=np.concatenate([s.structural_modes for s in snapshots], axis=1),
        cavity_modes=np.concatenate(cavity, axis=1) if cavity else np.zeros((0, 0)),
        forces=np.concatenate([s.forces for s in snapshots]),
    )
