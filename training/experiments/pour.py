"""`mg eval pour`: stable fields on SE(3) against Euler angles in the pouring task (thesis Fig. 3.11).

Every model is fitted by velocity matching (`mg_policies.iflow.fit`) to the same pouring
demonstrations (`mg_envs.se3_pour.demos`, 30 by default), then drives `mg/SE3Pour-v0` through
`ArmFieldPolicy` from `episodes` seeded starts of each start set (`close`, `far`, `random`;
episode i: seed + i, the same starts for every model) in each scenario (`normal`,
`disturbance`: force pulses on the links; `moving-target`: the pot slides mid-episode and the
goal follows it). An episode runs the env's whole 15 s unless the robot collides; it succeeds
when the cup reached the pouring pose (the env's `success`) without a collision; its balls are
those in the pot at its end. Rows: `{"model", "start", "scenario", "episodes", "success",
"balls_mean", "collide"}` (success and collide as fractions of the episodes).

Fit quality: `held_out` more demonstrations (8 by default, 21 % of the 38) are generated and
never trained on; each fitted field is integrated kinematically from their starts (`dt` steps
of the chart's retraction, for the demonstration's duration and 5 s more) and compared with them:
`position_error_m`, the distance from each of the demonstration's cup positions to the nearest
position of the reproduction, averaged along the demonstration (how far the path strays from
the demonstrated one, whatever its speed); `timed_error_m`, the distance between the two at the
same time, averaged likewise (the demonstrations' speeds are drawn at random, 0.25-0.4 m/s,
which no field can tell from the start); `final_distance_m` and `final_angle_rad`, the
reproduction's end against the goal. Rows `{"model", "train_time_s", "mse", "held_out",
"position_error_m", "timed_error_m", "final_distance_m", "final_angle_rad"}` (the means over the
held-out demonstrations) go to the JSON's `meta["fit_quality"]`.

Models, fitted with the same data, iterations and seed:
- `se3-bounded`: the stable field on SE(3) through the bounded flow (Eqs. 3.19-3.27, 10
  Euler steps), executed by operational-space control (its compiled snapshot `FastSE3Field`);
- `se3-coupling`: the same stable field through an affine coupling INN on R⁶ (the thesis's
  "vanilla INN", not confined to the first cover), by operational-space control;
- `euler`: the stable field with the bounded flow on R⁶ of the cup's position and roll, pitch,
  yaw (`mg_envs.lie.euler`), executed by position control (the thesis's baseline): the
  demonstrations' angles unwrapped along each demonstration, backwards from the goal's
  principal values, so that every one ends at the same goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mg_envs.lie.euler import matrix_to_rpy, rpy_to_matrix
from mg_envs.se3_pour.demos import PourDemonstrations, pour_demonstrations
from mg_policies.iflow import EuclideanChart, SE3Chart, StableVectorField, fit, load_checkpoint, save_checkpoint
from mg_policies.iflow.arm_policy import ArmFieldPolicy
from mg_policies.iflow.metrics import reproduce
from mg_policies.iflow.models import build_field

MODELS = ("se3-bounded", "se3-coupling", "euler")
STARTS = ("close", "far", "random")
SCENARIOS = ("normal", "disturbance", "moving-target")
DEMOS = 30
HELD_OUT = 8
EXTRA_SECONDS = 5.0  # the reproductions run this long past the demonstration's end
ENV_ID = "mg/SE3Pour-v0"
# the chart boxes around the goal: the demonstrations' goal-frame log coordinates ρ stay within
# 1.0 m, their positions within 0.9 m of the goal's, and their unwrapped Euler angles within
# 2.6 rad of the goal's (30 demonstrations of seed 0)
SE3_HALF_EXTENTS = (1.5, 1.5, 1.5)
EULER_HALF_EXTENTS = (1.5, 1.5, 1.5, 2 * np.pi, 2 * np.pi, 2 * np.pi)
# Euler steps of both bounded flows: 10 keep one SE(3) query of the compiled snapshot well under
# a millisecond (`mg bench iflow`, bounded-compiled), within the 10 ms control step
BOUNDED_STEPS = 10


def euler_coordinates(poses: np.ndarray, unwrap: bool = False) -> np.ndarray:
    """(T, 6) position and roll, pitch, yaw of (T, 4, 4) poses: principal values, or with
    `unwrap` continuous along the sequence and equal to the principal values at its end."""
    angles = matrix_to_rpy(poses[:, :3, :3])
    if unwrap:
        angles = np.unwrap(angles[::-1], axis=0)[::-1]
    return np.concatenate([poses[:, :3, 3], angles], axis=1)


def build_pour_field(model: str, seed: int) -> StableVectorField:
    """A fresh field of the named model (float32), module docstring."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose from {list(MODELS)}")
    if model == "euler":
        return build_field(EuclideanChart(half_extents=EULER_HALF_EXTENTS), "bounded", BOUNDED_STEPS, seed)
    return build_field(SE3Chart(half_extents=SE3_HALF_EXTENTS), model.removeprefix("se3-"), BOUNDED_STEPS, seed)


