"""``mg_envs.lie.numpy_fast`` agrees with the torch functions it copies (float64).

Samples cover the regimes where the formulas differ most: steps of length 0, 1e-12 … 1e-3,
up to π, π − [1e-9 … 1e-3] and beyond π (with normal velocity components); point pairs near
each other and near antipodes; rotation angles 0, near 0, uniform, near π and π.
"""

import math
import subprocess
import sys

import mujoco
import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mg_envs.lie import numpy_fast, s2, so3

DTYPE = torch.float64
N = 500
DT = 0.01
SETTINGS = settings(max_examples=10, deadline=None, database=None)
SEEDS = st.integers(0, 2**32 - 1)
EPS = np.finfo(np.float64).eps


def random_points(n, seed):
    return s2.random((n,), generator=torch.Generator().manual_seed(seed)).numpy()


def lengths(u: torch.Tensor, near_zero: float, near_pi: float, beyond: float) -> torch.Tensor:
    """Lengths in five regimes from uniform u (n,): 0, [near_zero, 1), [0, π), π − [near_pi, 1), [0, beyond)."""
    k = len(u) // 5
    return torch.cat([
        torch.zeros(k, dtype=u.dtype), 10 ** (math.log10(near_zero) * (1 - u[k:2 * k])), math.pi * u[2 * k:3 * k],
        math.pi - 10 ** (math.log10(near_pi) * (1 - u[3 * k:4 * k])), beyond * u[4 * k:],
    ])  # fmt: skip


