"""The reductor: from a full :class:`~tiremodels.fetire.model.FETire` to its MEM reduced model.

Offline, in four stages whose wall times are kept in :attr:`Reduction.info`:

1. **snapshots** (:func:`~tiremodels.mor.snapshots.compute_snapshots`): static contact
   configurations over the road with their structural and cavity modes, through the runner;
2. **static training**: the inflated tire and the tire pressed to a few loads on a flat road,
   with their modes, so that the static and modal rigs of the reduced model stay in the span;
3. **basis** (:func:`~tiremodels.mor.basis.mass_orthonormal_basis`): ``V_s`` from the reference
   state, the configurations and static states relative to it and all structural modes; ``V_a``
   from all cavity modes;
4. **sampling** (:mod:`tiremodels.mor.ecsw`): element weights trained on the nonlinear
   remainder of the internal force increments of the configurations and the static states
   (default; the linear part about the reference is projected exactly) and on the remainder
   of the tangent along the lowest modes of the static states; or, in the increment form, on
   the increments themselves with the reference state perturbed along its lowest modes as
   well (which trains the tangent the dynamics needs).

Equations: ``docs/theory/mem.md``.
"""

from __future__ import annotations

import logging
import math
import os
import pickle
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from tiremodels._validation import require_positive
from tiremodels.fe.solvers import eigenmodes
from tiremodels.fetire.model import FETire
from tiremodels.mor.basis import mass_orthonormal_basis
from tiremodels.mor.ecsw import ecsw_per_group, tangent_training_matrix, training_matrix
from tiremodels.mor.reduced import LINEAR_KINDS, SAMPLING_FORMS, Reduction, SamplingForm
from tiremodels.mor.snapshots import SnapshotPlan, compute_snapshots
from tiremodels.road import FlatRoad

if TYPE_CHECKING:
    from tiremodels.mor.model import ReducedFETire