def space_of(model: str) -> str:
    return "euler" if model == "euler" else "task"


def training_data(model: str, trajectories: list[np.ndarray], goal_pose: np.ndarray):
    """The demonstrations (cup poses) and the goal in the model's coordinates."""
    if model == "euler":
        return [euler_coordinates(p, unwrap=True) for p in trajectories], euler_coordinates(goal_pose[None])[0]
    return list(trajectories), goal_pose


def as_poses(model: str, points: np.ndarray) -> np.ndarray:
    """(..., 4, 4) cup poses of points in the model's coordinates."""
    if model != "euler":
        return points
    poses = np.zeros((*points.shape[:-1], 4, 4))
    poses[..., :3, :3], poses[..., :3, 3], poses[..., 3, 3] = rpy_to_matrix(points[..., 3:]), points[..., :3], 1.0
    return poses


def fit_quality(model: str, field: StableVectorField, held_out: list[np.ndarray], goal_pose: np.ndarray, dt: float):
    """The held-out reproduction errors of the module docstring, means over the demonstrations."""
    longest = max(len(p) for p in held_out)
    steps = longest - 1 + int(round(EXTRA_SECONDS / dt))
    starts, goal = training_data(model, [p[:1] for p in held_out], goal_pose)
    paths = as_poses(model, reproduce(field, np.concatenate(starts), goal, dt, steps))
    errors, timed, distances, angles = [], [], [], []
    for path, demo in zip(paths, held_out):
        gaps = np.linalg.norm(demo[:, None, :3, 3] - path[None, :, :3, 3], axis=-1)  # (demo, reproduction)
        errors.append(gaps.min(axis=1).mean())
        timed.append(np.linalg.norm(path[: len(demo), :3, 3] - demo[:, :3, 3], axis=1).mean())
        distances.append(np.linalg.norm(path[-1, :3, 3] - goal_pose[:3, 3]))
        cosine = 0.5 * (np.trace(path[-1, :3, :3].T @ goal_pose[:3, :3]) - 1.0)
        angles.append(np.arccos(np.clip(cosine, -1.0, 1.0)))
    return {
        "held_out": len(held_out),
        "position_error_m": float(np.mean(errors)),
        "timed_error_m": float(np.mean(timed)),
        "final_distance_m": float(np.mean(distances)),
        "final_angle_rad": float(np.mean(angles)),
    }


@dataclass(frozen=True)
class PourFit:
    """One model's fit (picklable): its checkpoint goes to `checkpoint`."""

    model: str
    seed: int
    iterations: int
    checkpoint: str
    demos: int = DEMOS
    held_out: int = HELD_OUT
    demo_seed: int = 0


def run_pour_fit(job: PourFit) -> dict[str, Any]:
    """Fit the model on the first `demos` demonstrations, save it, measure it on the held-out ones."""
    demos = pour_demonstrations(job.demos + job.held_out, seed=job.demo_seed, progress=False)
    field = build_pour_field(job.model, job.seed)
    trajectories, goal = training_data(job.model, demos.poses[: job.demos], demos.goal_pose)
    log = fit(field, trajectories, goal, dt=demos.dt, iterations=job.iterations, seed=job.seed, progress=False)
    config = {"model": job.model, "seed": job.seed, "goal": np.asarray(goal).tolist(), "space": space_of(job.model)}
    save_checkpoint(job.checkpoint, field.eval(), config)
    quality = fit_quality(job.model, field, demos.poses[job.demos :], demos.goal_pose, demos.dt) if job.held_out else {}
    return {"model": job.model, "train_time_s": log.seconds, "mse": log.mse_after, **quality}


@dataclass(frozen=True)
class PourEpisodes:
    """The episodes of one model in one start set and scenario (picklable)."""

    model: str
    checkpoint: str
    start: str
    scenario: str
    seed: int
    episodes: int


def env_kwargs(start: str, scenario: str) -> dict[str, Any]:
    return {"start": start, "disturbance": scenario == "disturbance", "moving_target": scenario == "moving-target"}


