"""Checks of what users hand to envs and wrappers, with errors that name the problem."""

from __future__ import annotations

import math

import numpy as np


def validated_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """`action` as a float array of `shape`; ValueError for another size, or naming the
    entries that are NaN or infinite."""
    array = np.asarray(action, dtype=float)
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
