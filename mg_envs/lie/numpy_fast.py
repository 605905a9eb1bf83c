"""Numpy copies of a few ``mg_envs.lie`` torch functions, for hot loops (env steps, rewards).

A torch call costs microseconds of dispatch, which dominates an env step on one point; these
functions compute the same formulas in float64 numpy (``s2_step`` with scalar math for one
point). Each copies a named torch function, and ``tests/mg_envs/lie/test_lie_numpy_fast.py``
keeps them equal to it (to ~1e-12; ``quaternion_angle``: to the conditioning of arccos):

* ``s2_step(x, v, dt)``: ``mg_envs.lie.s2.step``;
* ``s2_distance(a, b)``: ``mg_envs.lie.s2.distance``;
* ``quaternion_angle(quat_a, quat_b)``: ``mg_envs.lie.so3.distance`` of the rotation matrices
  ``so3.from_quaternion``; quaternions are (w, x, y, z), as MuJoCo's.

This module imports numpy only (not torch). Batched over leading dims (...), no shape checks.
"""

import math

import numpy as np

__all__ = ["quaternion_angle", "s2_distance", "s2_step"]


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
