"""Experimental designs: control factors on an inner orthogonal array, noise on an outer array.

A :class:`Design` is the crossed (inner x outer) layout of a Taguchi study. Control factors
(:class:`Factor`) set model parameters and are assigned to columns of an inner orthogonal array;
noise factors (:class:`NoiseFactor`) pick the tire, road, load, ... of a run and span an outer
array, by default their full factorial. :meth:`Design.runs` expands the product into one
:class:`Run` per (inner row, outer row), each with a stable :attr:`Run.key` for the runner's
store. The column assignment rule and the layout are in ``docs/theory/doe_design.md``.

Examples
--------
>>> shift = Factor("ELLIPS_SHIFT", (0.7095, 0.8347, 0.95991))
>>> order = Factor("ELLIPS_ORDER", (1.5147, 1.782, 2.0493))
>>> q_ra1 = Factor("Q_RA1", (0.45526, 0.5356, 0.61594))
>>> q_ra2 = Factor("Q_RA2", (0.806565, 0.9489, 1.091235))
>>> load = NoiseFactor("load", (6300.0, 2000.0))
>>> design = make_design([shift, order, q_ra1, q_ra2], noise=[load])
>>> design.array_name, len(design.runs())
('L9(3^4)', 18)
"""

from __future__ import annotations

import hashlib
import json
import keyword
import logging
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from tiremodels._validation import require_finite
from tiremodels.doe.arrays import (
    available_arrays,
    canonical_array_name,
    column_levels,
    full_factorial,
    orthogonal_array,
)

logger = logging.getLogger(__name__)

__all__ = [
    "Design",
    "Factor",
    "LevelValue",
    "NoiseFactor",
    "Run",
    "make_design",
    "safe_identifier",
]

LevelValue = float | str | tuple[float, ...] | object
"""What one level of a factor may be: a number, a tuple of numbers, or any hashable noise value."""

# Names that patsy (the formula layer statsmodels uses) resolves to its own functions, plus the
# module name formulas commonly use: a data column of this name shadows them.
_PATSY_RESERVED = frozenset(
    {
        "C",
        "I",
        "Q",
        "Treatment",
        "Poly",
        "Sum",
        "Helmert",
        "Diff",
        "center",
        "standardize",
        "scale",
        "bs",
        "cr",
        "cc",
        "te",
        "np",
    }
)
_SAFE_PREFIX = "f_"


def safe_identifier(name: str) -> str:
    """A patsy-safe identifier for a factor name (for statsmodels formulas).

    Valid Python identifiers that are not keywords and not patsy built-ins (``C``, ``I``, ``Q``,
    ...) are returned unchanged; any other name gets the prefix ``"f_"``, with every character
    that cannot appear in an identifier replaced by ``"_"``.

    Parameters
    ----------
    name : str
        A factor name as the user wrote it (``"C"``, ``"No. of cams"``, ``"ELLIPS_SHIFT"``).

    Returns
    -------
    str
        ``"ELLIPS_SHIFT"`` -> ``"ELLIPS_SHIFT"``, ``"C"`` -> ``"f_C"``,
        ``"No. of cams"`` -> ``"f_No__of_cams"``.
    """
    if name.isidentifier() and not keyword.iskeyword(name) and name not in _PATSY_RESERVED:
        return name
    cleaned = re.sub(r"\W", "_", name, flags=re.ASCII)
    return _SAFE_PREFIX + cleaned


def _require_name(kind: str, name: object) -> str:
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{kind} name = {name!r} must be a non-empty string")
    return name


def _as_level_tuple(owner: str, levels: object) -> tuple[Any, ...]:
    if isinstance(levels, str | bytes) or not isinstance(levels, Sequence):
        raise ValueError(f"{owner} levels = {levels!r} must be a sequence of level values")
    return tuple(levels)


def _level_number(factor: str, level: int, parameter: str, value: object) -> float:
    where = f"factor {factor!r} level {level}" + (f" parameter {parameter!r}" if parameter else "")
    if isinstance(value, bool):
        raise ValueError(f"{where} = {value!r} must be a finite number, not a bool")
    return require_finite(where, value)


