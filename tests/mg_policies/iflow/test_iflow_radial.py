"""The radial stretch before the bounded flow on ball covers: a bijection of the π-ball with an
exact Jacobian, its data-dependent start, and the stretched flow inside the stable field."""

import math

import pytest
import torch

from mg_policies.iflow import BoundedFlow, S2Chart, SE2Chart, StableVectorField, fit
from mg_policies.iflow.radial import RadialStretch, outward_radius
from mg_policies.iflow.training import load_checkpoint, save_checkpoint

BALL_COVERS = ["s2", "so3"]  # the `manifold` fixture's charts whose first cover is the π-ball


def _at_radius(dim: int, r: float) -> torch.Tensor:
    point = torch.zeros(dim, dtype=torch.float64)
    point[0] = r
    return point


def _out_and_back(dim: int, start: float = 2.0, r_max: float = math.pi - 0.1) -> torch.Tensor:
    """A straight path from radius `start` out to `r_max`, then in to the origin."""
    out, back = torch.linspace(start, r_max, 20, dtype=torch.float64), torch.linspace(r_max, 0, 40, dtype=torch.float64)
    radii = torch.cat([out, back[1:]])
    return radii[:, None] * _at_radius(dim, 1.0)


def stretch(dim: int) -> RadialStretch:
    """A stretch started for a path moving outward to 0.1 rad from the boundary (LASA S²'s scale)."""
    module = RadialStretch(dim).double()
    module.initialise([_out_and_back(dim)])
    return module


@pytest.mark.parametrize("manifold", BALL_COVERS, indirect=True)
def test_radial_stretch_is_a_bijection_of_the_ball_fixing_the_origin_and_the_boundary(manifold, generator, perturb):
    dim = manifold.chart.dim
    module = perturb(stretch(dim), generator, 0.5)
    x = manifold.random_coords(256, generator)
    y = module.transform(x)
    assert (y.norm(dim=-1) < math.pi).all() and (y - x).abs().max() > 0.1
    torch.testing.assert_close(module.inverse(y, 1e-12), x, atol=1e-10, rtol=0)
    radii = torch.linspace(0, math.pi, 2001, dtype=torch.float64)
    rho = module.ratio_and_slope(radii)[0] * radii
    assert (rho.diff() > 0).all() and rho[0] == 0
    torch.testing.assert_close(rho[-1], torch.tensor(math.pi, dtype=torch.float64))
    zero, beyond = torch.zeros(dim, dtype=torch.float64), _at_radius(dim, 4.0)
    assert torch.equal(module.transform(zero), zero) and torch.equal(module.transform(beyond), beyond)


@pytest.mark.parametrize("manifold", BALL_COVERS, indirect=True)
def test_radial_stretch_jacobian_matches_autograd_also_at_the_origin(manifold, generator, perturb):
    dim = manifold.chart.dim
    module = perturb(stretch(dim), generator, 0.5)
    points = torch.cat([manifold.random_coords(5, generator), torch.full((1, dim), 1e-9, dtype=torch.float64)])
    _, J = module(points)
    for i, point in enumerate(points):
        auto = torch.autograd.functional.jacobian(module.transform, point)
        torch.testing.assert_close(J[i], auto, atol=1e-9, rtol=1e-7)
    ratio0, slope0 = module.ratio_and_slope(torch.zeros((), dtype=torch.float64))
    torch.testing.assert_close(ratio0, slope0)  # J(0) = ρ'(0)·I: no kink at the goal


def test_initialise_pulls_the_farthest_point_to_half_the_radius_once():
    module = RadialStretch(2).double()
    far = _at_radius(2, math.pi - 0.1)
    before = module.transform(far)
    module.initialise([_out_and_back(2)])
    torch.testing.assert_close(module.transform(far).norm(), torch.tensor(math.pi / 2, dtype=torch.float64))
    assert before.norm() > 3.0 and bool(module.initialised)
    weights = module.weights.detach().clone()
    module.initialise([_out_and_back(2, r_max=3.1)])
    assert torch.equal(module.weights, weights)  # a second fit keeps what the first learnt
    near = RadialStretch(2).double()
    untouched = near.weights.detach().clone()
    near.initialise([_out_and_back(2, start=0.5, r_max=1.0)])
    assert torch.equal(near.weights, untouched)  # data well inside the cover: nothing to move


