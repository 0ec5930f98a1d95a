"""Calibration of the rigid ring from another model's virtual tests (issue 8, point 2).

``calibrate_ring(reference, prior)`` identifies VERTICAL_STIFFNESS, Q_RA1, Q_RA2 (static press),
FREQ_LONG, FREQ_WINDUP, DAMP_LONG, DAMP_WINDUP, BELT_MASS, BELT_IYY (modes), ELLIPS_* (a
quasi-static cleat run) and the damping again by a multiple-shooting CasADi / ipopt fit of a
dynamic cleat run; it checks the result on a held-out cleat run and writes a ``.tir`` and a fit
report. The command line: ``tiremodels calibrate --from-model SPEC --out FILE.tir``. Theory:
``docs/theory/calibration.md``.
"""

from tiremodels.calibrate.calibration import STAGE_NAMES, CalibrationResult, calibrate_ring
from tiremodels.calibrate.plan import DEFAULT_CLEAT, CalibrationError, CalibrationPlan
from tiremodels.calibrate.reference import ReferenceTests, run_reference_tests
from tiremodels.calibrate.stages import StageFit

__all__ = [
    "DEFAULT_CLEAT",
    "STAGE_NAMES",
    "CalibrationError",
    "CalibrationPlan",
    "CalibrationResult",
    "ReferenceTests",
    "StageFit",
    "calibrate_ring",
    "run_reference_tests",
]
