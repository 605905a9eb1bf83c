"""Numpy copies of a few ``mg_envs.lie`` torch functions, for hot loops (env steps, rewards).

A torch call costs microseconds of dispatch, which dominates an env step on one point; these
functions compute the same formulas in float64 numpy (``s2_step`` with scalar math for one
point). Each copies a named torch function, and ``tests/mg_envs/lie/test_lie_numpy_fast.py``
keeps them equal to it (to ~1e-12; ``quaternion_angle``: to the conditioning of arccos):

* ``s2_step(x, v, dt)``: ``mg_envs.lie.s2.step``;
* ``s2_distance(a, b)``: ``mg_envs.lie.s2.distance``;
* ``quaternion_angle(quat_a, quat_b)``: ``mg_envs.lie.so3.distance`` of the rotation matrices
  ``so3.from_quaternion``; quaternions are (w, x, y, z), as MuJoCo's.
* for one pose (a field query's chart, `mg_policies.iflow.fast_field`; the grasp env's palm,
  `mg_envs.grasp_mug.env`), not batched: ``so3_exp(phi)``, ``so3_log(R)``, ``se3_log(T)``,
  ``se3_right_jacobian(xi)``: ``so3.exp``, ``so3.log``, ``se3.log`` and
  ``se3.right_jacobian``, with the same series near θ = 0 (``mg_envs.lie._series``) and the
  same branch near θ = π.

This module imports numpy only (not torch). The S² and quaternion functions are batched over
leading dims (...); none checks shapes.
"""

import math
import sys

import numpy as np

from mg_envs.lie import _series

__all__ = ["quaternion_angle", "s2_distance", "s2_step", "se3_log", "se3_right_jacobian", "so3_exp", "so3_log"]
EPS = sys.float_info.epsilon


def s2_step(x: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
    """One step on S²: x <- Exp_x(dt · P_x v), renormalised, in float64; batched over (..., 3).

    P_x v = v - (x·v)x is the projection onto the tangent plane T_x S², and Exp_x(w) =
    cos‖w‖·x + (sin‖w‖/‖w‖)·w the geodesic, so the point moves along a great circle by
    dt·‖P_x v‖ radians (``mg_envs.lie.s2.step``; about 20x faster than it on one point).
    sin θ/θ and cos θ have no cancellation, so no series branch is needed.
    """
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(velocity, dtype=np.float64)
    if x.ndim == 1 and v.ndim == 1:  # one point: scalar math, ~4x faster than the batched path
        w = dt * (v - (x @ v) * x)
        theta = math.sqrt(w @ w)
        y = math.cos(theta) * x + (math.sin(theta) / theta if theta > 0.0 else 1.0) * w
        return y / math.sqrt(y @ y)
    w = dt * (v - (x * v).sum(-1)[..., None] * x)
    theta = np.sqrt((w * w).sum(-1))[..., None]
    y = np.cos(theta) * x + np.sinc(theta / np.pi) * w
    return y / np.sqrt((y * y).sum(-1))[..., None]


def _cross_norm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c0 = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    c1 = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    c2 = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)


def s2_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic distance atan2(‖a × b‖, a·b) in [0, π] over the last axis (``mg_envs.lie.s2.distance``)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.arctan2(_cross_norm(a, b), (a * b).sum(-1))


