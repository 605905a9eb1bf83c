"""Maclaurin coefficients of the Lie-group closed forms (``_taylor`` has the torch functions,
``numpy_fast`` numpy copies): plain floats, importable without torch.

Each tuple holds the coefficients c_j of Σ c_j (θ²)^j, j = 0 ... TERMS: the first TERMS are
summed, the last one only places the switch point between the series and the closed form.
"""

from collections.abc import Callable
from math import comb, factorial

TERMS = 8  # series terms kept; one more is stored to place the switch point.


def _maclaurin(term: Callable[[int], float]) -> tuple[float, ...]:
    return tuple(term(j) for j in range(TERMS + 1))


SINC = _maclaurin(lambda j: (-1) ** j / factorial(2 * j + 1))
SINC_RESIDUAL = _maclaurin(lambda j: (-1) ** j / factorial(2 * j + 3))
Q3 = _maclaurin(lambda j: (-1) ** j / factorial(2 * j + 4))
Q4 = _maclaurin(lambda j: (-1) ** j * (j + 1) / factorial(2 * j + 5))
# |B_2|, |B_4|, ... |B_18|: (θ/2)cot(θ/2) = 1 − Σ_{n≥1} |B_2n| θ^2n / (2n)!.
BERNOULLI = (1 / 6, 1 / 30, 1 / 42, 1 / 30, 5 / 66, 691 / 2730, 7 / 6, 3617 / 510, 43867 / 798)
COT_RESIDUAL = _maclaurin(lambda j: BERNOULLI[j] / factorial(2 * j + 2))
ASIN_RATIO = _maclaurin(lambda j: comb(2 * j, j) / (4**j * (2 * j + 1)))
