"""Joint grasp-and-motion optimisation by annealed Langevin over whole trajectories (thesis
Eq. 5.7).

Particles τ (P, T, 7) start from the smooth prior (`mg_policies.pick.prior.smooth_samples`
around the start) and follow

    τ ← τ − ½ α_k² ∇_τ J(τ, k) + α_k ν_k ε,    ε ~ N(0, I),

for `annealed_steps` steps whose grasp phase k falls from 1 to `eps` (the grasp energy's noise
level, as the grasp sampler's `AnnealedSchedule`) and whose noise ν_k falls with it, then
`noise_free_steps` steps at k = eps without noise. Each step is clipped per joint to a bound
that falls geometrically from `max_step` to `min_step` rad over the run (the costs' gradients
span orders of magnitude, and the grasp needs millimetres at the end: a fixed 0.05 rad bound
left the jaw rattling by centimetres).

The clearance costs (`collision`, `mug`) are annealed too: their weights rise from
`clearance_floor` of theirs to all of them, quadratically, over the first `clearance_ramp` of
the steps, then stay. With full weights from the start, a particle that met an obstacle on its
way to the mug stayed pressed against it; softened early, a trajectory may cut through an
obstacle while it finds the mug and is pushed clear of it as the weight rises
(the measurements behind it: docs/results/design_choices.md). The plan is the particle of lowest J(τ, eps),
all weights full, at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from mg_policies.pick.costs import PickCosts
from mg_policies.pick.prior import smooth_samples


@dataclass(frozen=True)
class PlanSettings:
    """The optimiser's particles and schedule (module docstring)."""

    particles: int = 25
    prior_scale: float = 0.02  # rad: s of the prior (an end's std ≈ 0.5 rad per joint for 12 waypoints)
    annealed_steps: int = 100
    noise_free_steps: int = 50
    step: float = 1e-3  # α² at every step
    noise: float = 0.3  # ν at the first step, falling linearly to 0
    max_step: float = 0.1  # rad per joint, the first step's bound
    min_step: float = 0.001  # rad per joint, the last step's bound
    eps: float = 1e-3
    clearance_ramp: float = 0.6  # share of the steps over which the clearance weights rise
    clearance_floor: float = 0.03  # their first step's share of their weights

    def __post_init__(self):
        if self.particles < 1 or self.annealed_steps < 0 or self.noise_free_steps < 0:
            raise ValueError("need >= 1 particle and non-negative step counts")
        if not (0.0 <= self.clearance_ramp <= 1.0 and 0.0 <= self.clearance_floor <= 1.0):
            raise ValueError("clearance_ramp and clearance_floor must lie in [0, 1]")

    def steps(self):
        """(phase, noise std, step bound, clearance share) of every step in order."""
        total = self.annealed_steps + self.noise_free_steps
        for k in range(total):
            bound = self.max_step * (self.min_step / self.max_step) ** (k / max(total - 1, 1))
            ramp = min(1.0, k / (self.clearance_ramp * total)) if self.clearance_ramp else 1.0
            clearance = self.clearance_floor + (1.0 - self.clearance_floor) * ramp**2
            if k < self.annealed_steps:
                fraction = k / self.annealed_steps
                yield 1.0 - fraction * (1.0 - self.eps), self.noise * (1.0 - fraction), bound, clearance
            else:
                yield self.eps, 0.0, bound, clearance


def _gradient(costs: PickCosts, trajectories: torch.Tensor, phase: float, clearance: float) -> torch.Tensor:
    """∇_τ J(τ, k) with the clearance costs' weights times `clearance` (module docstring)."""
    full = costs.weights
    weights = replace(full, collision=clearance * full.collision, mug=clearance * full.mug)
    with torch.enable_grad():
        trajectories = trajectories.detach().requires_grad_(True)
        (gradient,) = torch.autograd.grad(costs.total(trajectories, phase, weights).sum(), trajectories)
    return gradient


def optimise_trajectories(
    costs: PickCosts, waypoints: int, settings: PlanSettings, generator: torch.Generator | None = None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Evolve `settings.particles` trajectories of `waypoints` waypoints (module docstring);
    returns them (P, T, 7) and their final costs J(τ, eps) (P,)."""
    trajectories = smooth_samples(costs.start, waypoints, settings.particles, settings.prior_scale, generator)
    scale = settings.step**0.5
    for phase, noise, bound, clearance in settings.steps():
        step = (-0.5 * settings.step * _gradient(costs, trajectories, phase, clearance)).clamp(-bound, bound)
        if noise:
            step = step + scale * noise * torch.randn(trajectories.shape, generator=generator, dtype=trajectories.dtype)
        trajectories = trajectories + step
    with torch.no_grad():
        final = costs.total(trajectories, settings.eps)
    return trajectories, final
