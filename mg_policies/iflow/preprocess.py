"""Real demonstrations made fit for a stable field: outliers out, rest trimmed, noise smoothed, ends aligned.

Kinesthetic demonstrations differ from generated ones in ways a velocity-matching fit takes
literally: the robot rests at the start and end of a recording (zero velocities far from the
goal, which no stable field can follow and which drag its learned speed down), the sensors are
noisy (finite-difference velocities of 100 Hz poses spike to several m/s), each demonstration
ends at its own pose a few cm and tens of degrees from the others', and one may be far off.
``prepare`` handles each, in this order, with the goal taken as the Karcher mean of the kept
demonstrations' ends (``karcher_mean``):

1. ``outlier_mads``: a demonstration whose end lies further from the goal of all ends than the
   median plus ``outlier_mads`` scaled median absolute deviations (1.4826·MAD, a standard
   deviation for Gaussian data), in position or in rotation (SE(n)), or in angle (S²), is left out;
2. ``trim_rest``: the leading and trailing samples whose speed in the goal coordinates is below
   ``trim_rest`` times the demonstration's peak speed are cut;
3. ``retime``: each demonstration is resampled (linearly in the goal coordinates) to the median
   length of the kept, trimmed ones: one speed scale for all, where people's speeds differ by
   several times from one demonstration to the next (only the paths and the speed profiles'
   shapes stay);
4. ``smooth``: a cubic Savitzky–Golay filter of ``smooth`` samples runs along each coordinate;
5. ``align_ends``: each demonstration's end offset from the goal, ξ_T, is treated as noise spread
   along it by its progress s(t) ∈ [0, 1] (arc length in the goal coordinates), ξ(t) − s(t)·ξ_T,
   so that every demonstration ends at the goal.

All of it works in the log coordinates at the goal, ξ = Log(goal⁻¹x) on SE(2) and SE(3) (the
order of `mg_envs.lie.se2` / `se3`: translation part ρ, then rotation) and the 2-D
``s2.log_coords`` on S², the coordinates the fields' charts use up to a per-axis scale, and maps
the result back to points. Each step is measured on held-out demonstrations by `mg eval demos`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import torch
from scipy.signal import savgol_filter

from mg_envs.lie import s2, se2, se3
from mg_policies.iflow.metrics import arc_length_progress

MANIFOLDS = ("s2", "se2", "se3")
GROUPS = {"se2": se2, "se3": se3}
KARCHER_ITERATIONS = 100
MAD_TO_SIGMA = 1.4826  # median absolute deviation to standard deviation, for Gaussian data
SMOOTHING_ORDER = 3


@dataclass(frozen=True)
class Preparation:
    """The steps of ``prepare`` (module docstring); the defaults do nothing."""

    outlier_mads: float = 0.0
    trim_rest: float = 0.0
    smooth: int = 0
    align_ends: bool = False
    retime: bool = False

    def __post_init__(self) -> None:
        if not self.outlier_mads >= 0:
            raise ValueError(f"outlier_mads must be >= 0 (0: keep all), got {self.outlier_mads}")
        if not 0 <= self.trim_rest < 1:
            raise ValueError(f"trim_rest must be in [0, 1) of the peak speed, got {self.trim_rest}")
        if self.smooth and (self.smooth < SMOOTHING_ORDER + 2 or self.smooth % 2 == 0):
            shortest = SMOOTHING_ORDER + 2
            raise ValueError(f"smooth must be 0 or an odd window of at least {shortest} samples, got {self.smooth}")

    @property
    def config(self) -> dict:
        return asdict(self)


NO_PREPARATION = Preparation()


@dataclass
class PreparedDemos:
    """The prepared demonstrations, their goal, and what was done: ``kept`` (indices into the
    input), ``left_out`` (the outliers' indices), ``trimmed`` (samples cut as rest per kept
    demonstration, before any retiming)."""

    demos: list[np.ndarray]
    goal: np.ndarray
    kept: list[int]
    left_out: list[int]
    trimmed: list[int]


def _check_manifold(manifold: str) -> None:
    if manifold not in MANIFOLDS:
        raise ValueError(f"manifold must be one of {MANIFOLDS}, got {manifold!r}")


def karcher_mean(points: np.ndarray, manifold: str) -> np.ndarray:
    """The Karcher (Fréchet) mean of points on S², SE(2) or SE(3): m ← m·Exp(mean Log(m⁻¹xᵢ))
    (on S², m ← Exp_m(mean Log_m xᵢ)) from the first point, until the step is below 1e-12."""
    _check_manifold(manifold)
    x = torch.as_tensor(np.asarray(points, dtype=float))
    mean = x[0]
    for _ in range(KARCHER_ITERATIONS):
        if manifold == "s2":
            step = s2.log(mean.expand_as(x), x).mean(0)
            mean = s2.exp(mean, step)
        else:
            group = GROUPS[manifold]
            step = group.log(group.inverse(mean) @ x).mean(0)
            mean = mean @ group.exp(step)
        if float(step.norm()) < 1e-12:
            break
    return mean.numpy()


def goal_coordinates(points: np.ndarray, goal: np.ndarray, manifold: str) -> np.ndarray:
    """ξ (T, d) of points (T, ...) at the goal (module docstring)."""
    x, g = torch.as_tensor(np.asarray(points, dtype=float)), torch.as_tensor(np.asarray(goal, dtype=float))
    if manifold == "s2":
        return s2.log_coords(g.expand_as(x), x).numpy()
    group = GROUPS[manifold]
    return group.log(group.inverse(g) @ x).numpy()


def from_goal_coordinates(xi: np.ndarray, goal: np.ndarray, manifold: str) -> np.ndarray:
    """The points of ξ (T, d): the inverse of ``goal_coordinates``."""
    u, g = torch.as_tensor(np.asarray(xi, dtype=float)), torch.as_tensor(np.asarray(goal, dtype=float))
    if manifold == "s2":
        return s2.exp_coords(g.expand(*u.shape[:-1], 3), u).numpy()
    return (g @ GROUPS[manifold].exp(u)).numpy()


def end_offsets(demos: Sequence[np.ndarray], goal: np.ndarray, manifold: str) -> np.ndarray:
    """(N, 1) angles (S²) or (N, 2) position and rotation distances (SE(n)) of each end from the goal."""
    ends = goal_coordinates(np.stack([demo[-1] for demo in demos]), goal, manifold)
    if manifold == "s2":
        return np.linalg.norm(ends, axis=1, keepdims=True)
    translation = 2 if manifold == "se2" else 3
    g = np.asarray(goal, dtype=float)
    position = np.linalg.norm(np.stack([demo[-1, :translation, -1] for demo in demos]) - g[:translation, -1], axis=1)
    return np.stack([position, np.linalg.norm(ends[:, translation:], axis=1)], axis=1)


def outliers(offsets: np.ndarray, mads: float) -> np.ndarray:
    """(N,) True where any column of ``offsets`` exceeds its median + ``mads``·1.4826·MAD."""
    median = np.median(offsets, axis=0)
    spread = MAD_TO_SIGMA * np.median(np.abs(offsets - median), axis=0)
    return (offsets > median + mads * spread).any(axis=1)


def _trim_rest(xi: np.ndarray, fraction: float, dt: float) -> np.ndarray:
    speed = np.linalg.norm(np.gradient(xi, dt, axis=0), axis=1)
    moving = np.flatnonzero(speed > fraction * speed.max())
    if len(moving) < 2 or moving[-1] == moving[0]:  # (almost) never moves: nothing to cut by speed
        return xi
    return xi[moving[0] : moving[-1] + 1]


def _resample(xi: np.ndarray, length: int) -> np.ndarray:
    times = np.linspace(0.0, len(xi) - 1, length)
    return np.stack([np.interp(times, np.arange(len(xi)), xi[:, k]) for k in range(xi.shape[1])], axis=1)


def _align_end(xi: np.ndarray) -> np.ndarray:
    return xi - arc_length_progress(xi)[:, None] * xi[-1]


def prepare(
    demos: Sequence[np.ndarray], manifold: str, preparation: Preparation, dt: float, goal: np.ndarray | None = None
) -> PreparedDemos:
    """The demonstrations (points, one (T, ...) array each) after ``preparation`` (module docstring).

    ``goal`` None: the Karcher mean of the kept demonstrations' ends (after the outliers are out);
    a given goal stays fixed. Raises ``ValueError`` if every demonstration would be left out.
    """
    _check_manifold(manifold)
    indices = list(range(len(demos)))
    left_out: list[int] = []
    if preparation.outlier_mads > 0 and len(demos) > 2:
        centre = karcher_mean(np.stack([demo[-1] for demo in demos]), manifold) if goal is None else goal
        far = outliers(end_offsets(demos, centre, manifold), preparation.outlier_mads)
        left_out = [i for i in indices if far[i]]
        indices = [i for i in indices if not far[i]]
    if not indices:
        raise ValueError("every demonstration is an outlier: nothing left to fit")
    kept = [demos[i] for i in indices]
    if goal is None:
        goal = karcher_mean(np.stack([demo[-1] for demo in kept]), manifold)
    if not (preparation.trim_rest > 0 or preparation.smooth or preparation.align_ends or preparation.retime):
        return PreparedDemos(list(kept), np.asarray(goal, dtype=float), indices, left_out, [0] * len(kept))
    paths = [goal_coordinates(demo, goal, manifold) for demo in kept]
    if preparation.trim_rest > 0:
        paths = [_trim_rest(xi, preparation.trim_rest, dt) for xi in paths]
    trimmed = [len(demo) - len(xi) for demo, xi in zip(kept, paths)]
    if preparation.retime:
        length = int(np.median([len(xi) for xi in paths]))
        paths = [_resample(xi, length) for xi in paths]
    prepared = []
    for xi in paths:
        if preparation.smooth and len(xi) > preparation.smooth:
            xi = savgol_filter(xi, preparation.smooth, SMOOTHING_ORDER, axis=0, mode="interp")
        if preparation.align_ends:
            xi = _align_end(xi)
        prepared.append(from_goal_coordinates(xi, goal, manifold))
    return PreparedDemos(prepared, np.asarray(goal, dtype=float), indices, left_out, trimmed)
