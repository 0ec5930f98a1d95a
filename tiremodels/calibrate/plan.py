"""What a rigid-ring calibration measures on its reference model, and how.

The virtual tests (``docs/theory/calibration.md`` section 1): a static press over several loads,
the modes of the clamped-rim tire unloaded and at the operating load, a quasi-static cleat run
(the enveloping), a dynamic cleat run (the time-domain fit) and a held-out cleat run that no fit
sees (the validation).
"""

from __future__ import annotations

from dataclasses import dataclass

from tiremodels._validation import as_float_tuple, require_positive
from tiremodels.rigs import Modal, RoadRun, StaticLoad
from tiremodels.road import FlatRoad, parse_road_spec

__all__ = ["DEFAULT_CLEAT", "CalibrationError", "CalibrationPlan"]

#: The cross-fidelity study's cleat: 10 mm high, 50 mm top, 10 mm ramps, starting at x = 1 m.
DEFAULT_CLEAT = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"


class CalibrationError(RuntimeError):
    """A calibration step cannot identify its parameters from the reference's virtual tests."""


@dataclass(frozen=True, kw_only=True)
class CalibrationPlan:
    """The virtual tests of a calibration and their settings.

    Parameters
    ----------
    load : float
        Operating load [N]: the static stiffness is matched here, the modes are computed here and
        every cleat run is pressed to it.
    static_fractions : tuple of float
        Loads of the static press as fractions of ``load`` [-] (the contact-length fit uses every
        one; at least two).
    cleat : str
        Road of the quasi-static and dynamic fits (:func:`tiremodels.road.parse_road_spec`).
    quasi_static_speed_kph : float
        Speed of the enveloping fit [km/h]; slow enough that the belt dynamics do not show.
    fit_speed_kph : float
        Speed of the time-domain fit of the dynamic cleat response [km/h].
    validation_cleat : str
        Road of the held-out run (default: the same cleat).
    validation_speed_kph : float
        Speed of the held-out run [km/h].
    max_frequency : float
        Highest modal frequency asked of the reference [Hz].
    held_rim_inertia : float
        Rim inertia of the ring in the cleat runs of the fits and the validation [kg m^2]. The FE
        tires roll at a held spin; a large rim inertia holds the ring's rim spin alike, so that
        both see the same test. It is not written to the ``.tir``.
    """

    load: float = 4000.0
    static_fractions: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0, 1.25)
    cleat: str = DEFAULT_CLEAT
    quasi_static_speed_kph: float = 1.12
    fit_speed_kph: float = 30.0
    validation_cleat: str = DEFAULT_CLEAT
    validation_speed_kph: float = 60.0
    max_frequency: float = 150.0
    held_rim_inertia: float = 1.0e4

    def __post_init__(self) -> None:
        require_positive("load", self.load, "N")
        fractions = as_float_tuple(
            "static_fractions", self.static_fractions, "-", minimum=0.0, strict=True
        )
        if len(set(fractions)) < 2:
            raise ValueError(
                f"static_fractions = {fractions} needs at least two different loads "
                "(the contact-length law has two coefficients)"
            )
        object.__setattr__(self, "static_fractions", tuple(sorted(fractions)))
        for name in ("quasi_static_speed_kph", "fit_speed_kph", "validation_speed_kph"):
            require_positive(name, getattr(self, name), "km/h")
        require_positive("max_frequency", self.max_frequency, "Hz")
        require_positive("held_rim_inertia", self.held_rim_inertia, "kg m^2")
        for name in ("cleat", "validation_cleat"):
            try:
                road = parse_road_spec(getattr(self, name))
            except ValueError as error:
                raise ValueError(f"{name} = {getattr(self, name)!r}: {error}") from None
            if isinstance(road, FlatRoad) or getattr(road, "feature_extent", None) is None:
                raise ValueError(
                    f"{name} = {getattr(self, name)!r} must be a road with a feature (a cleat "
                    "or a step): the runs start before it and end past it"
                )

    # ------------------------------------------------------------------ the rigs

    @property
    def static(self) -> StaticLoad:
        """The static press over ``static_fractions`` of ``load``."""
        return StaticLoad(loads=tuple(f * self.load for f in self.static_fractions))

    @property
    def modes_unloaded(self) -> Modal:
        """Modes of the inflated, unloaded tire, rim clamped (FREQ_LONG, FREQ_WINDUP)."""
        return Modal(max_frequency=self.max_frequency)

    @property
    def modes_loaded(self) -> Modal:
        """Modes at the operating load, standing, rim clamped (the belt mass)."""
        return Modal(load=self.load, max_frequency=self.max_frequency)

    def _cleat_run(self, road_spec: str, speed_kph: float) -> RoadRun:
        road = parse_road_spec(road_spec)
        speed = speed_kph / 3.6
        # a slow run: 500 Hz and 0.2 m either side; faster: 2 or 4 kHz, and at least 50 ms of
        # ringing after the cleat
        slow = speed_kph < 5.0
        rate = 500.0 if slow else (2000.0 if speed_kph < 45.0 else 4000.0)
        before = 0.2 if slow else 0.3
        after = 0.2 if slow else max(0.5, 0.05 * speed)
        return RoadRun.past_feature(
            road, speed, after=after, before=before, load=self.load, sample_rate=rate
        )

    @property
    def quasi_static(self) -> RoadRun:
        """The slow cleat run of the enveloping fit."""
        return self._cleat_run(self.cleat, self.quasi_static_speed_kph)

    @property
    def dynamic(self) -> RoadRun:
        """The cleat run of the time-domain fit."""
        return self._cleat_run(self.cleat, self.fit_speed_kph)

    @property
    def validation(self) -> RoadRun:
        """The held-out cleat run."""
        return self._cleat_run(self.validation_cleat, self.validation_speed_kph)
