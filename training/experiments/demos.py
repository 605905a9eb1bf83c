"""`mg eval demos`: a user's own demonstrations split, fitted and measured where the fit never looked.

Split: a permutation drawn from `seed` puts round(holdout·N) demonstrations aside (at least
one, and at least two are left to fit); the others are prepared and fitted exactly as by
`mg train iflow` (`training.train.iflow.fit_demonstrations`). The held-out demonstrations stay
raw: they are what a user's next demonstration would look like.

From each held-out demonstration's first point these paths are compared with it:
- `field`: the fitted field integrated by its chart's retraction every `dt` for twice the
  demonstration's duration (`mg_policies.iflow.metrics.reproduce`, float64);
- `geodesic`: the geodesic from the same start to the field's goal at constant speed over the
  demonstration's duration, then at rest at the goal: what a user gets without learning;
- `lieflows` (`--lieflows`, SE(3)): the authors' LieFlows model fitted by their own pipeline on
  the same training demonstrations and rolled out from the same starts (`lieflows_peer`); its
  distances to the goal are to its own goal (the meta says how far that is from mg's);
- `ceiling` (`--ceiling`): per metric, the best training demonstration moved to the same start,
  chosen knowing the held-out one (`demo_ceiling`): as close as one human demonstration of the
  set comes.

Metrics (`path_metrics`), per held-out demonstration and path; distances are in metres between the
translations on SE(n), in radians between the 2-D log coordinates at the goal on S²; angles
(SE(n)) are rotation angles in radians:
- `timed_m` / `timed_rad`: the mean over the demonstration's samples of the distance / angle at
  equal times (speed and timing count);
- `matched_m` / `matched_rad`: the same with the demonstration's duration given to the path as
  it is to the geodesic: the path run faster or slower (x(c·t), which is the same field scaled
  by c, stable alike) so that it covers 95 % of its start's distance to the goal (in the goal
  coordinates) when the geodesic does, at 95 % of the duration (`duration_matched`; None, left
  out of the means, if the field never covers it within twice the duration). A field cannot
  tell from a start how fast a person will move; this separates the wrong speed from the wrong path;
- `shape_m`: the timing-free path error (`shape_error`, both paths resampled at equal arc-length
  steps, the path over twice the demonstration's duration), `dtw_m` (the sum of distances along
  the best alignment, `dtw`) and `frechet_m` (`frechet`) over the same paths;
- `final_m_1x`, `final_m_1.5x`, `final_m_2x` and the same `final_rad_*`: the distance / angle
  from the goal after 1, 1.5 and 2 times the demonstration's duration.
Rows: one per held-out demonstration and path, then `summary_rows` (means, and the largest
final distance and angle at 1.5 times the duration) per path; `fit_s` and the velocity MSE
before and after the fit go to meta.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mg_envs.lie import s2
from mg_policies.iflow.metrics import dtw, frechet, reproduce, shape_error
from mg_policies.iflow.models import BOUNDED_HIDDEN, BOUNDED_STEPS
from mg_policies.iflow.preprocess import GROUPS, NO_PREPARATION, Preparation, from_goal_coordinates, goal_coordinates
from training.experiments import demo_ceiling
from training.experiments.demo_ceiling import best_per_metric
from training.experiments.lieflows_peer import LieFlowsPeer, PeerFit
from training.train.iflow import BOX_MARGIN, fit_demonstrations

PATHS = ("field", "geodesic", "lieflows", "ceiling")
FINAL_TIMES = (1.0, 1.5, 2.0)
REPRODUCTION_DURATIONS = 2.0  # the field runs twice the demonstration's duration
ARRIVAL = 0.95  # the share of the start's distance to the goal covered on "arrival" (`arrival_time`)


@dataclass(frozen=True)
class DemoSplit:
    """Indices of the demonstrations fitted and held out."""

    train: list[int]
    held_out: list[int]


def split(count: int, holdout: float, seed: int) -> DemoSplit:
    """round(holdout·count) held out by a permutation drawn from `seed` (at least 1; 2 left to fit)."""
    if count < 3:
        raise ValueError(f"a held-out split needs at least 3 demonstrations, got {count}")
    held = min(max(1, round(holdout * count)), count - 2)
    order = np.random.default_rng(seed).permutation(count)
    return DemoSplit(sorted(order[held:].tolist()), sorted(order[:held].tolist()))


def features(points: np.ndarray, goal: np.ndarray, chart: str) -> np.ndarray:
    """(T, d) coordinates the distances are taken in: translations (SE(n)), log coordinates at the goal (S²)."""
    if chart == "s2":
        return goal_coordinates(points, goal, chart)
    return np.asarray(points)[:, :-1, -1]


def angles(a: np.ndarray, b: np.ndarray, chart: str) -> np.ndarray | None:
    """Rotation angles (T,) between the poses a and b (SE(n)); None on S²."""
    if chart == "s2":
        return None
    group = GROUPS[chart]
    relative = group.inverse(torch.as_tensor(a)) @ torch.as_tensor(b)
    xi = group.log(relative)
    return xi[..., 2:].abs()[..., 0].numpy() if chart == "se2" else xi[..., 3:].norm(dim=-1).numpy()


def geodesic(start: np.ndarray, goal: np.ndarray, chart: str, samples: int, total: int) -> np.ndarray:
    """`total` points from start to goal along the geodesic, at constant speed over `samples`, then at the goal."""
    progress = np.minimum(np.arange(total) / max(samples - 1, 1), 1.0)
    x, g = torch.as_tensor(start), torch.as_tensor(goal)
    s = torch.as_tensor(progress)
    if chart == "s2":
        v = s2.log(x, g)
        return s2.exp(x.expand(total, 3), s[:, None] * v).numpy()
    group = GROUPS[chart]
    xi = group.log(group.inverse(x) @ g)
    return (x @ group.exp(s[:, None] * xi)).numpy()


def arrival_time(path: np.ndarray, goal: np.ndarray, chart: str) -> float | None:
    """The (fractional) sample at which the path first covers ARRIVAL of its start's distance to the
    goal, ‖ξ(t)‖ ≤ (1 − ARRIVAL)·‖ξ(0)‖ in the goal coordinates (None if it never does)."""
    remaining = np.linalg.norm(goal_coordinates(path, goal, chart), axis=1)
    threshold = (1 - ARRIVAL) * remaining[0]
    below = np.flatnonzero(remaining <= threshold)
    if len(below) == 0 or remaining[0] <= 0:
        return None
    k = int(below[0])
    if k == 0:
        return 0.0
    return k - 1 + (remaining[k - 1] - threshold) / (remaining[k - 1] - remaining[k])


def time_scaled(path: np.ndarray, goal: np.ndarray, chart: str, rate: float, samples: int) -> np.ndarray | None:
    """`samples` points of the path run `rate` times as fast (x(rate·t), linear in the goal
    coordinates between samples), or None if the path is too short for it."""
    times = rate * np.arange(samples)
    if times[-1] > len(path) - 1:
        return None
    xi = goal_coordinates(path, goal, chart)
    lower = np.minimum(np.floor(times).astype(int), len(path) - 2)
    weight = (times - lower)[:, None]
    return from_goal_coordinates((1 - weight) * xi[lower] + weight * xi[lower + 1], goal, chart)


def duration_matched(path: np.ndarray, demo: np.ndarray, goal: np.ndarray, chart: str) -> np.ndarray | None:
    """The path run faster or slower so that it arrives (`arrival_time`) when the geodesic at the
    demonstration's duration does, at ARRIVAL·(T − 1): what the field does given the duration."""
    arrival = arrival_time(path, goal, chart)
    if arrival is None or len(demo) < 2:
        return None
    return time_scaled(path, goal, chart, arrival / (ARRIVAL * (len(demo) - 1)), len(demo))


