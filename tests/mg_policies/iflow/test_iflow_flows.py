"""Flows between first covers: bijectivity for any weights, boundary identity, exact Jacobians."""

import math

import pytest
import torch

from mg_policies.common.lipschitz import spectral_bound
from mg_policies.iflow import BoundedFlow, CouplingFlow, KernelCouplingFlow, S2Chart, StableVectorField


def bounded(chart, **kw):
    return BoundedFlow(chart, hidden=32, **kw).double()


def test_spectral_bound_is_an_upper_bound_of_the_spectral_norm(generator):
    low_rank = torch.randn(50, 3, generator=generator, dtype=torch.float64) @ torch.randn(
        3, 40, generator=generator, dtype=torch.float64
    )
    for W in [
        torch.randn(128, 128, generator=generator, dtype=torch.float64),
        torch.randn(2, 128, generator=generator, dtype=torch.float64) * 1e6,
        low_rank,
        torch.eye(16, dtype=torch.float64),
    ]:
        exact = torch.linalg.matrix_norm(W, ord=2)
        assert exact <= spectral_bound(W) <= 1.2 * exact


@pytest.mark.parametrize("weight_scale", [0.0, 1.0, 10.0])
def test_bounded_phi_inverse_inverts_phi_for_any_weights(manifold, generator, perturb, weight_scale):
    """Φ⁻¹∘Φ = id on random points: initial weights and weights moved by N(0, 1) or N(0, 10²)
    noise (large weights saturate the tanh units, so their deformations are smaller)."""
    chart = manifold.chart
    flow = perturb(bounded(chart, seed=3), generator, weight_scale)
    field = StableVectorField(chart, flow).double()
    x = manifold.random_points(128, generator)
    goal = manifold.random_points(1, generator)[0]
    z = field.phi(x, goal)
    assert (z - x).abs().max() > 1e-5  # a real deformation, not the identity
    torch.testing.assert_close(field.phi_inverse(z, goal), x, atol=1e-6, rtol=0)


@pytest.mark.parametrize("time_dependent", [False, True], ids=["autonomous", "time"])
@pytest.mark.parametrize("weight_scale", [0.0, 1.0, 10.0])
def test_bounded_flow_jacobian_is_certified(manifold, generator, perturb, weight_scale, time_dependent):
    """‖J_F − I‖ ≤ γ per step ⇒ the singular values of J_f lie in [(1 − γ)^K, (1 + γ)^K]."""
    flow = perturb(bounded(manifold.chart, seed=4, time_dependent=time_dependent), generator, weight_scale)
    _, J = flow(manifold.random_coords(256, generator))
    singular = torch.linalg.svdvals(J)
    gamma, K = flow.step_lipschitz, flow.steps
    assert singular.max() <= (1 + gamma) ** K and singular.min() >= (1 - gamma) ** K
    assert (singular - 1).abs().max() > 1e-4  # not the identity


@pytest.mark.parametrize("time_dependent", [False, True], ids=["autonomous", "time"])
@pytest.mark.parametrize("chart", [S2Chart(), pytest.param("so3", id="so3")], ids=["s2", "so3"])
def test_bounded_flow_tends_to_the_identity_at_the_boundary(chart, generator, perturb, time_dependent):
    """‖f(x̂) − x̂‖ ≤ ((1 + γ)^K − 1)·(π − ‖x̂‖), f stays in the cover, and f = id where α = 0."""
    if chart == "so3":
        from mg_policies.iflow import SO3Chart

        chart = SO3Chart()
    flow = perturb(bounded(chart, seed=5, time_dependent=time_dependent), generator, 1.0)
    constant = (1 + flow.step_lipschitz) ** flow.steps - 1
    direction = torch.randn(64, chart.dim, generator=generator, dtype=torch.float64)
    direction = direction / torch.linalg.vector_norm(direction, dim=-1, keepdim=True)
    for distance in (0.5, 1e-2, 1e-4, 1e-6):
        x_hat = (math.pi - distance) * direction
        z = flow.transform(x_hat)
        assert torch.linalg.vector_norm(z - x_hat, dim=-1).max() <= constant * distance
        assert torch.linalg.vector_norm(z, dim=-1).max() < math.pi
    assert torch.linalg.vector_norm(flow.transform(0.5 * direction) - 0.5 * direction, dim=-1).max() > 1e-2
    for radius in (math.pi * (1 + 1e-12), 4.0):
        assert torch.equal(flow.transform(radius * direction), radius * direction)


