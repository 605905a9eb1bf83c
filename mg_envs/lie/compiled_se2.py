"""Compiled (numba) one-pose SE(2) functions, for callers that are compiled themselves
(`mg_policies.iflow.compiled_field`): the formulas of ``mg_envs.lie.se2`` for one float64 pose,
the coefficients through ``compiled_se3``'s series-or-closed forms (the same switch points as
``mg_envs.lie._taylor``).

* ``se2_log(T)``: ξ = (V(θ)⁻¹t, θ), θ = atan2(R₁₀, R₀₀) (``se2.log``);
* ``se2_right_jacobian(xi)``: J_l(−ξ) = [[V(θ'), w'], [0, 1]] with ξ' = −ξ and
  w' = θ'C(θ')ρ' − B(θ')·perp(ρ') (``se2.right_jacobian``, Solà et al. Eqs. (163)-(164)).

``tests/mg_envs/lie/test_lie_compiled_se2.py`` checks them against ``se2`` on random poses and
near θ = 0 and θ = π. Inputs must be C-contiguous float64.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mg_envs.lie.compiled_se3 import _sinc, _sinc_residual, _versinc


@numba.njit(cache=True)
def se2_log(T: np.ndarray) -> np.ndarray:
    """ξ = (ρx, ρy, θ) of a 3x3 SE(2) matrix, θ ∈ (−π, π]."""
    theta = math.atan2(T[1, 0], T[0, 0])
    t2 = theta * theta
    a = _sinc(t2) / (2 * _versinc(t2))  # (θ/2)cot(θ/2)
    half = theta / 2
    xi = np.empty(3)
    xi[0] = a * T[0, 2] + half * T[1, 2]
    xi[1] = -half * T[0, 2] + a * T[1, 2]
    xi[2] = theta
    return xi


@numba.njit(cache=True)
def se2_right_jacobian(xi: np.ndarray) -> np.ndarray:
    """J_r(ξ), 3x3."""
    rx, ry, theta = -xi[0], -xi[1], -xi[2]
    t2 = theta * theta
    a, b, c = _sinc(t2), _versinc(t2), _sinc_residual(t2)
    jacobian = np.zeros((3, 3))
    jacobian[0, 0] = jacobian[1, 1] = a
    jacobian[0, 1] = -theta * b
    jacobian[1, 0] = theta * b
    jacobian[0, 2] = theta * c * rx + b * ry  # −B·perp(ρ') = −B·(−ρy', ρx')
    jacobian[1, 2] = theta * c * ry - b * rx
    jacobian[2, 2] = 1.0
    return jacobian
