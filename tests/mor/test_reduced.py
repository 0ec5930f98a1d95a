"""The MEM reduced FE tire against the full model on the same mesh (coarse 205/55R16).

The reduction is :meth:`ReducedFETire.example`'s: trained once per process for a 1 cm cleat at
10 m/s and 3000 N (the contract suite's road run). Targets from issue 6: static load-deflection
and modal frequencies within 1 %, road-run time-history correlation >= 0.95.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from tiremodels.fe.lowrank import LowRankTangent
from tiremodels.mor import ReducedFETire, Reduction, ReductionMismatchError
from tiremodels.mor.ecsw import ecsw_per_group
from tiremodels.mor.reduced import LINEAR_KINDS, ProjectedForces, _RimForce
from tiremodels.rigs import Modal, RoadRun, StaticLoad
from tiremodels.road import parse_road_spec
from tiremodels.signals import correlation


@pytest.fixture(scope="module")
def reduced() -> ReducedFETire:
    return ReducedFETire.example()


def test_the_reduction_is_smaller_than_the_model(reduced: ReducedFETire) -> None:
    info = reduced.reduction.info
    assert reduced.reduction.structure_size < info["structural_dofs"] / 4
    assert reduced.reduction.cavity_size < info["cavity_dofs"] / 4
    assert reduced.system.forces.n_elements < info["elements"]
    basis = reduced.reduction.structure_basis
    mass = reduced.full.system.mass
    np.testing.assert_allclose(basis.T @ (mass @ basis), np.eye(basis.shape[1]), atol=1e-10)
    # the basis vanishes on the beads the rim holds
    assert np.abs(basis[reduced.full.system.fixed]).max() == 0.0


def test_static_load_deflection_within_one_percent(reduced: ReducedFETire) -> None:
    rig = StaticLoad(loads=(1500.0, 3000.0, 4500.0))
    full = reduced.full.run(rig).curve
    mor = reduced.run(rig).curve
    for column in ("deflection", "radial_stiffness", "contact_length"):
        np.testing.assert_allclose(mor[column], full[column], rtol=0.01, err_msg=column)


def test_modal_frequencies_within_one_percent(reduced: ReducedFETire) -> None:
    for rig in (Modal(max_frequency=250.0), Modal(max_frequency=250.0, load=3000.0)):
        full = reduced.full.run(rig).modes
        mor = reduced.run(rig).modes
        assert len(mor) == len(full)
        np.testing.assert_allclose(mor["frequency"], full["frequency"], rtol=0.01)
        assert list(mor["label"]) == list(full["label"])


def test_a_parameter_change_keeps_the_basis_and_stays_close(reduced: ReducedFETire) -> None:
    # 2.5 bar on the basis trained at 2.0 bar: the operators are projected anew
    rig = StaticLoad(loads=(3000.0,))
    full = reduced.full.with_parameters(inflation_pressure=2.5e5).run(rig).curve
    mor = reduced.with_parameters(inflation_pressure=2.5e5).run(rig).curve
    nominal = reduced.run(rig).curve
    assert mor["radial_stiffness"].iloc[0] > 1.05 * nominal["radial_stiffness"].iloc[0]
    np.testing.assert_allclose(mor["radial_stiffness"], full["radial_stiffness"], rtol=0.02)


def _cleat_run(start: float, distance: float) -> RoadRun:
    """The contract's 1 cm cleat at 10 m/s and 3000 N, placed ``start`` m down the road."""
    return RoadRun(
        road=parse_road_spec(
            f"trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start={start:g}"
        ),
        speed=10.0,
        load=3000.0,
        distance=distance,
        sample_rate=1000.0,
    )


def test_road_run_follows_the_full_model(reduced: ReducedFETire) -> None:
    rig = _cleat_run(start=0.5, distance=1.0)
    full = reduced.full.run(rig).timeseries
    mor = reduced.run(rig).timeseries
    assert correlation(full["t"], full["Fz"], mor["t"], mor["Fz"]) >= 0.95
    assert np.ptp(mor["Fz"]) > 0.5 * np.ptp(full["Fz"])  # the cleat is seen
    assert abs(mor["Fz"].iloc[0] - full["Fz"].iloc[0]) < 0.01 * 3000.0