def path_metrics(path: np.ndarray, demo: np.ndarray, goal: np.ndarray, chart: str) -> dict[str, float]:
    """The module docstring's metrics of one path (2T samples from the demo's start) against one demo (T)."""
    samples = len(demo)
    ours, theirs = features(path, goal, chart), features(demo, goal, chart)
    target = features(goal[None], goal, chart)[0]
    matched = duration_matched(path, demo, goal, chart)
    matched_gaps = None if matched is None else np.linalg.norm(features(matched, goal, chart) - theirs, axis=1)
    row = {
        "timed_m": float(np.linalg.norm(ours[:samples] - theirs, axis=1).mean()),
        "matched_m": None if matched_gaps is None else float(matched_gaps.mean()),
        "shape_m": shape_error(ours, theirs),
        "dtw_m": dtw(ours, theirs),
        "frechet_m": frechet(ours, theirs),
    }
    turned = angles(path[:samples], demo, chart)
    if turned is not None:
        row["timed_rad"] = float(turned.mean())
        row["matched_rad"] = None if matched is None else float(angles(matched, demo, chart).mean())
    for factor in FINAL_TIMES:
        index = min(int(round(factor * samples)) - 1, len(path) - 1)
        row[f"final_m_{factor:g}x"] = float(np.linalg.norm(ours[index] - target))
        if turned is not None:
            row[f"final_rad_{factor:g}x"] = float(angles(path[index : index + 1], goal[None], chart)[0])
    return row