def test_bounded_flow_keeps_rigid_positions_in_the_workspace(generator, perturb):
    """SE(3) chart coordinates scale the box to [−π, π]³; f maps it onto itself."""
    from mg_policies.iflow import SE3Chart

    flow = perturb(bounded(SE3Chart(half_extents=(0.4, 0.5, 0.6)), seed=6), generator, 1.0)
    rho = math.pi * (2 * torch.rand(512, 3, generator=generator, dtype=torch.float64) - 1)
    x_hat = torch.cat([rho, torch.randn(512, 3, generator=generator, dtype=torch.float64).clamp(-1.5, 1.5)], -1)
    z = flow.transform(x_hat)
    assert (z[:, :3].abs() < math.pi).all() and (z - x_hat).abs().max() > 1e-2


FLOWS = {
    "bounded": lambda chart, dim: BoundedFlow(chart, hidden=16, seed=7),
    "bounded_time": lambda chart, dim: BoundedFlow(chart, hidden=16, time_dependent=True, seed=7),
    "coupling": lambda chart, dim: CouplingFlow(dim, hidden=16, seed=7),
    "kernel": lambda chart, dim: KernelCouplingFlow(dim, features=16, seed=7),
}
NOISE = {"bounded": 3.0, "bounded_time": 3.0, "coupling": 0.3, "kernel": 0.05}  # the couplings are unbounded


@pytest.mark.parametrize("kind", sorted(FLOWS))
def test_analytic_jacobian_matches_autograd(manifold, generator, perturb, kind):
    flow = perturb(FLOWS[kind](manifold.chart, manifold.chart.dim).double(), generator, NOISE[kind])
    x_hat = manifold.random_coords(6, generator)
    z, J = flow(x_hat)
    torch.testing.assert_close(z, flow.transform(x_hat), atol=1e-12, rtol=0)
    for i in range(len(x_hat)):
        auto = torch.autograd.functional.jacobian(flow.transform, x_hat[i])
        torch.testing.assert_close(J[i], auto, atol=1e-9, rtol=1e-9)
    assert (J - torch.eye(manifold.chart.dim, dtype=J.dtype)).abs().max() > 1e-3


@pytest.mark.parametrize("kind", sorted(FLOWS))
def test_flows_fix_the_origin_and_invert(manifold, generator, perturb, kind):
    flow = perturb(FLOWS[kind](manifold.chart, manifold.chart.dim).double(), generator, NOISE[kind])
    zero = torch.zeros(manifold.chart.dim, dtype=torch.float64)
    assert torch.equal(flow.transform(zero), zero)
    x_hat = manifold.random_coords(64, generator)
    z = flow.transform(x_hat)
    assert (z - x_hat).abs().max() > 1e-3
    torch.testing.assert_close(flow.inverse(z), x_hat, atol=1e-8, rtol=0)


def test_bounded_flow_rejects_an_uncertifiable_step_bound():
    with pytest.raises(ValueError, match="step_lipschitz"):
        BoundedFlow(S2Chart(), step_lipschitz=1.0)


def test_one_dimensional_coupling_layers_learn_their_tanh_terms():
    """The element-wise layers (n = 1) fit y = x + sin 2x far better than any slope eᵃx can;
    their weights enter squared, so zero-initialised weights would have stayed zero."""
    flow = CouplingFlow(1, layers=2, hidden=8, seed=0).double()
    x = torch.linspace(-2, 2, 50, dtype=torch.float64)[:, None]
    target = x + torch.sin(2 * x)
    optimiser = torch.optim.Adam(flow.parameters(), lr=1e-2)
    for _ in range(300):
        loss = ((flow.transform(x) - target) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    best_linear = ((x * (x * target).sum() / (x * x).sum() - target) ** 2).mean()
    assert loss < 0.2 * best_linear
    torch.testing.assert_close(flow.inverse(flow.transform(x)), x, atol=1e-8, rtol=0)
