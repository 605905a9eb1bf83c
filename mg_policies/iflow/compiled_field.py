"""The compiled (numba) queries of `FastSE3Field` and `FastSE2Field`: one pose's velocity in one call.

`FastSE3Field`'s numpy path spends most of a query in numpy's per-call overhead (some forty
small operations per Euler step); `velocity` here is the same computation, operation for
operation (the chart's Log by `mg_envs.lie.compiled_se3`, the Euler steps of the bounded flow
with their Jacobian, Eqs. 3.24-3.26, x̂̇ = −k(z)·J⁻¹z, Eqs. 3.19, 3.22, and the pullback
through the right Jacobian), with the products through the same BLAS calls as numpy's.
`velocity_se2` is the same on SE(2) (`mg_envs.lie.compiled_se2`; the flow's steps shared,
their dimension the chart's). `tests/mg_policies/iflow/test_iflow_fast_field.py` checks the
SE(3) query against the numpy path and both against the torch field.
"""

from __future__ import annotations

import math
import sys

import numba
import numpy as np
from numba.typed import List

from mg_envs.lie.compiled_se2 import se2_log, se2_right_jacobian
from mg_envs.lie.compiled_se3 import se3_log, se3_right_jacobian

PI2 = math.pi**2
EXCLUDED_ANGLE = math.pi * (1 - 4 * sys.float_info.epsilon)  # the field is zero from here on


def typed_layers(arrays: list[np.ndarray], ndim: int) -> List:
    """`arrays` (weights: ndim 2, biases: 1) as a numba typed list of C-contiguous float64
    arrays, typed also when empty."""
    layers = List.empty_list(numba.float64[:, ::1] if ndim == 2 else numba.float64[::1])
    for array in arrays:
        layers.append(np.ascontiguousarray(array, dtype=np.float64))
    return layers


@numba.njit(cache=True)
def _alpha(x_hat: np.ndarray, ball: bool, grad: np.ndarray) -> float:
    """`FastSE3Field._alpha`: α, its gradient into grad."""
    r0, r1, r2, w0, w1, w2 = x_hat[0], x_hat[1], x_hat[2], x_hat[3], x_hat[4], x_hat[5]
    a_ori = 1 - (w0 * w0 + w1 * w1 + w2 * w2) / PI2
    if ball:
        a_pos = 1 - (r0 * r0 + r1 * r1 + r2 * r2) / PI2
        g = -2 * max(a_ori, 0.0) / PI2 if a_pos > 0 else 0.0
        grad[0], grad[1], grad[2] = g * r0, g * r1, g * r2
        a_pos = max(a_pos, 0.0)
    else:
        f0, f1, f2 = max(1 - r0 * r0 / PI2, 0.0), max(1 - r1 * r1 / PI2, 0.0), max(1 - r2 * r2 / PI2, 0.0)
        a_pos = f0 * f1 * f2
        a = max(a_ori, 0.0)
        grad[0] = -2 * r0 / PI2 * f1 * f2 * a if f0 > 0 else 0.0
        grad[1] = -2 * r1 / PI2 * f0 * f2 * a if f1 > 0 else 0.0
        grad[2] = -2 * r2 / PI2 * f0 * f1 * a if f2 > 0 else 0.0
    g_ori = -2 * a_pos / PI2 if a_ori > 0 else 0.0
    grad[3], grad[4], grad[5] = g_ori * w0, g_ori * w1, g_ori * w2
    return a_pos * max(a_ori, 0.0)


@numba.njit(cache=True)
def _alpha_se2(x_hat: np.ndarray, ball: bool, grad: np.ndarray) -> float:
    """α of `SE2Chart` (`_RigidChart.alpha_and_grad`) at x̂ = (Sρx, Sρy, θ), its gradient into grad."""
    r0, r1, w0 = x_hat[0], x_hat[1], x_hat[2]
    a_ori = 1 - w0 * w0 / PI2
    if ball:
        a_pos = 1 - (r0 * r0 + r1 * r1) / PI2
        g = -2 * max(a_ori, 0.0) / PI2 if a_pos > 0 else 0.0
        grad[0], grad[1] = g * r0, g * r1
        a_pos = max(a_pos, 0.0)
    else:
        f0, f1 = max(1 - r0 * r0 / PI2, 0.0), max(1 - r1 * r1 / PI2, 0.0)
        a_pos = f0 * f1
        a = max(a_ori, 0.0)
        grad[0] = -2 * r0 / PI2 * f1 * a if f0 > 0 else 0.0
        grad[1] = -2 * r1 / PI2 * f0 * a if f1 > 0 else 0.0
    grad[2] = -2 * a_pos / PI2 * w0 if a_ori > 0 else 0.0
    return a_pos * max(a_ori, 0.0)


