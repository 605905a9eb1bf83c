"""Compiled (numba) copies of ``numpy_fast``'s one-pose SE(3) functions, for callers that are
compiled themselves (`mg_policies.iflow.compiled_field`).

Each does the IEEE operations of its ``numpy_fast`` namesake in the same order, the small
products through the same BLAS calls (``np.dot``), the series near θ = 0 with the same
coefficients and switch points (``mg_envs.lie._series``):

* ``so3_log(R)``, ``se3_log(T)``: ``numpy_fast.so3_log``, ``numpy_fast.se3_log``;
* ``se3_right_jacobian(xi)``: ``numpy_fast.se3_right_jacobian``.

``tests/mg_envs/lie/test_lie_compiled_se3.py`` checks them against ``numpy_fast`` on random
poses and near θ = 0 and θ = π. Inputs must be C-contiguous float64.
"""

from __future__ import annotations

import math
import sys

import numba
import numpy as np

from mg_envs.lie import _series

EPS = sys.float_info.epsilon


def _series_and_switch(coefficients: tuple[float, ...]) -> tuple[np.ndarray, float]:
    """The summed coefficients and the θ² below which the series is used
    (``numpy_fast._series_or_closed``)."""
    *series, omitted = coefficients
    return np.array(series), (EPS * abs(series[0] / omitted)) ** (1 / len(series))


SINC, SINC_SWITCH = _series_and_switch(_series.SINC)
SINC_RESIDUAL, SINC_RESIDUAL_SWITCH = _series_and_switch(_series.SINC_RESIDUAL)
COT_RESIDUAL, COT_RESIDUAL_SWITCH = _series_and_switch(_series.COT_RESIDUAL)
Q3, Q3_SWITCH = _series_and_switch(_series.Q3)
Q4, Q4_SWITCH = _series_and_switch(_series.Q4)
ASIN_RATIO, ASIN_RATIO_SWITCH = _series_and_switch(_series.ASIN_RATIO)


@numba.njit(cache=True)
def _horner(coefficients: np.ndarray, t2: float) -> float:
    value = coefficients[-1]
    for i in range(coefficients.shape[0] - 2, -1, -1):
        value = value * t2 + coefficients[i]
    return value


@numba.njit(cache=True)
def _sinc(t2: float) -> float:
    if t2 < SINC_SWITCH:
        return _horner(SINC, t2)
    return math.sin(math.sqrt(t2)) / math.sqrt(t2)


@numba.njit(cache=True)
def _versinc(t2: float) -> float:
    return 0.5 * _sinc(t2 / 4) ** 2


@numba.njit(cache=True)
def _sinc_residual(t2: float) -> float:
    if t2 < SINC_RESIDUAL_SWITCH:
        return _horner(SINC_RESIDUAL, t2)
    return (1 - _sinc(t2)) / t2


@numba.njit(cache=True)
def _cot_residual(t2: float) -> float:
    if t2 < COT_RESIDUAL_SWITCH:
        return _horner(COT_RESIDUAL, t2)
    return (1 - _sinc(t2) / (2 * _versinc(t2))) / t2


@numba.njit(cache=True)
def _q3(t2: float) -> float:
    if t2 < Q3_SWITCH:
        return _horner(Q3, t2)
    return (1 - 2 * _versinc(t2)) / (2 * t2)


@numba.njit(cache=True)
def _q4(t2: float) -> float:
    if t2 < Q4_SWITCH:
        return _horner(Q4, t2)
    return (3 * _sinc_residual(t2) - _versinc(t2)) / (2 * t2)


@numba.njit(cache=True)
def _hat(v: np.ndarray) -> np.ndarray:
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2] = -v[2], v[1]
    K[1, 0], K[1, 2] = v[2], -v[0]
    K[2, 0], K[2, 1] = -v[1], v[0]
    return K


@numba.njit(cache=True)
def _quadratic(phi: np.ndarray, c1: float, c2: float) -> np.ndarray:
    K = _hat(phi)
    return np.eye(3) + c1 * K + c2 * np.dot(K, K)


@numba.njit(cache=True)
def so3_log(R: np.ndarray) -> np.ndarray:
    """``numpy_fast.so3_log`` of a C-contiguous 3x3 rotation."""
    cos = (R[0, 0] + R[1, 1] + R[2, 2] - 1) / 2
    sin_axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    if cos > 0:
        sin2 = np.dot(sin_axis, sin_axis)
        if sin2 < ASIN_RATIO_SWITCH:
            ratio = _horner(ASIN_RATIO, sin2)
        else:
            ratio = math.atan2(math.sqrt(sin2), cos) / math.sqrt(sin2)
        return sin_axis * ratio
    outer = (R + R.T) / 2 - cos * np.eye(3)
    column = np.argmax(np.diag(outer))
    axis = np.ascontiguousarray(outer[:, column])
    axis = axis / math.sqrt(np.dot(axis, axis))
    sin_far = np.dot(sin_axis, axis)
    if sin_far < 0:
        axis = -axis
    return math.atan2(abs(sin_far), cos) * axis


@numba.njit(cache=True)
def se3_log(T: np.ndarray) -> np.ndarray:
    """``numpy_fast.se3_log`` of a C-contiguous 4x4 pose: ξ = (J_l(φ)⁻¹t, φ)."""
    phi = so3_log(np.ascontiguousarray(T[:3, :3]))
    j_inv = _quadratic(phi, -0.5, _cot_residual(np.dot(phi, phi)))
    xi = np.empty(6)
    xi[:3] = np.dot(j_inv, np.ascontiguousarray(T[:3, 3]))
    xi[3:] = phi
    return xi


@numba.njit(cache=True)
def se3_right_jacobian(xi: np.ndarray) -> np.ndarray:
    """``numpy_fast.se3_right_jacobian``: J_l(−ξ) = [[J_l(φ'), Q(ρ', φ')], [0, J_l(φ')]], ξ' = −ξ."""
    rho, phi = -xi[:3], -xi[3:]
    t2 = np.dot(phi, phi)
    c = _sinc_residual(t2)
    rotation = _quadratic(phi, _versinc(t2), c)
    P, X = _hat(phi), _hat(rho)
    PX, XP = np.dot(P, X), np.dot(X, P)
    PXP = np.dot(PX, P)
    q = (
        X / 2
        + c * (PX + XP + PXP)
        + _q3(t2) * (np.dot(P, PX) + np.dot(XP, P) - 3 * PXP)
        + _q4(t2) * (np.dot(PXP, P) + np.dot(P, PXP))
    )
    jacobian = np.zeros((6, 6))
    jacobian[:3, :3] = rotation
    jacobian[3:, 3:] = rotation
    jacobian[:3, 3:] = q
    return jacobian
