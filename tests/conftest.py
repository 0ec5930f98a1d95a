"""Shared test fixtures: where the shared real-data folder is, and a skip marker for it."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
TNO_TIR = SHARED_DATA / "tir" / "TNO_car205_60R15.tir"

needs_shared_data = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason="../shared/data not present: real-data tests need the shared data folder",
)


@pytest.fixture
def tno_tir() -> Path:
    """Path of the TNO MF-Swift 6.2 example file (skips when the shared data is absent)."""
    if not TNO_TIR.is_file():
        pytest.skip("../shared/data not present: real-data tests need the shared data folder")
    return TNO_TIR
