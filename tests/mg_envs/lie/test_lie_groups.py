"""Properties shared by SO(2), SE(2), SO(3), SE(3), plus group-specific checks.

Tangents and elements are drawn in three regimes: ``uniform`` (Haar elements,
angles in [0, π − 1e-3)), ``identity`` (angles 1e-9 … 1e-3) and ``pi`` (angles
π − [1e-8 … 1e-3]); ``zero`` adds exactly-zero tangents where gradients matter.
Hypothesis draws the seed; each example checks a batch of BATCH samples.
"""

import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mg_envs.lie import se2, se3, so2, so3

DTYPE = torch.float64
BATCH = 16
SETTINGS = settings(max_examples=15, deadline=None, database=None)
FEW = settings(max_examples=8, deadline=None, database=None)  # for the autograd-heavy tests
SEEDS = st.integers(0, 2**32 - 1)


@dataclass(frozen=True)
class Group:
    module: ModuleType
    dim: int  # tangent size
    rot_dim: int  # rotation part, stored last in the tangent
    point_dim: int

    @property
    def size(self) -> int:
        """Matrix size: point_dim for rotations, point_dim + 1 for rigid motions."""
        return self.point_dim + (self.dim > self.rot_dim)

    def __repr__(self) -> str:
        return self.module.__name__.rsplit(".", 1)[-1]


SO2, SE2, SO3, SE3 = Group(so2, 1, 1, 2), Group(se2, 3, 1, 2), Group(so3, 3, 3, 3), Group(se3, 6, 3, 3)
GROUPS = [SO2, SE2, SO3, SE3]
over_groups = pytest.mark.parametrize("group", GROUPS, ids=repr)
over_regimes = pytest.mark.parametrize("regime", ["uniform", "identity", "pi"])


def _log_uniform(g: torch.Generator, n: int, lo: float, hi: float) -> torch.Tensor:
    return 10 ** (lo + (hi - lo) * torch.rand(n, generator=g, dtype=DTYPE))


def angles(regime: str, g: torch.Generator, n: int = BATCH) -> torch.Tensor:
    if regime == "zero":
        return torch.zeros(n, dtype=DTYPE)
    if regime == "uniform":
        return (math.pi - 1e-3) * torch.rand(n, generator=g, dtype=DTYPE)
    if regime == "identity":
        return _log_uniform(g, n, -9, -3)
    return math.pi - _log_uniform(g, n, -8, -3)


def tangent(group: Group, regime: str, g: torch.Generator, n: int = BATCH) -> torch.Tensor:
    """(n, dim) tangents (ρ, φ) whose rotation angle ‖φ‖ follows ``regime``."""
    axis = torch.randn(n, group.rot_dim, generator=g, dtype=DTYPE)
    phi = angles(regime, g, n)[:, None] * axis / axis.norm(dim=-1, keepdim=True)
    rho = torch.randn(n, group.dim - group.rot_dim, generator=g, dtype=DTYPE)
    if regime in ("zero", "identity"):
        rho = rho * angles(regime, g, n)[:, None]
    return torch.cat([rho, phi], -1)


def element(group: Group, regime: str, g: torch.Generator, n: int = BATCH) -> torch.Tensor:
    if regime == "uniform":
        return group.module.random(n, generator=g)
    return group.module.exp(tangent(group, regime, g, n))


