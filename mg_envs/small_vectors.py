"""numpy's results on 3-vectors without numpy's per-call overhead (a few µs per call, a tenth
of an env step's budget): the same IEEE operations in the same order, so bitwise the same
(`tests/mg_envs/test_kernels.py` checks them against numpy)."""

from __future__ import annotations

import math
from collections.abc import Sequence


def norm3(vector: Sequence[float]) -> float:
    """`float(np.linalg.norm(vector))` of a 3-vector (a list of floats is cheapest: numpy's
    scalars cost more per operation)."""
    x, y, z = vector
    return math.sqrt(x * x + y * y + z * z)
