"""Quasi-static steady rolling of the NPT: the mesh turns with the wheel, the road slides under it.

The spokes break the axisymmetry that a steady-state (ALE, streamline) formulation needs: a spoke
is a material feature that moves with the wheel, so no field of the NPT is steady in a
non-rotating frame; only the pitch-periodic cycle is. This module therefore rolls the wheel
itself, in the Lagrangian frame of the FE core, and takes the steady state as the cycle it
settles into:

* the hub is rigid and turns by ``theta`` about the axle, which stays put; the flat road sits
  ``deflection`` above the unloaded tread bottom and moves backwards by ``rho`` per radian of
  hub rotation, ``rho = V / Omega`` (so the slip ratio ``kappa = (Omega Re - V) / V`` is
  ``Re / rho - 1``);
* every increment ``dtheta`` is a static equilibrium (quasi-static: at 10 km/h the centrifugal
  load on the band is about 0.1 % of its stiffness stress, see ``docs/theory/npt.md``), solved
  by Newton from the previous state turned rigidly by ``dtheta``;
* tread nodes touch the road by the FE core's penalty contact (:class:`~tiremodels.fe.contact.\
  RoadContact`, frictionless normal part) and carry Coulomb friction with elastic stick: a
  tangential penalty ``k_t`` and a return map on ``|f_t| <= mu f_n`` with the friction force of
  the previous increment as history, so the force depends on the slip path, not on a slip rate;
* the forces are averaged over one spoke pitch, the period of the steady cycle, once the cycle
  is estimated to be within a tolerance of its limit.

The slow part of the transient is the wind-up of the shear band against the hub: the spokes
make the wheel torsionally soft, so the longitudinal force relaxes towards its steady value by
only about 10 % per pitch (a relaxation length of about 1 m). Rather than rolling for several
revolutions, :meth:`RollingProblem.steady` shoots for the steady wind-up: after three pitches
it extrapolates their means geometrically (Aitken), turns the hub against the stuck
patch by the angle that moves the force there (the wind-up stiffness ``dFx/dpsi`` measured by
the same kind of step) and rolls on, until the extrapolated distance of the pitch average from
its limit is below a tolerance.

Sign conventions: wheel plane, x forward, z up (ISO-W); the road's force on the tire ``F_x > 0``
forward (driving), ``F_z > 0`` pressing; hub rotation positive when the wheel rolls forward.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import scipy.sparse as sp
from numpy.typing import NDArray
from tqdm import tqdm

from tiremodels._validation import require_positive
from tiremodels.fe.assembly import Assembler
from tiremodels.fe.contact import RoadContact
from tiremodels.fe.solvers import ConvergenceError, Ordering, newton

__all__ = ["RollingCycle", "RollingProblem", "RollingSettings", "RollingState"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class RollingSettings:
    """Discretisation and convergence of a quasi-static rolling run.

    Attributes
    ----------
    steps_per_pitch : int
        Increments per spoke pitch (the averaging period), >= 4.
    window : float
        Half angle [rad] of the candidate contact window about the bottom.
    tolerance : float
        Relative Newton tolerance (-).
    drift_tolerance : float
        Steady when the pitch average of ``F_x`` is estimated to lie within this share of
        ``F_z`` of its limit (-).
    max_corrections : int
        Most wind-up corrections before :meth:`RollingProblem.steady` gives up.
    contraction : float
        First guess of the share of the force error left after one pitch (-), in (0, 1); refined
        from the drifts as the run goes.
    branch_workers : int
        Processes of a slip sweep (1 or 2): with 2 the driving and the braking branch run at
        the same time (each a spawned process that rebuilds the model, about 1 s).
    progress : bool
        Show a progress bar of the pitches rolled by each steady-state search (a rolling run
        takes tens of seconds to minutes); hidden when the output is not a terminal.
    """

    steps_per_pitch: int = 6
    window: float = math.radians(35.0)
    tolerance: float = 1e-6
    drift_tolerance: float = 5e-3
    max_corrections: int = 8
    contraction: float = 0.9
    branch_workers: int = 1
    progress: bool = False

    def __post_init__(self) -> None:
        if int(self.steps_per_pitch) != self.steps_per_pitch or self.steps_per_pitch < 4:
            raise ValueError(f"steps_per_pitch = {self.steps_per_pitch!r} must be an integer >= 4")
        require_positive("window", self.window, "rad")
        require_positive("tolerance", self.tolerance, "-")
        require_positive("drift_tolerance", self.drift_tolerance, "-")
        if int(self.max_corrections) != self.max_corrections or self.max_corrections < 0:
            raise ValueError(f"max_corrections = {self.max_corrections!r} must be an integer >= 0")
        if not 0.0 < self.contraction < 1.0:
            raise ValueError(f"contraction = {self.contraction!r} must be in (0, 1)")
        if self.branch_workers not in (1, 2):
            raise ValueError(f"branch_workers = {self.branch_workers!r} must be 1 or 2")
        if not isinstance(self.progress, bool):
            raise ValueError(f"progress = {self.progress!r} must be True or False")


@dataclass(frozen=True)
class RollingState:
    """Where a rolling run stands: hub angle, displacement and the friction history.

    Attributes
    ----------
    theta : float
        Hub rotation [rad] from the reference mesh (positive rolling forward).
    u : ndarray, shape (n_dofs,)
        Displacement from the reference mesh [m], the rigid rotation included.
    traction : ndarray, shape (n_nodes,)
        Friction force of the road on each node along x [N] (zero off the road).
    previous_u : ndarray, optional
        The displacement one increment earlier (the predictor extrapolates it).
    """

    theta: float
    u: FloatArray = field(repr=False)
    traction: FloatArray = field(repr=False)
    previous_u: FloatArray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class RollingCycle:
    """A steady rolling cycle: histories and the averages over its last spoke pitch.

    Attributes
    ----------
    history : pandas.DataFrame
        Per increment: ``theta`` [rad], ``road_shift`` [m], ``Fx``, ``Fz`` [N], ``My`` [N m]
        (moment of the contact forces about the axle, ISO-W), ``sliding`` (share of the touching
        nodes that use more than 95 % of their friction), ``iterations`` (Newton) and ``kind``
        (``"roll"`` or ``"wind"``).
    Fx, Fz, My : float
        Averages over the last pitch [N, N, N m].
    drift : float
        Change of the pitch average of ``F_x`` over the last pitch [N].
    remaining : float
        Estimated distance of ``Fx`` from its steady limit [N] (Aitken's geometric extrapolation
        of the last three pitch averages).
    rolling_radius : float
        ``rho = V / Omega`` [m] of the run.
    state : RollingState
        The state at the end, to continue from.
    """

    history: pd.DataFrame
    Fx: float
    Fz: float
    My: float
    drift: float
    remaining: float
    rolling_radius: float
    state: RollingState


class RollingProblem:
    """Quasi-static rolling of a wheel with a rigid hub on a flat road with Coulomb friction.

    Parameters
    ----------
    assembler : Assembler
        Internal forces and tangent of the structure.
    reference : ndarray, shape (n_nodes, 2)
        Reference node coordinates [m], axle at the origin.
    surface_nodes : ndarray of int
        Tread surface nodes (contact candidates as they pass the bottom).
    hub_nodes : ndarray of int
        Nodes bonded to the rigid hub.
    contact : RoadContact
        Normal contact with the flat road (its candidate nodes are chosen at every increment).
    friction : float
        Coulomb coefficient ``mu`` (-).
    tangential_penalty : float
        Stick stiffness ``k_t`` per unit patch area [Pa/m].
    pitch : float
        Spoke pitch [rad] (the averaging period).
    settings : RollingSettings
        Step size, window and tolerances.
    ordering : str
        Sparse LU ordering.
    """

    def __init__(
        self,
        assembler: Assembler,
        reference: FloatArray,
        surface_nodes: IntArray,
        hub_nodes: IntArray,
        contact: RoadContact,
        friction: float,
        tangential_penalty: float,
        pitch: float,
        settings: RollingSettings | None = None,
        ordering: Ordering = "COLAMD",
    ) -> None:
        self.assembler = assembler
        self.reference = np.asarray(reference, dtype=np.float64)
        self.surface_nodes = np.asarray(surface_nodes, dtype=np.int64)
        self.hub_nodes = np.asarray(hub_nodes, dtype=np.int64)
        self.contact = contact
        self.friction = float(friction)
        self.tangential_penalty = require_positive("tangential_penalty", tangential_penalty, "Pa/m")
        self.pitch = require_positive("pitch", pitch, "rad")
        self.settings = settings or RollingSettings()
        self.ordering: Ordering = ordering
        self._surface_angles = np.arctan2(
            self.reference[self.surface_nodes, 0], -self.reference[self.surface_nodes, 1]
        )
        self._hub_dofs = np.concatenate([2 * self.hub_nodes, 2 * self.hub_nodes + 1])

    @property
    def step(self) -> float:
        """Hub rotation of one rolling increment [rad]."""
        return self.pitch / self.settings.steps_per_pitch

    def start(self, u: FloatArray) -> RollingState:
        """A rolling state at ``theta = 0`` from a static displacement ``u`` [m], no traction."""
        return RollingState(
            0.0, np.asarray(u, dtype=np.float64).copy(), np.zeros(len(self.reference))
        )

    # ------------------------------------------------------------------ one increment

    def advance(
        self, state: RollingState, dtheta: float, road_shift: float, kind: str = "roll"
    ) -> tuple[RollingState, dict[str, float | str]]:
        """One increment (see :meth:`_increment`), halved up to ``MAX_HALVINGS`` times when its
        Newton solve fails: the friction path is then followed more finely, not changed.

        Raises
        ------
        ConvergenceError
            When even the smallest part fails.
        """
        return self._advance(state, dtheta, road_shift, kind, MAX_HALVINGS)

    def _advance(
        self, state: RollingState, dtheta: float, road_shift: float, kind: str, halvings: int
    ) -> tuple[RollingState, dict[str, float | str]]:
        try:
            return self._increment(state, dtheta, road_shift, kind)
        except ConvergenceError:
            if halvings == 0:
                raise
            logger.debug("increment of %.4f deg failed: halved", math.degrees(dtheta))
            half, first = self._advance(state, dtheta / 2, road_shift / 2, kind, halvings - 1)
            if kind != "roll":
                half = RollingState(half.theta, half.u, half.traction, None)
            end, row = self._advance(half, dtheta / 2, road_shift / 2, kind, halvings - 1)
            row = {**row, "road_shift": road_shift,
                   "iterations": float(row["iterations"]) + float(first["iterations"])}  # fmt: skip
            return end, row

    def _increment(
        self, state: RollingState, dtheta: float, road_shift: float, kind: str = "roll"
    ) -> tuple[RollingState, dict[str, float | str]]:
        """One quasi-static increment: the hub turns by ``dtheta`` [rad], the road moves by
        ``road_shift`` [m] along x.

        Returns the new state and its row of the history (see :class:`RollingCycle`).
        """
        reference = self.reference
        n_dofs = 2 * reference.shape[0]
        theta = state.theta + dtheta
        window = _ordered_window(
            self.surface_nodes, self._surface_angles, theta, self.settings.window
        )
        contact = _with_nodes(self.contact, window)
        node_stiffness = contact.node_stiffness(reference)
        k_t = self.tangential_penalty * contact.thickness * contact.tributary(reference)
        previous = state.u.reshape(-1, 2)
        previous_x = previous[window, 0].copy()
        history_force = state.traction[window]
        mu = self.friction

        if state.previous_u is None or kind != "roll":  # the previous shape turned rigidly
            guess = ((reference + previous) @ _rotation(dtheta).T - reference).reshape(-1)
        else:  # the last increment turned on: x_n + Rot(dtheta) (x_n - x_n-1), error O(dtheta^2)
            increment = previous - state.previous_u.reshape(-1, 2)
            guess = (previous + increment @ _rotation(dtheta).T).reshape(-1)
        hub = reference[self.hub_nodes]
        turned = hub @ _rotation(theta).T - hub
        guess[2 * self.hub_nodes] = turned[:, 0]
        guess[2 * self.hub_nodes + 1] = turned[:, 1]

        def friction_terms(
            u: FloatArray, normal: FloatArray, gaps: FloatArray
        ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
            on = np.where(normal > 0.0, contact.penalty_slope(gaps), 0.0)
            slip = u.reshape(-1, 2)[window, 0] - previous_x - road_shift  # node minus road [m]
            trial = history_force - k_t * slip
            return _saturate(trial, mu * normal, -k_t, -mu * node_stiffness * on)

        rows = np.concatenate([2 * window, 2 * window])
        cols = np.concatenate([2 * window, 2 * window + 1])

        def system(u: FloatArray) -> tuple[FloatArray, sp.csr_matrix]:
            out = self.assembler.assemble(u)
            normal_state = contact.forces(u, reference)
            normal = np.asarray(normal_state.normal_forces, dtype=np.float64)
            force, d_dx, d_dz, _ = friction_terms(u, normal, normal_state.gaps)
            residual = out.residual + normal_state.residual
            residual[2 * window] -= force
            friction_tangent = sp.csr_matrix(
                (-np.concatenate([d_dx, d_dz]), (rows, cols)), shape=(n_dofs, n_dofs)
            )
            assert out.tangent is not None
            return residual, sp.csr_matrix(out.tangent + normal_state.tangent + friction_tangent)

        result = newton(
            system,
            guess,
            tolerance=self.settings.tolerance,
            fixed=self._hub_dofs,
            step=theta,
            ordering=self.ordering,
        )
        u = result.solution
        normal_state = contact.forces(u, reference)
        normal = np.asarray(normal_state.normal_forces, dtype=np.float64)
        force, _, _, used = friction_terms(u, normal, normal_state.gaps)
        traction = np.zeros(len(reference))
        traction[window] = force
        current = reference[window] + u.reshape(-1, 2)[window]
        touching = normal > 0.0
        row: dict[str, float | str] = {
            "theta": theta,
            "road_shift": road_shift,
            "Fx": float(force.sum()),
            "Fz": float(normal.sum()),
            "My": float(np.sum(current[:, 1] * force - current[:, 0] * normal)),
            "sliding": float(np.mean(used[touching] > 0.95)) if touching.any() else 0.0,
            "iterations": float(result.iterations),
            "kind": kind,
        }
        return RollingState(theta, u, traction, state.u), row

    # ------------------------------------------------------------------ runs

    def roll(
        self, state: RollingState, rolling_radius: float, steps: int
    ) -> tuple[RollingState, list[dict[str, float | str]]]:
        """Roll ``steps`` increments with ``rho = V / Omega = rolling_radius`` [m]."""
        rows = []
        for _ in range(steps):
            state, row = self.advance(state, self.step, -rolling_radius * self.step)
            rows.append(row)
        return state, rows

    def wind(
        self, state: RollingState, angle: float
    ) -> tuple[RollingState, list[dict[str, float | str]]]:
        """Turn the hub by ``angle`` [rad] with the road held: the stuck patch winds the band up.

        In parts of at most a quarter of a rolling increment (a part is a stiff solve: the whole
        wind-up force changes at once).
        """
        parts = max(1, math.ceil(abs(angle) / (WIND_PART * self.step)))
        rows = []
        for _ in range(parts):
            state, row = self.advance(state, angle / parts, 0.0, kind="wind")
            rows.append(row)
        return RollingState(state.theta, state.u, state.traction, None), rows

    def wind_stiffness(self, state: RollingState, angle: float = math.radians(0.05)) -> float:
        """``dFx / dpsi`` [N/rad]: the change of ``F_x`` per hub turn against a held road."""
        base = float(np.sum(state.traction))
        _, rows = self.wind(state, angle)
        return (float(rows[-1]["Fx"]) - base) / angle

    def steady(
        self,
        state: RollingState,
        rolling_radius: float,
        wind_stiffness: float,
        load_scale: float,
        *,
        guess: float | None = None,
        loosen: float = 1.0,
    ) -> RollingCycle:
        """Roll to the steady pitch cycle at ``rho = rolling_radius`` [m], from ``state``.

        Parameters
        ----------
        state : RollingState
            Where to start (a static press or the steady state of a nearby ``rho``).
        rolling_radius : float
            ``rho = V / Omega`` [m].
        wind_stiffness : float
            ``dFx / dpsi`` [N/rad] (:meth:`wind_stiffness`) for the wind-up corrections.
        load_scale : float
            Vertical load [N] the drift tolerance is relative to.
        guess : float, optional
            An estimate of the steady ``F_x`` [N] (e.g. extrapolated from neighbouring slip
            ratios): the hub is first wound ``FIRST_WIND_SHARE`` of the way there.
        loosen : float
            Factor (>= 1) on the tolerance, for the first points of a search.

        Raises
        ------
        RuntimeError
            When, after ``max_corrections`` corrections, the force is still more than
            ``ACCEPTABLE_MISS`` tolerances from its estimated limit (within that, the cycle is
            returned with a warning and its ``remaining``).
        """
        require_positive("rolling_radius", rolling_radius, "m")
        settings = self.settings
        tolerance = settings.drift_tolerance * abs(load_scale) * max(loosen, 1.0)
        history: list[dict[str, float | str]] = []
        if guess is not None:
            current = float(np.sum(state.traction))
            angle = FIRST_WIND_SHARE * (guess - current) / wind_stiffness
            angle = min(max(angle, -MAX_WIND * self.step), MAX_WIND * self.step)
            state, wound = self.wind(state, angle)
            history += wound
        bar = tqdm(
            desc=f"rolling at rho = {rolling_radius * 1e3:.2f} mm",
            unit="pitch",
            leave=False,
            disable=None if settings.progress else True,
        )
        try:
            return self._steady(state, rolling_radius, wind_stiffness, tolerance, history, bar)
        finally:
            bar.close()

    def _steady(
        self,
        state: RollingState,
        rolling_radius: float,
        wind_stiffness: float,
        tolerance: float,
        history: list[dict[str, float | str]],
        bar: tqdm[Any],
    ) -> RollingCycle:
        """The corrections loop of :meth:`steady` (``tolerance`` in N), one bar tick a pitch."""
        settings = self.settings
        n = settings.steps_per_pitch
        means: list[float] = []
        stiffness, wound_by, before = wind_stiffness, 0.0, 0.0
        for correction in range(settings.max_corrections + 1):
            for _ in range(MEASURED_PITCHES):
                state, rows = self.roll(state, rolling_radius, n)
                history += rows
                means.append(_mean(rows, "Fx"))
                bar.update(1)
                bar.set_postfix(Fx=f"{means[-1]:.0f} N", correction=correction)
            first, second, third = means[-3:]
            if wound_by != 0.0:  # what the last wind-up did, the first pitch after it included
                seen = (first - before) / wound_by
                stiffness = min(max(seen, 0.3 * wind_stiffness), 3.0 * wind_stiffness)
            drift = third - second
            contraction = settings.contraction
            if (second - first) * drift > 0.0 and abs(drift) < abs(second - first):
                contraction = min(max(drift / (second - first), MIN_CONTRACTION), MAX_CONTRACTION)
            remaining = drift * contraction / (1.0 - contraction)  # Aitken: F_inf - F [N]
            last = correction == settings.max_corrections
            if last and abs(remaining) <= ACCEPTABLE_MISS * tolerance:
                logger.warning(
                    "rolling at rho = %.2f mm: Fx %.1f N is still %.1f N from its limit after "
                    "%d wind-up corrections (tolerance %.1f N); kept (see RollingCycle.remaining)",
                    rolling_radius * 1e3, third, remaining, correction, tolerance,
                )  # fmt: skip
            if abs(remaining) <= tolerance or (
                last and abs(remaining) <= ACCEPTABLE_MISS * tolerance
            ):
                return RollingCycle(
                    history=pd.DataFrame(history),
                    Fx=third,
                    Fz=_mean(rows, "Fz"),
                    My=_mean(rows, "My"),
                    drift=drift,
                    remaining=remaining,
                    rolling_radius=rolling_radius,
                    state=state,
                )
            if correction == settings.max_corrections:
                break
            angle = remaining / stiffness
            if correction == 0:
                angle *= FIRST_WIND_SHARE
            angle = min(max(angle, -MAX_WIND * self.step), MAX_WIND * self.step)
            wound_by, before = angle, third
            logger.debug(
                "rho %.3f mm: pitch mean Fx %.1f N drifts %.2f N (contraction %.3f); "
                "wind-up %.4f deg towards %.1f N",
                rolling_radius * 1e3, third, drift, contraction, math.degrees(angle),
                third + remaining,
            )  # fmt: skip
            state, wound = self.wind(state, angle)
            history += wound
        raise RuntimeError(
            f"rolling at rho = {rolling_radius * 1e3:.2f} mm did not settle: the pitch average of "
            f"Fx is still {remaining:.1f} N from its limit after {settings.max_corrections} "
            f"wind-up corrections (tolerance {tolerance:.1f} N)"
        )


#: A run that has used all its corrections is kept, with a warning, when its estimated
#: distance from the limit is within this many tolerances; beyond, it raises.
ACCEPTABLE_MISS = 5.0
#: Pitches rolled between wind-up corrections: three pitch means give the geometric limit.
MEASURED_PITCHES = 3
#: Share of the first wind-up correction: the force keeps moving in the pitch after a wind-up
#: (by 25-45 % of the jump on the coarse wheel), so the first correction aims short; later ones
#: use the wind-up stiffness seen in the run.
FIRST_WIND_SHARE = 0.7
#: Bounds of the measured contraction per pitch (-).
MIN_CONTRACTION, MAX_CONTRACTION = 0.3, 0.98
#: Most halvings of an increment whose Newton solve fails.
MAX_HALVINGS = 3
#: Largest wind-up correction, in rolling increments (a larger one is a sign that the measured
#: stiffness is off, e.g. with most of the patch sliding).
MAX_WIND = 2.0
#: Largest wind-up part, in rolling increments.
WIND_PART = 0.25


def _mean(rows: list[dict[str, float | str]], key: str) -> float:
    return float(np.mean([float(row[key]) for row in rows]))


def _rotation(angle: float) -> FloatArray:
    """Rotation of the wheel plane (x, z) by ``angle`` [rad] rolling forward (bottom to -x)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, s], [-s, c]])


