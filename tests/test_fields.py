"""Field export: FE and NPT rigs write their fields to VTK files that meshio reads back."""

from __future__ import annotations

import builtins
import functools
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tiremodels.cli import main
from tiremodels.fe.fields import quad4_cauchy_stress
from tiremodels.fe.materials import NeoHookean, SaintVenantKirchhoff
from tiremodels.fetire import FETire
from tiremodels.fields import FieldHistory
from tiremodels.npt.model import NPTTire
from tiremodels.rigidring import RigidRingTire, SolverOptions
from tiremodels.rigs import FieldsUnavailableError, RoadRun, StaticLoad, StaticLoadResult
from tiremodels.road import parse_road_spec

meshio = pytest.importorskip("meshio")

CLEAT = "trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=0.1"


@functools.lru_cache(maxsize=1)
def _fe_press() -> tuple[FETire, StaticLoadResult]:
    tire = FETire.example()
    result = tire.run(StaticLoad(loads=(2000.0, 4000.0), fields=True))
    assert isinstance(result, StaticLoadResult)
    return tire, result


@pytest.fixture(scope="module")
def fe_press() -> tuple[FETire, StaticLoadResult]:
    return _fe_press()


@pytest.fixture(scope="module")
def fe_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    _, result = _fe_press()
    assert result.fields is not None
    folder = tmp_path_factory.mktemp("fe_fields")
    result.fields.write(folder)
    return folder


def test_a_static_press_writes_one_file_per_load_and_mesh(fe_files: Path) -> None:
    names = sorted(p.name for p in fe_files.iterdir())
    assert names == [
        "README.txt", "cavity.pvd", "cavity_0000.vtu", "cavity_0001.vtu", "structure.pvd",
        "structure_0000.vtu", "structure_0001.vtu",
    ]  # fmt: skip
    collection = ET.parse(fe_files / "structure.pvd").getroot()
    data_sets = collection.findall("./Collection/DataSet")
    assert [d.get("file") for d in data_sets] == ["structure_0000.vtu", "structure_0001.vtu"]
    assert "contact_pressure [Pa]" in (fe_files / "README.txt").read_text()


def test_the_structure_file_holds_the_expected_fields_and_shapes(
    fe_press: tuple[FETire, StaticLoadResult], fe_files: Path
) -> None:
    tire, _ = fe_press
    mesh = meshio.read(fe_files / "structure_0001.vtu")
    n_nodes = tire.system.mesh.n_nodes
    blocks = tire.system.mesh.blocks
    quads = len(blocks["tread"]) + len(blocks["belt"])
    lines = len(blocks["belt_inner_ply"]) + len(blocks["belt_outer_ply"]) + len(blocks["sidewall"])
    assert mesh.points.shape == (n_nodes, 3)
    assert {c.type: len(c) for c in mesh.cells} == {"quad": quads, "line": lines}
    assert mesh.point_data["displacement"].shape == (n_nodes, 3)
    assert mesh.point_data["contact_pressure"].shape == (n_nodes,)
    stress = np.concatenate(mesh.cell_data["stress"])
    assert stress.shape == (quads + lines, 9)
    assert np.all(np.isfinite(stress[:quads])) and np.all(np.isnan(stress[quads:]))
    # the wheel plane: y = 0 everywhere, no y displacement, no xy / yz shear
    assert np.all(mesh.points[:, 1] == 0.0)
    assert np.all(mesh.point_data["displacement"][:, 1] == 0.0)
    assert np.all(stress[:quads, [1, 3, 5, 7]] == 0.0)


def test_the_displacement_in_the_file_is_the_models(
    fe_press: tuple[FETire, StaticLoadResult], fe_files: Path
) -> None:
    tire, result = fe_press
    system = tire.system
    mesh = meshio.read(fe_files / "structure_0001.vtu")
    displacement = mesh.point_data["displacement"][:, [0, 2]]
    np.testing.assert_allclose(mesh.points[:, [0, 2]], system.X + displacement, atol=1e-12)
    # the tread bottom sits on the road, raised by the deflection above the inflated bottom
    bottom = system.contact_nodes[np.argmin(system.X[system.contact_nodes, 1])]
    inflated = system.inflated().reshape(-1, 2)[bottom, 1]
    rise = displacement[bottom, 1] - inflated
    deflection = float(result.curve["deflection"].iloc[1])
    assert rise == pytest.approx(deflection, rel=0.03)  # less the penalty penetration (1 %)
    # the rim (bead) does not move: the axle holds it
    np.testing.assert_allclose(displacement[system.fixed_nodes], 0.0, atol=1e-15)