@dataclass(frozen=True)
class Factor:
    """A control factor: one or more model parameters set together at each level.

    Parameters
    ----------
    name : str
        Factor name, e.g. ``"FREQ_LONG"`` or ``"BELT_MASS_INERTIA"``. Any non-empty string is
        allowed (also ``"C"`` or ``"No. of cams"``); :attr:`safe_name` gives a formula-safe form.
    levels : tuple
        One entry per level (>= 2). With one parameter each level is a finite number; with
        several each level is a tuple holding one finite number per parameter, in the order of
        ``parameters``. Repeated levels are allowed (Taguchi's dummy-level technique).
    parameters : tuple of str, optional
        Model parameter names the factor sets (see ``TireModel.parameters``); default ``(name,)``.

    Raises
    ------
    ValueError
        If a name is empty, there are fewer than two levels, a level tuple does not match the
        number of parameters, or a value is not finite; the message names factor, level and rule.

    Examples
    --------
    >>> belt = Factor(
    ...     "BELT_MASS_INERTIA",
    ...     ((5.208, 0.41216), (6.975, 0.552), (8.928, 0.70656)),
    ...     parameters=("BELT_MASS", "BELT_IYY"),
    ... )
    >>> belt.settings(1)
    {'BELT_MASS': 6.975, 'BELT_IYY': 0.552}
    """

    name: str
    levels: tuple[Any, ...]
    parameters: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        name = _require_name("factor", self.name)
        levels = _as_level_tuple(f"factor {name!r}", self.levels)
        if len(levels) < 2:
            raise ValueError(
                f"factor {name!r} has {len(levels)} level(s); a factor needs at least 2 levels"
            )
        raw_parameters: object = self.parameters
        if isinstance(raw_parameters, str) or not isinstance(raw_parameters, Sequence):
            raise ValueError(
                f"factor {name!r} parameters = {raw_parameters!r} must be a tuple of names"
            )
        parameters = tuple(raw_parameters) or (name,)
        for parameter in parameters:
            _require_name(f"factor {name!r} parameter", parameter)
        if len(set(parameters)) != len(parameters):
            raise ValueError(f"factor {name!r} parameters = {parameters!r} must be distinct")
        if len(parameters) == 1:
            checked: list[Any] = []
            for index, value in enumerate(levels):
                if isinstance(value, tuple | list):
                    raise ValueError(
                        f"factor {name!r} level {index} = {value!r} must be a single number: "
                        f"the factor sets one parameter ({parameters[0]!r})"
                    )
                _level_number(name, index, "", value)
                checked.append(value)
        else:
            checked = []
            for index, value in enumerate(levels):
                if not isinstance(value, tuple | list) or len(value) != len(parameters):
                    raise ValueError(
                        f"factor {name!r} level {index} = {value!r} must be a tuple of "
                        f"{len(parameters)} numbers, one per parameter {parameters!r}"
                    )
                for parameter, number in zip(parameters, value, strict=True):
                    _level_number(name, index, parameter, number)
                checked.append(tuple(value))
        object.__setattr__(self, "levels", tuple(checked))
        object.__setattr__(self, "parameters", parameters)

    @property
    def level_count(self) -> int:
        """Number of levels of the factor."""
        return len(self.levels)

    @property
    def safe_name(self) -> str:
        """A patsy-safe identifier for the factor (see :func:`safe_identifier`)."""
        return safe_identifier(self.name)

    def settings(self, level: int) -> dict[str, float]:
        """Model parameter values at one level.

        Parameters
        ----------
        level : int
            0-based level index.

        Returns
        -------
        dict of str to float
            Parameter name -> value.

        Raises
        ------
        ValueError
            If ``level`` is not a valid 0-based level index of this factor.
        """
        if isinstance(level, bool) or not isinstance(level, int | np.integer):
            raise ValueError(f"factor {self.name!r} level = {level!r} must be an integer index")
        if not 0 <= level < self.level_count:
            raise ValueError(
                f"factor {self.name!r} level = {level} must lie in [0, {self.level_count - 1}] "
                "(0-based level index)"
            )
        value = self.levels[level]
        if len(self.parameters) == 1:
            return {self.parameters[0]: float(value)}
        return {
            parameter: float(number)
            for parameter, number in zip(self.parameters, value, strict=True)
        }


