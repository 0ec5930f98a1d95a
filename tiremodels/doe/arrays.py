"""Orthogonal arrays (Taguchi L4 ... L81) and full factorials, as 0-based level indices.

The arrays come from ``pydoe`` (>= 1.7, ``get_orthogonal_array``; see
``docs/decisions/0001-pydoe-for-orthogonal-arrays.md``), never from tables typed in by hand. This
module adds short aliases (``"L18"`` is the standard mixed ``"L18(2^1 3^7)"``), per-column level
counts, and the balance check every array we use is tested with (``docs/theory/doe_design.md``).
"""

from __future__ import annotations

import itertools
import logging
import re
from collections import Counter
from collections.abc import Sequence
from functools import cache

import numpy as np
import pydoe
from numpy.typing import NDArray

logger = logging.getLogger(__name__)

__all__ = [
    "available_arrays",
    "canonical_array_name",
    "column_levels",
    "full_factorial",
    "is_pairwise_balanced",
    "orthogonal_array",
]

# Short names whose pydoe catalogue holds more than one form: the standard (first-listed in the
# Taguchi literature) form is the one a bare "Lnn" means. L18 must be the 2^1 3^7 array of the
# rigid-ring paper, not pyDOE3's 6^1 3^6 form.
_STANDARD_FORMS: dict[str, str] = {
    "L16": "L16(2^15)",
    "L18": "L18(2^1 3^7)",
    "L32": "L32(2^31)",
    "L64": "L64(2^31)",
}

_NAME_PATTERN = re.compile(r"^(L\d+)\((.*)\)$")


@cache
def _catalogue() -> tuple[str, ...]:
    names = tuple(str(name) for name in pydoe.list_orthogonal_arrays())
    logger.debug("pydoe orthogonal arrays: %s", ", ".join(names))
    return names


@cache
def _aliases() -> dict[str, str]:
    """Short name -> full pydoe name, for every short name pydoe's catalogue implies."""
    by_short: dict[str, list[str]] = {}
    for name in _catalogue():
        match = _NAME_PATTERN.match(name)
        if match is not None:
            by_short.setdefault(match.group(1), []).append(name)
    aliases: dict[str, str] = {}
    for short, names in by_short.items():
        standard = _STANDARD_FORMS.get(short)
        aliases[short] = standard if standard in names else names[0]
    return aliases


def available_arrays() -> list[str]:
    """Full names of the orthogonal arrays that can be asked for, in pydoe's order.

    Returns
    -------
    list of str
        Names such as ``"L18(2^1 3^7)"``; each short alias (``"L18"``) maps to one of them.
    """
    return list(_catalogue())


def canonical_array_name(name: str) -> str:
    """The full pydoe name of an array given by its full name or its short alias.

    Parameters
    ----------
    name : str
        A pydoe name (``"L18(2^1 3^7)"``) or a short alias (``"L18"``, case-insensitive).

    Returns
    -------
    str
        The full name, e.g. ``"L18(2^1 3^7)"``.

    Raises
    ------
    ValueError
        If the name is unknown; the message lists the available names and aliases.
    """
    text = str(name).strip()
    catalogue = _catalogue()
    if text in catalogue:
        return text
    compact = text.replace(" ", "").upper()
    for full in catalogue:
        if full.replace(" ", "").upper() == compact:
            return full
    aliases = _aliases()
    if compact in aliases:
        return aliases[compact]
    listed_aliases = ", ".join(f"{short} = {full}" for short, full in aliases.items())
    raise ValueError(
        f"orthogonal array = {name!r} is unknown; available arrays: {', '.join(catalogue)} "
        f"(short names: {listed_aliases})"
    )


@cache
def _read_only_array(full_name: str) -> NDArray[np.int64]:
    table = np.asarray(pydoe.get_orthogonal_array(full_name), dtype=np.int64)
    if table.ndim != 2 or table.size == 0:
        raise ValueError(f"pydoe returned a malformed array for {full_name!r}: shape {table.shape}")
    if table.min() != 0:
        raise ValueError(f"pydoe array {full_name!r} is not 0-based (minimum {table.min()})")
    table.setflags(write=False)
    return table


