"""First-cover charts: exp∘log, velocities as derivatives of chart curves, α, input checks."""

import math

import pytest
import torch

from mg_envs.lie import s2, so3
from mg_policies.iflow import S2Chart, SE2Chart, SE3Chart, SO3Chart, chart_from_config


def test_exp_inverts_log(manifold, generator):
    chart = manifold.chart
    x = manifold.random_points(64, generator)
    goal = manifold.random_points(1, generator)[0]
    x_hat = chart.log(x, goal)
    assert x_hat.shape == (64, chart.dim)
    torch.testing.assert_close(chart.exp(x_hat, goal), x, atol=1e-9, rtol=0)


def test_velocity_is_the_derivative_of_the_chart_curve(manifold, generator):
    """Moving x along velocity(x̂, u) changes its chart coordinates at rate u."""
    chart = manifold.chart
    goal = manifold.random_points(1, generator)[0]
    x_hat = manifold.random_coords(32, generator)
    u = torch.randn(x_hat.shape, generator=generator, dtype=torch.float64)
    x = chart.exp(x_hat, goal)
    v = chart.velocity(x_hat, u, goal)
    dt = 1e-6
    rate = (chart.log(chart.retract(x, v, dt), goal) - chart.log(chart.retract(x, v, -dt), goal)) / (2 * dt)
    torch.testing.assert_close(rate, u, atol=1e-6, rtol=1e-6)


def test_so3_velocity_is_the_world_angular_velocity(generator):
    """Ṙ = ω^R with ω = R_goal·J_l(x̂)·x̂̇, for R(t) = goal·Exp(x̂ + t x̂̇)."""
    chart = SO3Chart()
    goal = so3.random((), generator)
    x_hat = torch.tensor([0.4, -1.1, 0.7], dtype=torch.float64)
    u = torch.tensor([0.3, 0.2, -0.5], dtype=torch.float64)
    dt = 1e-6
    R_dot = (chart.exp(x_hat + dt * u, goal) - chart.exp(x_hat - dt * u, goal)) / (2 * dt)
    omega_hat = R_dot @ chart.exp(x_hat, goal).T
    torch.testing.assert_close(so3.vee(omega_hat), chart.velocity(x_hat, u, goal), atol=1e-8, rtol=0)


def test_alpha_vanishes_outside_the_cover_and_its_gradient_is_exact(manifold, generator):
    chart = manifold.chart
    x_hat = manifold.random_coords(64, generator, max_angle=0.9 * math.pi).requires_grad_(True)
    alpha, grad = chart.alpha_and_grad(x_hat)
    assert ((alpha > 0) & (alpha <= 1)).all()
    (auto,) = torch.autograd.grad(alpha.sum(), x_hat)
    torch.testing.assert_close(grad, auto, atol=1e-12, rtol=0)
    # α + ‖∇α‖·‖x̂‖ stays below the bound the bounded flow relies on
    factor = alpha + torch.linalg.vector_norm(grad, dim=-1) * torch.linalg.vector_norm(x_hat, dim=-1)
    assert factor.max() <= chart.alpha_jacobian_bound + 1e-12
    outside = manifold.random_outside(16, generator)
    alpha_out, grad_out = chart.alpha_and_grad(torch.cat([outside, 1.5 * outside]))
    assert (alpha_out == 0).all() and (grad_out == 0).all()


def test_s2_alpha_is_the_thesis_form():
    chart = S2Chart()
    x_hat = torch.tensor([[0.0, 0.0], [math.pi / 2, 0.0], [0.0, -3.0], [4.0, 0.0]], dtype=torch.float64)
    alpha = chart.alpha(x_hat)
    torch.testing.assert_close(alpha, torch.tensor([1.0, 0.5, (math.pi - 3) / math.pi, 0.0], dtype=torch.float64))


def test_s2_chart_at_the_north_pole_is_azimuthal_equidistant():
    """LieFlows' chart: x̂ = θ·(cos φ, sin φ) with θ the polar angle and φ the azimuth."""
    theta, phi = 1.2, 2.5
    x = torch.tensor([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)])
    x_hat = S2Chart().log(x.double(), torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64))
    torch.testing.assert_close(x_hat, theta * torch.tensor([math.cos(phi), math.sin(phi)], dtype=torch.float64))


def test_excluded_set_is_the_antipode_or_a_half_turn():
    goal = s2.random((), torch.Generator().manual_seed(0))
    chart = S2Chart()
    assert chart.excluded(chart.log(-goal, goal))
    assert not chart.excluded(chart.log(s2.exp(-goal, 1e-3 * s2.tangent_basis(-goal)[:, 0]), goal))
    half_turn = so3.exp(torch.tensor([0.0, math.pi, 0.0], dtype=torch.float64))
    assert SO3Chart().excluded(SO3Chart().log(half_turn, torch.eye(3, dtype=torch.float64)))


def test_configs_round_trip():
    for chart in (S2Chart(), SO3Chart(), SE2Chart(radius=0.7), SE3Chart(half_extents=[0.1, 0.2, 0.3])):
        rebuilt = chart_from_config(chart.config)
        assert type(rebuilt) is type(chart) and rebuilt.config == chart.config


def test_rigid_charts_need_exactly_one_workspace_bound():
    with pytest.raises(ValueError, match="exactly one"):
        SE3Chart()
    with pytest.raises(ValueError, match="exactly one"):
        SE2Chart(radius=1.0, half_extents=[1.0, 1.0])
    with pytest.raises(ValueError, match="half_extents"):
        SE3Chart(half_extents=[1.0, 1.0])


def test_validate_rejects_points_off_the_manifold():
    with pytest.raises(ValueError, match="unit"):
        S2Chart().validate(torch.tensor([[1.0, 1.0, 0.0]]))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        S2Chart().validate(torch.zeros(4, 2))
    with pytest.raises(ValueError, match="orthonormal"):
        SO3Chart().validate(2 * torch.eye(3))
    with pytest.raises(ValueError, match="orthonormal"):
        SO3Chart().validate(-torch.eye(3))  # det −1
    bad = torch.eye(4)
    bad[3, 0] = 0.5
    with pytest.raises(ValueError, match="last row"):
        SE3Chart(radius=1.0).validate(bad)