@dataclass(frozen=True)
class NoiseFactor:
    """A noise factor of the outer array: which tire, road, load, ... a run uses.

    Parameters
    ----------
    name : str
        Factor name, e.g. ``"tire"``, ``"road"``, ``"load"``.
    levels : tuple
        One hashable value per level (a tire file name, a road spec string, a load in N); at
        least one.
    labels : tuple of str, optional
        Display label per level; default ``str(level)`` (see :attr:`level_labels`).

    Raises
    ------
    ValueError
        If the name is empty, there are no levels, a level is not hashable, or the labels do not
        match the levels.
    """

    name: str
    levels: tuple[Any, ...]
    labels: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        name = _require_name("noise factor", self.name)
        levels = _as_level_tuple(f"noise factor {name!r}", self.levels)
        if not levels:
            raise ValueError(f"noise factor {name!r} needs at least 1 level, got none")
        for index, value in enumerate(levels):
            try:
                hash(value)
            except TypeError:
                raise ValueError(
                    f"noise factor {name!r} level {index} = {value!r} must be hashable"
                ) from None
        object.__setattr__(self, "levels", levels)
        raw_labels: object = self.labels
        if raw_labels is not None:
            if (
                isinstance(raw_labels, str)
                or not isinstance(raw_labels, Sequence)
                or len(raw_labels) != len(levels)
            ):
                raise ValueError(
                    f"noise factor {name!r} labels = {raw_labels!r} must hold one string per "
                    f"level ({len(levels)})"
                )
            labels = tuple(raw_labels)
            for index, label in enumerate(labels):
                if not isinstance(label, str):
                    raise ValueError(
                        f"noise factor {name!r} label {index} = {label!r} must be a string"
                    )
            object.__setattr__(self, "labels", labels)

    @property
    def level_count(self) -> int:
        """Number of levels of the noise factor."""
        return len(self.levels)

    @property
    def level_labels(self) -> tuple[str, ...]:
        """Display label of each level (``labels`` if given, else ``str(level)``)."""
        if self.labels is not None:
            return self.labels
        return tuple(str(value) for value in self.levels)

    @property
    def safe_name(self) -> str:
        """A patsy-safe identifier for the noise factor (see :func:`safe_identifier`)."""
        return safe_identifier(self.name)