def test_the_fast_road_run_gives_the_states_of_plain_newton(reduced: ReducedFETire) -> None:
    # as shipped: compiled residuals and the structural tangent kept between iterations; the
    # plain run evaluates the NumPy kernels with their tangent in every iteration
    assert reduced.kernels == "compiled" and reduced.reuse_tangent
    plain = ReducedFETire(reduced.full, reduced.reduction, kernels="numpy", reuse_tangent=False)
    rig = _cleat_run(start=0.3, distance=0.6)
    fast = reduced.run(rig).timeseries
    slow = plain.run(rig).timeseries
    assert correlation(slow["t"], slow["Fz"], fast["t"], fast["Fz"]) >= 0.999
    assert np.abs(fast["Fz"] - slow["Fz"]).max() < 0.01 * np.ptp(slow["Fz"]) + 1.0
    # the same reduced force either way, to round-off
    q = reduced.system.inflated() + 1e-4 * np.random.default_rng(3).standard_normal(
        reduced.system.n_structure
    )
    compiled_force, _ = reduced.system.forces(q, tangent=False)
    numpy_force, _ = plain.system.forces(q, tangent=False)
    np.testing.assert_allclose(compiled_force, numpy_force, atol=1e-10 * np.abs(numpy_force).max())


def test_the_road_run_contact_equals_the_full_contact_projected(reduced: ReducedFETire) -> None:
    # the hot path (touching nodes only, no sparse matrices) against RoadContact.forces on the
    # window projected with the basis, over a cleat entering the window, with friction and spin
    system = reduced.system
    free = system.free_rolling(3000.0, 10.0)
    q = system._q(free)
    road = parse_road_spec("trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=0.0")
    contact = system.road_contact(road, free.deflection, speed=10.0, start=-0.05)
    stiffness = contact.node_stiffness(system._compact_X)
    rate = 1e-2 * np.random.default_rng(0).standard_normal(q.size)
    for time in (0.0, 0.004, 0.008):
        force, tangent, damping, normal = system.vertical_contact(
            contact, stiffness, q, rate, free.omega, time
        )
        _, expected, expected_tangent, expected_damping = system.contact_forces(
            contact, q, rate, free.omega, time
        )
        assert 0 < np.count_nonzero(normal) < normal.size  # some nodes off the road
        assert expected_damping is not None and damping is not None
        for value, reference in (
            (force, expected), (tangent, expected_tangent), (damping, expected_damping)
        ):  # fmt: skip
            np.testing.assert_allclose(value, reference, atol=1e-12 * np.abs(reference).max())
        # the same tangents as factors (the road run's Woodbury solve)
        _, factored, factored_damping, _ = system.vertical_contact(
            contact, stiffness, q, rate, free.omega, time, factored=True
        )
        assert isinstance(factored, LowRankTangent) and isinstance(factored_damping, LowRankTangent)
        assert factored.rank == 2 * np.count_nonzero(normal)
        for value, reference in ((factored, tangent), (factored_damping, damping)):
            np.testing.assert_allclose(
                value.toarray(), reference, atol=1e-12 * np.abs(reference).max()
            )
        # on taller columns (the cavity's unknowns after the k coordinates, zero rows): the
        # same tangents in the leading block, zeros elsewhere
        k, extra = q.size, 5
        columns = np.zeros((k + extra, system._window_columns.shape[1]))
        columns[:k] = system._window_columns
        _, padded, padded_damping, _ = system.vertical_contact(
            contact, stiffness, q, rate, free.omega, time, factored=True, columns=columns
        )
        assert isinstance(padded, LowRankTangent) and isinstance(padded_damping, LowRankTangent)
        assert padded.columns is columns and padded.shape == (k + extra, k + extra)
        for value, reference in ((padded, tangent), (padded_damping, damping)):
            dense = value.toarray()
            np.testing.assert_array_equal(dense[k:], 0.0)
            np.testing.assert_array_equal(dense[:, k:], 0.0)
            np.testing.assert_allclose(
                dense[:k, :k], reference, atol=1e-12 * np.abs(reference).max()
            )
        with pytest.raises(ValueError, match="need factored=True"):
            system.vertical_contact(contact, stiffness, q, rate, free.omega, time, columns=columns)
        with pytest.raises(ValueError, match="need factored=True"):
            system.vertical_contact(
                contact, stiffness, q, rate, free.omega, time, factored=True,
                columns=columns[: k - 1],
            )  # fmt: skip
        # the normal forces alone, as an output sample takes them
        np.testing.assert_array_equal(
            system.vertical_normal_forces(contact, stiffness, q, time), normal
        )


