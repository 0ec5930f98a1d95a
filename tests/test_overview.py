"""The main job (``tiremodels overview``) writes a complete, offline report folder."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import pandas as pd

from tiremodels.overview import build_overview


def test_overview_report_has_every_figure_and_table(tmp_path: Path) -> None:
    page = build_overview(tmp_path / "report")
    html = page.read_text(encoding="utf-8")
    images = re.findall(r'<img src="data:image/png;base64,([^"]+)"', html)
    assert len(images) >= 6  # embedded, so the page works on its own
    for image in images:
        assert base64.b64decode(image)[:4] == b"\x89PNG"
    for figure in re.findall(r'<a href="(figures/[^"]+)"', html):
        assert (page.parent / figure).read_bytes()[:4] == b"\x89PNG"
    assert "http://" not in html and "https://" not in html  # works offline
    tires = pd.read_csv(page.parent / "tables" / "tires.csv")
    assert set(tires["tire"]) == {"205/55R16", "205/60R15", "265/45R21"}
    # REFERENCE 2.1 [derived]: the TNO tire's contact length at 4000 N is about 132 mm
    tno = tires.set_index("tire").loc["205/60R15"]
    assert abs(tno["contact_length_m"] - 0.1318) < 1e-3
    modes = pd.read_csv(page.parent / "tables" / "rigid_ring_modes.csv")
    assert set(modes["mode"]) >= {"vertical", "fore-aft", "wind-up", "in-phase rotation"}
    peaks = pd.read_csv(page.parent / "tables" / "rigid_ring_cleat_peaks.csv")
    by_speed = peaks.pivot(index="tire", columns="speed_kph", values="Fz_max_N")
    assert (by_speed[60.0] > by_speed[1.12]).all()  # the dynamic overshoot over the cleat
    assert (peaks["Fx_min_N"] < 0).all() and (peaks["Fx_max_N"] > 0).all()


def test_overview_replaces_an_old_report_whole(tmp_path: Path) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    (folder / "stale.txt").write_text("old")
    build_overview(folder)
    assert not (folder / "stale.txt").exists()
    assert not list(tmp_path.glob(".report*"))  # no staging folder left behind
