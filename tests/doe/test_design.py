"""Crossed designs: factors, column assignment, inner x outer runs and their keys.

The two experiments are the paper's (REFERENCE.md section 2.4, Tables 1-3).
"""

from __future__ import annotations

import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from tiremodels.doe import (
    Design,
    Factor,
    NoiseFactor,
    is_pairwise_balanced,
    make_design,
    orthogonal_array,
)
from tiremodels.doe.design import safe_identifier

# Experiment 1 (quasi-static enveloping): levels 1, 2, 3 = -15 %, 0 %, +15 %.
EXPERIMENT_1_THREE_LEVEL = {
    "ELLIPS_LENGTH": (0.94945, 1.117, 1.28455),
    "ELLIPS_HEIGHT": (0.94163, 1.1078, 1.27397),
    "ELLIPS_ORDER": (1.5147, 1.782, 2.0493),
    "ELLIPS_SHIFT": (0.70950, 0.8347, 0.95991),
    "ELLIPS_MAX_STEP": (0.02125, 0.025, 0.02875),
    "Q_RA1": (0.45526, 0.5356, 0.61594),
    "Q_RA2": (0.806565, 0.9489, 1.091235),
}

# Experiment 2 (30 / 60 / 90 km/h over the cleat).
EXPERIMENT_2_THREE_LEVEL = {
    "Q_BVX": (0.0, 5.0, 10.0),
    "FREQ_LONG": (50.0, 70.0, 90.0),
    "FREQ_WINDUP": (50.0, 70.0, 90.0),
    "DAMP_LONG": (0.1, 0.3, 0.5),
    "DAMP_WINDUP": (0.1, 0.3, 0.5),
}
BELT_MASS = (5.208, 6.975, 8.928)
BELT_IYY = (0.41216, 0.552, 0.70656)
DAMP_RESIDUAL = (0.30, 0.35)


def experiment_1_factors() -> list[Factor]:
    cams = Factor("No. of cams", (2, 3), parameters=("cam_count",))
    others = [Factor(name, levels) for name, levels in EXPERIMENT_1_THREE_LEVEL.items()]
    return [cams, *others]


def experiment_2_factors() -> list[Factor]:
    belt = Factor(
        "BELT_MASS_INERTIA",
        tuple(zip(BELT_MASS, BELT_IYY, strict=True)),
        parameters=("BELT_MASS", "BELT_IYY"),
    )
    others = [Factor(name, levels) for name, levels in EXPERIMENT_2_THREE_LEVEL.items()]
    return [Factor("DAMP_RESIDUAL", DAMP_RESIDUAL), *others, belt]


def paper_noise() -> list[NoiseFactor]:
    return [
        NoiseFactor("tire", ("265/45 R21", "205/60 R15")),
        NoiseFactor("road", ("trapezoidal cleat", "triangular cleat")),
        NoiseFactor("load", (6300.0, 2000.0), labels=("6300 N", "2000 N")),
    ]


def experiment_1() -> Design:
    return make_design(experiment_1_factors(), noise=paper_noise())


def experiment_2() -> Design:
    return make_design(experiment_2_factors(), noise=paper_noise())


# --- column assignment and array choice ---------------------------------------------------------


def test_experiment_1_lands_in_l18_with_the_two_level_factor_on_column_0() -> None:
    design = experiment_1()
    assert design.array_name == "L18(2^1 3^7)"
    assert design.assignment["No. of cams"] == 0
    assert [design.assignment[name] for name in EXPERIMENT_1_THREE_LEVEL] == list(range(1, 8))
    assert design.unused_columns == ()


def test_experiment_2_lands_in_l18_with_one_three_level_column_unused() -> None:
    design = experiment_2()
    assert design.array_name == "L18(2^1 3^7)"
    assert design.assignment["DAMP_RESIDUAL"] == 0
    assert sorted(design.assignment.values()) == list(range(7))
    assert design.unused_columns == (7,)


def test_experiment_2_settings_at_each_run_match_the_table() -> None:
    design = experiment_2()
    table = orthogonal_array("L18")
    three_level = list(EXPERIMENT_2_THREE_LEVEL.items())
    for run in design.runs():
        row = table[run.inner_row]
        expected = {"DAMP_RESIDUAL": DAMP_RESIDUAL[row[0]]}
        for column, (name, values) in enumerate(three_level, start=1):
            expected[name] = values[row[column]]
        expected["BELT_MASS"] = BELT_MASS[row[6]]
        expected["BELT_IYY"] = BELT_IYY[row[6]]
        assert dict(run.settings) == expected