def test_the_rim_force_equals_the_full_rim_rows(reduced: ReducedFETire) -> None:
    # the axle reaction's internal force: compiled kernels, the springs as matrix rows and the
    # NumPy kernels for the rest, against the full assembly of the rim-touching elements
    system = reduced.system
    full = reduced.full.system
    q = system._q(system.free_rolling(3000.0, 10.0))
    q = q + 1e-3 * np.random.default_rng(1).standard_normal(q.size)
    expected = full.assembler.assemble(
        system.displacement(q), elements=full._touching, tangent=False
    ).residual[full.fixed]
    assert np.abs(expected).max() > 0.0
    for compiled in (True, False):
        rim = _RimForce(system, compiled=compiled)
        np.testing.assert_allclose(rim(q), expected, atol=1e-12 * np.abs(expected).max())


def test_the_solver_choices_travel_with_the_model(reduced: ReducedFETire) -> None:
    plain = ReducedFETire(
        reduced.full, reduced.reduction, kernels="numpy", reuse_tangent=False, compiled_step=False
    )
    for copy in (
        pickle.loads(pickle.dumps(plain)),
        plain.with_parameters(inflation_pressure=2.2e5),
        plain.with_options(spectral_radius=0.7),
    ):
        assert (copy.kernels, copy.reuse_tangent, copy.compiled_step) == ("numpy", False, False)
    with pytest.raises(ValueError, match="kernels"):
        ReducedFETire(reduced.full, reduced.reduction, kernels="fortran")  # type: ignore[arg-type]


def test_save_and_load_round_trip(reduced: ReducedFETire, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = reduced.save(tmp_path / "tire.npz")
    loaded = ReducedFETire.load(path)
    assert loaded.reduction.structure_size == reduced.reduction.structure_size
    assert loaded.reduction.form == reduced.reduction.form == "remainder"
    assert dict(loaded.parameters) == dict(reduced.parameters)
    rig = StaticLoad(loads=(3000.0,))
    np.testing.assert_allclose(
        loaded.run(rig).curve["deflection"], reduced.run(rig).curve["deflection"], rtol=1e-9
    )
    from_tir = ReducedFETire.from_tir(reduced.properties.source, reduction=path)
    assert from_tir.reduction.sampled_elements == reduced.reduction.sampled_elements


def test_bad_files_and_options_are_refused(reduced: ReducedFETire, tmp_path) -> None:  # type: ignore[no-untyped-def]
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="is not a"):
        Reduction.load(other)
    with pytest.raises(FileNotFoundError):
        Reduction.load(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="needs reduction"):
        ReducedFETire.from_tir(reduced.properties.source)
    with pytest.raises(ReductionMismatchError, match="mesh"):
        reduced.with_options(mesh="medium")
    with pytest.raises(ReductionMismatchError, match="mesh"):
        ReducedFETire(reduced.full.with_options(mesh="medium"), reduced.reduction)


def test_per_group_sampling_meets_the_tolerance() -> None:
    rng = np.random.default_rng(4)
    # two groups: a large one and a small one, each of rank 3 over 40 elements
    big = rng.normal(size=(30, 3)) @ rng.uniform(0.5, 1.5, size=(3, 40)) * 100.0
    small = rng.normal(size=(30, 3)) @ rng.uniform(0.5, 1.5, size=(3, 40))
    G = np.hstack([big, small])
    b = G.sum(axis=1)
    result = ecsw_per_group(G, b, {"big": 40, "small": 40}, 1e-6)
    assert result.relative_residual <= 1e-6
    assert 0 < result.n_elements <= 2 * 6  # a vertex of each rank-3 cone
    split = result.per_group({"big": 40, "small": 40})
    assert split["big"][0].size >= 1 and split["small"][0].size >= 1


