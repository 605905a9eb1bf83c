"""Denoising score matching on SE(3) (thesis Eqs. 5.3-5.5).

The Lie-group Gaussian q(Ĥ | H, σ) ∝ exp(−‖Log(H⁻¹ Ĥ)‖² / 2σ²) (Eq. 5.3, Σ = σ² I) is sampled
as Ĥ = H Exp(ε), ε ~ N(0, σ² I) (Eq. 5.4). Scores are derivatives by the *left* perturbation,
D f(Ĥ)/DĤ = ∂f(Exp(ξ) Ĥ)/∂ξ at ξ = 0, the convention of the Langevin sampler (Eq. 5.6,
`mg_policies.common.langevin`), so the learnt score is the sampler's step direction. For the
Gaussian, with ε = Log(H⁻¹ Ĥ),

    H⁻¹ Exp(ξ) Ĥ = Exp(ε) Exp(Ad(Ĥ⁻¹) ξ),   Log(Exp(ε) Exp(η)) = ε + J_r⁻¹(ε) η + O(η²),

so the target of Eq. 5.5 is D log q / DĤ = −Ad(Ĥ⁻¹)ᵀ J_r⁻ᵀ(ε) ε / σ² (`gaussian_score`); the
tests check it against autograd through Log.

The diffusion runs in *diffusion coordinates*: the pose's translation in units of
`LENGTH_UNIT` = 1/8 m, the authors' scale (their dataset multiplies metres by 8). The tangent's
translation and rotation then share one noise schedule sensibly: σ from 0.03 to 0.74 is 4 mm to
9 cm of translation beside 0.03 to 0.74 rad of rotation (in metres the finest level would be
3 cm, too coarse to place a 7 cm-wide jaw). `to_diffusion` and `to_metres` convert.
"""

from __future__ import annotations

import torch

from mg_envs.lie import se3

LENGTH_UNIT = 0.125  # m: one unit of translation in diffusion coordinates (module docstring)


def to_diffusion(H: torch.Tensor) -> torch.Tensor:
    """Poses (..., 4, 4) in metres -> diffusion coordinates (translation / LENGTH_UNIT)."""
    scaled = H.clone()
    scaled[..., :3, 3] = H[..., :3, 3] / LENGTH_UNIT
    return scaled


def to_metres(H: torch.Tensor) -> torch.Tensor:
    """Poses (..., 4, 4) in diffusion coordinates -> metres; differentiable (the score of a
    metre-pose energy in diffusion coordinates is taken through it)."""
    scale = torch.ones(H.shape[-2:], dtype=H.dtype, device=H.device)
    scale[:3, 3] = LENGTH_UNIT
    return H * scale


def perturb(H: torch.Tensor, sigma: torch.Tensor, generator: torch.Generator | None = None):
    """(Ĥ, ε): Ĥ = H Exp(ε), ε ~ N(0, σ² I) per pose (Eq. 5.4); sigma broadcasts over H's batch."""
    noise = torch.randn((*H.shape[:-2], 6), generator=generator, dtype=H.dtype, device=H.device)
    epsilon = noise * torch.as_tensor(sigma, dtype=H.dtype, device=H.device)[..., None]
    return H @ se3.exp(epsilon), epsilon


def log_density(H_hat: torch.Tensor, H: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """log q(Ĥ | H, σ) up to its constant (Eq. 5.3)."""
    residual = se3.log(torch.linalg.inv(H) @ H_hat)
    return -0.5 * (residual**2).sum(-1) / torch.as_tensor(sigma, dtype=H.dtype, device=H.device) ** 2


def gaussian_score(H_hat: torch.Tensor, H: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """D log q(Ĥ | H, σ) / DĤ, the left-perturbation score (module docstring), (..., 6)."""
    epsilon = se3.log(torch.linalg.inv(H) @ H_hat)
    jr_inv = se3.right_jacobian_inverse(epsilon)
    ad_inv = se3.adjoint(torch.linalg.inv(H_hat))
    direction = (ad_inv.transpose(-1, -2) @ (jr_inv.transpose(-1, -2) @ epsilon[..., None]))[..., 0]
    return -direction / torch.as_tensor(sigma, dtype=H.dtype, device=H.device)[..., None] ** 2


def left_gradient(function, H: torch.Tensor, create_graph: bool = False) -> torch.Tensor:
    """∂ function(Exp(ξ) H) / ∂ξ at ξ = 0 per pose, by autograd (`function` maps (..., 4, 4) to
    (...,)); `create_graph` keeps it differentiable (the DSM loss trains through it)."""
    with torch.enable_grad():
        xi = torch.zeros((*H.shape[:-2], 6), dtype=H.dtype, device=H.device, requires_grad=True)
        value = function(se3.exp(xi) @ H)
        return torch.autograd.grad(value.sum(), xi, create_graph=create_graph)[0]