#: Exponent ``n`` of the smooth Coulomb cap ``f = t / (1 + |t / L|^n)^(1/n)``: sticking nodes
#: (``|t| < L / 2``) keep 99 % of their trial force, sliding ones reach 0.89 L at ``|t| = L``
#: and L beyond; Newton converges where the sharp return map cycles between stick and slip.
CAP_EXPONENT = 6


def _saturate(
    trial: FloatArray, limit: FloatArray, d_trial_dx: FloatArray, d_limit_dz: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Friction force from the trial force ``t`` [N] and the Coulomb limit ``L = mu f_n`` [N].

    Returns the force [N], its derivatives along x and z of the node [N/m] and the share of the
    limit it uses, ``|f| / L`` (0 off the road).
    """
    n = CAP_EXPONENT
    touching = limit > 0.0
    safe = np.where(touching, limit, 1.0)
    a = np.where(touching, trial / safe, 0.0)
    q = (1.0 + np.abs(a) ** n) ** (1.0 / n)
    force = np.where(touching, safe * a / q, 0.0)
    d_force_d_trial = np.where(touching, q ** -(n + 1), 0.0)
    d_force_d_limit = np.where(touching, a * np.abs(a) ** n / q ** (n + 1), 0.0)
    used = np.where(touching, np.abs(a) / q, 0.0)
    return force, d_force_d_trial * d_trial_dx, d_force_d_limit * d_limit_dz, used


def _ordered_window(
    surface_nodes: IntArray, surface_angles: FloatArray, theta: float, half_angle: float
) -> IntArray:
    """Surface nodes within ``half_angle`` of the bottom after turning by ``theta``, in order."""
    angle = np.angle(np.exp(1j * (surface_angles - theta)))
    inside = np.abs(angle) <= half_angle
    order = np.argsort(angle[inside])
    window: IntArray = surface_nodes[inside][order]
    return window


def _with_nodes(contact: RoadContact, nodes: IntArray) -> RoadContact:
    """``contact`` with other candidate nodes (an ordered chain)."""
    return dataclasses.replace(contact, nodes=nodes)