def test_the_reduced_press_writes_the_full_fields_and_its_road_run_refuses(
    reduced: ReducedFETire,
) -> None:
    pytest.importorskip("meshio")
    from tiremodels.rigs import FieldsUnavailableError

    rig = StaticLoad(loads=(3000.0,), fields=True)
    full = reduced.full.run(rig).fields  # type: ignore[attr-defined]
    mor = reduced.run(rig).fields  # type: ignore[attr-defined]
    assert full is not None and mor is not None
    u_full = full.frames[0].point_data["structure"]["displacement"]
    u_mor = mor.frames[0].point_data["structure"]["displacement"]
    # the reduced press is within 1 % in deflection: its displacement field is close everywhere
    assert np.abs(u_mor - u_full).max() < 0.02 * np.abs(u_full).max()
    road = RoadRun(road=parse_road_spec("trapezoid:height=0.01,top_length=0.05,ramp_length=0.01"),
                   speed=10.0, load=3000.0, distance=0.05, fields=True)  # fmt: skip
    with pytest.raises(FieldsUnavailableError, match="ReducedFETire does not write fields"):
        reduced.run(road)


def test_the_remainder_form_has_the_exact_tangent_at_the_reference(reduced: ReducedFETire) -> None:
    system = reduced.system
    assert system.forces.form == "remainder"
    tangent = system.full.assembler.assemble(system.offset).tangent
    assert tangent is not None
    exact = system.V.T @ (tangent @ system.V)
    _, reduced_tangent = system.forces(np.zeros(system.n_structure))
    np.testing.assert_allclose(reduced_tangent, exact, atol=1e-9 * np.abs(exact).max())


@pytest.mark.parametrize("form", ["increment", "remainder"])
def test_with_every_element_sampled_both_forms_are_the_galerkin_force(
    reduced: ReducedFETire, form: str
) -> None:
    system = reduced.system
    assembler = system.full.assembler
    every = {
        name: (np.arange(assembler.n_elements(name)), np.ones(assembler.n_elements(name)))
        for name, group in assembler.groups.items()
        if group.kind not in LINEAR_KINDS
    }
    forces = ProjectedForces(assembler, system.V, every, system.offset, form=form)  # type: ignore[arg-type]
    direction = np.random.default_rng(3).normal(size=system.n_structure)
    q = 1e-3 * direction / np.abs(system.V @ direction).max()  # at most 1 mm
    full = assembler.assemble(system.displacement(q))
    assert full.tangent is not None
    expected = system.V.T @ full.residual
    residual, tangent = forces(q)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(residual, expected, atol=1e-9 * scale)
    np.testing.assert_allclose(forces(q, tangent=False)[0], expected, atol=1e-9 * scale)
    exact = system.V.T @ (full.tangent @ system.V)
    np.testing.assert_allclose(tangent, exact, atol=1e-9 * np.abs(exact).max())


def test_a_reduction_saved_without_a_form_loads_as_increments(
    reduced: ReducedFETire, tmp_path
) -> None:  # type: ignore[no-untyped-def]
    path = reduced.reduction.save(tmp_path / "reduction.npz")
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files if key != "form"}
    np.savez(path, **arrays)
    assert Reduction.load(path)[0].form == "increment"
    with pytest.raises(ValueError, match="form"):
        ProjectedForces(
            reduced.system.full.assembler,
            reduced.system.V,
            {},
            reduced.system.offset,
            form="quadratic",  # type: ignore[arg-type]
        )


