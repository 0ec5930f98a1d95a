"""Orthogonal arrays from pydoe: names, aliases, level counts, balance, and the standard L18."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tiremodels.doe.arrays import (
    available_arrays,
    canonical_array_name,
    column_levels,
    full_factorial,
    is_pairwise_balanced,
    orthogonal_array,
)

# REFERENCE.md section 3: the standard L18 (2^1 3^7), 1-based, rows 1-18, typed in from the text.
STANDARD_L18_ROWS = (
    "11111111 11222222 11333333 12112233 12223311 12331122 13121323 13232131 13313212 "
    "21133221 21211332 21322113 22123132 22231213 22312321 23132312 23213123 23321231"
)


def standard_l18() -> np.ndarray:
    rows = [[int(digit) for digit in row] for row in STANDARD_L18_ROWS.split()]
    return np.array(rows, dtype=np.int64)


def levels_from_name(name: str) -> tuple[int, ...]:
    """Column levels written in the array's name: ``L18(2^1 3^7)`` -> (2, 3, 3, 3, 3, 3, 3, 3)."""
    inside = re.fullmatch(r"L\d+\((.*)\)", name)
    assert inside is not None, name
    levels: list[int] = []
    for term in inside.group(1).split():
        base, power = term.split("^")
        levels.extend([int(base)] * int(power))
    return tuple(levels)


@pytest.mark.parametrize("name", available_arrays())
def test_every_available_array_is_pairwise_balanced(name: str) -> None:
    assert is_pairwise_balanced(orthogonal_array(name))


@pytest.mark.parametrize("name", available_arrays())
def test_array_shape_and_column_levels_match_its_name(name: str) -> None:
    table = orthogonal_array(name)
    runs = int(re.match(r"L(\d+)", name).group(1))  # type: ignore[union-attr]
    assert table.shape == (runs, len(levels_from_name(name)))
    assert column_levels(name) == levels_from_name(name)
    assert table.min() == 0
    assert tuple(int(column.max()) + 1 for column in table.T) == column_levels(name)


def test_l18_equals_the_standard_table_of_the_reference() -> None:
    expected = standard_l18() - 1
    np.testing.assert_array_equal(orthogonal_array("L18"), expected)
    np.testing.assert_array_equal(orthogonal_array("L18(2^1 3^7)"), expected)


def test_standard_l18_typed_from_the_reference_is_balanced() -> None:
    assert is_pairwise_balanced(standard_l18())


def test_l18_with_column_8_rows_5_and_6_swapped_is_not_balanced() -> None:
    # The published R-package error of REFERENCE.md section 3 (1-based column 8, rows 5 and 6).
    table = standard_l18()
    table[[4, 5], 7] = table[[5, 4], 7]
    assert not np.array_equal(table, standard_l18())
    assert not is_pairwise_balanced(table)


def test_unbalanced_single_column_is_detected() -> None:
    assert not is_pairwise_balanced(np.array([[0], [0], [1]]))


def test_balance_check_rejects_a_one_dimensional_input() -> None:
    with pytest.raises(ValueError, match="two-dimensional"):
        is_pairwise_balanced(np.array([0, 1]))


def test_returned_array_is_a_fresh_writable_copy() -> None:
    first = orthogonal_array("L9")
    assert first.flags.writeable
    assert first.dtype == np.int64
    first[0, 0] = 99
    assert orthogonal_array("L9")[0, 0] == 0


@pytest.mark.parametrize(
    ("short", "full"),
    [
        ("L4", "L4(2^3)"),
        ("L8", "L8(2^7)"),
        ("L9", "L9(3^4)"),
        ("L12", "L12(2^11)"),
        ("L16", "L16(2^15)"),
        ("L18", "L18(2^1 3^7)"),
        ("L27", "L27(3^13)"),
        ("l18", "L18(2^1 3^7)"),
    ],
)
def test_short_alias_maps_to_the_standard_form(short: str, full: str) -> None:
    assert canonical_array_name(short) == full
    np.testing.assert_array_equal(orthogonal_array(short), orthogonal_array(full))


def test_every_array_number_of_runs_has_a_short_alias() -> None:
    for name in available_arrays():
        short = name.split("(")[0]
        assert canonical_array_name(short) in available_arrays()


def test_the_other_l18_form_is_still_reachable_by_its_full_name() -> None:
    assert column_levels("L18(6^1 3^6)") == (6, 3, 3, 3, 3, 3, 3)


def test_unknown_array_name_lists_the_available_ones() -> None:
    with pytest.raises(ValueError, match=r"L7.*L18\(2\^1 3\^7\)"):
        orthogonal_array("L7")


def test_full_factorial_holds_every_combination_once() -> None:
    table = full_factorial([2, 2, 3])
    assert table.shape == (12, 3)
    assert table.dtype == np.int64
    assert len({tuple(row) for row in table.tolist()}) == 12
    assert is_pairwise_balanced(table)


def test_full_factorial_first_column_changes_fastest() -> None:
    np.testing.assert_array_equal(full_factorial([2, 2]), [[0, 0], [1, 0], [0, 1], [1, 1]])


@pytest.mark.parametrize("levels", [[], [0], [2, -1], [2.5]])
def test_full_factorial_rejects_bad_level_counts(levels: list[float]) -> None:
    with pytest.raises(ValueError, match="levels"):
        full_factorial(levels)  # type: ignore[arg-type]