def run_pour_episodes(job: PourEpisodes) -> dict[str, Any]:
    """The job's episodes, all envs stepped together (one batched field query per step)."""
    field, config = load_checkpoint(job.checkpoint)
    envs = [gym.make(ENV_ID, **env_kwargs(job.start, job.scenario)) for _ in range(job.episodes)]
    for i, env in enumerate(envs):
        env.reset(seed=job.seed + i)
    policy = ArmFieldPolicy(field, envs[0], space=config["space"])
    reached = [False] * len(envs)
    outcomes: list[dict[str, Any] | None] = [None] * len(envs)
    active = list(range(len(envs)))
    while active:
        still = []
        for i, action in zip(active, policy.actions([envs[i] for i in active])):
            _, _, terminated, truncated, info = envs[i].step(action)
            reached[i] = reached[i] or info["success"]
            if terminated or truncated:
                outcomes[i] = {
                    "success": reached[i] and not info["collision"],
                    "balls": info["balls_in_pot"],
                    "collide": info["collision"],
                }
            else:
                still.append(i)
        active = still
    for env in envs:
        env.close()
    return {
        "model": job.model,
        "start": job.start,
        "scenario": job.scenario,
        "episodes": job.episodes,
        "success": float(np.mean([o["success"] for o in outcomes])),
        "balls_mean": float(np.mean([o["balls"] for o in outcomes])),
        "collide": float(np.mean([o["collide"] for o in outcomes])),
    }


def plot_pour_results(rows: list[dict], path: Path) -> None:
    """Fig. 3.11 in two panels: success per start set in normal execution, and the balls poured
    per scenario (mean over the start sets), one bar per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(row["model"] for row in rows))
    starts = list(dict.fromkeys(row["start"] for row in rows))
    scenarios = list(dict.fromkeys(row["scenario"] for row in rows))
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    width = 0.8 / max(1, len(models))
    for k, model in enumerate(models):
        mine = {(row["start"], row["scenario"]): row for row in rows if row["model"] == model}
        offsets = np.arange(len(starts)) + (k - (len(models) - 1) / 2) * width
        normal = [mine[(start, "normal")]["success"] if (start, "normal") in mine else np.nan for start in starts]
        left.bar(offsets, normal, width, label=model)
        balls = [
            np.mean([mine[(start, scenario)]["balls_mean"] for start in starts if (start, scenario) in mine])
            for scenario in scenarios
        ]
        right.bar(np.arange(len(scenarios)) + (k - (len(models) - 1) / 2) * width, balls, width, label=model)
    episodes = rows[0]["episodes"] if rows else 0
    left.set_xticks(range(len(starts)), starts)
    left.set_ylim(0, 1.05)
    left.set_ylabel("success (pouring pose reached)")
    left.set_title(f"normal execution, {episodes} starts per set")
    right.set_xticks(range(len(scenarios)), scenarios)
    right.set_ylim(0, 4.2)
    right.set_ylabel("balls in the pot (of 4), mean over the start sets")
    right.set_title("pouring under disturbances and a moving pot")
    for axis in (left, right):
        axis.grid(axis="y", alpha=0.3)
    right.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_demonstrations(demos: PourDemonstrations, path: Path) -> None:
    """The cup's paths seen from above with the table and the pot, and its tilt against the time
    left to the end of each demonstration (the late tilt)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from mg_envs.se3_pour import poses, scene

    figure, (top, tilt) = plt.subplots(1, 2, figsize=(11, 4.5))
    (x0, y0), (hx, hy) = scene.TABLE_CENTER, scene.TABLE_HALF
    top.add_patch(Rectangle((x0 - hx, y0 - hy), 2 * hx, 2 * hy, color=scene.TABLE_RGBA[:3], alpha=0.35))
    top.add_patch(Circle(scene.POT_CENTER, scene.POT_RADIUS, color=scene.POT_RGBA[:3], alpha=0.8))
    for trajectory in demos.poses:
        (line,) = top.plot(trajectory[:, 0, 3], trajectory[:, 1, 3], lw=0.9, alpha=0.8)
        top.plot(trajectory[0, 0, 3], trajectory[0, 1, 3], "o", color=line.get_color(), ms=3)
        seconds_left = (np.arange(len(trajectory)) - len(trajectory) + 1) * demos.dt
        tilts = np.degrees([poses.cup_tilt(pose) for pose in trajectory])
        tilt.plot(seconds_left, tilts, color=line.get_color(), lw=0.9)
    top.plot(0, 0, "ks", ms=6)
    top.plot(*demos.goal_pose[:2, 3], "k*", ms=9)
    top.set_aspect("equal")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title(f"{len(demos)} pouring demonstrations: the cup from above")
    tilt.set_xlabel("time to the end of the demonstration (s)")
    tilt.set_ylabel("cup tilt from upright (degrees)")
    tilt.set_title("a late tilt")
    tilt.grid(alpha=0.3)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