@dataclass(frozen=True)
class DemoEvaluation:
    """One `mg eval demos` run's settings (training.train.iflow.fit_demonstrations)."""

    chart: str
    dt: float
    holdout: float = 0.2
    seed: int = 0
    model: str = "bounded"
    iterations: int = 3000
    steps: int = BOUNDED_STEPS
    hidden: int = BOUNDED_HIDDEN
    box_margin: float = BOX_MARGIN
    preparation: Preparation = NO_PREPARATION
    ceiling: bool = False


def evaluate(
    demos: list[np.ndarray], job: DemoEvaluation, goal: np.ndarray | None = None, peer: LieFlowsPeer | None = None
) -> tuple[list[dict], dict, dict]:
    """(rows, meta, paths): fit on the training split, measure on the held-out one (module docstring).
    `paths` maps each reproduced path's name to its held-out paths and holds the demos and the goal, for the figure.
    `job.ceiling` adds the `ceiling` rows (`demo_ceiling`), `peer` the `lieflows` rows (`lieflows_peer`)."""
    parts = split(len(demos), job.holdout, job.seed)
    train = [demos[i] for i in parts.train]
    field, log, prepared = fit_demonstrations(
        train, job.chart, goal, job.dt, model=job.model, iterations=job.iterations, steps=job.steps,
        hidden=job.hidden, box_margin=job.box_margin, seed=job.seed, preparation=job.preparation,
        source="the training demonstrations",
    )  # fmt: skip
    held = [demos[i] for i in parts.held_out]
    starts = np.stack([demo[0] for demo in held])
    total = int(round(REPRODUCTION_DURATIONS * max(len(demo) for demo in held)))
    reproduced = {"field": reproduce(field, starts, prepared.goal, job.dt, total - 1, progress=True)}
    goals = {"field": prepared.goal, "geodesic": prepared.goal}
    meta = {}
    if peer is not None:
        fitted = peer.fit_and_reproduce(train, starts, job.dt, total - 1, job.seed)
        reproduced["lieflows"], goals["lieflows"] = fitted.paths, fitted.goal
        meta["lieflows"] = peer_meta(fitted, peer, prepared.goal, parts.held_out)
    rows, paths = [], {name: [] for name in PATHS} | {"demos": held, "goal": prepared.goal}
    for k, (index, demo) in enumerate(zip(parts.held_out, held)):
        length = int(round(REPRODUCTION_DURATIONS * len(demo)))
        candidates = {name: path[k][:length] for name, path in reproduced.items()}
        candidates["geodesic"] = geodesic(demo[0], prepared.goal, job.chart, len(demo), length)
        measured = {name: path_metrics(path, demo, goals[name], job.chart) for name, path in candidates.items()}
        if job.ceiling:
            moved = demo_ceiling.candidates(demo, train, prepared.goal, job.chart, length)
            measured["ceiling"] = best_per_metric([path_metrics(p, demo, prepared.goal, job.chart) for p in moved])
        for name in (name for name in PATHS if name in measured):
            if name in candidates:  # the ceiling is per metric, no one path
                paths[name].append(candidates[name])
            rows.append({"path": name, "demo": index, "duration_s": round(len(demo) * job.dt, 4)} | measured[name])
    meta |= {
        "fit_s": log.seconds, "mse_before": log.mse_before, "mse_after": log.mse_after,
        "diverged_at": log.diverged_at, "train": parts.train, "held_out": parts.held_out,
        "left_out": [parts.train[i] for i in prepared.left_out], "trimmed": prepared.trimmed,
        "preparation": job.preparation.config, "model": job.model, "iterations": job.iterations,
        "steps": job.steps, "hidden": job.hidden, "box_margin": job.box_margin, "holdout": job.holdout,
        "chart": job.chart, "dt": job.dt, "ceiling": job.ceiling,
    }  # fmt: skip
    return rows, meta, paths