@numba.njit(cache=True)
def _flow(x, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias, ball):
    """`FastSE3Field._flow`: z = f(x̂) and J_f, with J_ψ in forward mode: each hidden layer's
    activations and their Jacobian (the columns of one (width, n + 1) block) by one product
    with its weights, the numpy path's backward pass of n rows through it and its separate
    forward product in one BLAS call; n = 6 on SE(3), 3 on SE(2)."""
    steps, width = first_bias.shape
    n = x.shape[0]
    J = np.eye(n)
    J_step = np.empty((n, n))
    grad = np.empty(n)
    psi = np.empty(n)
    block = np.empty((width, n + 1))  # column 0 the activations h, columns 1-n ∂h/∂x̂
    for step in range(steps):
        for r in range(width):
            pre = first_bias[step, r]
            for c in range(n):
                pre += first_weight[r, c] * x[c]
            h = math.tanh(pre)
            block[r, 0] = h
            for c in range(n):
                block[r, c + 1] = (1 - h * h) * first_weight[r, c]
        for layer in range(len(hidden_weights)):
            block = np.dot(hidden_weights[layer], block)
            bias = hidden_biases[layer]
            for r in range(block.shape[0]):
                h = math.tanh(block[r, 0] + bias[r])
                block[r, 0] = h
                for c in range(1, n + 1):
                    block[r, c] *= 1 - h * h
        alpha = _alpha(x, ball, grad) if n == 6 else _alpha_se2(x, ball, grad)
        for i in range(n):
            value = last_bias[step, i]
            for r in range(block.shape[0]):
                value += last_weight[i, r] * block[r, 0]
            psi[i] = value
        for i in range(n):
            for j in range(n):
                value = 0.0
                for r in range(block.shape[0]):
                    value += last_weight[i, r] * block[r, j + 1]
                J_step[i, j] = alpha * value + psi[i] * grad[j]
        J = J + np.dot(J_step, J) / steps
        x = x + alpha * psi / steps
    return x, J


@numba.njit(cache=True)
def _speed_factor(weights, biases, z: np.ndarray) -> float:
    """exp(tanh(m(z))) of the latent gain's network m (`field.speed`)."""
    last = len(weights) - 1
    h = z
    for layer in range(len(weights)):
        h = np.dot(weights[layer], h) + biases[layer]
        if layer < last:
            h = np.tanh(h)
    return math.exp(math.tanh(h[0]))


@numba.njit(cache=True)
def _log_rate(
    xi, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias,
    chart_scale, ball, gain, speed_weights, speed_biases,
):  # fmt: skip
    """ξ̇ of the field at ξ = Log(goal⁻¹x): x̂ = (S·ρ, θ), z = f(x̂), x̂̇ = −k(z)·J⁻¹z
    (Eqs. 3.19, 3.22), and back to (ρ̇, θ̇) = (x̂̇_ρ / S, x̂̇_θ)."""
    p = chart_scale.shape[0]
    x_hat = np.empty(xi.shape[0])
    x_hat[:p] = xi[:p] * chart_scale
    x_hat[p:] = xi[p:]
    z, J = _flow(x_hat, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias, ball)
    k = gain
    if len(speed_weights) > 0:
        k *= _speed_factor(speed_weights, speed_biases, z)
    x_hat_dot = -k * np.linalg.solve(J, z)
    rate = np.empty(xi.shape[0])
    rate[:p] = x_hat_dot[:p] / chart_scale
    rate[p:] = x_hat_dot[p:]
    return rate


@numba.njit(cache=True)
def velocity(
    x, goal, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias,
    chart_scale, ball, gain, speed_weights, speed_biases,
):  # fmt: skip
    """`FastSE3Field.velocity` of C-contiguous 4x4 float64 poses: (ṫ, ω) in world axes."""
    rotation = np.ascontiguousarray(goal[:3, :3])
    goal_inverse = np.eye(4)
    goal_inverse[:3, :3] = rotation.T
    goal_inverse[:3, 3] = -np.dot(np.ascontiguousarray(rotation.T), np.ascontiguousarray(goal[:3, 3]))
    xi = se3_log(np.dot(goal_inverse, x))
    if math.sqrt(np.dot(xi[3:], xi[3:])) >= EXCLUDED_ANGLE:
        return np.zeros(6)
    chart_dot = _log_rate(
        xi, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias, chart_scale, ball, gain,
        speed_weights, speed_biases,
    )  # fmt: skip
    body = np.dot(se3_right_jacobian(xi), chart_dot)
    R = np.ascontiguousarray(x[:3, :3])
    out = np.empty(6)
    out[:3] = np.dot(R, np.ascontiguousarray(body[:3]))
    out[3:] = np.dot(R, np.ascontiguousarray(body[3:]))
    return out


@numba.njit(cache=True)
def velocity_se2(
    x, goal, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias,
    chart_scale, ball, gain, speed_weights, speed_biases,
):  # fmt: skip
    """`FastSE2Field.velocity` of C-contiguous 3x3 float64 poses: (ṫx, ṫy, θ̇) in world axes
    (`SE2Chart.velocity`)."""
    goal_inverse = np.eye(3)
    goal_inverse[0, 0], goal_inverse[0, 1] = goal[0, 0], goal[1, 0]
    goal_inverse[1, 0], goal_inverse[1, 1] = goal[0, 1], goal[1, 1]
    goal_inverse[0, 2] = -(goal[0, 0] * goal[0, 2] + goal[1, 0] * goal[1, 2])
    goal_inverse[1, 2] = -(goal[0, 1] * goal[0, 2] + goal[1, 1] * goal[1, 2])
    xi = se2_log(np.dot(goal_inverse, x))
    if abs(xi[2]) >= EXCLUDED_ANGLE:
        return np.zeros(3)
    chart_dot = _log_rate(
        xi, first_weight, first_bias, hidden_weights, hidden_biases, last_weight, last_bias, chart_scale, ball, gain,
        speed_weights, speed_biases,
    )  # fmt: skip
    body = np.dot(se2_right_jacobian(xi), chart_dot)
    out = np.empty(3)  # the body's linear part rotated by x's heading (the chart's goal·Exp(ξ))
    out[0] = x[0, 0] * body[0] + x[0, 1] * body[1]
    out[1] = x[1, 0] * body[0] + x[1, 1] * body[1]
    out[2] = body[2]
    return out
