"""`FastSE3Field`, `FastSE2Field`: one velocity query of a fitted stable field in float64, compiled.

A control loop asks the field for one pose at a time, where torch spends its time dispatching
small operations (`mg bench iflow` times both). `FastSE3Field(field)` takes a snapshot of a `StableVectorField` on an
`SE3Chart` through a `BoundedFlow` (its effective, Lipschitz-normalised weights and ψ(0) at
every step, from `BoundedFlow._prepare`; the latent gain's network) and evaluates the same
formulas for one pose: the chart's Log (`mg_envs.lie.numpy_fast.se3_log`), the flow's Euler
steps with their Jacobian (Eqs. 3.24-3.26), x̂̇ = −k(z)·J⁻¹z (Eqs. 3.19, 3.22) and the chart's
pullback to a world-aligned (ṫ, ω) through the right Jacobian. `velocity` runs them in one
compiled call (`mg_policies.iflow.compiled_field`); `FastSE3Field(field, reference=True)`
keeps the numpy path written here, the reference the compiled one is tested against. The
velocities equal `field.double().velocity` to ~1e-12
(`tests/mg_policies/iflow/test_iflow_fast_field.py`, at 1000 random poses). A snapshot does
not follow later changes of the field's weights: take a new one after training.
`FastSE2Field` is the same snapshot on SE(2) (the peg's fields), compiled only
(`compiled_field.velocity_se2`), tested against the torch field.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from mg_envs.lie.numpy_fast import se3_log, se3_right_jacobian
from mg_policies.iflow import compiled_field
from mg_policies.iflow.charts import SE2Chart, SE3Chart
from mg_policies.iflow.field import StableVectorField
from mg_policies.iflow.flows import BoundedFlow

PI2 = math.pi**2


def _numpy(params) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(W.detach().double().numpy().copy(), b.detach().double().numpy().copy()) for W, b in params]


def _mlp(params: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    """`TanhMLP.apply_params` for one input, without the Jacobian."""
    last = len(params) - 1
    for i, (W, b) in enumerate(params):
        x = W @ x + b
        if i < last:
            x = np.tanh(x)
    return x


class _FieldSnapshot:
    """The bounded stable field's weights with its constants folded, in float64: what the
    compiled queries evaluate (module docstring); a subclass names its `chart_type`."""

    chart_type: type

    def __init__(self, field: StableVectorField):
        name, chart = type(self).__name__, self.chart_type.__name__
        if not (isinstance(field, StableVectorField) and isinstance(field.chart, self.chart_type)):
            raise TypeError(f"{name} needs a StableVectorField on an {chart}, got {type(field).__name__}")
        flow = field.flow
        if not isinstance(flow, BoundedFlow):
            raise TypeError(f"{name} evaluates a BoundedFlow, got {type(flow).__name__}")
        dim = field.chart.dim
        with torch.no_grad():
            params, psi0 = flow._prepare(torch.zeros(dim, dtype=next(field.parameters()).dtype))
            params, psi0 = _numpy(params), [p.double().numpy().copy() for p in psi0]
            self.gain = float(field.log_gain.exp())
            self.speed = None if field.speed is None else _numpy(field.speed.effective())
        self.steps = flow.steps
        self.chart_scale = field.chart._scale.double().numpy().copy()  # S on ρ (charts._RigidChart)
        self.ball = "radius" in field.chart.config
        # ψ̃ = c·N(x, t) − ψ(0, t) with the constants folded: the first layer's time column into
        # one bias per step, c into the output layer, ψ(0) into one output offset per step
        scale = float(flow.scale)
        (W_first, b_first), *self.hidden, (W_last, b_last) = params
        times = [step / self.steps for step in range(self.steps)]
        self.first_weight = W_first[:, :dim].copy()
        self.first_bias = [b_first + (W_first[:, dim] * t if flow.time_dependent else 0.0) for t in times]
        self.last_weight = scale * W_last
        self.last_bias = [scale * b_last - origin for origin in psi0]
        self._compiled_arguments = (
            self.first_weight, np.stack(self.first_bias), compiled_field.typed_layers([W for W, _ in self.hidden], 2),
            compiled_field.typed_layers([b for _, b in self.hidden], 1), np.ascontiguousarray(self.last_weight),
            np.stack(self.last_bias), self.chart_scale, self.ball, self.gain,
            compiled_field.typed_layers([W for W, _ in self.speed or []], 2),
            compiled_field.typed_layers([b for _, b in self.speed or []], 1),
        )  # fmt: skip


class FastSE2Field(_FieldSnapshot):
    """`velocity(x, goal)` of a stable SE(2) field for one pose, compiled
    (`compiled_field.velocity_se2`): (ṫx, ṫy, θ̇) in world axes at the 3x3 pose x for the 3x3
    goal, equal to `field.double().velocity` to ~1e-12."""

    chart_type = SE2Chart

    def velocity(self, x: np.ndarray, goal: np.ndarray) -> np.ndarray:
        x, goal = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(goal, dtype=float)
        return compiled_field.velocity_se2(x, goal, *self._compiled_arguments)


class FastSE3Field(_FieldSnapshot):
    """`velocity(x, goal)` of a stable SE(3) field for one pose, compiled or (`reference`) in
    numpy (module docstring)."""

    chart_type = SE3Chart

    def __init__(self, field: StableVectorField, reference: bool = False):
        super().__init__(field)
        self.reference = reference

    def _alpha(self, x_hat: np.ndarray) -> tuple[float, np.ndarray]:
        """α = α_pos·α_ori and its gradient (`_RigidChart.alpha_and_grad`), in float arithmetic
        (a third of the numpy version's time): α_pos of the position ball, or the product of
        the box's three factors."""
        r0, r1, r2, w0, w1, w2 = x_hat.tolist()
        a_ori = 1 - (w0 * w0 + w1 * w1 + w2 * w2) / PI2
        if self.ball:
            a_pos = 1 - (r0 * r0 + r1 * r1 + r2 * r2) / PI2
            g = -2 * max(a_ori, 0.0) / PI2 if a_pos > 0 else 0.0  # ∂α/∂ρ = α_ori·(−2ρ/π²)
            g_pos = (g * r0, g * r1, g * r2)
            a_pos = max(a_pos, 0.0)
        else:
            f0, f1, f2 = (max(1 - r * r / PI2, 0.0) for r in (r0, r1, r2))
            a_pos = f0 * f1 * f2
            a = max(a_ori, 0.0)  # ∂α/∂ρᵢ = α_ori·(−2ρᵢ/π²)·Π_{j≠i} fⱼ where fᵢ > 0
            g_pos = (
                -2 * r0 / PI2 * f1 * f2 * a if f0 > 0 else 0.0,
                -2 * r1 / PI2 * f0 * f2 * a if f1 > 0 else 0.0,
                -2 * r2 / PI2 * f0 * f1 * a if f2 > 0 else 0.0,
            )
        g_ori = -2 * a_pos / PI2 if a_ori > 0 else 0.0
        grad = np.array([*g_pos, g_ori * w0, g_ori * w1, g_ori * w2])
        return a_pos * max(a_ori, 0.0), grad

    def _flow(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z = f(x̂) and J_f (`BoundedFlow.forward`): per Euler step ψ̃ and J_ψ by one pass
        forward and one backward through the tanh layers."""
        J = np.eye(6)
        for step in range(self.steps):
            h = np.tanh(self.first_weight @ x + self.first_bias[step])
            slopes = [1 - h * h]
            for W, b in self.hidden:
                h = np.tanh(W @ h + b)
                slopes.append(1 - h * h)
            psi = self.last_weight @ h + self.last_bias[step]
            rows = self.last_weight * slopes[-1]  # ∂ψ/∂(last hidden pre-activation), backwards
            for (W, _), slope in zip(reversed(self.hidden), reversed(slopes[:-1])):
                rows = (rows @ W) * slope
            alpha, grad = self._alpha(x)
            J_h = alpha * (rows @ self.first_weight) + np.outer(psi, grad)
            J = J + J_h @ J / self.steps
            x = x + alpha * psi / self.steps
        return x, J

    def velocity(self, x: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """(ṫ, ω) in world axes at the 4x4 pose x for the 4x4 goal (`StableVectorField.velocity`)."""
        x, goal = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(goal, dtype=float)
        if not self.reference:
            return compiled_field.velocity(x, goal, *self._compiled_arguments)
        goal_inverse = np.eye(4)
        goal_inverse[:3, :3] = goal[:3, :3].T
        goal_inverse[:3, 3] = -goal[:3, :3].T @ goal[:3, 3]
        xi = se3_log(goal_inverse @ x)
        if np.linalg.norm(xi[3:]) >= math.pi * (1 - 4 * np.finfo(float).eps):
            return np.zeros(6)  # the excluded set: the field is zero there
        x_hat = np.concatenate([xi[:3] * self.chart_scale, xi[3:]])
        z, J = self._flow(x_hat)
        k = self.gain
        if self.speed is not None:
            k *= math.exp(math.tanh(float(_mlp(self.speed, z)[0])))
        x_hat_dot = -k * np.linalg.solve(J, z)
        body = se3_right_jacobian(xi) @ np.concatenate([x_hat_dot[:3] / self.chart_scale, x_hat_dot[3:]])
        R = x[:3, :3]  # the chart rotates by that of goal·Exp(ξ), which is x to rounding
        return np.concatenate([R @ body[:3], R @ body[3:]])