def _json_ready(value: Any) -> Any:
    """Value as plain JSON types; anything else becomes ``str(value)``."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic):
        return _json_ready(value.item())
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, tuple | list):
        return [_json_ready(item) for item in value]
    if isinstance(value, Mapping) and all(isinstance(key, str) for key in value):
        return {key: _json_ready(item) for key, item in value.items()}
    return str(value)


@dataclass(frozen=True)
class Run:
    """One run of a crossed design: an inner-array row under one noise condition.

    Attributes
    ----------
    index : int
        Position in :meth:`Design.runs` (inner-major: ``inner_row * n_outer + outer_row``).
    inner_row : int
        0-based row of the inner array.
    outer_row : int
        0-based row of the outer array.
    levels : Mapping of str to int
        Control factor name -> 0-based level index.
    settings : Mapping of str to float
        Model parameter -> value, merged over all control factors.
    noise : Mapping of str to Any
        Noise factor name -> level value.
    """

    index: int
    inner_row: int
    outer_row: int
    levels: Mapping[str, int]
    settings: Mapping[str, float]
    noise: Mapping[str, Any]

    @property
    def key(self) -> str:
        """Stable identifier of the run's inputs (hex sha256).

        The hash covers a canonical JSON (sorted keys) of ``levels``, ``settings`` and ``noise``;
        noise values that are not JSON types enter as ``str(value)``. It does not depend on the
        run's position, so the same inputs give the same key in any design or session.
        """
        payload = {
            "levels": {name: int(level) for name, level in self.levels.items()},
            "settings": {name: float(value) for name, value in self.settings.items()},
            "noise": {name: _json_ready(value) for name, value in self.noise.items()},
        }
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, eq=False)
class Design:
    """A crossed inner x outer design (build it with :func:`make_design`).

    Attributes
    ----------
    factors : tuple of Factor
        Control factors, in the order given.
    array_name : str
        Full pydoe name of the inner orthogonal array, e.g. ``"L18(2^1 3^7)"``.
    assignment : Mapping of str to int
        Control factor name -> 0-based column of the inner array.
    inner : pandas.DataFrame
        One row per inner run: columns are the factor names, values 0-based level indices; index
        ``"run"`` numbered 1..N.
    noise : tuple of NoiseFactor
        Noise factors, in the order given.
    outer : pandas.DataFrame
        One row per noise condition: columns are the noise factor names, values 0-based level
        indices; index ``"condition"`` numbered 1..M. Without noise: one row and no columns.
    outer_array : str
        ``"full"`` (full factorial of the noise factors) or the full name of the outer array.
    outer_assignment : Mapping of str to int
        Noise factor name -> 0-based column of the outer array (column order for ``"full"``).

    Notes
    -----
    Equality is identity (``eq=False``): the DataFrame fields cannot be compared with ``==``.
    """

    factors: tuple[Factor, ...]
    array_name: str
    assignment: Mapping[str, int]
    inner: pd.DataFrame
    noise: tuple[NoiseFactor, ...]
    outer: pd.DataFrame
    outer_array: str = "full"
    outer_assignment: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [factor.name for factor in self.factors]
        if list(self.inner.columns) != names:
            raise ValueError(
                f"inner columns {list(self.inner.columns)} must be the factor names {names}"
            )
        noise_names = [factor.name for factor in self.noise]
        if list(self.outer.columns) != noise_names:
            raise ValueError(
                f"outer columns {list(self.outer.columns)} must be the noise names {noise_names}"
            )
        if set(self.assignment) != set(names):
            raise ValueError(
                f"assignment keys {sorted(self.assignment)} must be the factor names {names}"
            )

    @property
    def n_inner(self) -> int:
        """Number of inner-array rows."""
        return len(self.inner)

    @property
    def n_outer(self) -> int:
        """Number of noise conditions (outer rows)."""
        return len(self.outer)

    @property
    def unused_columns(self) -> tuple[int, ...]:
        """0-based columns of the inner array no factor is assigned to (left for error)."""
        used = set(self.assignment.values())
        return tuple(
            column for column in range(len(column_levels(self.array_name))) if column not in used
        )

    def runs(self) -> list[Run]:
        """Every (inner row, outer row) combination, inner-major.

        Returns
        -------
        list of Run
            ``n_inner * n_outer`` runs; run ``i * n_outer + j`` is inner row ``i`` under noise
            condition ``j``.
        """
        inner_levels = self.inner.to_numpy(dtype=np.int64)
        outer_levels = self.outer.to_numpy(dtype=np.int64).reshape(self.n_outer, len(self.noise))
        conditions = [
            {noise.name: noise.levels[int(row[column])] for column, noise in enumerate(self.noise)}
            for row in outer_levels
        ]
        runs: list[Run] = []
        for inner_row, row in enumerate(inner_levels):
            levels = {factor.name: int(row[column]) for column, factor in enumerate(self.factors)}
            settings: dict[str, float] = {}
            for factor in self.factors:
                settings.update(factor.settings(levels[factor.name]))
            for outer_row, condition in enumerate(conditions):
                runs.append(
                    Run(
                        index=inner_row * self.n_outer + outer_row,
                        inner_row=inner_row,
                        outer_row=outer_row,
                        levels=dict(levels),
                        settings=dict(settings),
                        noise=dict(condition),
                    )
                )
        return runs

    def describe(self) -> str:
        """A plain-text summary: arrays, column assignment, level values, noise, run count."""
        lines = [
            f"inner array {self.array_name}: {self.n_inner} runs, "
            f"{len(self.factors)} control factor(s)",
        ]
        levels_per_column = column_levels(self.array_name)
        for factor in self.factors:
            column = self.assignment[factor.name]
            values = ", ".join(map(str, factor.levels))
            parameters = ", ".join(factor.parameters)
            lines.append(
                f"  column {column} ({levels_per_column[column]} levels): {factor.name} "
                f"-> {parameters}: {values}"
            )
        unused = self.unused_columns
        lines.append(
            "  unused columns (error): " + (", ".join(map(str, unused)) if unused else "none")
        )
        if self.noise:
            lines.append(
                f"outer array {self.outer_array}: {self.n_outer} noise condition(s), "
                f"{len(self.noise)} noise factor(s)"
            )
            for noise in self.noise:
                labels = ", ".join(noise.level_labels)
                lines.append(
                    f"  column {self.outer_assignment[noise.name]}: {noise.name}: {labels}"
                )
        else:
            lines.append("outer array: none (one noise condition)")
        lines.append(f"total runs: {self.n_inner} x {self.n_outer} = {self.n_inner * self.n_outer}")
        return "\n".join(lines)


def _assign_columns(
    kind: str, names: Sequence[str], counts: Sequence[int], array_name: str
) -> dict[str, int] | None:
    """First free column with the factor's level count, in factor order; None if it fails."""
    levels = column_levels(array_name)
    free = list(range(len(levels)))
    assignment: dict[str, int] = {}
    for name, count in zip(names, counts, strict=True):
        column = next((column for column in free if levels[column] == count), None)
        if column is None:
            logger.debug(
                "%s %r (%d levels) finds no free column in %s", kind, name, count, array_name
            )
            return None
        free.remove(column)
        assignment[name] = column
    return assignment


