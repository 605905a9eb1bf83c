"""Sampling optimisers: the cross-entropy method and reward-weighted regression of Composable
Energy Policies (thesis Alg. 6, Eqs. 4.17-4.19), for any batched score over a box.

`optimise` maximises a batched score over a box by sampling particles from a diagonal
Gaussian, refitting it to the best particles by the cross-entropy method (Eq. 4.17) or to all
of them by reward-weighted regression (Eq. 4.18), smoothing the refit with the previous
Gaussian (Eq. 4.19), and returning the best particle seen. It restarts from zero mean every
call: the thesis's energies need not be continuous in time, so the last solution is no prior.

Scores come as (energy, violation): a particle with violation > 0 breaks a hard energy (its
energy is -inf). Feasible particles rank by energy, above every infeasible one; infeasible
ones rank by least violation, so that a step with no feasible particle still returns the
action that breaks the hard energies least instead of an arbitrary one.

The same code runs on numpy arrays (the CPU path of a control step: a few tens of particles,
where torch's per-operation overhead would dominate) and on torch tensors (any device); the
noise always comes from a `torch.Generator`, so both draw the same particles for a seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from mg_envs.core.validation import integer

Array = np.ndarray | torch.Tensor
ScoreFn = Callable[[Array], tuple[Array, Array]]
METHODS = ("cem", "rwr")


def _namespace(array: Array):
    return torch if isinstance(array, torch.Tensor) else np


def standard_normal(
    shape: tuple[int, int], like: Array, generator: torch.Generator | None, fast: bool = False
) -> Array:
    """N(0, I) draws of `like`'s kind, dtype and device, from the torch `generator`; `fast`:
    drawn in float32 (torch's vectorised fill) and widened to `like`'s dtype."""
    if isinstance(like, torch.Tensor):
        dtype = torch.float32 if fast else like.dtype
        return torch.randn(shape, generator=generator, dtype=dtype, device=like.device).to(like.dtype)
    dtype = torch.float32 if fast else torch.float64
    return torch.randn(shape, generator=generator, dtype=dtype).numpy().astype(like.dtype, copy=False)


@dataclass(frozen=True)
class OptimiserConfig:
    """particles N, optimisation steps I, method ("cem" or "rwr"), elite fraction (CEM: M =
    ceil(fraction N)), temperature beta (RWR: weights softmax(beta e / std(e)), the energies
    in units of their spread over the particles, so that one beta suits any energy scale),
    smoothing alpha (Eq. 4.19), the initial standard deviation as a fraction of the box
    half-width, and `fast_noise`: the N(0, I) draws in float32 (torch's vectorised fill, about
    6x faster than float64 on the CPU, the cost of a step at thousands of particles), widened
    to the particles' dtype. Those are other draws than the default's, so other actions: the
    default keeps float64 draws, those every CEP result was made with."""

    particles: int = 50
    steps: int = 1
    method: str = "cem"
    elite_fraction: float = 0.1
    temperature: float = 1.0
    smoothing: float = 0.1
    initial_std: float = 1.0
    fast_noise: bool = False

    @property
    def elite_count(self) -> int:
        """M = ceil(elite_fraction N), at least 1: the particles CEM refits to."""
        return max(1, int(-(-self.elite_fraction * self.particles // 1)))

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        integer("particles", self.particles, 1)
        integer("steps", self.steps, 1)
        if not 0 < self.elite_fraction <= 1 or not 0 <= self.smoothing < 1:
            raise ValueError("elite_fraction must be in (0, 1] and smoothing in [0, 1)")


def ranking_key(energy: Array, violation: Array) -> tuple[Array, Array]:
    """(key, feasible): key orders particles among those of equal feasibility; when no
    particle is feasible it is -violation. Computed without a host synchronisation."""
    xp = _namespace(energy)
    feasible = violation <= 0
    key = xp.where(feasible.any(), xp.where(feasible, energy, -math.inf), -violation)
    return key, feasible


def refit(particles: Array, key: Array, config: OptimiserConfig) -> tuple[Array, Array]:
    """Mean and standard deviation fitted to the particles (Eq. 4.17 or 4.18)."""
    xp = _namespace(key)
    if config.method == "cem":
        order = np.argsort(-key, kind="stable") if xp is np else torch.argsort(-key, stable=True)
        elite = particles[order[: config.elite_count]]  # stable: ties (-inf keys) by index, on either backend
        return elite.mean(0), xp.std(elite, 0, correction=0)
    # the temperature acts on keys in units of their spread, so one beta suits every energy scale
    finite = xp.isfinite(key)
    count = xp.clip(finite.sum(), 1, None)
    mean = xp.where(finite, key, 0.0).sum() / count
    spread = xp.clip(xp.sqrt(xp.where(finite, (key - mean) ** 2, 0.0).sum() / count), 1e-12, None)
    logits = config.temperature * key / spread
    weights = xp.exp(logits - logits.max())  # the softmax, shifted against overflow
    weights = weights / weights.sum()
    mean = weights @ particles
    return mean, xp.sqrt(weights @ (particles - mean) ** 2)


def optimise(
    score: ScoreFn,
    lower: Array,
    upper: Array,
    config: OptimiserConfig,
    generator: torch.Generator | None = None,
) -> tuple[Array, Array]:
    """Best particle within [lower, upper] (numpy arrays or torch tensors; `score` takes the
    same kind) and whether it is feasible (a 0-dim bool)."""
    xp = _namespace(lower)
    mean = xp.zeros_like(lower)  # the first draw is centred at 0 (below, without the add)
    std = (config.initial_std / 2) * (upper - lower)
    winners, energies, violations = [], [], []  # each iteration's best particle
    for iteration in range(config.steps):
        noise = standard_normal((config.particles, len(lower)), lower, generator, config.fast_noise)
        particles = xp.clip(std * noise if iteration == 0 else mean + std * noise, lower, upper)
        energy, violation = score(particles)
        key, _ = ranking_key(energy, violation)
        index = xp.argmax(key)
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
    key, feasible = ranking_key(xp.stack(energies), xp.stack(violations))
    index = xp.argmax(key)
    return winners[index], feasible[index]