def test_the_contact_pressure_sits_in_the_patch_and_carries_the_load(
    fe_press: tuple[FETire, StaticLoadResult], fe_files: Path
) -> None:
    tire, result = fe_press
    mesh = meshio.read(fe_files / "structure_0001.vtu")
    pressure = mesh.point_data["contact_pressure"]
    x, z = mesh.points[:, 0], mesh.points[:, 2]
    loaded = pressure > 0.0
    length = float(result.curve["contact_length"].iloc[1])
    assert loaded.sum() >= 3
    assert np.all(np.abs(x[loaded]) < length)  # only near the patch ...
    assert np.all(z[loaded] < z.min() + 0.005)  # ... at the bottom of the tread
    # the pressure integrated over the deformed patch (trapezoids in x, times the tread
    # width) is the vertical force within 3 %: the file's pressure is the node force over the
    # reference tributary length, the integral uses the deformed node spacing and the
    # patch ends fall between nodes
    order = np.argsort(x[loaded])
    width = tire.system.section.tread_width
    patch = np.flatnonzero(loaded)[order]
    ends = [max(patch[0] - 1, 0), patch[-1] + 1]  # one unloaded node each side: p = 0 there
    nodes = np.concatenate([[ends[0]], patch, [ends[1]]])
    nodes = nodes[np.argsort(x[nodes])]
    p, xs = pressure[nodes], x[nodes]
    force = width * float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(xs)))
    assert force == pytest.approx(float(result.curve["Fz"].iloc[1]), rel=0.03)


def test_the_cavity_file_holds_the_inflation_pressure(
    fe_press: tuple[FETire, StaticLoadResult], fe_files: Path
) -> None:
    tire, _ = fe_press
    mesh = meshio.read(fe_files / "cavity_0001.vtu")
    cavity = tire.system.tire_mesh.cavity
    assert mesh.points.shape == (cavity.n_nodes, 3)
    assert [c.type for c in mesh.cells] == ["quad"]
    np.testing.assert_allclose(mesh.point_data["cavity_pressure"], tire.system.pressure)
    assert np.all(mesh.point_data["acoustic_pressure"] == 0.0)
    # the outer cavity ring (the last ring of nodes) follows the inner liner
    liner = tire.system.mesh.node_sets["inner_liner"]
    structure = meshio.read(fe_files / "structure_0001.vtu")
    outer = mesh.points[-liner.size :]
    np.testing.assert_allclose(outer, structure.points[liner], atol=1e-12)


def test_a_road_run_writes_one_file_per_field_time(tmp_path: Path) -> None:
    tire = FETire.example()
    rig = RoadRun(
        road=parse_road_spec(CLEAT), speed=10.0, load=3000.0, distance=0.04, sample_rate=1000.0,
        fields=True, field_stride=2,
    )  # fmt: skip
    result = tire.run(rig)
    fields = result.fields  # type: ignore[attr-defined]
    assert isinstance(fields, FieldHistory)
    np.testing.assert_allclose(fields.times, rig.field_times)
    assert len(fields) == 3 and len(result.timeseries) == 5  # type: ignore[attr-defined]
    written = fields.write(tmp_path)
    assert len(written) == 2 * len(fields)  # structure and cavity per output time
    times = [
        float(d.get("timestep", "nan"))
        for d in ET.parse(tmp_path / "structure.pvd").getroot().iter("DataSet")
    ]
    np.testing.assert_allclose(times, rig.field_times)
    last = meshio.read(tmp_path / "cavity_0002.vtu")
    acoustic = last.point_data["acoustic_pressure"]
    assert np.abs(acoustic).max() > 1.0  # the rolling tire drives the cavity
    np.testing.assert_allclose(last.point_data["cavity_pressure"], tire.system.pressure + acoustic)
    structure = meshio.read(tmp_path / "structure_0002.vtu")
    assert structure.point_data["contact_pressure"].max() > 1e4


