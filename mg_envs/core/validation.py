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
    if not np.isfinite(array).all():
        bad = np.flatnonzero(~np.isfinite(array))
        raise ValueError(f"action has non-finite entries at indices {bad.tolist()}: {array.reshape(-1)[bad].tolist()}")
    return array