def _level_summary(counts: Sequence[int]) -> str:
    """Level counts in the notation of the array names: ``(2, 3, 3)`` -> ``"2^1 3^2"``."""
    tally: dict[int, int] = {}
    for count in counts:
        tally[count] = tally.get(count, 0) + 1
    return " ".join(f"{count}^{number}" for count, number in sorted(tally.items()))


def _fit_error(kind: str, counts: Sequence[int], array_name: str) -> ValueError:
    levels = column_levels(array_name)
    return ValueError(
        f"{kind} with level counts {tuple(counts)} ({_level_summary(counts)}) do not fit the "
        f"orthogonal array {array_name}: its column levels are {levels} "
        f"({_level_summary(levels)}); each factor needs its own column with as many levels"
    )


def _check_explicit_assignment(
    names: Sequence[str], counts: Sequence[int], assignment: Mapping[str, int], array_name: str
) -> dict[str, int]:
    levels = column_levels(array_name)
    if set(assignment) != set(names):
        raise ValueError(
            f"assignment keys {sorted(assignment)} must be exactly the factor names {list(names)}"
        )
    checked: dict[str, int] = {}
    for name, count in zip(names, counts, strict=True):
        column = assignment[name]
        if isinstance(column, bool) or not isinstance(column, int) or not 0 <= column < len(levels):
            raise ValueError(
                f"assignment[{name!r}] = {column!r} must be a column index in "
                f"[0, {len(levels) - 1}] of {array_name}"
            )
        if levels[column] != count:
            raise ValueError(
                f"assignment[{name!r}] = {column}: column {column} of {array_name} has "
                f"{levels[column]} levels but factor {name!r} has {count}"
            )
        checked[name] = column
    if len(set(checked.values())) != len(checked):
        raise ValueError(f"assignment = {dict(assignment)} puts two factors on one column")
    return checked


def _smallest_fitting_array(
    names: Sequence[str], counts: Sequence[int]
) -> tuple[str, dict[str, int]]:
    catalogue = available_arrays()
    standard = {canonical_array_name(name.split("(")[0]) for name in catalogue}
    # Fewest runs first; among arrays of equal size the standard form of the short name wins.
    ordered = sorted(
        catalogue,
        key=lambda name: (len(orthogonal_array(name)), name not in standard, catalogue.index(name)),
    )
    for name in ordered:
        assignment = _assign_columns("factor", names, counts, name)
        if assignment is not None:
            return name, assignment
    raise ValueError(
        f"no available orthogonal array fits factors with level counts {tuple(counts)} "
        f"({_level_summary(counts)}); "
        "available arrays (runs and column levels): " + ", ".join(catalogue)
    )


