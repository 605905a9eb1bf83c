"""Stable vector fields on a manifold pulled back from latent linear dynamics (thesis Sec. 3.3.3).

``StableVectorField(chart, flow)`` is ẋ = dΦ*_x ∘ g ∘ Φ(x) (Eq. 3.19) with
* Φ by parts (Eq. 3.20): Exp_goal ∘ f ∘ Log_goal inside the first cover, the identity on the
  excluded set (there f is the identity anyway, α = 0, so Exp∘f∘Log = x);
* latent dynamics g = −k(z)·Log (Eq. 3.22, k ≡ 1 there) with the shortcut of Fig. 3.7: the
  latent chart velocity is −k(z)·z computed from f's output z = f(x̂); zero on the excluded set;
* pullback dΦ* = A∘J_f⁻¹: x̂̇ = −k(z)·J_f(x̂)⁻¹ z, then the chart's ``velocity`` (A).
V(x) = ‖Log Φ(x)‖² = ‖f(x̂)‖² is a Lyapunov function: dV/dt = 2zᵀJ_f x̂̇ = −2k(z)‖z‖² < 0 away
from the goal (where z = 0, f being a bijection fixing 0) and the excluded set.

The latent gain k(z) > 0 sets the speed along the latent rays: k(z) = k₀·exp(tanh(m(z))) ∈
[k₀/e, k₀e] with a small MLP m (``speed_hidden`` units, output from zero) and k₀ = ``gain``
(learned as log k₀ with ``learn_gain``). Without it LASA fits poorly: J_f⁻¹f is unchanged when
f is scaled, so the latent speed would be pinned at ‖z‖, fastest at the start, while the
demonstrations start at rest (on LASA S² shapes the velocity MSE roughly halves with it). It
follows the authors' code (LieFlows ``ScaledLinearDynamics``: ż = −s(z)·z/‖z‖, s ∈ [1/e, e]) but
keeps z unnormalised, so the field stays continuous and zero at the goal. ``speed_hidden=0,
learn_gain=False`` is Eq. 3.22 exactly (k ≡ ``gain``).

``MLPVectorField(chart)`` is the unconstrained baseline: x̂̇ = MLP(x̂) in the chart coordinates.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from mg_policies.common.lipschitz import TanhMLP
from mg_policies.iflow.charts import Chart
from mg_policies.iflow.flows import Flow


class StableVectorField(nn.Module):
    """Globally stable field to a query-time goal (module docstring); batched over (...)."""

    def __init__(
        self,
        chart: Chart,
        flow: Flow,
        *,
        gain: float = 1.0,
        learn_gain: bool = True,
        speed_hidden: int = 64,
        seed: int = 0,
    ):
        super().__init__()
        if flow.dim != chart.dim:
            raise ValueError(f"flow dim {flow.dim} != chart dim {chart.dim}")
        if not gain > 0 or speed_hidden < 0:
            raise ValueError(f"gain must be > 0 and speed_hidden >= 0, got {gain}, {speed_hidden}")
        self.chart = chart
        self.flow = flow
        log_gain = torch.tensor(math.log(gain))
        if learn_gain:
            self.log_gain = nn.Parameter(log_gain)
        else:
            self.register_buffer("log_gain", log_gain)
        sizes = [chart.dim, speed_hidden, speed_hidden, 1]
        self.speed = TanhMLP(sizes, zero_last=True, seed=seed) if speed_hidden else None
        self.config = {
            "kind": "stable", "chart": chart.config, "flow": flow.config, "gain": gain,
            "learn_gain": learn_gain, "speed_hidden": speed_hidden, "seed": seed,
        }  # fmt: skip

    def latent_gain(self, z: torch.Tensor) -> torch.Tensor:
        """k(z) > 0, shape (..., 1)."""
        k = self.log_gain.exp().expand(*z.shape[:-1], 1)
        return k if self.speed is None else k * torch.exp(torch.tanh(self.speed(z)))

    def tangent_velocity(self, x_hat: torch.Tensor) -> torch.Tensor:
        """x̂̇ = −k(z)·J_f(x̂)⁻¹ z, z = f(x̂) (Eqs. 3.19, 3.22), zero on the excluded set."""
        z, J = self.flow(x_hat)
        x_hat_dot = -self.latent_gain(z) * torch.linalg.solve(J, z)
        return torch.where(self.chart.excluded(x_hat)[..., None], torch.zeros_like(x_hat_dot), x_hat_dot)

    def velocity(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """The field at points x (chart conventions: ``mg_policies.iflow.charts``)."""
        x_hat = self.chart.log(x, goal)
        return self.chart.velocity(x_hat, self.tangent_velocity(x_hat), goal)

    def lyapunov(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """V(x) = ‖Log Φ(x)‖² = ‖f(x̂)‖², shape (...)."""
        z = self.flow.transform(self.chart.log(x, goal))
        return (z * z).sum(-1)

    def _by_parts(self, x: torch.Tensor, goal: torch.Tensor, f) -> torch.Tensor:
        """Exp_goal(f(Log_goal x)) in the first cover, x itself on the excluded set (Eq. 3.20)."""
        x_hat = self.chart.log(x, goal)
        y = self.chart.exp(f(x_hat), goal)
        excluded = self.chart.excluded(x_hat).reshape(*x_hat.shape[:-1], *(1,) * len(self.chart.point_shape))
        return torch.where(excluded, x, y)

    def phi(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Φ(x) (Eq. 3.20)."""
        return self._by_parts(x, goal, self.flow.transform)

    def phi_inverse(self, z: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Φ⁻¹(z): Exp_goal(f⁻¹(Log_goal z)) in the first cover, z on the excluded set."""
        return self._by_parts(z, goal, self.flow.inverse)


class MLPVectorField(nn.Module):
    """Baseline without stability guarantee: x̂̇ = MLP(x̂) (tanh, ``depth`` hidden layers)."""

    def __init__(self, chart: Chart, *, hidden: int = 128, depth: int = 2, seed: int = 0):
        super().__init__()
        self.chart = chart
        self.net = TanhMLP([chart.dim] + [hidden] * depth + [chart.dim], seed=seed)
        self.config = {"kind": "mlp", "chart": chart.config, "hidden": hidden, "depth": depth, "seed": seed}

    def tangent_velocity(self, x_hat: torch.Tensor) -> torch.Tensor:
        return self.net(x_hat)

    def velocity(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        x_hat = self.chart.log(x, goal)
        return self.chart.velocity(x_hat, self.tangent_velocity(x_hat), goal)