def test_belt_mass_and_inertia_move_together_as_one_factor() -> None:
    design = experiment_2()
    pairs = {(run.settings["BELT_MASS"], run.settings["BELT_IYY"]) for run in design.runs()}
    assert pairs == set(zip(BELT_MASS, BELT_IYY, strict=True))


def test_assigned_inner_array_is_pairwise_balanced() -> None:
    for design in (experiment_1(), experiment_2()):
        assert is_pairwise_balanced(design.inner.to_numpy())


def test_inner_frame_has_factor_columns_and_runs_numbered_from_1() -> None:
    design = experiment_2()
    assert list(design.inner.columns) == [factor.name for factor in experiment_2_factors()]
    assert design.inner.index.name == "run"
    assert list(design.inner.index) == list(range(1, 19))
    np.testing.assert_array_equal(
        design.inner["FREQ_LONG"].to_numpy(), orthogonal_array("L18")[:, 2]
    )


def test_l9_is_picked_automatically_for_four_three_level_factors() -> None:
    design = make_design([Factor(f"x{index}", (1.0, 2.0, 3.0)) for index in range(4)])
    assert design.array_name == "L9(3^4)"
    assert design.unused_columns == ()


@pytest.mark.parametrize(
    ("counts", "expected"),
    [
        ((2, 2, 2), "L4(2^3)"),
        ((2, 2, 2, 2), "L8(2^7)"),
        ((2, 3, 3, 3), "L18(2^1 3^7)"),
        ((3,) * 6, "L18(2^1 3^7)"),
        ((3,) * 8, "L27(3^13)"),
    ],
)
def test_smallest_fitting_array_is_picked(counts: tuple[int, ...], expected: str) -> None:
    factors = [Factor(f"x{index}", tuple(range(count))) for index, count in enumerate(counts)]
    assert make_design(factors).array_name == expected


def test_short_array_name_is_stored_in_its_full_form() -> None:
    design = make_design(experiment_1_factors(), array="L18")
    assert design.array_name == "L18(2^1 3^7)"


def test_explicit_assignment_is_honoured() -> None:
    factors = [Factor("a", (1.0, 2.0, 3.0)), Factor("b", (1.0, 2.0, 3.0))]
    design = make_design(factors, array="L9", assignment={"a": 3, "b": 1})
    assert design.assignment == {"a": 3, "b": 1}
    assert design.unused_columns == (0, 2)
    np.testing.assert_array_equal(design.inner["a"].to_numpy(), orthogonal_array("L9")[:, 3])


def test_explicit_assignment_to_a_column_with_other_levels_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"column 1 of L18.*3 levels.*has 2"):
        make_design([Factor("a", (1.0, 2.0))], array="L18", assignment={"a": 1})


def test_describe_names_array_factors_columns_and_run_count() -> None:
    text = experiment_2().describe()
    assert "L18(2^1 3^7)" in text
    assert "BELT_MASS_INERTIA" in text
    assert "unused columns (error): 7" in text
    assert "18 x 8 = 144" in text
    assert "6300 N" in text


# --- errors -------------------------------------------------------------------------------------


def test_too_many_factors_for_the_given_array_is_an_error_listing_levels() -> None:
    factors = [Factor(f"x{index}", (1.0, 2.0, 3.0)) for index in range(5)]
    with pytest.raises(ValueError, match=r"\(3, 3, 3, 3, 3\).*L9\(3\^4\).*\(3, 3, 3, 3\)"):
        make_design(factors, array="L9")


def test_too_many_factors_for_any_array_is_an_error() -> None:
    factors = [Factor(f"x{index}", (1.0, 2.0, 3.0)) for index in range(41)]
    with pytest.raises(ValueError, match="no available orthogonal array fits"):
        make_design(factors)


def test_two_level_factor_does_not_fit_an_all_three_level_array() -> None:
    with pytest.raises(ValueError, match=r"level counts \(2,\)"):
        make_design([Factor("a", (1.0, 2.0))], array="L9")