def orthogonal_array(name: str) -> NDArray[np.int64]:
    """An orthogonal array as 0-based level indices.

    Parameters
    ----------
    name : str
        A pydoe name (``"L18(2^1 3^7)"``, see :func:`available_arrays`) or a short alias
        (``"L4"``, ``"L8"``, ``"L9"``, ``"L12"``, ``"L16"``, ``"L18"``, ``"L27"``, ...).

    Returns
    -------
    numpy.ndarray of int64, shape (runs, columns)
        A fresh, writable copy; entry ``[r, c]`` is the 0-based level of column ``c`` in run ``r``.

    Raises
    ------
    ValueError
        If the name is unknown; the message lists the available arrays.

    Examples
    --------
    >>> orthogonal_array("L9").shape
    (9, 4)
    """
    return _read_only_array(canonical_array_name(name)).copy()


def column_levels(name: str) -> tuple[int, ...]:
    """Number of levels of each column of an orthogonal array.

    Parameters
    ----------
    name : str
        Full pydoe name or short alias.

    Returns
    -------
    tuple of int
        One entry per column, e.g. ``(2, 3, 3, 3, 3, 3, 3, 3)`` for ``"L18"``.
    """
    table = _read_only_array(canonical_array_name(name))
    return tuple(int(column.max()) + 1 for column in table.T)


def _balanced_counts(counts: Counter[tuple[int, ...]], expected_cells: int) -> bool:
    return len(counts) == expected_cells and len(set(counts.values())) == 1


def is_pairwise_balanced(array: NDArray[np.integer] | Sequence[Sequence[int]]) -> bool:
    """Whether an array is orthogonal of strength 2 (the property Taguchi analysis relies on).

    Every column must show each of its levels equally often, and every pair of columns must show
    each combination of their levels equally often.

    Parameters
    ----------
    array : array_like of int, shape (runs, columns)
        Level indices (0- or 1-based; levels of a column are the distinct values it holds).

    Returns
    -------
    bool
        True if the array is balanced in every column and every pair of columns.

    Raises
    ------
    ValueError
        If ``array`` is not two-dimensional.
    """
    table = np.asarray(array)
    if table.ndim != 2:
        raise ValueError(f"array must be two-dimensional (runs x columns), got shape {table.shape}")
    columns = [table[:, index].tolist() for index in range(table.shape[1])]
    level_counts = [len(set(column)) for column in columns]
    for column, levels in zip(columns, level_counts, strict=True):
        if not _balanced_counts(Counter((value,) for value in column), levels):
            return False
    for first, second in itertools.combinations(range(len(columns)), 2):
        pairs: Counter[tuple[int, ...]] = Counter(zip(columns[first], columns[second], strict=True))
        if not _balanced_counts(pairs, level_counts[first] * level_counts[second]):
            return False
    return True


def full_factorial(levels: Sequence[int]) -> NDArray[np.int64]:
    """All combinations of the given numbers of levels, as 0-based level indices.

    Built with ``pydoe.fullfact``: the first column changes fastest (Yates order).

    Parameters
    ----------
    levels : sequence of int
        Number of levels of each factor, each >= 1.

    Returns
    -------
    numpy.ndarray of int64, shape (prod(levels), len(levels))

    Raises
    ------
    ValueError
        If ``levels`` is empty or an entry is not a whole number >= 1.

    Examples
    --------
    >>> full_factorial([2, 3]).shape
    (6, 2)
    """
    counts = list(levels)
    if not counts:
        raise ValueError("levels must hold at least one factor's level count, got none")
    for index, count in enumerate(counts):
        if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
            raise ValueError(f"levels[{index}] = {count!r} must be a whole number >= 1")
    table = np.asarray(pydoe.fullfact(counts))
    result: NDArray[np.int64] = np.rint(table).astype(np.int64).reshape(-1, len(counts))
    return result
