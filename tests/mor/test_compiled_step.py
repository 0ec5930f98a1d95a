"""The compiled time step of the reduced road run (:mod:`tiremodels.mor.compiled_step`).

It must take the same Newton iterations as the Python path and give its forces to round-off
(the road table and the explicit inverse only change the rounding), hand every step it cannot
take back to the Python path, and be absent, not wrong, without Numba.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from tiremodels.mor import ReducedFETire
from tiremodels.mor import compiled_step as step
from tiremodels.rigs import RoadRun
from tiremodels.road import AveragedRoad, TextureRoad, parse_road_spec

numba = pytest.importorskip("numba", reason="the compiled step needs Numba (the fast extra)")


@pytest.fixture(scope="module")
def reduced() -> ReducedFETire:
    return ReducedFETire.example()


def _run(spec: str = "texture:length=10,seed=3") -> RoadRun:
    """0.3 m at 10 m/s and 3000 N, on a texture road by default."""
    return RoadRun(
        road=parse_road_spec(spec), speed=10.0, load=3000.0, distance=0.3, sample_rate=1000.0
    )


def test_the_compiled_step_takes_the_python_paths_iterations(reduced: ReducedFETire) -> None:
    python = ReducedFETire(reduced.full, reduced.reduction, compiled_step=False)
    rig = _run()
    slow = python.run(rig)
    fast = reduced.run(rig)
    solver = reduced.system.step_solver
    assert solver is not None and solver.fallbacks == 0 and solver.steps > 0
    assert python.system.step_solver is None
    # the same Newton iterations (measured: 260 and 260)
    assert abs(int(fast.info["newton_iterations"]) - int(slow.info["newton_iterations"])) <= 2
    assert solver._rim is not None  # the output samples compiled too
    for column in ("Fz", "Fx", "My", "contact_normal_force"):
        a, b = slow.timeseries[column].to_numpy(), fast.timeseries[column].to_numpy()
        # measured: 6e-4 N in Fz of 3250 N, 2e-3 N in Fx, 0.018 N in the normal force of
        # 8150 N (the road table's 4 nm); Newton's tolerance is 1e-7 of each step's first
        # residual
        assert np.abs(a - b).max() <= 1e-5 * float(np.abs(a).max()) + 1e-3, column


def test_without_numba_the_python_path_runs(
    reduced: ReducedFETire, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(step.NUMBA_VARIABLE, "0")
    assert not step.numba_available()
    assert not step.warm_up()
    model = ReducedFETire(reduced.full, reduced.reduction)
    result = model.run(_run())
    assert model.system.step_solver is None
    assert int(result.info["newton_iterations"]) > 0


def test_steps_it_cannot_take_go_back_to_python(reduced: ReducedFETire) -> None:
    model = ReducedFETire(reduced.full, reduced.reduction)
    model.run(_run())
    solver = model.system.step_solver
    assert solver is not None

    class Halved:  # a halved step: another step matrix
        h = 0.5 * solver._scalars.h

    assert solver(Halved(), np.zeros(3)) is None  # type: ignore[arg-type]
    solver._kept.exact = True  # after a failed step the Python path computes exact tangents
    try:
        assert solver(Halved(), np.zeros(3)) is None  # type: ignore[arg-type]
    finally:
        solver._kept.exact = False


def test_the_road_table_follows_the_averaged_road() -> None:
    road = AveragedRoad(TextureRoad(length=4.0, seed=3), 0.02)
    table = step.RoadTable.build(road, 0.5, 1.5)
    assert table.error <= step.ROAD_TOLERANCE
    s = np.random.default_rng(0).uniform(0.5, 1.5, 200)
    np.testing.assert_allclose(table.height(s), road.height(s), atol=step.ROAD_TOLERANCE)
    assert np.isnan(table.height(np.array([0.4, 1.6]))).all()  # off the table: NaN, not a value
    with pytest.raises(ValueError, match="lower < upper"):
        step.RoadTable.build(road, 1.0, 1.0)
    with pytest.raises(ValueError, match="spacing"):
        step.RoadTable.build(road, 0.0, 1.0, spacing=0.0)


def test_a_road_the_table_cannot_follow_is_left_to_python(reduced: ReducedFETire) -> None:
    # the contract's cleat, averaged by quadrature: slope jumps a cubic cannot follow
    model = ReducedFETire(reduced.full, reduced.reduction)
    result = model.run(_run("trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=0.3"))
    assert model.system.step_solver is None
    assert int(result.info["newton_iterations"]) > 0
    road = AveragedRoad(parse_road_spec("step:height=0.01,position=0.3"), 0.002)
    assert step.RoadTable.build(road, 0.0, 1.0).error > step.ROAD_TOLERANCE


def test_the_compiled_penalty_law_is_the_contacts(reduced: ReducedFETire) -> None:
    from tiremodels.mor import _step_kernels

    contact = reduced.full.system.road_contact(parse_road_spec("flat"), 0.02)
    depths = np.linspace(-2e-3, 4e-3, 61)
    for smoothing in (0.0, 1e-3):
        law = dataclasses.replace(contact, penalty_smoothing=smoothing)
        effective, slope = law._penalty(-depths)
        compiled = np.array([_step_kernels.penalty(d, smoothing) for d in depths])
        np.testing.assert_allclose(compiled[:, 0], effective, rtol=1e-15, atol=0.0)
        np.testing.assert_allclose(compiled[:, 1], slope, rtol=1e-15, atol=0.0)


def test_a_basis_that_moves_the_rim_keeps_the_python_samples(reduced: ReducedFETire) -> None:
    # the compiled sample sums the rim rows into the axle force once, which needs fixed rim
    # nodes; the reductions' bases vanish on the rim, another basis keeps the Python sample
    model = ReducedFETire(reduced.full, reduced.reduction)
    model.run(_run())
    solver = model.system.step_solver
    assert solver is not None and solver._rim is not None
    assert not np.any(model.system._rim_rows().basis)
    solver._rim = None
    none: Any = None
    step.attach_rim(
        solver, entry=none, basis_used=none, reference_used=none, unique_of_row=none,
        fixed_used=none, linear_constant=none, linear_rows=none, mass_rows=none,
        damping_rows=none, gyroscopic_rows=none, softening_rows=none, load=none,
        coupling_rows=none, air=none, basis_rows=np.ones((4, 3)), position=np.zeros((2, 2)),
    )  # fmt: skip
    assert solver._rim is None
    assert solver.sample(0.0, np.zeros(3), np.zeros(3), np.zeros(3)) is None
