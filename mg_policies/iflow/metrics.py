"""How well a learned field reproduces demonstrations, and how stable it is.

The imitation metrics compare a reproduction with its demonstration point by point, both
given as (T, d) arrays sampled at the same times (for S² the 2-D tangent coordinates at the
goal, where the LASA shapes live; thesis Sec. 3.4.1, Fig. 3.8):

- `mse`: mean squared distance between corresponding points;
- `swept_area`: area enclosed between the two curves (the sum of the quadrilaterals spanned by
  consecutive point pairs, Khansari-Zadeh & Billard's swept-area error);
- `dtw`: dynamic-time-warping distance (sum of point distances along the optimal alignment);
- `seds_velocity_error`: the velocity error of SEDS (Khansari-Zadeh & Billard 2011), used for
  the Euclidean iFlow on LASA;
- `frechet`: the discrete Fréchet distance (the largest point distance along the best alignment);
- `shape_error`: the timing-free path error, both paths resampled at equal arc-length steps.

`reproduce` integrates a field from starts on any chart; `instability_pct` rolls the field
out from many starts and counts those that do not reach the goal.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numba
import numpy as np
import torch
from tqdm import tqdm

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


@numba.njit(cache=True)
def _dtw_total(cost: np.ndarray) -> float:
    """The last entry of DTW's table over the (T, S) point distances."""
    rows, columns = cost.shape
    previous = np.full(columns + 1, np.inf)
    previous[0] = 0.0
    current = np.empty(columns + 1)
    for i in range(rows):
        current[0] = np.inf
        for j in range(1, columns + 1):
            diagonal_or_up = min(previous[j - 1], previous[j]) + cost[i, j - 1]
            current[j] = min(diagonal_or_up, current[j - 1] + cost[i, j - 1])
        previous, current = current, previous
    return previous[columns]


def _point_distances(reproduction: np.ndarray, demonstration: np.ndarray) -> np.ndarray:
    """(T, S) distances ‖a_i − b_j‖ between the points of a (T, d) and a (S, d) curve."""
    a, b = np.asarray(reproduction, dtype=float), np.asarray(demonstration, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"expected (T, d) and (S, d) arrays, got {a.shape} and {b.shape}")
    return np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)


def dtw(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """Dynamic-time-warping distance: min over monotone alignments of Σ ‖a_i − b_j‖."""
    return float(_dtw_total(_point_distances(reproduction, demonstration)))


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


def reproduce(
    field, starts: np.ndarray, goal: np.ndarray, dt: float, steps: int, progress: bool = False
) -> np.ndarray:
    """The field's paths (N, steps + 1, ...) from `starts` (N, ...) by its chart's retraction
    (``chart.retract``, every chart), in float64; `progress` shows a bar over the steps."""
    field = copy.deepcopy(field).double()
    x = torch.as_tensor(np.asarray(starts), dtype=torch.float64)
    target = torch.as_tensor(np.asarray(goal), dtype=torch.float64).expand_as(x)
    path = [x]
    with torch.no_grad():
        for _ in tqdm(range(steps), desc="reproduce", unit="step", disable=not progress):
            x = field.chart.retract(x, field.velocity(x, target), dt)
            path.append(x)
    return torch.stack(path, dim=1).numpy()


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
    after `horizon_s` seconds of the field (exact antipodes excluded); an end that is not a number
    (the field diverged) counts as further."""
    points = uniform_starts(starts, goal, torch.Generator().manual_seed(seed))
    final = rollout_s2(velocity, points, goal, dt, round(horizon_s / dt))[:, -1]
    failed = ~(s2.distance(final, goal.expand_as(final)) <= tolerance)  # a NaN end (a diverged field) failed
    return float(100.0 * failed.double().mean())


@numba.njit(cache=True)
def _frechet_coupling(cost: np.ndarray) -> float:
    """The last entry of the discrete Fréchet table over the (T, S) point distances."""
    rows, columns = cost.shape
    previous = np.empty(columns)
    current = np.empty(columns)
    previous[0] = cost[0, 0]
    for j in range(1, columns):  # row 0: only moves along b
        previous[j] = max(previous[j - 1], cost[0, j])
    for i in range(1, rows):
        current[0] = max(previous[0], cost[i, 0])
        for j in range(1, columns):
            current[j] = max(min(previous[j - 1], previous[j], current[j - 1]), cost[i, j])
        previous, current = current, previous
    return previous[columns - 1]


def frechet(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """Discrete Fréchet distance (Eiter & Mannila 1994): min over monotone alignments of the
    largest ‖a_i − b_j‖ along it."""
    return float(_frechet_coupling(_point_distances(reproduction, demonstration)))


def cumulative_length(path: np.ndarray) -> np.ndarray:
    """(T,) arc length of the polyline ``path`` (T, d) from its first point to each of its points."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])


def arc_length_progress(path: np.ndarray) -> np.ndarray:
    """(T,) the share of the polyline ``path`` (T, d)'s length covered at each point, 0 to 1
    (evenly spaced by index for a path that never moves)."""
    length = cumulative_length(path)
    return length / length[-1] if length[-1] > 0 else np.linspace(0.0, 1.0, len(path))


def arc_length_resample(path: np.ndarray, count: int = 100) -> np.ndarray:
    """(count, d) points at equal arc-length steps along the polyline ``path`` (T, d): its shape
    whatever its timing (a path that never moves gives its first point ``count`` times)."""
    path = np.asarray(path, dtype=float)
    length = cumulative_length(path)
    if length[-1] <= 0:
        return np.repeat(path[:1], count, axis=0)
    s = np.linspace(0.0, length[-1], count)
    return np.stack([np.interp(s, length, path[:, k]) for k in range(path.shape[1])], axis=1)


def shape_error(reproduction: np.ndarray, demonstration: np.ndarray, count: int = 100) -> float:
    """Timing-free path error: the mean distance between the two paths resampled at ``count``
    equal arc-length steps (``arc_length_resample``)."""
    a, b = arc_length_resample(reproduction, count), arc_length_resample(demonstration, count)
    return float(np.mean(np.linalg.norm(a - b, axis=1)))
