"""`mg eval pick`: picking amidst clutter by each planner at each particle count (thesis Fig. 5.5).

For every level, `episodes` layouts of `mg/PickClutter-v0` (episode k's reset seed is
1000 · seed + k, the same layouts for every method and particle count); each planner of
`mg_policies.pick.policy` plans the pick on one torch thread (the plan's seconds, the mug's
code fitted beforehand) and the env executes it. The grasp classifier of `joint-classifier` and
`joint-classifier-logp` is trained here as `mg eval grasp` trains it
(`training.experiments.grasp.train_dataset_classifier`, on DiF's codes and the checkpoint's dataset) and
saved in OUT/classifier.pt.

Rows `{"method", "particles", "level", "episodes", "success", "plan_time_s"}` (success the
share of picks that lifted the mug, plan_time_s the median plan) with `obstacle_contacts` (the
share of picks that touched an obstacle); `pick_results.png` plots success against particles,
one panel per level.
"""

from __future__ import annotations

import functools
import statistics
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from mg_envs.pick_clutter.env import PickClutterEnv, waypoints_to_action
from mg_policies.grasp import baselines
from mg_policies.grasp.checkpoint import load_grasp_dif
from mg_policies.pick.policy import CLASSIFIER_METHODS, PickPlanner
from training.experiments.grasp import checkpoint_dataset, train_dataset_classifier


@dataclass(frozen=True)
class PickJob:
    """One planned pick: a method at a particle count on episode `episode` of a level."""

    method: str
    particles: int
    level: str
    episode: int
    seed: int
    checkpoint: str
    classifier: str | None


@functools.lru_cache(maxsize=8)
def _planner(method: str, particles: int, checkpoint: str, classifier: str | None, seed: int) -> PickPlanner:
    model, info, _ = load_grasp_dif(checkpoint)
    grasp_classifier = None
    if method in CLASSIFIER_METHODS:
        grasp_classifier = baselines.GraspClassifier(model.config["code_dim"])
        grasp_classifier.load_state_dict(torch.load(classifier, weights_only=True))
    return PickPlanner(method, particles, model, info["training_mugs"], grasp_classifier, seed)


@functools.lru_cache(maxsize=3)
def _env(level: str) -> PickClutterEnv:
    return PickClutterEnv(level)


def run_pick(job: PickJob) -> dict:
    """Plan and execute one pick (module docstring)."""
    torch.set_num_threads(1)
    planner = _planner(job.method, job.particles, job.checkpoint, job.classifier, job.seed)
    env = _env(job.level)
    episode_seed = 1000 * job.seed + job.episode
    env.reset(seed=episode_seed)
    waypoints = planner.plan(env, torch.Generator().manual_seed(episode_seed))
    _, _, _, _, info = env.step(waypoints_to_action(waypoints, env.joint_low, env.joint_high))
    return {
        "method": job.method, "particles": job.particles, "level": job.level, "episode": job.episode,
        "success": bool(info["success"]), "obstacle_contact": info["obstacle_contacts"] > 0,
        "plan_time_s": planner.plan_seconds,
    }  # fmt: skip


def pick_jobs(
    methods: list[str],
    particles: list[int],
    levels: list[str],
    episodes: int,
    seed: int,
    checkpoint: str,
    out: Path,
    baseline_iterations: int = baselines.BaselineSettings.iterations,
    workers: int = 1,
    progress: bool = True,
    decoupled_particles: list[int] | None = None,
) -> list[PickJob]:
    """Every (method, particles, level, episode) job, the decoupled baseline at
    `decoupled_particles` grasps where given (its plans are cheaper: the thesis runs it to 800);
    trains the classifier first where asked."""
    classifier = None
    if CLASSIFIER_METHODS.keys() & set(methods):
        dif, info, _ = load_grasp_dif(checkpoint)
        data, training, _ = checkpoint_dataset(info, workers, progress)
        settings = baselines.BaselineSettings(iterations=baseline_iterations, seed=seed)
        model = train_dataset_classifier(dif, data, training, settings, progress)
        out.mkdir(parents=True, exist_ok=True)
        classifier = str(out / "classifier.pt")
        torch.save(model.state_dict(), classifier)
    return [
        PickJob(method, count, level, episode, seed, str(checkpoint), classifier)
        for level in levels
        for method in methods
        for count in ((decoupled_particles or particles) if method == "decoupled" else particles)
        for episode in range(episodes)
    ]


def summarise(results: list[dict]) -> list[dict]:
    """One row per (method, particles, level) in the order first seen (module docstring)."""
    groups: dict[tuple, list[dict]] = {}
    for row in results:
        groups.setdefault((row["method"], row["particles"], row["level"]), []).append(row)
    return [
        {
            "method": method,
            "particles": particles,
            "level": level,
            "episodes": len(rows),
            "success": float(np.mean([r["success"] for r in rows])),
            "plan_time_s": statistics.median(r["plan_time_s"] for r in rows),
            "obstacle_contacts": float(np.mean([r["obstacle_contact"] for r in rows])),
        }  # fmt: skip
        for (method, particles, level), rows in groups.items()
    ]


def plot_pick_results(rows: list[dict], path: Path) -> None:
    """Success against particles per method, one panel per level (Fig. 5.5)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = list(dict.fromkeys(row["level"] for row in rows))
    methods = list(dict.fromkeys(row["method"] for row in rows))
    figure, axes = plt.subplots(1, len(levels), figsize=(4.2 * len(levels), 3.6), squeeze=False, sharey=True)
    for axis, level in zip(axes[0], levels):
        for method in methods:
            mine = sorted((r["particles"], r["success"]) for r in rows if r["level"] == level and r["method"] == method)
            axis.plot(*zip(*mine), marker="o", label=method)
        axis.set_xscale("log")
        axis.set_title(level)
        axis.set_xlabel("particles (trajectories, or grasps for decoupled)")
        axis.set_ylim(-0.03, 1.03)
        axis.grid(alpha=0.3)
    axes[0][0].set_ylabel("picks that lifted the mug")
    axes[0][-1].legend(loc="upper left", fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
