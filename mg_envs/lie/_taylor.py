"""Trigonometric coefficients of the Lie-group closed forms, safe at θ = 0.

Every coefficient is an even function of the angle θ and takes ``t2 = θ²``, so
callers never differentiate ``sqrt`` at zero. Near zero the closed form
cancels catastrophically, so it is swapped for its Maclaurin series in θ². The
switch point is set per dtype: it is where the first term the series leaves out
drops to machine epsilon relative to the leading term. Values *and* autograd
gradients are finite and accurate at exactly zero because of the "double where":
each branch only ever sees arguments that are valid for it.

The closed forms are those of Barfoot & Furgale 2014 ("Associating uncertainty with
3D poses", IEEE T-RO 30(3)) and Solà et al. 2018 ("A micro Lie theory for state
estimation in robotics", arXiv:1812.01537).
"""

from collections.abc import Callable

import torch

from mg_envs.lie._series import ASIN_RATIO as _ASIN_RATIO
from mg_envs.lie._series import COT_RESIDUAL as _COT_RESIDUAL
from mg_envs.lie._series import Q3 as _Q3
from mg_envs.lie._series import Q4 as _Q4
from mg_envs.lie._series import SINC as _SINC
from mg_envs.lie._series import SINC_RESIDUAL as _SINC_RESIDUAL


def _series_or_closed(
    t2: torch.Tensor,
    coefficients: tuple[float, ...],
    closed: Callable[[torch.Tensor], torch.Tensor],
    near_zero: torch.Tensor | None = None,
) -> torch.Tensor:
    """``closed(t2)`` away from zero, the series ``Σ c_j t2^j`` below the switch point."""
    *series, omitted = coefficients
    eps = torch.finfo(t2.dtype).eps
    small = t2 < (eps * abs(series[0] / omitted)) ** (1 / len(series))
    if near_zero is not None:
        small = small & near_zero
    t2_series = torch.where(small, t2, torch.zeros_like(t2))
    value = torch.full_like(t2, series[-1])
    for c in reversed(series[:-1]):
        value = value * t2_series + c
    return torch.where(small, value, closed(torch.where(small, torch.ones_like(t2), t2)))


def sinc(t2: torch.Tensor) -> torch.Tensor:
    """A(θ) = sin θ / θ."""
    return _series_or_closed(t2, _SINC, lambda s: torch.sin(s.sqrt()) / s.sqrt())


def versinc(t2: torch.Tensor) -> torch.Tensor:
    """B(θ) = (1 − cos θ) / θ² = ½·A(θ/2)², accurate for every θ."""
    return 0.5 * sinc(t2 / 4) ** 2


def sinc_residual(t2: torch.Tensor) -> torch.Tensor:
    """C(θ) = (θ − sin θ) / θ³ = (1 − A) / θ²."""
    return _series_or_closed(t2, _SINC_RESIDUAL, lambda s: (1 - sinc(s)) / s)


def half_cot(t2: torch.Tensor) -> torch.Tensor:
    """(θ/2)·cot(θ/2) = A / (2B); infinite at θ = 2π."""
    return sinc(t2) / (2 * versinc(t2))


def cot_residual(t2: torch.Tensor) -> torch.Tensor:
    """D(θ) = (1 − (θ/2)cot(θ/2)) / θ² = 1/θ² − (1 + cos θ)/(2θ sin θ); SO(3) J⁻¹."""
    return _series_or_closed(t2, _COT_RESIDUAL, lambda s: (1 - half_cot(s)) / s)


def q3(t2: torch.Tensor) -> torch.Tensor:
    """(θ² + 2 cos θ − 2) / (2θ⁴) = (1 − 2B) / (2θ²); third coefficient of Barfoot's Q."""
    return _series_or_closed(t2, _Q3, lambda s: (1 - 2 * versinc(s)) / (2 * s))


def q4(t2: torch.Tensor) -> torch.Tensor:
    """(2θ − 3 sin θ + θ cos θ) / (2θ⁵) = (3C − B) / (2θ²); fourth coefficient of Q."""
    return _series_or_closed(t2, _Q4, lambda s: (3 * sinc_residual(s) - versinc(s)) / (2 * s))


def theta_over_sin(sin2: torch.Tensor, cos: torch.Tensor) -> torch.Tensor:
    """θ / sin θ with θ = atan2(√sin2, cos), from (sin²θ, cos θ) as used by the logs.

    Near θ = 0 (``cos > 0``) it is the series of asin(x)/x in x² = sin²θ. Callers
    must keep ``sin2 > 0`` where ``cos ≤ 0``: the ratio is infinite at θ = π.
    """
    return _series_or_closed(sin2, _ASIN_RATIO, lambda s: torch.atan2(s.sqrt(), cos) / s.sqrt(), cos > 0)
