"""Calibration of the NPT's chosen dimensions on the force-deflection curve.

The paper (``../shared/seeds/002_a700d83cbb738314.txt``) gives the materials but not the spoke
thickness; issue 7 allows the chosen dimensions to be calibrated on the force-deflection curve
only. The one number of that curve in the text is the largest test force, 3563.5 +/- 167 N
(section 2.2); the rolling study imposes "the same vertical displacement of the static tests
(20 mm)" (section 4), read here as the deflection of that force (``docs/theory/npt.md``
section 4). :func:`calibrate_spoke_thickness` finds the spoke thickness that gives it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.optimize

from tiremodels.npt.model import NPTTire

__all__ = ["PAPER_DEFLECTION", "PAPER_FORCE", "SpokeCalibration", "calibrate_spoke_thickness"]

#: The largest test force of the paper [N] (seeds/002, section 2.2: 3563.5 +/- 167 N).
PAPER_FORCE = 3563.5
#: Its deflection [m], read from the rolling study's "same vertical displacement of the static
#: tests (20 mm)" (seeds/002, section 4).
PAPER_DEFLECTION = 0.020


class SpokeCalibration(NamedTuple):
    """Result of :func:`calibrate_spoke_thickness`."""

    spoke_thickness: float  # [m]
    force: float  # Fz at the deflection with that thickness [N]
    evaluations: int


def calibrate_spoke_thickness(
    model: NPTTire | None = None,
    force: float = PAPER_FORCE,
    deflection: float = PAPER_DEFLECTION,
    bracket: tuple[float, float] = (0.0012, 0.004),
    tolerance: float = 1e-5,
) -> SpokeCalibration:
    """The spoke thickness [m] for which the press to ``deflection`` [m] gives ``force`` [N].

    Brent's method on the thickness inside ``bracket`` [m] (``scipy.optimize.brentq``), every
    evaluation a full static press of ``model`` (default: :meth:`NPTTire.example`).

    Raises
    ------
    ValueError
        When the force at the bracket's ends does not straddle ``force``.
    """
    base = model or NPTTire.example()
    calls = 0

    def mismatch(thickness: float) -> float:
        nonlocal calls
        calls += 1
        state = base.with_parameters(spoke_thickness=thickness).press(deflection)
        return float(np.sum(state.contact.normal_forces)) - force

    low, high = mismatch(bracket[0]), mismatch(bracket[1])
    if low * high > 0:
        raise ValueError(
            f"Fz at {deflection * 1e3:g} mm is {low + force:.0f} N with {bracket[0] * 1e3:g} mm "
            f"spokes and {high + force:.0f} N with {bracket[1] * 1e3:g} mm: {force:g} N is "
            "outside; widen the bracket"
        )
    thickness = float(scipy.optimize.brentq(mismatch, *bracket, xtol=tolerance))
    return SpokeCalibration(thickness, mismatch(thickness) + force, calls)
