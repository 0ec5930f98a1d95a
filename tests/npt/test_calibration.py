"""The spoke-thickness calibration (the default is calibrated on seeds/002's largest force)."""

from __future__ import annotations

import pytest

from tiremodels.npt.calibration import calibrate_spoke_thickness

#: Fz of the default model pressed 5 mm (docs/theory/npt.md section 3): a short press keeps the
#: test quick; the calibration on the paper's 3563.5 N at 20 mm is the same code.
DEFAULT_FORCE_AT_5_MM = 1164.8


def test_the_calibration_recovers_the_spoke_thickness_of_a_force() -> None:
    result = calibrate_spoke_thickness(
        force=DEFAULT_FORCE_AT_5_MM, deflection=0.005, bracket=(0.0015, 0.0019), tolerance=1e-4
    )
    assert result.spoke_thickness == pytest.approx(0.0017, abs=1e-4)
    assert result.force == pytest.approx(DEFAULT_FORCE_AT_5_MM, rel=0.01)


def test_a_bracket_that_misses_the_force_is_refused() -> None:
    with pytest.raises(ValueError, match=r"3563.5 N is outside; widen the bracket"):
        calibrate_spoke_thickness(deflection=0.005, bracket=(0.0020, 0.0025))
