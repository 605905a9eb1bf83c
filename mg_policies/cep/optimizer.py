"""Sampling optimisers of Composable Energy Policies (thesis Alg. 6, Eqs. 4.17-4.19).

`optimise` maximises a batched score over a box by sampling particles from a diagonal
Gaussian, refitting it to the best particles by the cross-entropy method (Eq. 4.17) or to all
of them by reward-weighted regression (Eq. 4.18), smoothing the refit with the previous
Gaussian (Eq. 4.19), and returning the best particle seen. It restarts from zero mean every
call: the thesis's energies need not be continuous in time, so the last solution is no prior.

Scores come as (energy, violation): a particle with violation > 0 breaks a hard energy (its
energy is -inf). Feasible particles rank by energy, above every infeasible one; infeasible
ones rank by least violation, so that a step with no feasible particle still returns the
action that breaks the hard energies least instead of an arbitrary one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

ScoreFn = Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]]
METHODS = ("cem", "rwr")


@dataclass(frozen=True)
class OptimiserConfig:
    """particles N, optimisation steps I, method ("cem" or "rwr"), elite fraction (CEM: M =
    ceil(fraction N)), temperature beta (RWR: weights softmax(beta e / std(e)), the energies
    in units of their spread over the particles, so that one beta suits any energy scale),
    smoothing alpha (Eq. 4.19), and the initial standard deviation as a fraction of the box
    half-width."""

    particles: int = 50
    steps: int = 1
    method: str = "cem"
    elite_fraction: float = 0.1
    temperature: float = 1.0
    smoothing: float = 0.1
    initial_std: float = 1.0

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.particles < 1 or self.steps < 1:
            raise ValueError(f"particles and steps must be >= 1, got {self.particles} and {self.steps}")
        if not 0 < self.elite_fraction <= 1 or not 0 <= self.smoothing < 1:
            raise ValueError("elite_fraction must be in (0, 1] and smoothing in [0, 1)")


def ranking_key(energy: torch.Tensor, violation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(key, feasible): key orders particles among those of equal feasibility; when no
    particle is feasible it is -violation. Computed without a host synchronisation."""
    feasible = violation <= 0
    key = torch.where(feasible.any(), torch.where(feasible, energy, -torch.inf), -violation)
    return key, feasible


def refit(particles: torch.Tensor, key: torch.Tensor, config: OptimiserConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and standard deviation fitted to the particles (Eq. 4.17 or 4.18)."""
    if config.method == "cem":
        elite_count = max(1, int(-(-config.elite_fraction * len(key) // 1)))
        elite = particles[torch.topk(key, elite_count).indices]
        return elite.mean(0), elite.std(0, correction=0)
    # the temperature acts on keys in units of their spread, so one beta suits every energy scale
    finite = torch.isfinite(key)
    count = finite.sum().clamp_min(1)
    mean = torch.where(finite, key, 0.0).sum() / count
    spread = torch.sqrt(torch.where(finite, (key - mean) ** 2, 0.0).sum() / count).clamp_min(1e-12)
    weights = torch.softmax(config.temperature * key / spread, dim=0)
    mean = weights @ particles
    return mean, torch.sqrt(weights @ (particles - mean) ** 2)


def optimise(
    score: ScoreFn,
    lower: torch.Tensor,
    upper: torch.Tensor,
    config: OptimiserConfig,
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Best particle within [lower, upper] and whether it is feasible (a 0-dim bool tensor)."""
    mean = torch.zeros_like(lower)  # the first draw is centred at 0 (below, without the add)
    std = (config.initial_std / 2) * (upper - lower)
    winners, energies, violations = [], [], []  # each iteration's best particle
    for iteration in range(config.steps):
        noise = torch.randn((config.particles, len(lower)), generator=generator, dtype=lower.dtype, device=lower.device)
        particles = torch.clamp(std * noise if iteration == 0 else mean + std * noise, lower, upper)
        energy, violation = score(particles)
        key, _ = ranking_key(energy, violation)
        index = torch.argmax(key)
        if config.steps == 1:
            return particles[index], violation[index] <= 0
        winners.append(particles[index])
        energies.append(energy[index])
        violations.append(violation[index])
        if iteration == config.steps - 1:
            break  # the last refit could only shape particles that are never drawn
        fitted_mean, fitted_std = refit(particles, key, config)
        mean = config.smoothing * mean + (1 - config.smoothing) * fitted_mean
        std = config.smoothing * std + (1 - config.smoothing) * fitted_std
    key, feasible = ranking_key(torch.stack(energies), torch.stack(violations))
    index = torch.argmax(key)
    return winners[index], feasible[index]