def test_the_npt_press_writes_its_fields(tmp_path: Path) -> None:
    tire = NPTTire.example()
    result = tire.run(StaticLoad(deflections=(0.01,), fields=True))
    assert isinstance(result, StaticLoadResult) and result.fields is not None
    assert list(result.fields.meshes) == ["structure"]
    written = result.fields.write(tmp_path)
    assert [p.name for p in written] == ["structure_0000.vtu"]
    mesh = meshio.read(written[0])
    npt_mesh = tire.system.npt.mesh
    assert mesh.points.shape == (npt_mesh.n_nodes, 3)
    quads = sum(len(npt_mesh.blocks[b]) for b in ("inner_ring", "spokes", "shear_band", "tread"))
    assert {c.type: len(c) for c in mesh.cells} == {"quad": quads, "line": 2 * 312}
    # the pressure on the blocks over the land width carries the vertical force
    pressure = mesh.point_data["contact_pressure"]
    system = tire.system
    tributary = system.contact(0.0).tributary(npt_mesh.nodes)
    land = system.width * system.coverage
    carried = float(np.sum(pressure[system.window] * tributary * land))
    assert carried == pytest.approx(float(result.curve["Fz"].iloc[0]), rel=1e-9)
    hub = npt_mesh.node_sets["hub"]
    np.testing.assert_allclose(mesh.point_data["displacement"][hub], 0.0, atol=1e-15)


def test_the_rigid_ring_refuses_fields_with_the_typed_error_before_running(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ring = RigidRingTire.example()
    assert ring.run(StaticLoad(loads=(3000.0,))).fields is None  # type: ignore[attr-defined]

    def must_not_run(*_args: object) -> None:
        raise AssertionError("the model ran before refusing the fields")

    monkeypatch.setattr(RigidRingTire, "_run", must_not_run)
    with pytest.raises(FieldsUnavailableError, match="does not write fields for StaticLoad"):
        ring.run(StaticLoad(loads=(3000.0,), fields=True))
    ring_rk4 = RigidRingTire.from_tir(
        ring.properties.source, solver=SolverOptions(integrator="rk4")
    )
    rig = RoadRun(road=parse_road_spec(CLEAT), speed=10.0, load=3000.0, distance=0.2,
                  sample_rate=500.0, fields=True)  # fmt: skip
    with pytest.raises(FieldsUnavailableError, match=r"RoadRun \(the rigs it writes them for: no"):
        ring_rk4.run(rig)


def test_a_result_made_without_the_fields_asked_for_is_refused() -> None:
    """The schema check behind the contract's: a model that ignores fields=True is caught."""
    curve = RigidRingTire.example().run(StaticLoad(loads=(3000.0,))).curve  # type: ignore[attr-defined]
    with pytest.raises(FieldsUnavailableError, match="does not produce fields"):
        StaticLoadResult(model="m", rig=StaticLoad(loads=(3000.0,), fields=True), curve=curve)


def test_asking_for_fields_without_meshio_names_the_extra(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real_import = builtins.__import__

    def without_meshio(name: str, *args: Any, **kwargs: Any) -> Any:
        if name == "meshio" or name.startswith("meshio."):
            raise ImportError("No module named 'meshio'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without_meshio)
    with pytest.raises(ImportError, match=r"tiremodels\[fields\]"):
        FETire.example().run(StaticLoad(loads=(3000.0,), fields=True))
    with pytest.raises(ImportError, match=r"tiremodels\[fields\]"):
        NPTTire.example().run(StaticLoad(deflections=(0.01,), fields=True))


def test_the_rigs_validate_the_field_options() -> None:
    road = parse_road_spec(CLEAT)
    with pytest.raises(ValueError, match="field_stride"):
        RoadRun(road=road, speed=10.0, load=3000.0, duration=0.1, field_stride=0)
    with pytest.raises(ValueError, match="fields"):
        StaticLoad(loads=(3000.0,), fields="yes")  # type: ignore[arg-type]
    assert "fields at 500 Hz" in RoadRun(
        road=road, speed=10.0, load=3000.0, duration=0.1, sample_rate=1000.0, fields=True,
        field_stride=2,
    ).describe()  # fmt: skip


@pytest.mark.parametrize("material", [NeoHookean(1.0e6, 5.0e7, 1100.0),
                                      SaintVenantKirchhoff(2.0e9, 0.3, 2700.0)])  # fmt: skip
def test_the_cauchy_stress_of_a_homogeneous_deformation_is_the_laws(material: Any) -> None:
    F = np.array([[1.08, 0.05], [-0.02, 0.93]])  # (x, z) rows
    square = np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]])
    displacement = square @ (F - np.eye(2)).T
    stress = quad4_cauchy_stress(square[None], displacement[None], material)[0]
    J = np.linalg.det(F)
    P = material.evaluate(F[None]).stress[0]
    sigma = P @ F.T / J
    np.testing.assert_allclose(stress[np.ix_([0, 2], [0, 2])], sigma, rtol=1e-10)

    # the out-of-plane stress: d W / d F_yy at F_yy = 1 over J, W of the 3-D deformation
    def energy(f_yy: float) -> float:
        F3 = np.array([[F[0, 0], 0.0, F[0, 1]], [0.0, f_yy, 0.0], [F[1, 0], 0.0, F[1, 1]]])
        if isinstance(material, NeoHookean):
            J3 = np.linalg.det(F3)
            I1 = np.trace(F3.T @ F3)
            mu, K = material.shear_modulus, material.bulk_modulus
            return 0.5 * mu * (J3 ** (-2 / 3) * I1 - 3) + 0.5 * K * (J3 - 1) ** 2
        E = 0.5 * (F3.T @ F3 - np.eye(3))
        return 0.5 * material.lame_lambda * np.trace(E) ** 2 + material.shear_modulus * np.sum(
            E * E
        )

    h = 1e-6
    expected = (energy(1 + h) - energy(1 - h)) / (2 * h) / J
    assert stress[1, 1] == pytest.approx(expected, rel=1e-5)
    assert math.isfinite(stress[1, 1])