def unit_tangents(x: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    t = s2.project_tangent(x, torch.randn(x.shape, generator=g, dtype=DTYPE))
    t = s2.project_tangent(x, t / t.norm(dim=-1, keepdim=True))  # tangent to ~eps (see test_lie_s2)
    return t / t.norm(dim=-1, keepdim=True)


def step_sample(seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Points x (N, 3) and ambient velocities v whose steps DT·‖P_x v‖ follow the regimes."""
    g = torch.Generator().manual_seed(seed)
    x = s2.random(N, generator=g)
    length = lengths(torch.rand(N, generator=g, dtype=DTYPE), 1e-12, 1e-9, 3 * math.pi)
    normal = 50 * torch.randn(N, 1, generator=g, dtype=DTYPE)  # dropped by the projection
    return x, length[:, None] * unit_tangents(x, g) / DT + normal * x


@SETTINGS
@given(seed=SEEDS)
def test_s2_step_is_s2_step_in_torch(seed):
    x, v = step_sample(seed)
    expected = s2.step(x, v, DT).numpy()
    np.testing.assert_allclose(numpy_fast.s2_step(x.numpy(), v.numpy(), DT), expected, rtol=0, atol=1e-14)
    for i in range(0, N, 23):  # the one-point (scalar) path
        np.testing.assert_allclose(numpy_fast.s2_step(x[i].numpy(), v[i].numpy(), DT), expected[i], rtol=0, atol=1e-14)


def test_s2_step_is_the_geodesic_exponential_of_the_projected_velocity():
    rng = np.random.default_rng(0)
    x = random_points(200, 1)
    v = rng.normal(size=(200, 3)) * rng.choice([0.0, 1e-9, 1.0, 50.0], size=(200, 1))
    dt = 0.01
    expected = s2.exp(torch.from_numpy(x), s2.project_tangent(torch.from_numpy(x), torch.from_numpy(v)) * dt)
    np.testing.assert_allclose(numpy_fast.s2_step(x, v, dt), expected.numpy(), atol=2e-15)
    for i in range(0, 200, 17):  # the one-point path agrees with the batched one
        np.testing.assert_allclose(numpy_fast.s2_step(x[i], v[i], dt), expected[i].numpy(), atol=2e-15)
    # a tangent velocity moves the point dt * |v| along the great circle; a normal one not at all
    tangent = s2.project_tangent(torch.from_numpy(x), torch.from_numpy(v)).numpy()
    moved = numpy_fast.s2_distance(x, numpy_fast.s2_step(x, tangent, dt))
    np.testing.assert_allclose(moved, np.minimum(dt * np.linalg.norm(tangent, axis=-1), np.pi), atol=1e-12)
    np.testing.assert_array_equal(numpy_fast.s2_step(x[0], 3.0 * x[0], dt), x[0])


def test_s2_step_stays_on_the_sphere_for_1e5_steps():
    rng = np.random.default_rng(1)
    x = random_points(1, 2)[0]
    velocities = rng.uniform(-6.0, 6.0, size=(100_000, 3))
    for v in velocities:
        x = numpy_fast.s2_step(x, v, 0.01)
    assert abs(np.linalg.norm(x) - 1.0) < 1e-9


@SETTINGS
@given(seed=SEEDS)
def test_s2_distance_is_s2_distance_in_torch(seed):
    g = torch.Generator().manual_seed(seed)
    x = s2.random(N, generator=g)
    y = s2.exp(x, lengths(torch.rand(N, generator=g, dtype=DTYPE), 1e-12, 1e-9, math.pi)[:, None] * unit_tangents(x, g))
    y = torch.cat([y[: N // 2], -y[N // 2 :]])  # pairs near each other and near antipodes, both exact
    distance, xn = numpy_fast.s2_distance, x.numpy()
    np.testing.assert_allclose(distance(xn, y.numpy()), s2.distance(x, y).numpy(), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(distance(xn, xn), 0.0)
    np.testing.assert_array_equal(distance(xn, -xn), np.pi)
    # a single point broadcasts against a batch, lists are accepted
    np.testing.assert_array_equal(distance(xn, xn[0]), distance(xn, np.tile(xn[0], (N, 1))))
    assert distance([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]) == np.pi / 2


def quaternion_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (..., 4) in (w, x, y, z) order."""
    pw, pv, qw, qv = p[..., :1], p[..., 1:], q[..., :1], q[..., 1:]
    w = pw * qw - (pv * qv).sum(-1, keepdims=True)
    return np.concatenate([w, pw * qv + qw * pv + np.cross(pv, qv)], -1)


@SETTINGS
@given(seed=SEEDS)
def test_quaternion_angle_is_the_so3_distance(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(N, 4))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    theta = lengths(torch.from_numpy(rng.uniform(size=N)), 1e-12, 1e-12, math.pi).numpy()
    theta[-5:] = np.pi
    axis = rng.normal(size=(N, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    relative = np.concatenate([np.cos(theta / 2)[:, None], np.sin(theta / 2)[:, None] * axis], -1)
    b = quaternion_product(a, relative)
    b *= rng.choice([-1.0, 1.0], size=(N, 1)) / np.linalg.norm(b, axis=-1, keepdims=True)  # q and -q: one rotation
    Ra, Rb = so3.from_quaternion(torch.from_numpy(a)), so3.from_quaternion(torch.from_numpy(b))
    for i in range(0, N, 50):  # the reference's quaternion convention is MuJoCo's
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, b[i])
        np.testing.assert_allclose(Rb[i].numpy().ravel(), mat, rtol=0, atol=1e-15)
    expected = so3.distance(Ra, Rb).numpy()
    np.testing.assert_allclose(expected, theta, rtol=0, atol=1e-14)  # the torch reference is exact
    # 2·arccos(|a·b|) amplifies the few-ulp rounding of a·b by 2/sin(θ/2), and as √ near θ = 0
    # (≤ ~5e-8 there): the copy matches to 1e-12 from θ ≈ 0.01 rad on.
    err = np.abs(numpy_fast.quaternion_angle(a, b) - expected)
    bound = 1e-14 + np.minimum(16 * EPS / np.sin(expected / 2).clip(1e-300), 8 * math.sqrt(EPS))
    assert (err <= bound).all(), (err / bound).max()
    assert err[expected > 0.01].max() <= 1e-12
    assert (numpy_fast.quaternion_angle(a, -a) <= 8 * math.sqrt(EPS)).all()


def test_numpy_fast_does_not_import_torch():
    """The env hot loops import it without paying for torch (checked in a fresh interpreter)."""
    code = "import sys, mg_envs.lie.numpy_fast; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


@SETTINGS
@given(SEEDS)
def test_so3_exp_equals_torchs_for_angles_from_zero_to_pi(seed):
    generator = torch.Generator().manual_seed(seed)
    axis = torch.randn(N, 3, generator=generator, dtype=DTYPE)
    axis = axis / axis.norm(dim=-1, keepdim=True)
    small = torch.logspace(-12, -3, 45, dtype=DTYPE)
    uniform = torch.rand(N - 100, generator=generator, dtype=DTYPE) * math.pi
    ends = [torch.zeros(5, dtype=DTYPE), torch.full((5,), math.pi, dtype=DTYPE)]
    angles = torch.cat([ends[0], small, uniform, math.pi - small, ends[1]])
    phis = angles[:, None] * axis
    expected = so3.exp(phis).numpy()
    found = np.stack([numpy_fast.so3_exp(phi) for phi in phis.numpy()])
    # the products of phi^ sum in another order than torch's: up to 7 eps in 150,000 random rotations
    np.testing.assert_allclose(found, expected, rtol=0, atol=16 * EPS)