__all__ = ["ReductionSettings", "reduce_fe_tire", "train_reduction"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReductionSettings:
    """Tolerances of the basis and the sampling.

    Attributes
    ----------
    basis_tolerance : float
        Relative singular-value cut-off of the structural basis, in (0, 1).
    cavity_tolerance : float
        Relative singular-value cut-off of the cavity basis, in (0, 1).
    sampling_tolerance : float
        ECSW accuracy ``tau`` of the sampled reduced forces, > 0 (per training state, RMS).
    method : {"nnls", "lp"}
        ECSW solver: greedy sparse NNLS or the L1 linear program (HiGHS).
    static_loads : tuple of float
        Loads [N] of the static training states, as multiples of the plan's load.
    form : {"remainder", "increment"}
        What the sampled elements approximate (:class:`~tiremodels.mor.reduced.ProjectedForces`):
        the nonlinear remainder about the exactly projected linear part at the free-rolling
        state (default: on the medium mesh 299 elements instead of 541 at ``tau = 1e-2``,
        ``docs/theory/mem.md`` section 3.2), or the whole force increments.
    perturbed_modes : int or None
        Lowest modes of the reference state along which perturbed states train the sampling;
        ``None``: 12 in the increment form, 0 in the remainder form (whose tangent at the
        reference is exact, and whose remainder along a 1 mm mode is second order).
    tangent_modes : int or None
        Lowest modes of every static state (inflated, pressed) along which the sampled
        tangent is trained (:func:`~tiremodels.mor.ecsw.tangent_training_matrix`), relative to
        the stiffness along each mode; ``None``: 0 in the increment form, 25 in the remainder
        form. At most the modes computed per static state (the plan's ``modes``: a study's
        default of 20 trains 20; ``info["tangent_modes_per_state"]`` records the count). At
        rest the tire lacks the free-rolling state's centrifugal belt tension, so its tangent
        differs from the reference's all round the tire: without these rows the remainder form
        misses it (a 4.6 % modal error on the medium mesh, 0.47 % with them).
    perturbation : float
        Largest displacement [m] of a perturbed training state.
    exact_inflated_modes : bool
        Span the modes of the inflated, unloaded tire exactly (whatever ``basis_tolerance``).
        Off by default: the modal error of the reduced model comes from the sampled tangent,
        not the basis (on the coarse example the largest modal error grows from 0.25 % to
        2.0 % with it, ``docs/theory/mem.md`` section 6).
    """

    basis_tolerance: float = 1e-4
    cavity_tolerance: float = 1e-4
    sampling_tolerance: float = 2e-3
    method: Literal["nnls", "lp"] = "nnls"
    static_loads: tuple[float, ...] = (0.5, 1.0, 1.5)
    form: SamplingForm = "remainder"
    perturbed_modes: int | None = None
    tangent_modes: int | None = None
    perturbation: float = 1e-3
    exact_inflated_modes: bool = False

    def __post_init__(self) -> None:
        for name in ("basis_tolerance", "cavity_tolerance"):
            value = getattr(self, name)
            if not 0.0 < value < 1.0:
                raise ValueError(f"{name} = {value} must be in (0, 1)")
        require_positive("sampling_tolerance", self.sampling_tolerance)
        require_positive("perturbation", self.perturbation, "m")
        if self.method not in ("nnls", "lp"):
            raise ValueError(f"method = {self.method!r} must be 'nnls' or 'lp'")
        if any(not factor > 0.0 for factor in self.static_loads):
            raise ValueError(f"static_loads = {self.static_loads} must all be > 0")
        if self.form not in SAMPLING_FORMS:
            raise ValueError(f"form = {self.form!r} must be one of {SAMPLING_FORMS}")
        for name in ("perturbed_modes", "tangent_modes"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise ValueError(f"{name} = {value!r} must be None or an integer >= 0")
            object.__setattr__(self, name, int(value))  # a NumPy integer as a plain int

    @property
    def perturbed_mode_count(self) -> int:
        """Modes along which perturbed states are trained (``perturbed_modes`` resolved)."""
        if self.perturbed_modes is not None:
            return self.perturbed_modes
        return 12 if self.form == "increment" else 0

    @property
    def tangent_mode_count(self) -> int:
        """Modes per static state along which the tangent is trained (resolved)."""
        if self.tangent_modes is not None:
            return self.tangent_modes
        return 0 if self.form == "increment" else 25


def _static_training(
    model: FETire, plan: SnapshotPlan, settings: ReductionSettings, folder: Path
) -> dict[str, FloatArray]:
    """Inflated and statically pressed states with their modes (cached in ``static.npz``)."""
    target = folder / "static.npz"
    if target.is_file():
        with np.load(target) as data:
            return {key: data[key] for key in data.files}
    system = model.system
    states, modes, cavity_modes = [], [], []

    def add(u: FloatArray, stiffness: sp.csr_matrix) -> None:
        symmetric = sp.csr_matrix(0.5 * (stiffness + stiffness.T))
        _, shapes = eigenmodes(
            symmetric, system.mass, plan.modes, shift=-1.0, fixed=system.fixed, warn_unstable=False
        )
        states.append(u)
        modes.append(shapes)
        if system.options.cavity:
            _, pressure = system.cavity(u).cavity.modes(plan.cavity_modes)
            cavity_modes.append(np.asarray(pressure, dtype=np.float64))

    add(system.inflated(), system.structural_tangent(None))
    state = None
    for factor in settings.static_loads:
        state = system.press_to_load(
            FlatRoad(), factor * plan.load, guess=state, stiffness_guess=model._stiffness_guess
        )
        add(state.u, system.structural_tangent(state))
    data = {
        "states": np.stack(states, axis=1),
        "modes": np.concatenate(modes, axis=1),
        "cavity_modes": np.concatenate(cavity_modes, axis=1) if cavity_modes else np.zeros((0, 0)),
    }
    partial = folder / ".static.partial.npz"
    np.savez(partial, **data)
    os.replace(partial, target)
    return data


def train_reduction(
    model: FETire,
    plan: SnapshotPlan,
    folder: str | os.PathLike[str],
    settings: ReductionSettings | None = None,
    *,
    executor: Literal["serial", "processes", "dask"] = "serial",
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> Reduction:
    """Train (or finish training) the reduction of ``model`` for the runs of ``plan``.

    Parameters
    ----------
    model : FETire
        The full model; its mesh, rim and cavity option fix the reduction.
    plan : SnapshotPlan
        Road, speed, load and positions of the static contact configurations.
    folder : path
        Working folder: ``snapshots/`` (resumable), ``static.npz`` and the result
        ``reduction.npz``.
    settings : ReductionSettings, optional
        Tolerances.
    executor, workers, scheduler, progress
        How the configurations are computed (:func:`~tiremodels.doe.runner.run_tasks`).

    Returns
    -------
    Reduction
        Also written to ``folder / "reduction.npz"`` with the pickled model.
    """
    settings = settings or ReductionSettings()
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    clock = time.perf_counter()
    snapshots = compute_snapshots(
        model,
        plan,
        root / "snapshots",
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
    )
    timings["snapshots"] = time.perf_counter() - clock
    clock = time.perf_counter()
    static = _static_training(model, plan, settings, root)
    timings["static_training"] = time.perf_counter() - clock

    clock = time.perf_counter()
    system = model.system
    reference = snapshots.reference
    structure = np.concatenate(
        [
            reference[:, None],
            snapshots.displacements - reference[:, None],
            static["states"] - reference[:, None],
            snapshots.structural_modes,
            static["modes"],
        ],
        axis=1,
    )
    inflated_modes = static["modes"][:, : plan.modes] if settings.exact_inflated_modes else None
    basis = mass_orthonormal_basis(
        structure, system.mass, settings.basis_tolerance, exact=inflated_modes
    )
    cavity_basis = np.zeros((0, 0))
    cavity_size = 0
    if system.options.cavity:
        cavity_vectors = np.concatenate([snapshots.cavity_modes, static["cavity_modes"]], axis=1)
        cavity_mass = system.cavity(reference).cavity.mass
        cavity = mass_orthonormal_basis(cavity_vectors, cavity_mass, settings.cavity_tolerance)
        cavity_basis = cavity.vectors
        cavity_size = cavity.size
    timings["basis"] = time.perf_counter() - clock

    clock = time.perf_counter()
    training = [snapshots.displacements.T, static["states"].T]
    if settings.perturbed_mode_count:
        count = min(settings.perturbed_mode_count, snapshots.structural_modes.shape[1])
        shapes = snapshots.structural_modes[:, :count]
        scale = settings.perturbation / np.max(np.abs(shapes), axis=0)
        training += [
            (reference[:, None] + shapes * scale).T,
            (reference[:, None] - shapes * scale).T,
        ]
    states = np.concatenate(training, axis=0)
    # a configuration where the road is flat repeats the reference: no increment to train on
    change = states - reference[None, :]
    size = np.sqrt(np.einsum("ij,ij->i", change, (system.mass @ change.T).T))
    states = states[size > 1e-6 * math.sqrt(float(reference @ (system.mass @ reference)))]
    nonlinear = [
        name for name, group in system.assembler.groups.items() if group.kind not in LINEAR_KINDS
    ]
    remainder = settings.form == "remainder"
    G, b, layout = training_matrix(
        system.assembler,
        basis.vectors,
        states,
        nonlinear,
        normalize=True,
        reference=reference,
        linearised=remainder,
    )
    blocks = states.shape[0]
    static_states = static["states"].T
    per_state = static["modes"].shape[1] // static_states.shape[0]  # modes kept per state
    count = min(settings.tangent_mode_count, per_state)
    if count:
        directions = [
            static["modes"][:, j * per_state : j * per_state + count]
            for j in range(static_states.shape[0])
        ]
        G_t, b_t, _ = tangent_training_matrix(
            system.assembler,
            static_states,
            directions,
            nonlinear,
            reference=reference if remainder else None,
        )
        G, b = np.concatenate([G, G_t]), np.concatenate([b, b_t])
        blocks += count * static_states.shape[0]
    # each force block is divided by its state's whole increment, each tangent block by the
    # whole stiffness along its mode: tau is relative to the root-sum-square of those units
    sampling = ecsw_per_group(
        G, b, layout, settings.sampling_tolerance, settings.method, scale=math.sqrt(blocks)
    )
    timings["sampling"] = time.perf_counter() - clock
    sampled = sampling.per_group(layout)
    total_elements = int(sum(system.assembler.n_elements(name) for name in system.assembler.groups))
    info = {
        "plan": asdict(plan),
        "settings": asdict(settings),
        "structural_dofs": system.n_structure,
        "cavity_dofs": system.cavity().cavity.n_dofs if system.options.cavity else 0,
        "reduced_structural_dofs": basis.size,
        "reduced_cavity_dofs": cavity_size,
        "elements": total_elements,
        "sampled_elements": sampling.n_elements,
        "sampling_residual": sampling.relative_residual,
        "training_states": int(states.shape[0]),
        "tangent_training_blocks": int(blocks - states.shape[0]),
        "tangent_modes_per_state": int(count),
        "configurations": int(snapshots.displacements.shape[1]),
        "wall_time": timings,
        "model": model.describe(),
        "options": {name: str(getattr(model.options, name)) for name in ("mesh", "rim", "cavity")},
    }
    reduction = Reduction(
        offset=reference,
        structure_basis=basis.vectors,
        cavity_basis=cavity_basis,
        sampled=sampled,
        info=info,
        form=settings.form,
    )
    reduction.save(root / "reduction.npz", pickle.dumps(model))
    logger.info(
        "reduction: %d -> %d structural dofs, %d -> %d cavity dofs, %d of %d elements",
        system.n_structure, basis.size, info["cavity_dofs"], cavity_size, sampling.n_elements,
        total_elements,
    )  # fmt: skip
    return reduction


def reduce_fe_tire(
    model: FETire,
    plan: SnapshotPlan,
    folder: str | os.PathLike[str],
    settings: ReductionSettings | None = None,
    **runner: object,
) -> ReducedFETire:
    """The reduced model of ``model`` (:func:`train_reduction`, then :class:`ReducedFETire`)."""
    from tiremodels.mor.model import ReducedFETire

    reduction = train_reduction(model, plan, folder, settings, **runner)  # type: ignore[arg-type]
    return ReducedFETire(model, reduction)