def quaternion_angle(quat_a: np.ndarray, quat_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation between unit quaternions (..., 4), sign-independent.

    2·arccos(|a·b|) in [0, π] (``mg_envs.lie.so3.distance``). arccos is ill-conditioned
    near 1: the angle is accurate to ~1e-15/θ absolute, ~3e-8 at worst near θ = 0.
    """
    dot = np.abs(np.sum(quat_a * quat_b, axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


# --- one SE(3) pose --------------------------------------------------------------------------
def _series_or_closed(t2: float, coefficients: tuple[float, ...], closed) -> float:
    """``mg_envs.lie._taylor._series_or_closed`` for one float64 value."""
    *series, omitted = coefficients
    if t2 < (EPS * abs(series[0] / omitted)) ** (1 / len(series)):
        value = series[-1]
        for c in reversed(series[:-1]):
            value = value * t2 + c
        return value
    return closed(t2)


def _sinc(t2: float) -> float:
    return _series_or_closed(t2, _series.SINC, lambda s: math.sin(math.sqrt(s)) / math.sqrt(s))


def _versinc(t2: float) -> float:
    return 0.5 * _sinc(t2 / 4) ** 2


def _sinc_residual(t2: float) -> float:
    return _series_or_closed(t2, _series.SINC_RESIDUAL, lambda s: (1 - _sinc(s)) / s)


def _cot_residual(t2: float) -> float:
    return _series_or_closed(t2, _series.COT_RESIDUAL, lambda s: (1 - _sinc(s) / (2 * _versinc(s))) / s)


def _q3(t2: float) -> float:
    return _series_or_closed(t2, _series.Q3, lambda s: (1 - 2 * _versinc(s)) / (2 * s))


def _q4(t2: float) -> float:
    return _series_or_closed(t2, _series.Q4, lambda s: (3 * _sinc_residual(s) - _versinc(s)) / (2 * s))


def _hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _quadratic(phi: np.ndarray, c1: float, c2: float) -> np.ndarray:
    K = _hat(phi)
    return np.eye(3) + c1 * K + c2 * (K @ K)


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """``so3.exp``: Rodrigues, Exp(φ) = I + sinc(θ)·φ^ + versinc(θ)·φ^², θ = |φ|."""
    phi = np.asarray(phi, dtype=float)
    t2 = float(phi @ phi)
    return _quadratic(phi, _sinc(t2), _versinc(t2))


def so3_log(R: np.ndarray) -> np.ndarray:
    """``so3.log``: φ = θ·a, θ ∈ [0, π], by (θ/sin θ)·sin θ·a where cos θ > 0, else from the
    symmetric part's largest column."""
    cos = (R[0, 0] + R[1, 1] + R[2, 2] - 1) / 2
    sin_axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    if cos > 0:
        sin2 = float(sin_axis @ sin_axis)
        ratio = _series_or_closed(sin2, _series.ASIN_RATIO, lambda s: math.atan2(math.sqrt(s), cos) / math.sqrt(s))
        return sin_axis * ratio
    outer = (R + R.T) / 2 - cos * np.eye(3)
    axis = outer[:, int(np.argmax(np.diag(outer)))]
    axis = axis / np.linalg.norm(axis)
    sin_far = float(sin_axis @ axis)
    if sin_far < 0:
        axis = -axis
    return math.atan2(abs(sin_far), cos) * axis


def se3_log(T: np.ndarray) -> np.ndarray:
    """``se3.log``: ξ = (J_l(φ)⁻¹t, φ)."""
    phi = so3_log(T[:3, :3])
    j_inv = _quadratic(phi, -0.5, _cot_residual(float(phi @ phi)))
    return np.concatenate([j_inv @ T[:3, 3], phi])


def se3_right_jacobian(xi: np.ndarray) -> np.ndarray:
    """``se3.right_jacobian``: J_l(−ξ) = [[J_l(φ'), Q(ρ', φ')], [0, J_l(φ')]], ξ' = −ξ."""
    rho, phi = -xi[:3], -xi[3:]
    t2 = float(phi @ phi)
    c = _sinc_residual(t2)
    rotation = _quadratic(phi, _versinc(t2), c)
    P, X = _hat(phi), _hat(rho)
    PX, XP = P @ X, X @ P
    PXP = PX @ P
    q = X / 2 + c * (PX + XP + PXP) + _q3(t2) * (P @ PX + XP @ P - 3 * PXP) + _q4(t2) * (PXP @ P + P @ PXP)
    jacobian = np.zeros((6, 6))
    jacobian[:3, :3] = jacobian[3:, 3:] = rotation
    jacobian[:3, 3:] = q
    return jacobian
