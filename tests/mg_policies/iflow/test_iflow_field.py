"""Stable vector fields: Lyapunov decrease, the S² field's tangency, goal and antipode."""

import math

import pytest
import torch

from mg_envs.lie import s2, se3
from mg_policies.iflow import BoundedFlow, CouplingFlow, MLPVectorField, S2Chart, SE3Chart, StableVectorField


def stable_field(chart, generator, perturb, scale=1.0, flow=None):
    flow = BoundedFlow(chart, hidden=32, seed=11) if flow is None else flow
    field = StableVectorField(chart, flow, gain=1.5, speed_hidden=8, seed=12).double()
    return perturb(field, generator, scale)


@pytest.mark.parametrize("kind", ["bounded", "coupling"])
def test_lyapunov_function_decreases_along_the_field(manifold, generator, perturb, kind):
    """V(x(t)) = ‖f(x̂)‖² has dV/dt = −2k(z)‖z‖² < 0, checked by steps of ±dt along ``velocity``
    (dt·‖x̂̇‖ ≤ 1e-6: the unbounded coupling flow has steep regions)."""
    chart = manifold.chart
    flow = None if kind == "bounded" else perturb(CouplingFlow(chart.dim, hidden=16, seed=13), generator, 0.03)
    field = stable_field(chart, generator, perturb, flow=flow)
    goal = manifold.random_points(1, generator)[0]
    x_hat = manifold.random_coords(128, generator, max_angle=0.9 * math.pi)
    x_hat = x_hat[torch.linalg.vector_norm(x_hat, dim=-1) > 0.1]  # away from the goal
    x = chart.exp(x_hat, goal)
    with torch.no_grad():
        v = field.velocity(x, goal)
        dt = 1e-6 / (1 + torch.linalg.vector_norm(field.tangent_velocity(x_hat), dim=-1, keepdim=True))
        dV = (field.lyapunov(chart.retract(x, v, dt), goal) - field.lyapunov(chart.retract(x, v, -dt), goal)) / (
            2 * dt[:, 0]
        )
        z = field.flow.transform(chart.log(x, goal))
        expected = -2 * field.latent_gain(z)[:, 0] * (z * z).sum(-1)
    assert (dV < 0).all()
    torch.testing.assert_close(dV, expected, rtol=1e-4, atol=1e-8)
    assert (field.latent_gain(z).std() > 1e-3) and (z - chart.log(x, goal)).abs().max() > 1e-3  # non-trivial field


def test_s2_field_is_tangent_zero_at_the_goal_and_a_source_at_the_antipode(generator, perturb):
    chart = S2Chart()
    field = stable_field(chart, generator, perturb)
    goal = s2.random((), generator)
    x = s2.random(256, generator)
    with torch.no_grad():
        v = field.velocity(x, goal)
        assert v.shape == (256, 3)
        assert (x * v).sum(-1).abs().max() < 1e-12
        assert torch.equal(field.velocity(goal, goal), torch.zeros(3, dtype=torch.float64))
        assert torch.equal(field.velocity(-goal, goal), torch.zeros(3, dtype=torch.float64))
        # around the antipode a = −goal the field points away from it: v · log_x(a) < 0
        basis = s2.tangent_basis(-goal)
        angles = 2 * math.pi * torch.rand(64, generator=generator, dtype=torch.float64)
        for distance in (1e-6, 1e-3, 1e-1):
            tangent = distance * (basis @ torch.stack([angles.cos(), angles.sin()]))
            near = s2.exp(-goal, tangent.T)
            v_near = field.velocity(near, goal)
            assert ((v_near * s2.log(near, -goal.expand_as(near))).sum(-1) < 0).all()
            assert torch.linalg.vector_norm(v_near, dim=-1).min() > 1.0  # a source, not a rest point
        assert torch.equal(field.phi(-goal, goal), -goal)


def test_field_follows_a_moving_goal(generator, perturb):
    """SE(3): moving goal and point by the same rigid motion T rotates the velocity by R_T."""
    chart = SE3Chart(radius=0.8)
    field = stable_field(chart, generator, perturb)
    goal = se3.random((), generator, scale=0.3)
    x = se3.random(16, generator, scale=0.5)
    T = se3.random((), generator, scale=2.0)
    with torch.no_grad():
        v = field.velocity(x, goal)
        v_moved = field.velocity(T @ x, T @ goal)
    R = T[:3, :3]
    torch.testing.assert_close(v_moved, torch.cat([v[:, :3] @ R.T, v[:, 3:] @ R.T], -1), atol=1e-9, rtol=0)
    assert v.abs().max() > 1e-3


def test_mlp_field_has_the_same_interface(generator):
    chart = S2Chart()
    field = MLPVectorField(chart, hidden=16).double()
    goal = s2.random((), generator)
    x = s2.random(8, generator)
    v = field.velocity(x, goal)
    assert v.shape == (8, 3) and (x * v).sum(-1).abs().max() < 1e-12
    assert field.velocity(goal, goal).abs().max() > 1e-6  # no guarantee: not zero at the goal


def test_field_rejects_mismatched_flow():
    with pytest.raises(ValueError, match="dim"):
        StableVectorField(S2Chart(), CouplingFlow(3))