def generator(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def assert_relative(actual: torch.Tensor, expected: torch.Tensor, rtol: float, atol: float = 0.0) -> None:
    """‖actual − expected‖ ≤ rtol·‖expected‖ + atol per sample (norm over the last dim)."""
    err = torch.linalg.vector_norm(actual - expected, dim=-1)
    bound = rtol * torch.linalg.vector_norm(expected, dim=-1) + atol
    assert (err <= bound).all(), f"worst error {err.max():.3e}, bound there {bound[err.argmax()]:.3e}"


def assert_matrices(actual: torch.Tensor, expected: torch.Tensor, atol: float) -> None:
    torch.testing.assert_close(actual, expected, rtol=0.0, atol=atol)


def batch_jacobian(f, x: torch.Tensor) -> torch.Tensor:
    """(B, m, n) Jacobians of a map (B, n) → (B, m) acting sample-wise, by reverse mode."""
    x = x.detach().requires_grad_()
    y = f(x)
    rows = [torch.autograd.grad(y[:, k].sum(), x, retain_graph=True)[0] for k in range(y.shape[-1])]
    return torch.stack(rows, -2)


def eye(group: Group) -> torch.Tensor:
    return torch.eye(group.dim, dtype=DTYPE).expand(BATCH, -1, -1)


def matvec(m: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (m @ v[..., None])[..., 0]


# ---------------------------------------------------------------- exp / log


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_exp_log_round_trips(group, regime, seed):
    m, g = group.module, generator(seed)
    xi = tangent(group, regime, g)
    assert_relative(m.log(m.exp(xi)), xi, rtol=1e-12)
    T = element(group, regime, g)
    assert_matrices(m.exp(m.log(T)), T, atol=1e-13)


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_exp_is_matrix_exponential_of_hat(group, regime, seed):
    m = group.module
    xi = tangent(group, regime, generator(seed))
    assert torch.equal(m.vee(m.hat(xi)), xi)
    assert_matrices(m.exp(xi), torch.linalg.matrix_exp(m.hat(xi)), atol=1e-13)


# ---------------------------------------------------------------- group structure


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_adjoint_conjugates_exp(group, regime, seed):
    m, g = group.module, generator(seed)
    T = m.random(BATCH, generator=g)
    xi = tangent(group, regime, g)
    ad_xi = matvec(m.adjoint(T), xi)
    assert_matrices(m.compose(T, m.exp(xi)), m.compose(m.exp(ad_xi), T), atol=1e-13)
    # Conjugation multiplies O(1) entries: absolute error ~eps even for tiny ξ.
    assert_relative(m.log(m.compose(m.compose(T, m.exp(xi)), m.inverse(T))), ad_xi, rtol=1e-11, atol=1e-14)


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_compose_inverse_act(group, regime, seed):
    m, g = group.module, generator(seed)
    a, b, c = (element(group, regime, g) for _ in range(3))
    assert_matrices(m.compose(a, m.inverse(a)), m.identity(BATCH), atol=1e-14)
    assert_matrices(m.compose(m.compose(a, b), c), m.compose(a, m.compose(b, c)), atol=1e-14)
    p = torch.randn(BATCH, group.point_dim, generator=g, dtype=DTYPE)
    assert_relative(m.act(m.compose(a, b), p), m.act(a, m.act(b, p)), rtol=1e-14, atol=1e-14)
    homogeneous = torch.cat([p, torch.ones(BATCH, group.size - group.point_dim, dtype=DTYPE)], -1)
    assert_relative(m.act(a, p), matvec(a, homogeneous)[:, : group.point_dim], rtol=0.0, atol=1e-14)


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_distance_is_norm_of_relative_log(group, regime, seed):
    m, g = group.module, generator(seed)
    a = m.random(BATCH, generator=g)
    xi = tangent(group, regime, g)
    b = m.compose(a, m.exp(xi))
    # a⁻¹·(a·Exp(ξ)) multiplies O(1) entries: absolute error ~eps even for tiny ξ.
    torch.testing.assert_close(m.distance(a, b), xi.norm(dim=-1), rtol=1e-12, atol=1e-14)
    torch.testing.assert_close(m.distance(b, a), xi.norm(dim=-1), rtol=1e-12, atol=1e-14)


# ---------------------------------------------------------------- Jacobians


def _finite_difference(f, xi: torch.Tensor, h: float = 1e-5) -> torch.Tensor:
    """Central differences of f(xi, δ) in δ at 0, all steps in one batch: (B, m, n)."""
    steps = h * torch.eye(xi.shape[-1], dtype=DTYPE)[:, None, :]
    values = f(xi, torch.cat([steps, -steps]))
    forward, backward = values.chunk(2)
    return ((forward - backward) / (2 * h)).movedim(0, -1)


def _perturbations(m: ModuleType) -> dict:
    """Maps whose δ-derivative at 0 is each analytic Jacobian, keyed by its name."""
    exp, log, compose, inverse = m.exp, m.log, m.compose, m.inverse
    return {
        "left_jacobian": lambda xi, d: log(compose(exp(xi + d), inverse(exp(xi)))),
        "right_jacobian": lambda xi, d: log(compose(inverse(exp(xi)), exp(xi + d))),
        "left_jacobian_inverse": lambda xi, d: log(compose(exp(d), exp(xi))),
        "right_jacobian_inverse": lambda xi, d: log(compose(exp(xi), exp(d))),
    }


@over_groups
@over_regimes
@SETTINGS
@given(seed=SEEDS)
def test_jacobians_match_finite_differences(group, regime, seed):
    xi = tangent(group, regime, generator(seed))
    for name, f in _perturbations(group.module).items():
        if regime == "pi" and name.endswith("inverse"):
            continue  # Log(Exp(ξ)·Exp(±hδ)) wraps past π when ‖ξ‖ > π − h.
        scale = 1 + xi.norm(dim=-1)[:, None, None]
        analytic = getattr(group.module, name)(xi)
        assert_matrices(analytic / scale, _finite_difference(f, xi) / scale, atol=1e-9)


@over_groups
@pytest.mark.parametrize("regime", ["zero", "uniform", "identity", "pi"])
@FEW
@given(seed=SEEDS)
def test_jacobians_match_autograd_and_invert(group, regime, seed):
    m = group.module
    xi = tangent(group, regime, generator(seed))
    for name, f in _perturbations(m).items():
        exact = batch_jacobian(lambda d, f=f: f(xi, d), torch.zeros_like(xi))
        assert_matrices(getattr(m, name)(xi), exact, atol=1e-12 * (1 + xi.norm(dim=-1).max().item()))
    assert_matrices(m.left_jacobian(xi) @ m.left_jacobian_inverse(xi), eye(group), atol=1e-13)
    assert_matrices(m.right_jacobian(xi) @ m.right_jacobian_inverse(xi), eye(group), atol=1e-13)


# ---------------------------------------------------------------- autograd


def _weighted_grad(y: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    w = torch.linspace(-1, 1, y.numel(), dtype=y.dtype).reshape(y.shape)
    return torch.autograd.grad((w * y).sum(), x)[0]


@over_groups
@pytest.mark.parametrize("regime", ["zero", "identity", "pi"])
@FEW
@given(seed=SEEDS)
def test_gradients_are_finite_and_exact(group, regime, seed):
    m, g = group.module, generator(seed)
    xi = tangent(group, regime, g).requires_grad_()
    assert _weighted_grad(m.exp(xi), xi).isfinite().all()
    T = m.exp(xi).detach().requires_grad_()  # exactly the identity in the "zero" regime
    assert _weighted_grad(m.log(T), T).isfinite().all()
    assert _weighted_grad(m.distance(m.identity(BATCH), T), T).isfinite().all()
    assert _weighted_grad(m.distance(T, T), T).isfinite().all()
    a = m.random(BATCH, generator=g)
    b = m.compose(a, T).detach().requires_grad_()
    assert _weighted_grad(m.distance(a, b), b).isfinite().all()
    # d Log(Exp(ξ))/dξ = I also at 0 and near π: checks the Taylor branches' derivatives.
    assert_matrices(batch_jacobian(lambda x: m.log(m.exp(x)), xi), eye(group), atol=1e-12)


@over_groups
@over_regimes
def test_float32(group, regime):
    """The Taylor switch points follow the dtype: float32 stays accurate to a few eps."""
    m = group.module
    xi = tangent(group, regime, generator(0)).float().requires_grad_()
    # within float32's resolution of π (π − ‖φ‖ < 1e-5) Exp(ξ) and Exp of the other tangent of the
    # same half turn round to one matrix, so Log may return either (it did on an AMD EPYC host):
    # there only the matrices are compared
    resolved = math.pi - xi.detach()[:, group.dim - group.rot_dim :].double().norm(dim=-1) > 1e-5
    assert_relative(m.log(m.exp(xi))[resolved], xi[resolved], rtol=1e-6)
    assert_matrices(m.exp(m.log(m.exp(xi))), m.exp(xi), atol=2e-6)
    assert_matrices(m.left_jacobian(xi) @ m.left_jacobian_inverse(xi), eye(group).float(), atol=2e-6)
    assert _weighted_grad(m.log(m.exp(xi)), xi).isfinite().all()
    zero = torch.zeros_like(xi, requires_grad=True)
    assert _weighted_grad(m.log(m.exp(zero)), zero).isfinite().all()


@over_groups
def test_gradcheck_at_generic_points(group):
    m, g = group.module, generator(0)
    xi = tangent(group, "uniform", g, n=3).requires_grad_()
    a, b = (m.random(3, generator=g).requires_grad_() for _ in range(2))
    assert torch.autograd.gradcheck(m.exp, (xi,))
    assert torch.autograd.gradcheck(m.log, (b,))
    assert torch.autograd.gradcheck(m.distance, (a, b))


# ---------------------------------------------------------------- API


@over_groups
def test_identity_random_and_shapes(group):
    m, n = group.module, group.size
    assert torch.equal(m.identity((2, 3)), torch.eye(n, dtype=DTYPE).expand(2, 3, n, n))
    assert torch.equal(m.exp(torch.zeros(4, group.dim, dtype=DTYPE)), m.identity(4))
    assert m.random((), generator=generator(0)).shape == (n, n)
    T = m.random((5, 2), generator=generator(0), dtype=torch.float32)
    assert T.shape == (5, 2, n, n) and T.dtype == torch.float32
    assert m.log(T).shape == (5, 2, group.dim) and m.log(T).dtype == torch.float32
    assert m.adjoint(T).shape == (5, 2, group.dim, group.dim)
    assert m.act(T, torch.zeros(5, 2, group.point_dim)).shape == (5, 2, group.point_dim)


@over_groups
def test_wrong_shapes_raise(group):
    m = group.module
    bad = torch.zeros(4, group.dim + 1, dtype=DTYPE)
    for f in (m.exp, m.hat, m.left_jacobian, m.right_jacobian, m.left_jacobian_inverse, m.right_jacobian_inverse):
        with pytest.raises(ValueError, match=rf"\(\.\.\., {group.dim}\)"):
            f(bad)
    with pytest.raises(ValueError, match="must have shape"):
        m.log(torch.zeros(4, 5, 5, dtype=DTYPE))
    with pytest.raises(ValueError, match="points"):
        m.act(m.identity(4), torch.zeros(4, group.point_dim + 1, dtype=DTYPE))


@over_groups
def test_random_is_haar(group):
    """Haar angle statistics: E|θ| = π/2 on SO(2); density (1 − cos θ)/π, E θ = π/2 + 2/π on SO(3)."""
    m, rigid = group.module, group.dim > group.rot_dim
    T = m.random(40_000, generator=generator(1), **({"scale": 2.0} if rigid else {}))
    angle = m.log(T)[:, -group.rot_dim :].norm(dim=-1)
    expected = math.pi / 2 if group.rot_dim == 1 else math.pi / 2 + 2 / math.pi
    assert abs(angle.mean().item() - expected) < 0.015
    if rigid:
        t = m.translation(T)
        assert t.abs().max() <= 2.0 and t.abs().max() > 1.99 and t.mean(0).abs().max() < 0.03


@pytest.mark.parametrize("group", [SE2, SE3], ids=repr)
def test_split_distance_and_helpers(group):
    m, so, g = group.module, (so2 if group is SE2 else so3), generator(2)
    a, b = m.random(BATCH, generator=g), m.random(BATCH, generator=g)
    R, t = m.rotation(a), m.translation(a)
    assert torch.equal(m.from_rotation_translation(R, t), a)
    position, rotation = m.split_distance(a, b)
    torch.testing.assert_close(position, (t - m.translation(b)).norm(dim=-1), rtol=0.0, atol=0.0)
    angle = so.log(R.transpose(-1, -2) @ m.rotation(b)).norm(dim=-1)
    torch.testing.assert_close(rotation, angle, rtol=0.0, atol=4e-15)


# ---------------------------------------------------------------- SO(3) at exactly π


def test_so3_log_at_exactly_pi():
    axes = torch.cat(
        [torch.eye(3, dtype=DTYPE), -torch.eye(3, dtype=DTYPE), torch.randn(10, 3, generator=generator(4), dtype=DTYPE)]
    )
    axes = axes / axes.norm(dim=-1, keepdim=True)
    R = so3.exp(math.pi * axes).requires_grad_()
    phi = so3.log(R)
    torch.testing.assert_close(phi.norm(dim=-1), torch.full((16,), math.pi, dtype=DTYPE), rtol=1e-15, atol=0.0)
    torch.testing.assert_close(phi.abs(), (math.pi * axes).abs(), rtol=0.0, atol=1e-14)
    assert_matrices(so3.exp(phi), R.detach(), atol=4e-15)
    assert _weighted_grad(phi, R).isfinite().all()


# ---------------------------------------------------------------- pinocchio cross-check


@pytest.mark.parametrize("regime", ["uniform", "identity", "pi"])
@FEW
@given(seed=SEEDS)
def test_so3_se3_match_pinocchio(regime, seed):
    g = generator(seed)
    xi = tangent(SE3, regime, g)
    T = se3.exp(xi)
    R = se3.rotation(T)
    phi = so3.log(R)
    J_r, J_r_inv, log6 = so3.right_jacobian(xi[:, 3:]), so3.right_jacobian_inverse(phi), se3.log(T)
    for i, (v, w) in enumerate(zip(xi[:, :3].numpy(), xi[:, 3:].numpy(), strict=True)):
        Ri = R[i].numpy()
        np.testing.assert_allclose(T[i].numpy(), pin.exp6(pin.Motion(v, w)).homogeneous, rtol=0, atol=1e-12)
        np.testing.assert_allclose(log6[i].numpy(), pin.log6(pin.SE3(T[i].numpy())).vector, rtol=0, atol=1e-10)
        np.testing.assert_allclose(Ri, pin.exp3(w), rtol=0, atol=1e-14)
        np.testing.assert_allclose(phi[i].numpy(), pin.log3(Ri), rtol=0, atol=1e-10)
        np.testing.assert_allclose(J_r[i].numpy(), pin.Jexp3(w), rtol=0, atol=1e-12)
        # pinocchio's small-angle branches are off by up to 2e-9 (Jlog3) and 3e-8 (Jexp6) for
        # θ ~ 1e-4 … 1e-2; ours agree with autograd to 1e-12 there (test_jacobians_match_autograd...).
        if np.linalg.norm(w) > 0.1:
            np.testing.assert_allclose(J_r_inv[i].numpy(), pin.Jlog3(Ri), rtol=0, atol=1e-10)
            np.testing.assert_allclose(
                se3.right_jacobian(xi[i]).numpy(), pin.Jexp6(pin.Motion(v, w)), rtol=0, atol=1e-10
            )
