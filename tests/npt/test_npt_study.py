"""NPT studies through the study runner: a footprint DOE from a TOML file and the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest

from tiremodels.cli import main
from tiremodels.study import StudyError, StudySpec, load_study, run_study

SMALL = """
[study]
name = "npt_small"
fidelity = "npt"
array = "L4"
sn = "larger"
sensitivity = "means"
[model]
mesh = "coarse"
[[factors]]
name = "spoke_thickness"
levels = [1.5e-3, 1.9e-3]
[[factors]]
name = "shear_layer_modulus"
levels = [40e6, 84e6]
[[factors]]
name = "tread_shear_modulus"
levels = [1.2e6, 2.1e6]
[noise]
load = [3000.0]
[rig]
speed_kph = 10.0
[response]
kind = "footprint"
responses = ["radial_stiffness", "contact_area"]
"""


def test_the_bundled_npt_doe_parses_with_the_rolling_radius() -> None:
    spec = load_study("npt_l9")
    assert isinstance(spec, StudySpec)
    assert spec.response == "footprint"
    assert spec.response_names == ["radial_stiffness", "contact_area", "effective_rolling_radius"]
    assert {f.name for f in spec.factors} == {
        "spoke_thickness", "shear_layer_modulus", "shear_band_thickness", "tread_shear_modulus",
    }  # fmt: skip
    assert len(spec.design().runs()) == 9


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ('responses = ["radial_stiffness", "contact_area"]', 'responses = ["grip"]', "responses"),
        ("load = [3000.0]", 'load = [3000.0]\nroad = ["flat"]', "noise.road"),
        ("load = [3000.0]", 'load = [3000.0]\ntire = ["205/55R16"]', "noise.tire"),
        ('mesh = "coarse"', 'mesh = "coarse"\nspokes = 3', "model.spokes"),
        ("speed_kph = 10.0", "speed_kph = 10.0\ndeflection = 2.0", "rig.deflection"),
    ],
)
def test_bad_footprint_studies_name_the_key(tmp_path: Path, old: str, new: str, key: str) -> None:
    file = tmp_path / "bad.toml"
    file.write_text(SMALL.replace(old, new))
    with pytest.raises(StudyError, match=key):
        load_study(file)


def test_a_footprint_doe_runs_from_the_cli_and_ranks_the_spokes_on_the_stiffness(
    tmp_path: Path,
) -> None:
    file = tmp_path / "small.toml"
    file.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["-q", "study", "run", str(file), "--out", str(out)]) == 0
    result = run_study(file, out, progress=False)  # the rerun computes nothing
    assert result.reused == 4 and (result.runs["status"] == "ok").all()
    means = result.analyses["radial_stiffness"].means
    # thicker spokes (level 2) carry more of the load in tension: a stiffer wheel
    assert means.loc["Level 2", "spoke_thickness"] > means.loc["Level 1", "spoke_thickness"]
    # and the tread, a thin layer in series with the whole structure, matters least
    assert means.loc["Rank", "tread_shear_modulus"] == 3
    assert (out / "report.html").is_file()
    assert (out / "figures" / "main_effects_radial_stiffness.png").is_file()
