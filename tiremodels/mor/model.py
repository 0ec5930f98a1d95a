"""``ReducedFETire``: the MEM hyper-reduced FE tire as a :class:`~tiremodels.model.TireModel`.

The reduced model of an :class:`~tiremodels.fetire.model.FETire` (fidelity ``"fe-mem"``): the
same rigs (static load, free rolling, modal, road run) through the same code paths, on the
reduced equations of :class:`~tiremodels.mor.reduced.ReducedSystem`. A reduction is trained once
(:func:`~tiremodels.mor.reductor.train_reduction`) and kept on disk; parameter changes keep the
basis and the sampled elements and re-project the operators, so a DOE over the reduced model
trains once. Theory: ``docs/theory/mem.md``.
"""

from __future__ import annotations

import functools
import math
import os
import pickle
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, Self

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from tiremodels._validation import require_choice
from tiremodels.data import tire_file
from tiremodels.fe.solvers import gyroscopic_modes
from tiremodels.fetire.model import FETire, cavity_label
from tiremodels.fetire.system import LoadedState
from tiremodels.model import register_model
from tiremodels.mor.reduced import ReducedSystem, Reduction
from tiremodels.mor.snapshots import SnapshotPlan
from tiremodels.rigs import Rig, RigResult, StaticLoad

__all__ = ["EXAMPLE_PLAN", "ReducedFETire", "ReductionMismatchError"]

FloatArray = NDArray[np.float64]

#: Options of the full model that the trained basis depends on (the mesh and what it holds).
STRUCTURAL_OPTIONS = ("mesh", "rim", "cavity")

#: Training plan of :meth:`ReducedFETire.example`: the coarse 205/55R16 over a 1 cm cleat at
#: 10 m/s and 3000 N (the contract suite's road run), 12 configurations over 1 m.
EXAMPLE_PLAN = SnapshotPlan(
    road="trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=0.5",
    speed=10.0,
    load=3000.0,
    start=0.0,
    distance=1.0,
    count=12,
    modes=20,
    cavity_modes=6,
    sample_rate=1000.0,
)


class ReductionMismatchError(ValueError):
    """A reduction used with a model of another mesh, rim or cavity option."""


