"""The tiremodels command, run as a user would (in-process and as a console script)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tiremodels import __version__
from tiremodels.cli import main, si_unit_label
from tiremodels.data import tire_file

from .conftest import SHARED_DATA, needs_shared_data


def test_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_console_script_is_installed_and_prints_its_version() -> None:
    executable = shutil.which("tiremodels") or str(Path(sys.executable).parent / "tiremodels")
    done = subprocess.run([executable, "--version"], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == f"tiremodels {__version__}"


def test_tir_show_prints_sections_and_si_values(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tir", "show", str(tire_file("205/55R16"))]) == 0
    out = capsys.readouterr().out
    assert "[STRUCTURAL]" in out and "[CONTACT_PATCH]" in out
    assert "VERTICAL_STIFFNESS" in out and "N/m" in out
    assert "BELT_IYY" in out and "kg m^2" in out


@needs_shared_data
def test_tir_show_reads_the_tno_file_and_filters_a_section(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = SHARED_DATA / "tir" / "TNO_car205_60R15.tir"
    assert main(["tir", "show", str(path), "--section", "inertia"]) == 0
    out = capsys.readouterr().out
    assert "[INERTIA]" in out and "[VERTICAL]" not in out
    assert "MF 6.2" in out


def test_a_missing_file_ends_with_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tir", "show", str(tmp_path / "nope.tir")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tiremodels: error:") and err.count("\n") == 1
    assert "Traceback" not in err


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        main(["--debug", "tir", "show", str(tmp_path / "nope.tir")])


def test_road_plot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cleat.png"
    spec = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01"
    assert main(["road", "plot", spec, "--out", str(out), "--x-min", "-0.1", "--x-max", "0.2"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "trapezoid" in capsys.readouterr().out


def test_road_plot_of_an_iso_road(tmp_path: Path) -> None:
    out = tmp_path / "road.png"
    assert main(["road", "plot", "iso8608:class=C,length=20,seed=1", "--out", str(out)]) == 0
    assert out.stat().st_size > 1000


@needs_shared_data
def test_road_plot_of_a_crg_file(tmp_path: Path) -> None:
    out = tmp_path / "crg.png"
    spec = f"crg:{SHARED_DATA / 'crg' / 'belgian_block.crg'}"
    assert main(["road", "plot", spec, "--out", str(out)]) == 0
    assert out.stat().st_size > 1000


def test_a_bad_road_spec_says_what_is_valid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["road", "plot", "pothole:depth=1", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "pothole" in err and "trapezoid" in err


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    assert "tir" in capsys.readouterr().out


def test_si_unit_labels() -> None:
    assert si_unit_label({"force": 1, "length": -1}) == "N/m"
    assert si_unit_label({"mass": 1, "length": 2}) == "kg m^2"
    assert si_unit_label({"time": -1}) == "Hz"
    assert si_unit_label({"length": 1, "time": -2}) == "m/s^2"
    assert si_unit_label({}) == ""


def test_run_cleat_writes_the_timeseries_and_both_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import pandas as pd

    out = tmp_path / "cleat"
    spec = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1"
    arguments = ["run", "cleat", "--tire", "205/60R15", "--speed-kph", "60", "--load", "4000",
                 "--cleat", spec, "--out", str(out), "--integrator", "rk4"]  # fmt: skip
    assert main(arguments) == 0
    table = pd.read_csv(out / "timeseries.csv")
    assert list(table.columns) == ["t", "x", "Fx", "Fz", "My", "Fz_contact", "w", "beta_y"]
    assert table["t"].iloc[-1] >= 1.0  # at least a second of rolling for the spectrum
    assert table["Fz"].iloc[0] == pytest.approx(4000.0, rel=1e-6)
    assert table["Fz"].max() > 5000.0
    for figure in ("forces.png", "spectrum.png"):
        assert (out / figure).read_bytes()[:4] == b"\x89PNG"
    assert "Fz 3" in capsys.readouterr().out


def test_run_cleat_with_a_free_axle_and_a_tir_path(tmp_path: Path) -> None:
    out = tmp_path / "free"
    arguments = ["run", "cleat", "--tire", str(tire_file("205/55R16")), "--speed-kph", "30",
                 "--load", "3000", "--cleat", "triangle:height=0.01,base_length=0.1,start=1",
                 "--axle", "free", "--out", str(out), "--integrator", "rk4"]  # fmt: skip
    assert main(arguments) == 0
    assert (out / "timeseries.csv").stat().st_size > 1000


def test_run_cleat_with_an_unknown_tire_names_the_bundled_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    arguments = ["run", "cleat", "--tire", "999/99R99", "--speed-kph", "30", "--load", "3000",
                 "--cleat", "step:height=0.01", "--out", str(tmp_path / "x")]  # fmt: skip
    assert main(arguments) == 2
    err = capsys.readouterr().err
    assert "205/55R16" in err and "999/99R99" in err
    assert not (tmp_path / "x").exists()  # nothing half-written
