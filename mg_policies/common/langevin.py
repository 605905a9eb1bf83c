"""Langevin samplers on Euclidean space and on Lie groups (thesis Alg. 3, Eqs. 5.2 and 5.6).

An energy E(x, phase) -> (batch,) defines ρ(x) ∝ exp(-E); its score is s = -∇E. One step of
the inverse Langevin diffusion with step c and noise ε ~ N(0, noise_std² I) is

    Euclidean (Eq. 5.2):  x  <- x + δ,               δ = (c/2) s(x) + sqrt(c) ε
    Lie group (Eq. 5.6):  H  <- Exp(δ) H,            δ = (c/2) s(H) + sqrt(c) ε

where on a group the score is the gradient of E(Exp(ξ) H) in ξ at ξ = 0 (the left-perturbation
derivative, a tangent vector: R⁶ for SE(3), translation first as in `mg_envs.lie`), taken by
autograd. With noise_std = 1 the chain's stationary law is ρ (`tests`); Alg. 3 is the same step
with c = 2α.

`AnnealedSchedule` is the schedule of the authors' grasp sampler (robotgradient/grasp_diffusion,
`Grasp_AnnealedLD`): `annealed_steps` steps whose phase falls from 1 to 0,
phase_k = (T - k)/T + eps, σ(phase) = sqrt((0.5^(2 phase) - 1) / (2 ln 0.5)), step
c_k = alpha (σ(phase_k) / σ(eps))², noise std 0.5, then `noise_free_steps` steps at phase eps
with step `fit_step` and no noise. The energy sees the phase as its noise level. (The authors
move the rotation by Exp(δ_φ) R and the translation by t + δ_ρ; Eq. 5.6, used here, moves the
pose by the SE(3) exponential.)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType

import torch

EnergyFn = Callable[[torch.Tensor, float], torch.Tensor]
TANGENT_DIM = {2: 1, 3: 3, 4: 6}  # by matrix size: SO(2); SE(2) and SO(3); SE(3)


@dataclass(frozen=True)
class AnnealedSchedule:
    """Phases, steps and noise of an annealed Langevin run (module docstring); the defaults are
    the authors' 70 annealed and 50 noise-free steps."""

    annealed_steps: int = 70
    noise_free_steps: int = 50
    alpha: float = 1e-3
    eps: float = 1e-3
    noise_std: float = 0.5
    fit_step: float = 3e-3

    def __post_init__(self):
        annealed, noise_free = self.annealed_steps, self.noise_free_steps
        if annealed < 0 or noise_free < 0 or annealed + noise_free < 1:
            raise ValueError(f"need >= 1 step, got {annealed} annealed and {noise_free} noise-free")
        if not (self.alpha > 0 and self.fit_step > 0 and self.eps > 0 and self.noise_std >= 0):
            raise ValueError("alpha, fit_step and eps must be positive and noise_std >= 0")

    @staticmethod
    def sigma(phase: float | torch.Tensor) -> float | torch.Tensor:
        """σ(phase) = sqrt((0.5^(2 phase) - 1) / (2 ln 0.5)): the std of the noise at that phase
        (a float, or element-wise for a tensor of phases)."""
        variance = (0.5 ** (2 * phase) - 1.0) / (2.0 * math.log(0.5))
        return torch.sqrt(variance) if isinstance(variance, torch.Tensor) else math.sqrt(variance)

    @staticmethod
    def phase(sigma: torch.Tensor) -> torch.Tensor:
        """The inverse of `sigma`: phase = ln(1 + 2 ln(0.5) σ²) / ln(0.25), element-wise."""
        return torch.log1p(2.0 * math.log(0.5) * sigma**2) / math.log(0.25)

    def steps(self) -> Iterator[tuple[float, float, float]]:
        """(phase, step c, noise std) of every step in order."""
        sigma_end = self.sigma(self.eps)
        for k in range(self.annealed_steps):
            phase = (self.annealed_steps - k) / self.annealed_steps + self.eps
            yield phase, self.alpha * (self.sigma(phase) / sigma_end) ** 2, self.noise_std
        for _ in range(self.noise_free_steps):
            yield self.eps, self.fit_step, 0.0


def euclidean_score(energy: EnergyFn, x: torch.Tensor, phase: float) -> torch.Tensor:
    """s = -∇ₓ E(x, phase), batched (the energies of the batch are summed before the gradient)."""
    with torch.enable_grad():
        x = x.detach().requires_grad_(True)
        return -torch.autograd.grad(energy(x, phase).sum(), x)[0]


def group_score(energy: EnergyFn, H: torch.Tensor, phase: float, group: ModuleType) -> torch.Tensor:
    """s = -∂E(Exp(ξ) H, phase)/∂ξ at ξ = 0, a tangent vector per element (Eq. 5.6's score).

    With G = ∂E/∂H by autograd: d/dξ_i Exp(ξ) H at ξ = 0 is ξ̂_i H, ξ̂_i the algebra's i-th
    generator (`group.hat` of a basis vector), so s_i = -⟨G Hᵀ, ξ̂_i⟩_F, the derivative without
    the exponential's graph (whose backward pass took a third of the grasp sampler's time)."""
    with torch.enable_grad():
        variable = H.detach().requires_grad_(True)
        (gradient,) = torch.autograd.grad(energy(variable, phase).sum(), variable)
    generators = group.hat(torch.eye(TANGENT_DIM[H.shape[-1]], dtype=H.dtype, device=H.device))
    return -torch.einsum("...ab,iab->...i", gradient @ H.detach().transpose(-1, -2), generators)


def langevin_step(
    score: torch.Tensor, step: float, noise_std: float, generator: torch.Generator | None
) -> torch.Tensor:
    """δ = (c/2) s + sqrt(c) ε, ε ~ N(0, noise_std² I) (Eqs. 5.2, 5.6)."""
    delta = 0.5 * step * score
    if noise_std > 0:
        noise = torch.randn(score.shape, generator=generator, dtype=score.dtype, device=score.device)
        delta = delta + math.sqrt(step) * noise_std * noise
    return delta


def annealed_langevin(
    energy: EnergyFn,
    start: torch.Tensor,
    schedule: AnnealedSchedule | None = None,
    generator: torch.Generator | None = None,
    group: ModuleType | None = None,
) -> torch.Tensor:
    """Run the schedule from `start`: points (..., d) on Euclidean space (`group=None`, Eq. 5.2)
    or group elements (..., n, n) of `group` (a `mg_envs.lie` module such as `se3`, Eq. 5.6)."""
    x = start.detach()
    for phase, step, noise_std in (schedule or AnnealedSchedule()).steps():
        if group is None:
            x = x + langevin_step(euclidean_score(energy, x, phase), step, noise_std, generator)
        else:
            x = group.exp(langevin_step(group_score(energy, x, phase, group), step, noise_std, generator)) @ x
    return x
