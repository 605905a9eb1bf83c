"""The shared coefficients against 120-digit mpmath, in float64 and float32, with derivatives."""

import math

import mpmath as mp
import numpy as np
import pytest
import torch

from mg_envs.lie import _taylor

mp.mp.dps = 120

# name → (implementation of t2 = θ², reference in θ, value at θ = 0, d/d(θ²) at θ = 0)
COEFFICIENTS = {
    "sinc": (_taylor.sinc, lambda t: mp.sin(t) / t, 1.0, -1 / 6),
    "versinc": (_taylor.versinc, lambda t: (1 - mp.cos(t)) / t**2, 1 / 2, -1 / 24),
    "sinc_residual": (_taylor.sinc_residual, lambda t: (t - mp.sin(t)) / t**3, 1 / 6, -1 / 120),
    "half_cot": (_taylor.half_cot, lambda t: t / 2 * mp.cot(t / 2), 1.0, -1 / 12),
    "cot_residual": (_taylor.cot_residual, lambda t: (1 - t / 2 * mp.cot(t / 2)) / t**2, 1 / 12, 1 / 720),
    "q3": (_taylor.q3, lambda t: (t**2 + 2 * mp.cos(t) - 2) / (2 * t**4), 1 / 24, -1 / 720),
    "q4": (_taylor.q4, lambda t: (2 * t - 3 * mp.sin(t) + t * mp.cos(t)) / (2 * t**5), 1 / 120, -1 / 2520),
}
over_coefficients = pytest.mark.parametrize("name", list(COEFFICIENTS))
# 1e-9 … 3 rad, densest around the float64 and float32 switch points; θ ≤ 3 keeps sin θ well conditioned.
THETAS = np.unique(np.concatenate([np.logspace(-9, math.log10(3), 60), np.linspace(0.3, 2.0, 40)]))


def reference(f, t2: torch.Tensor) -> np.ndarray:
    """f at the exact θ = √t2 of each (rounded) input."""
    return np.array([float(f(mp.sqrt(mp.mpf(float(s))))) for s in t2.double()])


@over_coefficients
@pytest.mark.parametrize(("dtype", "rtol"), [(torch.float64, 2e-14), (torch.float32, 2e-6)])
def test_values_match_mpmath(name, dtype, rtol):
    f, ref, at_zero, _ = COEFFICIENTS[name]
    t2 = torch.tensor(THETAS**2, dtype=dtype)
    np.testing.assert_allclose(f(t2).double().numpy(), reference(ref, t2), rtol=rtol, atol=0)
    assert f(torch.zeros(1, dtype=dtype)).item() == pytest.approx(at_zero, rel=torch.finfo(dtype).eps)


@over_coefficients
def test_derivatives_match_mpmath_and_are_finite_at_zero(name):
    f, ref, _, slope_at_zero = COEFFICIENTS[name]
    t2 = torch.tensor(np.concatenate([[0.0], THETAS[::4] ** 2]), requires_grad=True)
    (grad,) = torch.autograd.grad(f(t2).sum(), t2)
    expected = [slope_at_zero] + [float(mp.diff(lambda s: ref(mp.sqrt(s)), mp.mpf(float(s)))) for s in t2.detach()[1:]]
    np.testing.assert_allclose(grad.numpy(), expected, rtol=1e-10, atol=0)
    for dtype in (torch.float32, torch.float64):
        zero = torch.zeros(1, dtype=dtype, requires_grad=True)
        assert torch.autograd.grad(f(zero).sum(), zero)[0].isfinite().all()


def test_theta_over_sin():
    theta = torch.tensor(np.concatenate([THETAS, math.pi - np.logspace(-8, -1, 10)]))
    sin, cos = torch.sin(theta), torch.cos(theta)
    expected = [float(mp.mpf(float(t)) / mp.sin(mp.mpf(float(t)))) for t in theta]
    np.testing.assert_allclose(_taylor.theta_over_sin(sin**2, cos).numpy(), expected, rtol=1e-14, atol=0)
    sin2 = torch.zeros(1, dtype=torch.float64, requires_grad=True)
    value = _taylor.theta_over_sin(sin2, torch.ones(1, dtype=torch.float64))
    assert value.item() == 1.0
    assert torch.autograd.grad(value.sum(), sin2)[0].item() == pytest.approx(1 / 6, rel=1e-15)
