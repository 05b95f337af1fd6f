"""Checks of optimiser option values: one-line RobotctlErrors naming the option."""

from __future__ import annotations

import math

import numpy as np

from robotctl.errors import BadValueError, RobotctlError, whole_number

MAX_COUNT = 1_000_000
"""The largest population and number of iterations an optimiser takes (a budget beyond it is refused before
anything is allocated for it)."""


def check_int(name: str, value: object, minimum: int, *, maximum: int | None = None) -> int:
    """``value`` as an int >= minimum (:func:`robotctl.errors.whole_number`, naming the option), and <= ``maximum``
    when given."""
    n = whole_number(value, what=f"optimiser option {name}", minimum=minimum)
    if maximum is not None and n > maximum:
        raise BadValueError(f"optimiser option {name}", value, f"an integer from {minimum} to {maximum:,}")
    return n


def check_float(name: str, value: object, low: float, high: float = math.inf, *, open_low: bool = False) -> float:
    """``value`` as a float in [low, high] ((low, high] with ``open_low``), else RobotctlError."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        v = math.nan
    if not (low < v <= high if open_low else low <= v <= high):
        interval = f"({low}, {high}]" if open_low else f"[{low}, {high}]"
        raise RobotctlError(f"optimiser option {name}: expected a number in {interval}, found {value!r}")
    return v


def check_pair(name: str, value: object, low: float, high: float = math.inf) -> tuple[float, float]:
    """``value`` as a (start, end) pair of floats in [low, high], else RobotctlError."""
    try:
        a, b = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise RobotctlError(f"optimiser option {name}: expected a (start, end) pair, found {value!r}") from None
    return check_float(name, a, low, high), check_float(name, b, low, high)


def check_bool(name: str, value: object) -> bool:
    """``value`` as a bool (True or False only, numpy's too), else RobotctlError."""
    if not isinstance(value, bool | np.bool_):
        raise RobotctlError(f"optimiser option {name}: expected true or false, found {value!r}")
    return bool(value)
