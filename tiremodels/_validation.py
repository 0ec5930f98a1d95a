"""Checks shared by every frozen input type: errors name the field, the value and the rule.

Every public input of tiremodels (rigs, properties, roads) validates itself at construction with
these helpers, so a user sees ``ValueError: speed = -5 m/s must be > 0`` rather than a failure deep
inside a solver.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence


def _format(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value) if isinstance(value, str) else str(value)


def _unit_suffix(unit: str) -> str:
    return f" {unit}" if unit else ""


def require_finite(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : object
        The value to check.
    unit : str, optional
        Unit shown after the value in the message.

    Returns
    -------
    float
        The value converted to ``float``.

    Raises
    ------
    ValueError
        If the value is not a real number or is NaN or infinite.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        try:
            number = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            unit_text = f" in {unit}" if unit else ""
            raise ValueError(
                f"{name} = {_format(value)} must be a real number{unit_text}"
            ) from None
    else:
        number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} = {_format(value)}{_unit_suffix(unit)} must be finite")
    return number


def require_positive(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise ``ValueError``."""
    number = require_finite(name, value, unit)
    if number <= 0.0:
        raise ValueError(f"{name} = {_format(number)}{_unit_suffix(unit)} must be > 0")
    return number


def require_count(name: str, value: object, minimum: int = 1) -> int:
    """Return ``value`` if it is an integer (not a bool) >= ``minimum``, else raise ValueError."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{name} = {value!r} must be an integer >= {minimum}")
    return value


def require_non_negative(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise ``ValueError``."""
    number = require_finite(name, value, unit)
    if number < 0.0:
        raise ValueError(f"{name} = {_format(number)}{_unit_suffix(unit)} must be >= 0")
    return number


def require_in_range(
    name: str,
    value: object,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a float if it lies in the interval, else raise ``ValueError``."""
    number = require_finite(name, value, unit)
    above = number >= low if low_inclusive else number > low
    below = number <= high if high_inclusive else number < high
    if not (above and below):
        left = "[" if low_inclusive else "("
        right = "]" if high_inclusive else ")"
        raise ValueError(
            f"{name} = {_format(number)}{_unit_suffix(unit)} must lie in "
            f"{left}{_format(low)}, {_format(high)}{right}"
        )
    return number


def require_choice(name: str, value: object, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    allowed = tuple(choices)
    if value not in allowed:
        raise ValueError(
            f"{name} = {_format(value)} must be one of {', '.join(map(repr, allowed))}"
        )
    return str(value)


def as_float_tuple(
    name: str, values: object, unit: str = "", *, minimum: float | None = None, strict: bool = False
) -> tuple[float, ...]:
    """Convert a scalar or a sequence of numbers to a non-empty tuple of finite floats.

    Parameters
    ----------
    name : str
        Field name used in error messages.
    values : object
        A number or a sequence of numbers.
    unit : str, optional
        Unit shown in error messages.
    minimum : float, optional
        Lower bound every entry must respect.
    strict : bool, optional
        If True the bound is exclusive (entries must be > minimum), else inclusive.

    Returns
    -------
    tuple of float
        The checked values.
    """
    if isinstance(values, int | float) and not isinstance(values, bool):
        items: Sequence[object] = (values,)
    elif isinstance(values, str | bytes) or not isinstance(values, Iterable):
        raise ValueError(f"{name} = {_format(values)} must be a number or a sequence of numbers")
    else:
        items = tuple(values)
    if len(items) == 0:
        raise ValueError(f"{name} must hold at least one value, got an empty sequence")
    checked = []
    for index, item in enumerate(items):
        number = require_finite(f"{name}[{index}]", item, unit)
        if minimum is not None and (number <= minimum if strict else number < minimum):
            rule = ">" if strict else ">="
            raise ValueError(
                f"{name}[{index}] = {_format(number)}{_unit_suffix(unit)} must be "
                f"{rule} {_format(minimum)}"
            )
        checked.append(number)
    return tuple(checked)


def require_exactly_one(names: Sequence[str], values: Sequence[object]) -> str:
    """Return the name of the single argument that is not None, else raise ``ValueError``."""
    given = [name for name, value in zip(names, values, strict=True) if value is not None]
    if len(given) != 1:
        listed = " or ".join(names)
        found = ", ".join(given) if given else "none"
        raise ValueError(f"give exactly one of {listed} (got {found})")
    return given[0]