def peer_meta(fitted: PeerFit, peer: LieFlowsPeer, goal: np.ndarray, held_out: list[int]) -> dict:
    """The LieFlows fit's settings, time, loss and versions, and how far its goal is from mg's."""
    position = float(np.linalg.norm(fitted.goal[:3, 3] - goal[:3, 3]))
    angle = float(angles(fitted.goal[None], goal[None], "se3")[0])
    return {
        "epochs": peer.epochs, "fit_s": fitted.fit_s, "final_loss": fitted.loss[-1] if fitted.loss else None,
        "best_epoch": fitted.loss_epochs[-1] if fitted.loss_epochs else None, "versions": fitted.versions,
        "diverged": [index for index, gone in zip(held_out, fitted.diverged) if gone],
        "goal_from_mg_goal_m": position, "goal_from_mg_goal_rad": angle, "source": peer.source,
    }  # fmt: skip


def _mean_of_known(values: list[float | None]) -> float | None:
    known = [value for value in values if value is not None]
    return float(np.mean(known)) if known else None


def summary_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per path: the mean of every metric over the held-out demonstrations, and the largest final distances."""
    summary = []
    for name in PATHS:
        mine = [row for row in rows if row["path"] == name]
        if not mine:
            continue
        metrics = [key for key in mine[0] if key not in ("path", "demo", "duration_s")]
        entry: dict[str, Any] = {"path": name, "held_out": len(mine)}
        entry |= {key: _mean_of_known([row[key] for row in mine]) for key in metrics}
        entry |= {f"max_{key}": float(np.max([row[key] for row in mine])) for key in metrics if "1.5x" in key}
        summary.append(entry)
    return summary


def plot_reproductions(paths: dict, chart: str, dt: float, path: Path) -> None:
    """The held-out demonstrations (solid) against the field's reproductions (dashed), the
    geodesics (dotted) and LieFlows' reproductions where they were run (dash-dot): two
    projections of the paths, and the distance to the goal over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    goal = paths["goal"]
    planes = [(0, 1), (0, 2)] if chart == "se3" else [(0, 1)]
    names = "xyz" if chart != "s2" else ("u1", "u2")
    figure, axes = plt.subplots(1, len(planes) + 1, figsize=(5 * (len(planes) + 1), 4.5))
    target = features(goal[None], goal, chart)[0]
    for k, demo in enumerate(paths["demos"]):
        color = f"C{k % 10}"
        curves = {
            "demo": (features(demo, goal, chart), "-"),
            "field": (features(paths["field"][k], goal, chart), "--"),
            "geodesic": (features(paths["geodesic"][k], goal, chart), ":"),
        }
        if paths["lieflows"]:
            curves["LieFlows"] = (features(paths["lieflows"][k], goal, chart), "-.")
        for axis, (i, j) in zip(axes, planes):
            for label, (points, style) in curves.items():
                axis.plot(points[:, i], points[:, j], style, color=color, lw=1.0, label=label if k == 0 else None)
            axis.plot(points[0, i], points[0, j], "o", color=color, ms=3)
        for label, (points, style) in curves.items():
            seconds = np.arange(len(points)) * dt
            distance = np.linalg.norm(points - target, axis=1)
            axes[-1].plot(seconds, distance, style, color=color, lw=1.0, label=label if k == 0 else None)
    for axis, (i, j) in zip(axes, planes):
        axis.plot(target[i], target[j], "k*", ms=10)
        axis.set_xlabel(f"{names[i]} ({'rad' if chart == 's2' else 'm'})")
        axis.set_ylabel(f"{names[j]} ({'rad' if chart == 's2' else 'm'})")
        axis.set_aspect("equal", adjustable="datalim")
        axis.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(f"{len(paths['demos'])} held-out demonstrations")
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_ylabel(f"distance to the goal ({'rad' if chart == 's2' else 'm'})")
    peer = ", dash-dot: LieFlows" if paths["lieflows"] else ""
    axes[-1].set_title(f"solid: demonstration, dashed: field, dotted: geodesic{peer}", fontsize=9)
    axes[-1].grid(alpha=0.3)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
