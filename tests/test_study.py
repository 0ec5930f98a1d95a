"""Declarative studies: parsing, the paper's two studies, a small study end to end, resume."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from tiremodels.cli import main
from tiremodels.study import StudyError, bundled_studies, load_study, run_study

SMALL_STUDY = """
[study]
name = "small"
title = "A small enveloping study"
fidelity = "rigid-ring"
array = "L4"
sn = "larger"

[[factors]]
name = "ELLIPS_SHIFT"
levels = [0.7, 0.95]

[[factors]]
name = "Q_RA2"
levels = [0.8, 1.1]

[noise]
tire = ["205/60R15"]
road = ["trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"]
load = [4000.0, 2000.0]

[rig]
speed_kph = 5.0
start = 0.7
after = 0.25
sample_rate = 200.0

[response]
kind = "correlation"
signal = "contact_normal_force"

[[findings]]
text = "ELLIPS_SHIFT matters more than Q_RA2"
top = ["ELLIPS_SHIFT"]
"""


def test_both_paper_studies_are_bundled_and_parse() -> None:
    studies = bundled_studies()
    assert {"rigid_ring_enveloping_l18", "rigid_ring_dynamics_l18"} <= set(studies)
    enveloping = load_study("rigid_ring_enveloping_l18")
    assert enveloping.design().array_name == "L18(2^1 3^7)"
    assert len(enveloping.design().runs()) == 18 * 8  # 8 noise conditions (REFERENCE 2.4)
    dynamics = load_study(studies["rigid_ring_dynamics_l18"])
    assert len(dynamics.design().runs()) * len(dynamics.speeds_kph) == 432
    assert dynamics.design().unused_columns  # one three-level column left for error


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('fidelity = "rigid-ring"', 'fidelity = "wheel"'), "study.fidelity"),
        (('sn = "larger"', 'sn = "biggest"'), "study.sn"),
        (("speed_kph = 5.0", "speed_kph = -5.0"), "rig.speed_kph"),
        (('kind = "correlation"', 'kind = "vibes"'), "response.kind"),
        (('top = ["ELLIPS_SHIFT"]', 'top = ["NOPE"]'), "findings"),
        (("levels = [0.7, 0.95]", "levels = [0.7]"), "factors[0]"),
    ],
)
def test_bad_study_files_name_the_key(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(SMALL_STUDY.replace(*change))
    with pytest.raises(StudyError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_study(path)


def test_an_unknown_study_lists_the_bundled_ones() -> None:
    with pytest.raises(StudyError, match="rigid_ring_dynamics_l18"):
        load_study("no_such_study")


def test_a_small_study_runs_end_to_end_and_a_rerun_computes_nothing(tmp_path: Path) -> None:
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL_STUDY)
    out = tmp_path / "out"
    first = run_study(spec, out, progress=False)
    assert len(first.runs) == 4 * 2 and (first.runs["status"] == "ok").all()
    correlation = first.runs["contact_normal_force_correlation"]
    assert correlation.between(0.5, 1.0).all()
    page = first.report.read_text()
    assert "Comparison with the paper" in page and "<img" in page
    for table in ("runs", "design_inner", "paper_comparison", "sensitivity_index"):
        assert (out / "tables" / f"{table}.csv").is_file()
    assert set(first.comparison["agreement"]) <= {"agrees", "disagrees"} | {
        value for value in first.comparison["agreement"] if value.startswith("partly")
    }
    second = run_study(spec, out, progress=False)
    pd.testing.assert_series_equal(first.runs["started"], second.runs["started"])


def test_the_cli_lists_and_runs_studies(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["study", "list"]) == 0
    listing = capsys.readouterr().out
    assert "rigid_ring_dynamics_l18" in listing and "432 runs" in listing
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL_STUDY)
    assert main(["-q", "study", "run", str(spec), "--out", str(tmp_path / "cli")]) == 0
    assert "paper: ELLIPS_SHIFT matters more" in capsys.readouterr().out
    assert (tmp_path / "cli" / "report.html").is_file()


def test_a_killed_study_loses_no_finished_run_when_rerun(tmp_path: Path) -> None:
    import json
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "killed"
    runs = out / "runs"
    command = [sys.executable, "-m", "tiremodels.cli", "-q", "study", "run",
               "rigid_ring_enveloping_l18", "--out", str(out)]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            if runs.is_dir() and len(list(runs.glob("*.json"))) >= 20:
                break
            if process.poll() is not None:
                pytest.fail("the study finished before it could be interrupted")
            time.sleep(0.02)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    before = {path.name: json.loads(path.read_text())["started"] for path in runs.glob("*.json")}
    assert 20 <= len(before) < 144
    assert not (out / "report.html").exists()
    result = run_study("rigid_ring_enveloping_l18", out, progress=False)
    assert len(result.runs) == 144 and (result.runs["status"] == "ok").all()
    after = {path.name: json.loads(path.read_text())["started"] for path in runs.glob("*.json")}
    assert {name: after[name] for name in before} == before  # nothing finished ran twice
    assert len(after) == 144


def test_a_study_on_two_local_processes_gives_the_serial_responses(tmp_path: Path) -> None:
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL_STUDY)
    serial = run_study(spec, tmp_path / "serial", progress=False)
    parallel = run_study(spec, tmp_path / "pool", executor="processes", workers=2, progress=False)
    column = "contact_normal_force_correlation"
    pd.testing.assert_series_equal(serial.runs[column], parallel.runs[column])