def test_the_command_line_writes_fields(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fields = tmp_path / "fields"
    code = main(["run", "static", "--model", "fe:205/55R16:mesh=coarse,cavity=false",
                 "--load", "3000", "--fields", str(fields)])  # fmt: skip
    assert code == 0
    assert "wrote 1 field file to" in capsys.readouterr().out
    assert sorted(p.name for p in fields.iterdir()) == [
        "README.txt",
        "structure.pvd",
        "structure_0000.vtu",
    ]
    mesh = meshio.read(fields / "structure_0000.vtu")
    assert set(mesh.point_data) == {"displacement", "contact_pressure"}
    assert set(mesh.cell_data) == {"stress", "block_id"}


def test_the_command_line_rolls_the_fe_tire_over_a_cleat_with_fields(tmp_path: Path) -> None:
    fields = tmp_path / "fields"
    code = main(["run", "cleat", "--model", "fe:205/55R16", "--speed-kph", "36", "--load",
                 "3000", "--cleat", CLEAT, "--distance", "0.03", "--sample-rate", "1000",
                 "--out", str(tmp_path / "run"), "--fields", str(fields),
                 "--field-stride", "2"])  # fmt: skip
    assert code == 0
    assert (tmp_path / "run" / "timeseries.csv").is_file()
    assert sorted(p.name for p in fields.glob("*.vtu")) == [
        "cavity_0000.vtu",
        "cavity_0001.vtu",
        "structure_0000.vtu",
        "structure_0001.vtu",
    ]


def test_the_command_line_says_in_one_line_when_a_model_has_no_fields(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["run", "static", "--tire", "205/60R15", "--load", "3000",
                 "--fields", str(tmp_path / "f")])  # fmt: skip
    assert code == 2
    error = capsys.readouterr().err.strip()
    assert "does not write fields" in error and "drop --fields" in error and "\n" not in error
    assert not (tmp_path / "f").exists()


@pytest.mark.parametrize("where", ["same", "inside", "other files"])
def test_the_command_line_refuses_a_fields_folder_it_would_destroy(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, where: str
) -> None:
    out = tmp_path / "out"
    fields = {"same": out, "inside": out / "fields", "other files": tmp_path / "mine"}[where]
    if where == "other files":
        fields.mkdir()
        (fields / "notes.txt").write_text("keep me")

    def must_not_run(*_args: object) -> None:
        raise AssertionError("the model ran before the folders were checked")

    monkeypatch.setattr(RigidRingTire, "_run", must_not_run)
    code = main(["run", "static", "--tire", "205/60R15", "--load", "3000", "--out", str(out),
                 "--fields", str(fields)])  # fmt: skip
    assert code == 2
    error = capsys.readouterr().err
    assert "--fields" in error and ("--out" in error or "other files" in error)
    if where == "other files":
        assert (fields / "notes.txt").read_text() == "keep me"


def test_a_second_field_output_replaces_the_first(tmp_path: Path) -> None:
    fields = tmp_path / "fields"
    command = ["run", "static", "--model", "fe:205/55R16:mesh=coarse,cavity=false",
               "--fields", str(fields)]  # fmt: skip
    assert main([*command, "--load", "2000", "3000"]) == 0
    assert len(list(fields.glob("*.vtu"))) == 2
    assert main([*command, "--load", "3000"]) == 0  # an earlier field folder may be replaced
    assert len(list(fields.glob("*.vtu"))) == 1


def test_the_command_line_refuses_an_integrator_with_a_model_spec(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["run", "static", "--model", "rigid-ring:205/60R15", "--integrator", "rk4",
                 "--load", "3000"])  # fmt: skip
    assert code == 2
    assert "--integrator rk4 is for the rigid ring of --tire" in capsys.readouterr().err