def test_mismatched_level_tuples_are_an_error_naming_factor_and_level() -> None:
    with pytest.raises(ValueError, match=r"'BELT_MASS_INERTIA' level 1 .* tuple of 2 numbers"):
        Factor(
            "BELT_MASS_INERTIA",
            ((5.208, 0.41216), (6.975,), (8.928, 0.70656)),
            parameters=("BELT_MASS", "BELT_IYY"),
        )


def test_tuple_level_for_a_one_parameter_factor_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"level 0 .* single number"):
        Factor("FREQ_LONG", ((50.0, 1.0), (70.0, 1.0)))


def test_one_level_factor_is_an_error() -> None:
    with pytest.raises(ValueError, match="'FREQ_LONG' has 1 level"):
        Factor("FREQ_LONG", (50.0,))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "fifty", True])
def test_non_finite_or_non_numeric_level_is_an_error(bad: object) -> None:
    with pytest.raises(ValueError, match="'FREQ_LONG' level 1"):
        Factor("FREQ_LONG", (50.0, bad))


def test_empty_factor_name_is_an_error() -> None:
    with pytest.raises(ValueError, match="non-empty"):
        Factor("", (1.0, 2.0))


def test_duplicate_factor_names_are_an_error() -> None:
    with pytest.raises(ValueError, match="unique"):
        make_design([Factor("a", (1.0, 2.0)), Factor("a", (3.0, 4.0))])


def test_noise_name_equal_to_a_factor_name_is_an_error() -> None:
    with pytest.raises(ValueError, match="unique"):
        make_design([Factor("load", (1.0, 2.0))], noise=[NoiseFactor("load", (1.0, 2.0))])


def test_parameter_set_by_two_factors_is_an_error() -> None:
    first = Factor("mass", (1.0, 2.0), parameters=("BELT_MASS",))
    second = Factor("belt", ((1.0, 2.0), (3.0, 4.0)), parameters=("BELT_MASS", "BELT_IYY"))
    with pytest.raises(ValueError, match="'BELT_MASS' is set by both"):
        make_design([first, second])


def test_unknown_outer_array_is_an_error() -> None:
    with pytest.raises(ValueError, match="unknown"):
        make_design(experiment_1_factors(), noise=paper_noise(), outer="L5")


def test_level_index_out_of_range_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"level = 2 must lie in \[0, 1\]"):
        Factor("DAMP_RESIDUAL", DAMP_RESIDUAL).settings(2)


def test_noise_labels_must_match_the_levels() -> None:
    with pytest.raises(ValueError, match="one string per level"):
        NoiseFactor("load", (6300.0, 2000.0), labels=("6300 N",))


# --- factors ------------------------------------------------------------------------------------


def test_factor_parameters_default_to_its_name() -> None:
    factor = Factor("FREQ_LONG", (50.0, 70.0, 90.0))
    assert factor.parameters == ("FREQ_LONG",)
    assert factor.level_count == 3
    assert factor.settings(2) == {"FREQ_LONG": 90.0}


def test_factor_may_set_a_parameter_of_another_name() -> None:
    factor = Factor("No. of cams", (2, 3), parameters=("cam_count",))
    assert factor.settings(1) == {"cam_count": 3.0}


def test_factor_named_c_gets_a_safe_name_other_than_c() -> None:
    factor = Factor("C", (1.0, 2.0))
    assert factor.safe_name != "C"
    assert factor.safe_name.isidentifier()
    design = make_design([factor, Factor("D", (1.0, 2.0))])
    assert list(design.inner.columns) == ["C", "D"]


@pytest.mark.parametrize("name", ["I", "Q", "No. of cams", "lambda", "3rd", "a-b"])
def test_names_that_patsy_would_misread_get_a_prefixed_identifier(name: str) -> None:
    safe = safe_identifier(name)
    assert safe != name
    assert safe.startswith("f_")
    assert safe.isidentifier()


def test_ordinary_identifier_keeps_its_name_as_safe_name() -> None:
    assert Factor("ELLIPS_SHIFT", (0.7, 0.8)).safe_name == "ELLIPS_SHIFT"
    assert NoiseFactor("load", (1.0,)).safe_name == "load"


def test_factors_whose_safe_names_clash_are_an_error() -> None:
    with pytest.raises(ValueError, match="safe names"):
        make_design([Factor("a b", (1.0, 2.0)), Factor("a-b", (1.0, 2.0))])


def test_noise_level_labels_default_to_str_of_the_level() -> None:
    assert NoiseFactor("load", (6300.0, 2000.0)).level_labels == ("6300.0", "2000.0")