@register_model
class ReducedFETire(FETire):
    """MEM hyper-reduced FE tire (fidelity ``"fe-mem"``).

    Parameters
    ----------
    full : FETire
        The full model (parameters and options). Its parameters may differ from those the
        reduction was trained with (a DOE): the operators are projected anew.
    reduction : Reduction
        Basis, offset and sampled elements (:func:`~tiremodels.mor.reductor.train_reduction`).
    kernels : {"compiled", "numpy"}, optional
        How a road run's Newton iterations evaluate the sampled elements' residual: in one
        call of C code compiled from CasADi expressions of the kernels
        (:mod:`tiremodels.fe.compiled`, CasADi's virtual machine without a C compiler), or with
        the NumPy kernels of the full model. Tangents always come from the NumPy kernels.
    reuse_tangent : bool, optional
        In a road run, keep the hyper-reduced structural tangent (``sum xi_e V_e^T K_e V_e``,
        the costly part) between Newton iterations and steps (modified Newton), and retry a
        step that fails with exact tangents before it is halved; the contact, damping and ALE
        terms are exact in every iteration. The converged states are those of full Newton to
        its tolerance.
    compiled_step : bool, optional
        With the compiled kernels and the kept tangent: solve each road-run step's Newton
        iterations in one compiled loop when Numba is installed (the ``fast`` extra;
        :mod:`tiremodels.mor.compiled_step`), the same iterations as the Python path to
        round-off. Without Numba, or with ``TIREMODELS_NUMBA=0``, the Python path is used.

    The three are choices of this object, kept by pickling, ``with_parameters`` and
    ``with_options`` but not stored by :meth:`save` (a loaded model has the defaults).

    Examples
    --------
    >>> from tiremodels.mor import ReducedFETire
    >>> from tiremodels.rigs import StaticLoad
    >>> tire = ReducedFETire.example()      # trains once per process on the coarse mesh
    >>> curve = tire.run(StaticLoad(loads=(3000.0,))).curve
    >>> 150e3 < curve["radial_stiffness"].iloc[0] < 350e3
    True
    """

    fidelity: ClassVar[str] = "fe-mem"
    #: Its states carry the full displacement in a press, not in a road run (reduced coordinates).
    field_rigs: ClassVar[tuple[type[Rig], ...]] = (StaticLoad,)
    full: FETire
    reduction: Reduction

    def __init__(
        self,
        full: FETire,
        reduction: Reduction,
        *,
        kernels: Literal["compiled", "numpy"] = "compiled",
        reuse_tangent: bool = True,
        compiled_step: bool = True,
    ) -> None:
        require_choice("kernels", kernels, ("compiled", "numpy"))
        if isinstance(full, ReducedFETire):
            full = full.full
        trained = reduction.info.get("options")
        if isinstance(trained, Mapping):
            for name in STRUCTURAL_OPTIONS:
                if name in trained and str(trained[name]) != str(getattr(full.options, name)):
                    raise ReductionMismatchError(
                        f"the reduction was trained with {name} = {trained[name]!r}, the model "
                        f"has {name} = {getattr(full.options, name)!r}"
                    )
        self.full = full
        self.reduction = reduction
        self.kernels = kernels
        self.reuse_tangent = bool(reuse_tangent)
        self.compiled_step = bool(compiled_step)
        self.properties = full.properties
        self.options = full.options
        self._values = full._values
        self._system = None
        self._reduced: ReducedSystem | None = None

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        return (
            functools.partial(ReducedFETire, **self._same_solver()),
            (self.full, self.reduction),
        )

    def _same_solver(self) -> dict[str, Any]:
        return {
            "kernels": self.kernels,
            "reuse_tangent": self.reuse_tangent,
            "compiled_step": self.compiled_step,
        }

    # ------------------------------------------------------------------ construction

    @classmethod
    def example(cls) -> Self:
        """The coarse 205/55R16 reduced for :data:`EXAMPLE_PLAN` (trained once per process)."""
        full = FETire.from_tir(tire_file("205/55R16"))
        return cls(full, _example_reduction())

    @classmethod
    def from_tir(
        cls,
        path: str | os.PathLike[str],
        *,
        reduction: str | os.PathLike[str] | None = None,
        **options: Any,
    ) -> Self:
        """A reduced model of the ``.tir`` tire from a saved reduction file.

        Parameters
        ----------
        path : path
            The ``.tir`` file (the tire's dimensions).
        reduction : path
            A ``reduction.npz`` written by :func:`~tiremodels.mor.reductor.train_reduction`
            (or :meth:`save`); its mesh, rim and cavity options are used.
        **options
            Other :class:`~tiremodels.fetire.system.FETireOptions` (structure, spectral
            radius, lead-in, progress, ...). ``mesh``, ``rim`` and ``cavity`` may be given
            when they are those the reduction was trained with.

        Raises
        ------
        ValueError
            Without ``reduction``.
        ReductionMismatchError
            When ``mesh``, ``rim`` or ``cavity`` differ from the reduction's.
        """
        if reduction is None:
            raise ValueError(
                "ReducedFETire.from_tir needs reduction = path of a reduction.npz (train one "
                "with tiremodels.mor.train_reduction, or `tiremodels reduce`)"
            )
        loaded, blob = Reduction.load(reduction)
        trained = pickle.loads(blob) if blob else None
        base = FETire.from_tir(path)
        if isinstance(trained, FETire):
            base = base.with_options(
                **{name: getattr(trained.options, name) for name in STRUCTURAL_OPTIONS}
            )
            base = type(base)(base.properties, dict(trained.parameters), options=base.options)
        if options:
            base = base.with_options(**options)  # a mesh, rim or cavity unlike the trained one
        return cls(base, loaded)  # raises ReductionMismatchError

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        """A reduced model saved by :meth:`save` (its full model pickled in the same file).

        Only load files you wrote: the model is stored as a pickle.
        """
        reduction, blob = Reduction.load(path)
        if not blob:
            raise ValueError(f"{path} holds a reduction without a model; use from_tir")
        full = pickle.loads(blob)
        if not isinstance(full, FETire):
            raise ValueError(f"{path} does not hold an FETire model")
        return cls(full, reduction)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the reduction and the full model's parameters and options to ``path``."""
        return self.reduction.save(path, pickle.dumps(self.full))

    def with_parameters(self, **values: float) -> Self:
        """A new reduced model with some physical parameters changed (same reduction)."""
        return type(self)(
            self.full.with_parameters(**values), self.reduction, **self._same_solver()
        )

    def with_options(self, **options: Any) -> Self:
        """A new reduced model with other solver options (not mesh, rim or cavity)."""
        fixed = sorted(set(options) & set(STRUCTURAL_OPTIONS))
        if fixed:
            raise ReductionMismatchError(
                f"options {fixed} change the mesh the reduction was trained on; train a new "
                "reduction for them"
            )
        return type(self)(self.full.with_options(**options), self.reduction, **self._same_solver())

    def describe(self) -> str:
        """One line: the full model and the reduced sizes."""
        r = self.reduction
        return (
            f"ReducedFETire (fe-mem, {r.structure_size}+{r.cavity_size} dofs, "
            f"{r.sampled_elements} sampled elements) of {self.full.describe()}"
        )

    def _run(self, rig: Rig) -> RigResult:
        # The reduced operators are small dense matrices (k ~ 100): multithreaded BLAS only
        # adds synchronisation, and on a busy machine (a DOE on every core) it is several
        # times slower (docs/decisions/0012). One BLAS thread per run.
        with threadpool_limits(limits=1, user_api="blas"):
            return super()._run(rig)

    @property
    def system(self) -> ReducedSystem:  # type: ignore[override]
        """The reduced system (built on first use)."""
        if self._reduced is None:
            self._reduced = ReducedSystem(
                self.full.system,
                self.reduction,
                compiled=self.kernels == "compiled",
                reuse_tangent=self.reuse_tangent,
                compiled_step=self.compiled_step,
            )
        return self._reduced

    # ------------------------------------------------------------------ modal hooks

    def _displacement_shapes(self, shapes: FloatArray) -> FloatArray:
        return np.asarray(self.system.mode_shapes(shapes), dtype=np.float64)

    def _cavity_modes(
        self, state: LoadedState | None, omega: float, max_frequency: float
    ) -> list[dict[str, Any]]:
        system = self.system
        q = system.inflated() if state is None else system._q(state)
        cavity = system.cavity(q)
        if omega == 0.0:
            values, vectors = scipy.linalg.eigh(cavity.stiffness, cavity.mass)
            frequencies = np.sqrt(np.clip(values, 0.0, None)) / (2.0 * math.pi)
            modes: NDArray[Any] = vectors
        else:
            G_a, K_ga = cavity.cavity.convection(-omega)
            Va = self.reduction.cavity_basis
            count = min(7, Va.shape[1] - 1)
            frequencies, modes = gyroscopic_modes(
                cavity.stiffness + Va.T @ (K_ga @ Va), Va.T @ (G_a @ Va), cavity.mass, count
            )
        shapes = self.reduction.cavity_basis @ modes
        rows = []
        for k, frequency in enumerate(frequencies[:8]):
            if frequency < 1.0 or frequency > max_frequency:
                continue
            rows.append(
                {
                    "frequency": float(frequency),
                    "damping_ratio": math.nan,
                    "label": cavity_label(cavity.cavity.mesh.nodes, shapes[:, k], omega),
                }
            )
        return rows


@functools.lru_cache(maxsize=1)
def _example_reduction() -> Reduction:
    from tiremodels.mor.reductor import train_reduction

    full = FETire.from_tir(tire_file("205/55R16"))
    with tempfile.TemporaryDirectory(prefix="tiremodels-mem-example-") as folder:
        return train_reduction(full, EXAMPLE_PLAN, folder, progress=False)