def test_initialise_compresses_only_for_paths_that_move_outward_near_the_boundary():
    inward = torch.linspace(math.pi - 0.1, 0, 50, dtype=torch.float64)[:, None] * _at_radius(2, 1.0)
    wiggle = _out_and_back(2, start=math.pi - 0.14)  # out by 0.04 rad: below the excursion threshold
    inner_excursion = torch.cat([inward[:20], _out_and_back(2, start=1.0, r_max=2.2)])  # out only to 2.2
    assert outward_radius([inward]) == 0.0 and outward_radius([wiggle]) == 0.0
    assert outward_radius([inner_excursion]) == pytest.approx(2.2)
    for paths in ([inward], [wiggle], [inward, inner_excursion]):
        module = RadialStretch(2).double()
        untouched = module.weights.detach().clone()
        module.initialise(paths)
        assert torch.equal(module.weights, untouched) and bool(module.initialised)
    module = RadialStretch(2).double()
    module.initialise([inward, _out_and_back(2, start=2.4)])  # out from 2.4 to π − 0.1: past the midpoint 2.36
    torch.testing.assert_close(module.transform(inward[0]).norm(), torch.tensor(math.pi / 2, dtype=torch.float64))


@pytest.mark.parametrize("manifold", BALL_COVERS, indirect=True)
def test_stretched_bounded_flow_inverts_and_tends_to_the_identity_at_the_boundary(manifold, generator, perturb):
    chart = manifold.chart
    flow = perturb(BoundedFlow(chart, hidden=16, steps=4, stretch_units=8, seed=2).double(), generator, 1.0)
    flow.initialise([_out_and_back(chart.dim)])
    x = manifold.random_coords(64, generator)
    z, J = flow(x)
    torch.testing.assert_close(flow.inverse(z), x, atol=1e-8, rtol=0)
    auto = torch.autograd.functional.jacobian(flow.transform, x[0])
    torch.testing.assert_close(J[0], auto, atol=1e-9, rtol=1e-9)
    direction = x / x.norm(dim=-1, keepdim=True)
    near = [(math.pi - d) * direction for d in (1e-2, 1e-4, 1e-6)]
    gaps = [(flow.transform(x_near) - x_near).norm(dim=-1).max() for x_near in near]
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 1e-3
    assert torch.equal(flow.transform(4.0 * direction), 4.0 * direction)


def test_stretch_needs_a_ball_cover():
    with pytest.raises(ValueError, match="ball cover"):
        BoundedFlow(SE2Chart(radius=1.0), stretch_units=8)


def test_fit_starts_the_stretch_from_the_demonstrations_and_checkpoints_keep_it(tmp_path):
    chart = S2Chart()
    angles = _out_and_back(1)[:, 0]
    demo = torch.stack([torch.sin(angles), torch.zeros_like(angles), torch.cos(angles)], -1)
    goal = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
    field = StableVectorField(chart, BoundedFlow(chart, hidden=16, steps=2, stretch_units=8)).double()
    fit(field, [demo], goal, dt=0.01, iterations=0, progress=False)
    far = _at_radius(2, math.pi - 0.1)
    torch.testing.assert_close(field.flow.stretch.transform(far).norm(), torch.tensor(math.pi / 2, dtype=torch.float64))
    save_checkpoint(tmp_path / "s2.pt", field)
    loaded, _ = load_checkpoint(tmp_path / "s2.pt")
    x = demo[5:10]
    torch.testing.assert_close(loaded.double().velocity(x, goal), field.velocity(x, goal), atol=0, rtol=0)
    assert bool(loaded.flow.stretch.initialised)
