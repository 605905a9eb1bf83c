"""A learned radial bijection of a ball cover, applied before the bounded flow.

On a ball cover Û = {‖x̂‖ < π} (S², SO(n)) the bounded flow is pinned near ∂Û: an Euler step
moves a point at distance d from the boundary by at most γd (``BoundedFlow``). LASA's
demonstrations on S² at the authors' scale reach 0.1 rad from ∂Û, and a shape that first moves
away from the goal (BendedLine, Snake) must there be mapped to latent points nearer the origin
than its start: a radial compression by ~25x within 0.1 rad, which the Lipschitz-bounded steps
hardly find. ``RadialStretch`` supplies that compression as a cheap, exact bijection:

    R(x̂) = ρ(‖x̂‖)·x̂/‖x̂‖,   ρ(r) = π·(u(r) − u(0)) / (u(π) − u(0)),   u(r) = r + Σⱼ wⱼ² tanh(aⱼ(r − cⱼ)),

ρ strictly increasing (u' ≥ 1) from ρ(0) = 0 to ρ(π) = π, so R maps Û onto Û, fixes the origin
and is the identity on ∂Û and beyond; its Jacobian is ρ'·r̂r̂ᵀ + (ρ/r)(I − r̂r̂ᵀ), ρ'(0)·I at the
origin. The composite f = g ∘ R keeps every property the stable field needs (a bijection of Û
fixing 0, the identity on ∂Û).

``initialise(paths)`` is a data-dependent initialisation (as Glow's actnorm) from the
demonstrations in the chart. Where f is the identity, at ∂Û, the stable field points straight at
the goal (Eq. 3.27), so paths that move inward there need no compression; paths that move *away*
from the goal near ∂Û do. So when some demonstration moves outward (by more than
``OUTWARD_EXCURSION`` from the nearest it has been) beyond the midpoint between π/2 and the data's
farthest radius r_max > π/2, one steep term (centre (r_max + π)/2, rate 3/(π − r_max)) is
weighted so that ρ(r_max) = π/2, pulling the data halfway from the boundary; otherwise the
stretch starts near the identity, since its steep flank makes R anisotropic (radial slope ~15
against ~0.5 across at LASA's scale) where paths start on it. It runs once (a further fit keeps
the weights), and every weight stays learnable; the other terms start small (wⱼ = 0.1) with
centres spread over [0, π].

On by default for the bounded flow on ball covers (``models.build_field``): compressing every
shape helps those that move outward near ∂Û and hurts those that start at their farthest point
and only move inward there, which is what the rule above tells apart
(the measurements behind it: docs/results/design_choices.md).
"""

from __future__ import annotations

import math

import torch
from torch import nn

INITIAL_WEIGHT = 0.1
INITIAL_RATE = 4.0
STEEP_RATE_TIMES_GAP = 3.0  # the steep term's rate times the gap π − r_max
SMALL_RATE_TIMES_R = 1e-4  # below it, tanh(a·r)/r is taken as a
OUTWARD_EXCURSION = 0.05  # rad: a path moving outward by more than this from its nearest point


def outward_radius(paths) -> float:
    """The farthest radius at which any path (T, n) has moved outward by more than
    ``OUTWARD_EXCURSION`` from the smallest radius it reached before; 0 if none does."""
    farthest = 0.0
    for path in paths:
        r = path.norm(dim=-1)
        moved_out = r - torch.cummin(r, dim=0).values > OUTWARD_EXCURSION
        if moved_out.any():
            farthest = max(farthest, float(r[moved_out].max()))
    return farthest


