"""S²: exp/log, distance, tangent basis and the exp_coords Jacobian.

Tangent lengths are drawn in regimes ``uniform`` ([0, π − 1e-3)), ``identity``
(1e-9 … 1e-3) and ``antipode`` (π − [1e-6 … 1e-3]).
"""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mg_envs.lie import s2

DTYPE = torch.float64
BATCH = 32
SETTINGS = settings(max_examples=25, deadline=None, database=None)
SEEDS = st.integers(0, 2**32 - 1)
over_regimes = pytest.mark.parametrize("regime", ["uniform", "identity", "antipode"])
SOUTH = torch.tensor([0.0, 0.0, -1.0], dtype=DTYPE)


def sample(regime: str, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Points x (B, 3) and tangents v at x (B, 3) whose lengths follow ``regime``."""
    g = torch.Generator().manual_seed(seed)
    x = s2.random(BATCH, generator=g)
    direction = s2.project_tangent(x, torch.randn(BATCH, 3, generator=g, dtype=DTYPE))
    # A Gaussian nearly parallel to x leaves a short remainder whose x-component, ~eps·‖randn‖,
    # is large relative to it: a second projection of the unit remainder makes it tangent to ~eps.
    direction = s2.project_tangent(x, direction / direction.norm(dim=-1, keepdim=True))
    u = torch.rand(BATCH, generator=g, dtype=DTYPE)
    length = {
        "uniform": (math.pi - 1e-3) * u,
        "identity": 10 ** (-9 + 6 * u),
        "antipode": math.pi - 10 ** (-6 + 3 * u),
    }[regime]
    return x, length[:, None] * direction / direction.norm(dim=-1, keepdim=True)


def near_south_pole(seed: int) -> torch.Tensor:
    """Points 1e-9 … 1e-3 rad from −e_z, the pole where the tangent basis is singular."""
    x, v = sample("identity", seed)
    return s2.exp(SOUTH.expand_as(x), s2.project_tangent(SOUTH.expand_as(x), v))


def assert_close(actual, expected, atol, rtol=0.0):
    torch.testing.assert_close(actual, expected, rtol=rtol, atol=atol)


@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_exp_log_round_trip(regime, seed):
    x, v = sample(regime, seed)
    y = s2.exp(x, v)
    assert_close(y.norm(dim=-1), torch.ones(BATCH, dtype=DTYPE), atol=1e-12)
    # Unit vectors resolve y only to ~eps absolute, so log recovers v to ~eps absolute; near the
    # antipode its direction comes from w = y − (x·y)x with ‖w‖ ≥ 1e-6, i.e. ~eps/1e-6 relative.
    v_back = s2.log(x, y)
    err = (v_back - v).norm(dim=-1)
    assert (err <= (1e-9 if regime == "antipode" else 1e-12) * v.norm(dim=-1) + 1e-15).all(), err.max()
    assert_close((v_back * x).sum(-1), torch.zeros(BATCH, dtype=DTYPE), atol=5e-15)
    assert_close(s2.exp(x, v_back), y, atol=5e-15)
    assert_close(s2.distance(x, y), v.norm(dim=-1), atol=5e-15, rtol=1e-12)


@SETTINGS
@given(seed=SEEDS)
def test_log_norm_is_arccos(seed):
    x, v = sample("uniform", seed)
    y = s2.exp(x, v)
    err = (s2.log(x, y).norm(dim=-1) - torch.arccos((x * y).sum(-1))).abs()
    eps = torch.finfo(DTYPE).eps
    assert (err <= 1e-12 + 4 * eps / v.norm(dim=-1).sin()).all()  # arccos amplifies rounding by 1/sin θ


def test_log_at_exact_antipode_is_finite():
    x = torch.cat([s2.random(8, generator=torch.Generator().manual_seed(0)), SOUTH[None], -SOUTH[None]])
    v = s2.log(x, -x)
    assert v.isfinite().all()
    assert_close(v.norm(dim=-1), torch.full((10,), math.pi, dtype=DTYPE), atol=5e-15)
    assert_close(s2.exp(x, v), -x, atol=5e-15)
    assert_close(s2.log(x, x), torch.zeros_like(x), atol=5e-15)


@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_step_is_exp_of_the_projected_velocity(regime, seed):
    x, v = sample(regime, seed)
    normal = torch.randn(BATCH, 1, generator=torch.Generator().manual_seed(seed), dtype=DTYPE) * x
    dt = 0.01
    y = s2.step(x, (v + normal) / dt, dt)  # the normal part is dropped
    assert_close(y, s2.exp(x, v), atol=5e-15)
    assert_close(s2.distance(x, y), v.norm(dim=-1), atol=5e-15, rtol=1e-12)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_step_keeps_points_on_the_sphere(dtype):
    g = torch.Generator().manual_seed(4)
    x = s2.random(64, generator=g, dtype=dtype)
    for _ in range(5_000):  # up to ~0.1 rad per step, the S² env's largest
        x = s2.step(x, 6 * (2 * torch.rand(64, 3, generator=g, dtype=dtype) - 1), 0.01)
    error = (x.norm(dim=-1) - 1).abs().max()
    assert error <= 4 * torch.finfo(dtype).eps
    assert x.dtype == dtype and x.shape == (64, 3)


@pytest.mark.parametrize("where", ["uniform", "south_pole"])
@SETTINGS
@given(seed=SEEDS)
def test_tangent_basis_is_orthonormal_right_handed_and_tangent(where, seed):
    x = s2.random(BATCH, generator=torch.Generator().manual_seed(seed)) if where == "uniform" else near_south_pole(seed)
    x = torch.cat([x, SOUTH[None], -SOUTH[None]])
    E = s2.tangent_basis(x)
    assert_close(E.transpose(-1, -2) @ E, torch.eye(2, dtype=DTYPE).expand(len(x), 2, 2), atol=5e-15)
    assert_close((x[:, :, None] * E).sum(-2), torch.zeros(len(x), 2, dtype=DTYPE), atol=5e-15)
    assert_close(torch.cross(E[..., 0], E[..., 1], dim=-1), x, atol=5e-15)


@SETTINGS
@given(seed=SEEDS)
def test_tangent_basis_is_smooth_away_from_south_pole(seed):
    g = torch.Generator().manual_seed(seed)
    x = s2.random(BATCH, generator=g)
    x = x[x[:, 2] > -0.9]
    x_near = s2.exp(x, s2.project_tangent(x, 1e-6 * torch.randn(x.shape, generator=g, dtype=DTYPE)))
    step = (x_near - x).norm(dim=-1)
    change = (s2.tangent_basis(x_near) - s2.tangent_basis(x)).flatten(1).norm(dim=-1)
    assert (change <= 20 * step).all()  # Lipschitz: |∂E/∂x| ≤ ~2/(1 + z) ≤ 20 for z > −0.9


@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_coordinates_and_their_jacobian(regime, seed):
    x, v = sample(regime, seed)
    u = s2.log_coords(x, s2.exp(x, v))
    assert_close(s2.exp_coords(x, u), s2.exp(x, v), atol=1e-13)
    assert_close(s2.log_coords(x, s2.exp_coords(x, u)), u, atol=1e-9 if regime == "antipode" else 1e-12)
    J = s2.exp_coords_jacobian(x, u)
    h = 1e-6
    steps = h * torch.eye(2, dtype=DTYPE)
    fd = torch.stack([(s2.exp_coords(x, u + e) - s2.exp_coords(x, u - e)) / (2 * h) for e in steps], -1)
    assert_close(J, fd, atol=1e-9)
    u = u.detach().requires_grad_()
    y = s2.exp_coords(x, u)
    exact = torch.stack([torch.autograd.grad(y[:, k].sum(), u, retain_graph=True)[0] for k in range(3)], -2)
    assert_close(J, exact, atol=1e-14)


def test_project_tangent_and_random():
    g = torch.Generator().manual_seed(3)
    x = s2.random(50_000, generator=g)
    assert x.dtype == DTYPE and x.shape == (50_000, 3)
    assert_close(x.norm(dim=-1), torch.ones(50_000, dtype=DTYPE), atol=5e-15)
    assert x.mean(0).abs().max() < 0.015 and ((x**2).mean(0) - 1 / 3).abs().max() < 0.01
    p = s2.project_tangent(x, torch.randn(50_000, 3, generator=g, dtype=DTYPE))
    assert_close((p * x).sum(-1), torch.zeros(50_000, dtype=DTYPE), atol=5e-15)
    assert_close(s2.project_tangent(x, p), p, atol=5e-15)


@pytest.mark.parametrize("regime", ["identity", "antipode"])
def test_gradients_are_finite(regime):
    x, v = sample(regime, 0)
    y = s2.exp(x, v)
    zero = torch.zeros_like(v)
    for tangent in (v, zero):
        tangent = tangent.clone().requires_grad_()
        assert torch.autograd.grad(s2.exp(x, tangent).sum(), tangent)[0].isfinite().all()
    for target in (y, x.clone()):
        target = target.clone().requires_grad_()
        assert torch.autograd.grad(s2.log(x, target).sum(), target)[0].isfinite().all()
        assert torch.autograd.grad(s2.distance(x, target).sum(), target)[0].isfinite().all()


def test_gradcheck():
    x, v = sample("uniform", 1)
    x, v = x[:4], v[:4].requires_grad_()
    y = s2.exp(x, v).detach().requires_grad_()
    assert torch.autograd.gradcheck(lambda t: s2.exp(x, t), (v,))
    assert torch.autograd.gradcheck(lambda t: s2.log(x, t), (y,))
    assert torch.autograd.gradcheck(lambda t: s2.distance(x, t), (y,))


def test_wrong_shapes_raise():
    x = torch.zeros(4, 3, dtype=DTYPE)
    with pytest.raises(ValueError, match=r"v must have shape \(\.\.\., 3\)"):
        s2.exp(x, torch.zeros(4, 2, dtype=DTYPE))
    with pytest.raises(ValueError, match=r"u must have shape \(\.\.\., 2\)"):
        s2.exp_coords_jacobian(x, torch.zeros(4, 3, dtype=DTYPE))
    with pytest.raises(ValueError, match=r"x must have shape \(\.\.\., 3\)"):
        s2.tangent_basis(torch.zeros(4, 4, dtype=DTYPE))
    with pytest.raises(ValueError, match=r"v must have shape \(\.\.\., 3\)"):
        s2.step(x, torch.zeros(4, 2, dtype=DTYPE), 0.01)


def test_distance_broadcasts_a_single_point_against_a_batch():
    x = s2.random(5, generator=torch.Generator().manual_seed(3))
    assert_close(s2.distance(x, SOUTH), s2.distance(x, SOUTH.expand(5, 3)), atol=0)