# --- runs and outer arrays ----------------------------------------------------------------------


def test_experiment_1_with_full_factorial_noise_has_144_runs() -> None:
    design = experiment_1()
    runs = design.runs()
    assert design.n_outer == 8
    assert len(runs) == 18 * 8
    conditions = {tuple(run.noise.values()) for run in runs}
    assert len(conditions) == 8
    assert {run.noise["load"] for run in runs} == {6300.0, 2000.0}


def test_run_index_is_inner_major() -> None:
    design = experiment_1()
    for position, run in enumerate(design.runs()):
        assert run.index == position == run.inner_row * 8 + run.outer_row
        assert dict(run.levels) == design.inner.iloc[run.inner_row].to_dict()


def test_run_keys_are_unique_and_stable_across_two_builds() -> None:
    first = [run.key for run in experiment_1().runs()]
    second = [run.key for run in experiment_1().runs()]
    assert len(set(first)) == len(first)
    assert first == second
    assert all(len(key) == 64 and int(key, 16) >= 0 for key in first)


def test_run_keys_are_unique_with_an_unused_column() -> None:
    keys = [run.key for run in experiment_2().runs()]
    assert len(set(keys)) == len(keys) == 144


def test_repeated_inner_rows_share_a_key_because_their_inputs_are_equal() -> None:
    # One 2-level factor in L4: rows 1-2 and 3-4 repeat its level (the design warns about it).
    design = make_design([Factor("a", (1.0, 2.0))])
    keys = [run.key for run in design.runs()]
    assert design.array_name == "L4(2^3)"
    assert len(keys) == 4
    assert len(set(keys)) == 2


def test_run_key_is_the_sha256_of_the_canonical_json_of_its_inputs() -> None:
    run = experiment_2().runs()[13]
    canonical = json.dumps(
        {"levels": dict(run.levels), "settings": dict(run.settings), "noise": dict(run.noise)},
        sort_keys=True,
        separators=(",", ":"),
    )
    assert run.key == hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def test_run_key_changes_with_the_noise_condition() -> None:
    runs = experiment_1().runs()
    assert runs[0].levels == runs[1].levels
    assert runs[0].key != runs[1].key


def test_non_json_noise_values_enter_the_key_as_text() -> None:
    design = make_design(
        [Factor("a", (1.0, 2.0)), Factor("b", (1.0, 2.0))],
        noise=[NoiseFactor("tire", (Path("a.tir"), Path("b.tir")))],
    )
    keys = [run.key for run in design.runs()]
    assert len(set(keys)) == len(keys) == 8
    assert design.runs()[1].noise["tire"] == Path("b.tir")


def test_runs_survive_pickling_for_worker_processes() -> None:
    run = experiment_1().runs()[5]
    copy = pickle.loads(pickle.dumps(run))
    assert copy == run
    assert copy.key == run.key


def test_outer_full_factorial_of_the_paper_has_8_conditions() -> None:
    design = experiment_1()
    assert design.outer_array == "full"
    assert list(design.outer.columns) == ["tire", "road", "load"]
    assert design.outer.index.name == "condition"
    assert len({tuple(row) for row in design.outer.to_numpy().tolist()}) == 8


def test_outer_orthogonal_array_assigns_noise_like_the_inner_array() -> None:
    design = make_design(experiment_1_factors(), noise=paper_noise(), outer="L4")
    assert design.outer_array == "L4(2^3)"
    assert design.n_outer == 4
    assert design.outer_assignment == {"tire": 0, "road": 1, "load": 2}
    assert is_pairwise_balanced(design.outer.to_numpy())
    assert len(design.runs()) == 18 * 4


def test_noise_that_does_not_fit_the_outer_array_is_an_error() -> None:
    noise = [NoiseFactor("load", (1.0, 2.0, 3.0))]
    with pytest.raises(ValueError, match="noise factors with level counts"):
        make_design([Factor("a", (1.0, 2.0))], noise=noise, outer="L4")


def test_no_noise_gives_one_outer_row() -> None:
    design = make_design(experiment_2_factors())
    assert design.n_outer == 1
    runs = design.runs()
    assert len(runs) == 18
    assert all(run.noise == {} and run.outer_row == 0 for run in runs)
    assert len({run.key for run in runs}) == 18