class RadialStretch(nn.Module):
    """x̂ ↦ ρ(‖x̂‖)·x̂/‖x̂‖ on the π-ball (module docstring); ``units`` terms of u, the last the steep one."""

    def __init__(self, dim: int, units: int = 16):
        super().__init__()
        if dim < 1 or units < 2:
            raise ValueError(f"dim must be >= 1 and units >= 2, got {dim}, {units}")
        self.dim = dim
        self.weights = nn.Parameter(torch.full((units,), INITIAL_WEIGHT))
        self.log_rates = nn.Parameter(torch.full((units,), math.log(INITIAL_RATE)))
        self.centres = nn.Parameter(torch.linspace(0, math.pi, units))
        self.register_buffer("initialised", torch.tensor(False))  # in checkpoints: a refit keeps the weights

    def _rise_over_r(self, r: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """((u(r) − u(0))/r, tanh(a(r − c))), stable at r → 0 by tanh A − tanh B = tanh(A − B)(1 − tanh A tanh B)."""
        rates = self.log_rates.exp()
        t = torch.tanh(rates * (r[..., None] - self.centres))
        t0 = torch.tanh(-rates * self.centres)
        ar = rates * r[..., None]
        tanh_ar_over_r = torch.where(ar < SMALL_RATE_TIMES_R, rates, torch.tanh(ar) / r[..., None].clamp_min(1e-30))
        return 1 + (self.weights**2 * tanh_ar_over_r * (1 - t * t0)).sum(-1), t

    def ratio_and_slope(self, r: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(ρ(r)/r, ρ'(r)) for radii r ≥ 0; (1, 1) at r ≥ π, where R is the identity."""
        rise, t = self._rise_over_r(r)
        scale = 1 / self._rise_over_r(r.new_full((), math.pi))[0]  # π / (u(π) − u(0))
        slope = scale * (1 + (self.weights**2 * self.log_rates.exp() * (1 - t * t)).sum(-1))
        outside = r >= math.pi
        return torch.where(outside, 1.0, scale * rise), torch.where(outside, 1.0, slope)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(R(x̂), ∂R/∂x̂)."""
        r = x.norm(dim=-1)
        ratio, slope = self.ratio_and_slope(r)
        direction = x / r.clamp_min(1e-30)[..., None]
        radial = direction[..., :, None] * direction[..., None, :]
        eye = torch.eye(self.dim, dtype=x.dtype, device=x.device)
        J = slope[..., None, None] * radial + ratio[..., None, None] * (eye - radial)
        return ratio[..., None] * x, J

    def transform(self, x: torch.Tensor) -> torch.Tensor:
        return self.ratio_and_slope(x.norm(dim=-1))[0][..., None] * x

    @torch.no_grad()
    def inverse(self, y: torch.Tensor, tol: float) -> torch.Tensor:
        """R⁻¹(y): the radius r with ρ(r) = ‖y‖ by bisection on [0, π] to ``tol``, along y's direction."""
        target = y.norm(dim=-1)
        inside = target < math.pi
        low, high = torch.zeros_like(target), torch.full_like(target, math.pi)
        while ((high - low)[inside] > tol).any():
            mid = (low + high) / 2
            above = mid * self.ratio_and_slope(mid)[0] > target
            low, high = torch.where(above, low, mid), torch.where(above, mid, high)
        r = torch.where(inside, (low + high) / 2, target)
        return torch.where(target[..., None] > 0, y * (r / target.clamp_min(1e-30))[..., None], y)

    @torch.no_grad()
    def initialise(self, paths) -> None:
        """Data-dependent start from the demonstrations' chart paths, a sequence of (T, n)
        tensors (module docstring): ρ(r_max) = π/2 where paths move outward near ∂Û; once only."""
        if self.initialised:
            return
        self.initialised.fill_(True)
        r_max = max(float(path.norm(dim=-1).max()) for path in paths)
        if not math.pi / 2 < r_max < math.pi or outward_radius(paths) <= (math.pi / 2 + r_max) / 2:
            return
        gap = math.pi - r_max
        self.centres[-1] = (r_max + math.pi) / 2
        self.log_rates[-1] = math.log(STEEP_RATE_TIMES_GAP / gap)
        self.weights[-1] = 0.0
        radii = paths[0].new_tensor([r_max, math.pi])
        rest = self._rise_over_r(radii)[0] * radii  # u(r) − u(0) without the steep term
        rate, centre = self.log_rates[-1].exp(), self.centres[-1]
        steep = torch.tanh(rate * (radii - centre)) - torch.tanh(-rate * centre)
        target = math.pi / 2  # ρ(r_max) = π·(rest_m + W·steep_m)/(rest_π + W·steep_π)
        W = (target * rest[1] - math.pi * rest[0]) / (math.pi * steep[0] - target * steep[1])
        self.weights[-1] = W.clamp_min(INITIAL_WEIGHT**2).sqrt()
