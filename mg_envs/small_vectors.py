"""numpy's results on 3-vectors without numpy's per-call overhead (a few µs per call, a tenth
of an env step's budget): the same IEEE operations in the same order, so bitwise the same
(`tests/mg_envs/test_kernels.py` checks them against numpy)."""

from __future__ import annotations

import math

import numpy as np


def norm3(vector: np.ndarray) -> float:
    """`float(np.linalg.norm(vector))` of a 3-vector."""
    x, y, z = vector.tolist()
    return math.sqrt(x * x + y * y + z * z)
