"""Lipschitz-bounded networks: tanh MLPs with an analytic input Jacobian and, optionally, a
certified Lipschitz bound (the bounded flows of `mg_policies.iflow` are built from them).

With ``lipschitz=True`` the output layer is divided by max(1, Πᵢ s(Wᵢ)), s(W) the
Schatten-2ᵏ norm (Σⱼ σⱼ^p)^{1/p}, p = 2ᵏ, an upper bound of the spectral norm σ₁ for ANY W
(equality at rank one); tanh being 1-Lipschitz, the network is then 1-Lipschitz. Dividing the
product rather than each layer leaves the hidden layers free to be steep (sharp features),
which fits LASA markedly better at the same bound. Power iteration
(``torch.nn.utils.parametrizations.spectral_norm``) approaches σ₁ from below, which certifies
nothing, and an exact SVD costs 2-20 ms per 128×128 matrix on these CPUs. s(W) comes from the
Gram matrix G by k − 1 repeated squarings with traces renormalised to 1 (σ₁² = λ_max(G) ≤
tr(G^{p/2})^{2/p}); k = 5 gives p = 32, within 128^{1/32} ≈ 1.16 of σ₁ in the worst case (all
singular values equal) and within ~2 % for random or trained matrices.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

SQUARINGS = 5


def spectral_bound(W: torch.Tensor, squarings: int = SQUARINGS) -> torch.Tensor:
    """Schatten-2^squarings norm of W: an upper bound of its largest singular value."""
    tiny = torch.finfo(W.dtype).tiny
    peak = W.detach().abs().max().clamp_min(tiny)  # s(W) = peak·s(W/peak): no overflow in G
    W = W / peak
    G = W @ W.T if W.shape[0] <= W.shape[1] else W.T @ W
    trace = G.diagonal().sum().clamp_min(tiny)
    log_trace, G = trace.log(), G / trace  # tr(Gram^(2^j)) = exp(log_trace), tr(G) = 1
    for j in range(1, squarings):
        square_trace = (G * G).sum().clamp_min(tiny)  # tr(G²) for symmetric G
        log_trace = 2 * log_trace + square_trace.log()
        if j < squarings - 1:
            G = (G @ G) / square_trace
    return peak * torch.exp(log_trace / 2**squarings)


class TanhMLP(nn.Module):
    """x ↦ W_L tanh(… tanh(W_1 x + b_1) …) + b_L for sizes (n_in, h_1, …, n_out).

    Weights are drawn from an explicit generator (``seed``), uniform in ±1/√fan_in like
    ``nn.Linear``; ``zero_last`` zeroes the output layer (an exact zero map at start).
    ``lipschitz=True`` makes the map 1-Lipschitz for any weights (module docstring).
    """

    def __init__(self, sizes: list[int], *, lipschitz: bool = False, zero_last: bool = False, seed: int = 0):
        super().__init__()
        generator = torch.Generator().manual_seed(seed)
        self.lipschitz = lipschitz
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            bound = 1 / math.sqrt(fan_in)
            scale = 0.0 if zero_last and i == len(sizes) - 2 else bound
            self.weights.append(nn.Parameter((2 * torch.rand(fan_out, fan_in, generator=generator) - 1) * scale))
            self.biases.append(nn.Parameter((2 * torch.rand(fan_out, generator=generator) - 1) * scale))

    def effective(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """The (W, b) pairs the map uses; with ``lipschitz`` the product of the spectral norms is ≤ 1."""
        params = list(zip(self.weights, self.biases))
        if self.lipschitz:
            bound = torch.stack([spectral_bound(W) for W in self.weights]).prod().clamp_min(1.0)
            W, b = params[-1]
            params[-1] = W / bound, b / bound
        return params

    @staticmethod
    def apply_params(params, x: torch.Tensor, jacobian: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(y, ∂y/∂x) for inputs (..., n_in); the Jacobian (..., n_out, n_in) is None unless asked."""
        J = None
        last = len(params) - 1
        for i, (W, b) in enumerate(params):
            x = F.linear(x, W, b)
            if jacobian:
                J = W if J is None else W @ J
            if i < last:
                x = torch.tanh(x)
                if jacobian:
                    J = (1 - x * x)[..., None] * J
        if jacobian:
            J = J.expand(*x.shape, J.shape[-1])
        return x, J

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.apply_params(self.effective(), x, jacobian=False)[0]