def make_design(
    factors: Sequence[Factor],
    array: str | None = None,
    noise: Sequence[NoiseFactor] = (),
    outer: str = "full",
    *,
    assignment: Mapping[str, int] | None = None,
) -> Design:
    """Build a crossed design: control factors on an inner array, noise factors on an outer one.

    Parameters
    ----------
    factors : sequence of Factor
        Control factors (at least one; names unique; no parameter set by two factors).
    array : str, optional
        Inner orthogonal array (full pydoe name or short alias, e.g. ``"L18"``). Default: the
        smallest available array that fits all factors.
    noise : sequence of NoiseFactor, optional
        Noise factors (names unique and distinct from the control factor names).
    outer : str, optional
        ``"full"`` (default): full factorial of the noise factors; or an orthogonal array name
        (e.g. ``"L4"``) whose columns take the noise factors by the same rule as the inner ones.
    assignment : Mapping of str to int, optional
        Explicit factor name -> inner column (0-based); each column's level count must match.
        Default: automatic (each factor, in order, takes the first free column with its number
        of levels).

    Returns
    -------
    Design

    Raises
    ------
    ValueError
        If the factors do not fit the array (the message lists the factor level counts and the
        array's column levels), names clash, or an array name is unknown.
    """
    factor_list = list(factors)
    if not factor_list:
        raise ValueError("factors must hold at least one control factor, got none")
    for control in factor_list:
        if not isinstance(control, Factor):
            raise ValueError(f"factors must be Factor instances, got {control!r}")
    noise_list = list(noise)
    for noise_factor in noise_list:
        if not isinstance(noise_factor, NoiseFactor):
            raise ValueError(f"noise must hold NoiseFactor instances, got {noise_factor!r}")
    names = [factor.name for factor in factor_list]
    noise_names = [factor.name for factor in noise_list]
    all_names = names + noise_names
    duplicates = sorted({name for name in all_names if all_names.count(name) > 1})
    if duplicates:
        raise ValueError(f"factor names must be unique across control and noise: {duplicates}")
    safe_names = [safe_identifier(name) for name in all_names]
    clashes = sorted(
        {
            f"{name!r} -> {safe}"
            for name, safe in zip(all_names, safe_names, strict=True)
            if safe_names.count(safe) > 1
        }
    )
    if clashes:
        raise ValueError(f"factor names must have distinct safe names: {', '.join(clashes)}")
    owner: dict[str, str] = {}
    for factor in factor_list:
        for parameter in factor.parameters:
            if parameter in owner:
                raise ValueError(
                    f"parameter {parameter!r} is set by both factor {owner[parameter]!r} and "
                    f"factor {factor.name!r}"
                )
            owner[parameter] = factor.name

    counts = [factor.level_count for factor in factor_list]
    if array is None:
        if assignment is not None:
            raise ValueError("an explicit assignment needs an explicit array name")
        array_name, columns = _smallest_fitting_array(names, counts)
    else:
        array_name = canonical_array_name(array)
        if assignment is not None:
            columns = _check_explicit_assignment(names, counts, assignment, array_name)
        else:
            found = _assign_columns("factor", names, counts, array_name)
            if found is None:
                raise _fit_error("factors", counts, array_name)
            columns = found
    table = orthogonal_array(array_name)
    inner = pd.DataFrame(
        {name: table[:, columns[name]] for name in names},
        index=pd.RangeIndex(1, len(table) + 1, name="run"),
        columns=names,
        dtype=np.int64,
    )

    repeated = int(inner.duplicated().sum())
    if repeated:
        # Possible only with unused columns; such rows are replicates with equal inputs, so
        # their runs share a Run.key (a deterministic model gives them equal responses).
        logger.warning(
            "%d row(s) of %s repeat another row's factor levels (replicates); their runs share "
            "a key",
            repeated,
            array_name,
        )

    noise_counts = [factor.level_count for factor in noise_list]
    if not noise_list:
        # No noise: a single condition; an outer array name is still checked, then unused.
        outer_name = "full" if outer == "full" else canonical_array_name(outer)
        outer_table = np.zeros((1, 0), dtype=np.int64)
        outer_columns: dict[str, int] = {}
    elif outer == "full":
        outer_name = "full"
        outer_table = full_factorial(noise_counts)
        outer_columns = {name: column for column, name in enumerate(noise_names)}
    else:
        outer_name = canonical_array_name(outer)
        found = _assign_columns("noise factor", noise_names, noise_counts, outer_name)
        if found is None:
            raise _fit_error("noise factors", noise_counts, outer_name)
        outer_columns = found
        full_outer = orthogonal_array(outer_name)
        outer_table = full_outer[:, [outer_columns[name] for name in noise_names]]
    outer_frame = pd.DataFrame(
        outer_table,
        index=pd.RangeIndex(1, len(outer_table) + 1, name="condition"),
        columns=noise_names,
        dtype=np.int64,
    )
    design = Design(
        factors=tuple(factor_list),
        array_name=array_name,
        assignment=columns,
        inner=inner,
        noise=tuple(noise_list),
        outer=outer_frame,
        outer_array=outer_name,
        outer_assignment=outer_columns,
    )
    logger.info(
        "design %s x %s: %d x %d = %d runs",
        array_name,
        outer_name,
        design.n_inner,
        design.n_outer,
        design.n_inner * design.n_outer,
    )
    return design
