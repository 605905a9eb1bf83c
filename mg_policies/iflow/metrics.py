"""How well a learned field reproduces demonstrations, and how stable it is.

The imitation metrics compare a reproduction with its demonstration point by point, both
given as (T, d) arrays sampled at the same times (for S² the 2-D tangent coordinates at the
goal, where the LASA shapes live; thesis Sec. 3.4.1, Fig. 3.8):

- `mse`: mean squared distance between corresponding points;
- `swept_area`: area enclosed between the two curves (the sum of the quadrilaterals spanned by
  consecutive point pairs, Khansari-Zadeh & Billard's swept-area error);
- `dtw`: dynamic-time-warping distance (sum of point distances along the optimal alignment);
- `seds_velocity_error`: the velocity error of SEDS (Khansari-Zadeh & Billard 2011), used for
  the Euclidean iFlow on LASA.

`instability_pct` rolls the field out from many starts and counts those that do not reach the
goal.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from mg_envs.lie import s2


def _pair(reproduction: np.ndarray, demonstration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.asarray(reproduction, dtype=float), np.asarray(demonstration, dtype=float)
    if a.ndim != 2 or a.shape != b.shape:
        raise ValueError(f"expected two (T, d) arrays of one shape, got {a.shape} and {b.shape}")
    return a, b


def mse(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """Mean over time of the squared distance between corresponding points."""
    a, b = _pair(reproduction, demonstration)
    return float(np.mean(np.sum((a - b) ** 2, axis=-1)))


def swept_area(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """Σ_t area of the quadrilateral (a_t, a_t+1, b_t+1, b_t) for 2-D curves (shoelace formula)."""
    a, b = _pair(reproduction, demonstration)
    if a.shape[1] != 2:
        raise ValueError(f"swept area needs 2-D curves, got dimension {a.shape[1]}")
    quad = np.stack([a[:-1], a[1:], b[1:], b[:-1]], axis=1)  # (T-1, 4, 2)
    x, y = quad[..., 0], quad[..., 1]
    signed = 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    return float(np.sum(np.abs(signed)))


def dtw(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """Dynamic-time-warping distance: min over monotone alignments of Σ ‖a_i − b_j‖."""
    a, b = np.asarray(reproduction, dtype=float), np.asarray(demonstration, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"expected (T, d) and (S, d) arrays, got {a.shape} and {b.shape}")
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
    total = np.full((len(a) + 1, len(b) + 1), np.inf)
    total[0, 0] = 0.0
    for i in range(1, len(a) + 1):  # one row at a time: the inner minimum is a running scan
        row = cost[i - 1]
        diagonal_or_up = np.minimum(total[i - 1, :-1], total[i - 1, 1:]) + row
        for j in range(1, len(b) + 1):
            total[i, j] = min(diagonal_or_up[j - 1], total[i, j - 1] + row[j - 1])
    return float(total[-1, -1])


def seds_velocity_error(
    predicted: np.ndarray, demonstrated: np.ndarray, r: float = 0.6, q: float = 0.4, eps: float = 1e-6
) -> float:
    """SEDS error: mean_t sqrt(r (1 − v̂·v/(‖v̂‖‖v‖+ε))² + q ‖v̂ − v‖²/(‖v̂‖‖v‖+ε))."""
    p, d = _pair(predicted, demonstrated)
    scale = np.linalg.norm(p, axis=-1) * np.linalg.norm(d, axis=-1) + eps
    direction = r * (1 - np.sum(p * d, axis=-1) / scale) ** 2
    magnitude = q * np.sum((p - d) ** 2, axis=-1) / scale
    return float(np.mean(np.sqrt(direction + magnitude)))


VelocityField = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


@torch.no_grad()
def rollout_s2(
    velocity: VelocityField, starts: torch.Tensor, goal: torch.Tensor, dt: float, steps: int
) -> torch.Tensor:
    """Points (N, steps + 1, 3) of x ← `s2.step`(x, velocity(x, goal), dt) from `starts` (N, 3):
    exp_x(dt · P_x velocity), renormalised."""
    x = starts / starts.norm(dim=-1, keepdim=True)
    goal = goal.expand_as(x)
    path = [x]
    for _ in range(steps):
        x = s2.step(x, velocity(x, goal), dt)
        path.append(x)
    return torch.stack(path, dim=1)


def uniform_starts(count: int, goal: torch.Tensor, generator: torch.Generator, min_antipode_distance: float = 1e-6):
    """`count` points uniform on S², redrawn where they fall within `min_antipode_distance` of −goal
    (the antipode is an unstable equilibrium of every field of Eq. 3.22 by construction)."""
    points = s2.random(count, generator=generator, dtype=goal.dtype)
    while True:
        near = s2.distance(points, -goal.expand_as(points)) < min_antipode_distance
        if not near.any():
            return points
        points[near] = s2.random(int(near.sum()), generator=generator, dtype=goal.dtype)


def instability_pct(
    velocity: VelocityField,
    goal: torch.Tensor,
    *,
    starts: int = 500,
    dt: float = 0.02,
    horizon_s: float = 20.0,
    tolerance: float = 0.05,
    seed: int = 0,
) -> float:
    """Percentage of `starts` uniform starts on S² further than `tolerance` rad from the goal
    after `horizon_s` seconds of the field (exact antipodes excluded)."""
    points = uniform_starts(starts, goal, torch.Generator().manual_seed(seed))
    final = rollout_s2(velocity, points, goal, dt, round(horizon_s / dt))[:, -1]
    failed = s2.distance(final, goal.expand_as(final)) > tolerance
    return float(100.0 * failed.double().mean())
