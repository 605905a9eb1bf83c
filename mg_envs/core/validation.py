"""Checks of what users hand to envs and wrappers, with errors that name the problem.

Arguments arrive from JSON (`--env-kwargs`, `--wrapper-kwargs`, `--policy-kwargs`) as well as
from code, so a string, a bool, a float where a count is meant, NaN and infinity are refused
by name (`finite_number`, `positive_number`, `integer`) rather than failing later, or, for an
infinite speed, silently driving the arm into the table.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def finite_number(name: str, value: Any, lowest: float = -math.inf, above: bool = False) -> float:
    """`value` as a float if it is a finite real number >= `lowest` (> with `above`), else ValueError."""
    bound = f"> {lowest:g}" if above else f">= {lowest:g}"
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < lowest or (above and value == lowest):
        raise ValueError(f"{name} must be a finite number{'' if lowest == -math.inf else ' ' + bound}, got {value!r}")
    return float(value)


def positive_number(name: str, value: Any) -> float:
    """A finite real number > 0 (a speed, a gain, a metric)."""
    return finite_number(name, value, 0.0, above=True)


def integer(name: str, value: Any, lowest: int = 0, highest: int | None = None) -> int:
    """`value` as an int if it is an integer in [`lowest`, `highest`] (not a bool, not a
    float), else ValueError."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok or value < lowest or (highest is not None and value > highest):
        span = f">= {lowest}" if highest is None else f"in [{lowest}, {highest}]"
        raise ValueError(f"{name} must be an integer {span}, got {value!r}")
    return int(value)


def validated_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """`action` as a float array of `shape`; ValueError for anything but real numbers (a
    string, a dict, complex numbers), another size, or naming the entries that are NaN or
    infinite."""
    try:
        array = np.asarray(action)
    except ValueError as error:  # ragged nesting
        raise ValueError(f"action must be an array of numbers of shape {shape}: {error}") from None
    if array.dtype.kind == "c":
        raise ValueError(f"action must be real, got complex numbers ({array.dtype})")
    if array.dtype.kind not in "biuf":
        raise ValueError(f"action must be an array of numbers of shape {shape}, got a {type(action).__name__}")
    array = array.astype(float)
    if array.size != math.prod(shape):
        raise ValueError(f"action must have shape {shape}, got {array.shape}")
    array = array.reshape(shape)
    require_finite(action=array)
    return array


def require_finite(**arrays) -> None:
    """ValueError naming the first of `arrays` (name=values) with NaN or infinite entries,
    their flat indices and values."""
    for name, values in arrays.items():
        values = np.asarray(values, dtype=float)
        if not np.isfinite(values).all():
            flat = values.reshape(-1)
            bad = np.flatnonzero(~np.isfinite(flat))
            raise ValueError(f"{name} has non-finite entries at indices {bad.tolist()}: {flat[bad].tolist()}")