def test_the_remainder_form_with_another_assembler_is_its_formula(
    reduced: ReducedFETire,
) -> None:
    """Half weights on every element, a halved inflation pressure: the remainder formula of
    ``docs/theory/mem.md`` section 3.2 written out element by element."""
    system = reduced.system
    V, u0 = system.V, system.offset
    assembler = system.full.assembler
    nonlinear = [n for n, g in assembler.groups.items() if g.kind not in LINEAR_KINDS]
    half = {n: (np.arange(assembler.n_elements(n)), np.full(assembler.n_elements(n), 0.5))
            for n in nonlinear}  # fmt: skip
    forces = ProjectedForces(assembler, V, half, u0, form="remainder")
    scaled = system.full.with_pressure(0.5)
    direction = np.random.default_rng(5).normal(size=system.n_structure)
    q = 1e-3 * direction / np.abs(V @ direction).max()
    u = u0 + V @ q
    at_reference = scaled.assemble(u0)
    assert at_reference.tangent is not None
    expected = V.T @ at_reference.residual + V.T @ (at_reference.tangent @ (V @ q))
    expected_tangent = V.T @ (at_reference.tangent @ V)
    for name in nonlinear:
        dofs = assembler.mesh.element_dofs(assembler.groups[name].block)
        now = scaled.element_arrays(name, u, tangent=True)
        then = scaled.element_arrays(name, u0, tangent=True)
        assert now.tangent is not None and then.tangent is not None
        local = V[dofs]  # (elements, element dofs, k)
        step = np.einsum("eij,ej->ei", then.tangent, (u - u0)[dofs])
        remainder = now.residual - then.residual - step
        expected += 0.5 * np.einsum("eik,ei->k", local, remainder)
        change = now.tangent - then.tangent
        expected_tangent += 0.5 * np.einsum("eik,eij,ejl->kl", local, change, local)
    residual, tangent = forces(q, assembler=scaled)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(residual, expected, atol=1e-9 * scale)
    np.testing.assert_allclose(
        tangent, expected_tangent, atol=1e-9 * np.abs(expected_tangent).max()
    )
    # the constant terms are kept for the same assembler object, and made anew for another
    np.testing.assert_array_equal(forces(q, assembler=scaled)[0], residual)
    other = forces(q, assembler=system.full.with_pressure(1.0))[0]
    np.testing.assert_allclose(other, forces(q)[0], atol=1e-9 * scale)
    assert np.abs(other - residual).max() > 1e-3 * scale


def test_a_reduction_file_with_an_unknown_form_is_refused(reduced: ReducedFETire, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = reduced.reduction.save(tmp_path / "reduction.npz")
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    arrays["form"] = np.array("quadratic")
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=r"reduction\.npz: form = 'quadratic' must be one of"):
        Reduction.load(path)


def test_training_adds_the_tangent_rows_of_every_static_state(reduced: ReducedFETire) -> None:
    info = reduced.reduction.info
    # the example plan computes 20 modes per static state: 20 of the default 25 are trained
    assert info["settings"]["form"] == "remainder"
    assert info["tangent_modes_per_state"] == 20
    static_states = 1 + len(info["settings"]["static_loads"])  # inflated, then pressed
    assert info["tangent_training_blocks"] == 20 * static_states
    assert "inflation" not in reduced.reduction.sampled or (
        reduced.reduction.sampled["inflation"][0].size == 0
    )


def test_reduction_settings_resolve_and_check_the_form_options() -> None:
    from tiremodels.mor import ReductionSettings

    default = ReductionSettings()
    assert (default.form, default.perturbed_mode_count, default.tangent_mode_count) == (
        "remainder", 0, 25,
    )  # fmt: skip
    legacy = ReductionSettings(form="increment")
    assert (legacy.perturbed_mode_count, legacy.tangent_mode_count) == (12, 0)
    given = ReductionSettings(tangent_modes=np.int64(3))  # type: ignore[arg-type]
    assert given.tangent_modes == 3 and type(given.tangent_modes) is int
    with pytest.raises(ValueError, match=r"tangent_modes = -1 must be None or an integer >= 0"):
        ReductionSettings(tangent_modes=-1)
    with pytest.raises(ValueError, match=r"perturbed_modes = 2\.5 must be None or an integer"):
        ReductionSettings(perturbed_modes=2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"perturbed_modes = True"):
        ReductionSettings(perturbed_modes=True)
    with pytest.raises(ValueError, match=r"form = 'quadratic' must be one of"):
        ReductionSettings(form="quadratic")  # type: ignore[arg-type]
