"""`mg eval peg`: success of learnt vector fields against the amount of data (thesis Fig. 3.10).

For every model and data fraction a field is fitted by velocity matching (`mg_policies.iflow.fit`)
to the first `fraction` of the RRT-Connect demonstrations (`mg_envs.se2_peg.demos`, 1000 by
default), then drives `mg/SE2Peg-v0` from `episodes` seeded starts (episode i: seed + i, the same
starts for every model and fraction) through `ArmFieldPolicy`. An episode succeeds when the
peg reaches the hole's bottom before any contact and within the env's 10 s; it collides when
the robot touches a wall or itself first. Rows: `{"model", "data_fraction", "demos",
"episodes", "success", "collide", "train_time_s"}` (success and collide as fractions of the
episodes).

Models, each fitted with the same data, iterations and seed:
- `se2-bounded`: the stable field on SE(2) through the bounded flow (Eqs. 3.19-3.27);
- `se2-coupling`: the same stable field through an affine coupling INN on R³ (the "vanilla
  INN" of the thesis: not confined to the first cover);
- `se2-mlp`: an unconstrained MLP in the tangent coordinates of SE(2) at the goal;
- `config-space`: the stable field with the bounded flow in the arm's 5-D joint space, towards
  the demonstrations' goal configuration (`EuclideanChart` over the joint ranges).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from mg_envs.se2_peg.demos import PegDemonstrations, peg_demonstrations
from mg_envs.se2_peg.scene import planar_robot_and_goal
from mg_policies.iflow import EuclideanChart, MLPVectorField, SE2Chart, StableVectorField, fit, save_checkpoint
from mg_policies.iflow.arm_policy import ArmFieldPolicy
from mg_policies.iflow.models import build_field
from mg_policies.iflow.training import TrainingLog

MODELS = ("se2-bounded", "se2-coupling", "se2-mlp", "config-space")
FRACTIONS = (0.01, 0.05, 0.1, 0.25, 0.5, 1.0)
DEMOS = 1000
# the SE(2) chart's box on the goal-frame log coordinates ρ (m): the demonstrations stay within
# 0.9 m of the goal, 90 degrees of its heading; a tighter box leaves the bounded flow more room to
# deform where the data are (docs/results/design_choices.md)
SE2_HALF_EXTENTS = (1.5, 1.5)
ENV_ID = "mg/SE2Peg-v0"


def build_peg_field(model: str, seed: int) -> StableVectorField | MLPVectorField:
    """A fresh field of the named model (float32), module docstring."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose from {list(MODELS)}")
    if model == "config-space":
        robot = planar_robot_and_goal()[0]
        chart = EuclideanChart(half_extents=(robot.q_upper - robot.q_lower).tolist())
        return build_field(chart, "bounded", seed=seed)
    return build_field(SE2Chart(half_extents=SE2_HALF_EXTENTS), model.removeprefix("se2-"), seed=seed)


@dataclass(frozen=True)
class PegJob:
    """One fit-and-evaluate of a model on a fraction of the demonstrations (picklable)."""

    model: str
    fraction: float
    seed: int
    episodes: int
    iterations: int
    demos: int = DEMOS
    demo_seed: int = 0
    checkpoint_dir: str | None = None


def demo_count(fraction: float, demos: int) -> int:
    return max(1, int(round(fraction * demos)))


def run_episodes_in_lockstep(policy: ArmFieldPolicy, seeds: list[int]) -> list[dict[str, bool]]:
    """One episode per seed, all envs stepped together (one batched field query per step); an
    episode ends at its first success, its first contact or the time limit."""
    envs = [gym.make(ENV_ID) for _ in seeds]
    outcomes: list[dict[str, bool] | None] = [None] * len(seeds)
    for env, seed in zip(envs, seeds):
        env.reset(seed=seed)
    active = list(range(len(envs)))
    while active:
        actions = policy.actions([envs[i] for i in active])
        still = []
        for i, action in zip(active, actions):
            _, _, terminated, truncated, info = envs[i].step(action)
            if info["success"] or info["collision"] or terminated or truncated:
                outcomes[i] = {"success": bool(info["success"] and not info["collision"]), "collide": info["collision"]}
            else:
                still.append(i)
        active = still
    for env in envs:
        env.close()
    return outcomes  # type: ignore[return-value]


def fit_peg_field(
    model: str, demos: PegDemonstrations, iterations: int, seed: int, checkpoint: Path | None = None
) -> tuple[StableVectorField | MLPVectorField, TrainingLog]:
    """`model` fitted to `demos` (the tip's poses, or the joints for `config-space`), in eval
    mode, and saved to `checkpoint` when given (its config: model, demos, seed, goal, space)."""
    field = build_peg_field(model, seed)
    joint_space = model == "config-space"
    trajectories = demos.configurations if joint_space else demos.poses
    goal = demos.goal_configuration if joint_space else demos.goal_pose
    log = fit(field, list(trajectories), goal, dt=demos.dt, iterations=iterations, seed=seed, progress=False)
    field.eval()
    if checkpoint is not None:
        config = {
            "model": model,
            "demos": len(demos),
            "seed": seed,
            "goal": np.asarray(goal).tolist(),
            "space": "joint" if joint_space else "task",
        }
        save_checkpoint(checkpoint, field, config)
    return field, log


def run_peg_job(job: PegJob) -> dict[str, Any]:
    """Fit `job.model` to its share of the demonstrations and evaluate it: the result row."""
    demos = peg_demonstrations(job.demos, seed=job.demo_seed, progress=False).subset(
        demo_count(job.fraction, job.demos)
    )
    joint_space = job.model == "config-space"
    checkpoint = None
    if job.checkpoint_dir is not None:
        checkpoint = Path(job.checkpoint_dir) / f"{job.model}_{job.fraction:g}.pt"
    field, log = fit_peg_field(job.model, demos, job.iterations, job.seed, checkpoint)
    policy = ArmFieldPolicy(field, gym.make(ENV_ID), space="joint" if joint_space else "task")
    outcomes = run_episodes_in_lockstep(policy, list(range(job.seed, job.seed + job.episodes)))
    return {
        "model": job.model,
        "data_fraction": job.fraction,
        "demos": len(demos),
        "episodes": job.episodes,
        "success": float(np.mean([o["success"] for o in outcomes])),
        "collide": float(np.mean([o["collide"] for o in outcomes])),
        "train_time_s": log.seconds,
    }


def peg_jobs(
    models, fractions, seed: int, episodes: int, iterations: int, checkpoint_dir: str | None, demos: int = DEMOS
) -> list[PegJob]:
    return [PegJob(m, f, seed, episodes, iterations, demos, 0, checkpoint_dir) for m in models for f in fractions]


def plot_success_vs_data(rows: list[dict], path: Path) -> None:
    """Fig. 3.10 (right): success rate against the share of the demonstrations, one line per
    model; collisions dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(7.5, 4))
    for model in dict.fromkeys(row["model"] for row in rows):
        mine = sorted((row for row in rows if row["model"] == model), key=lambda row: row["data_fraction"])
        fractions = [100 * row["data_fraction"] for row in mine]
        (line,) = axis.plot(fractions, [row["success"] for row in mine], "o-", label=model)
        axis.plot(fractions, [row["collide"] for row in mine], "x--", color=line.get_color(), alpha=0.6)
    axis.set_xscale("log")
    axis.set_xlabel("demonstrations used (%)")
    axis.set_ylabel("success (solid), collision (dashed)")
    axis.set_ylim(-0.03, 1.03)
    axis.grid(alpha=0.3)
    axis.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    episodes = rows[0]["episodes"] if rows else 0
    axis.set_title(f"SE(2) peg-in-hole, {episodes} starts per point")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_demonstrations(demos, path: Path, shown: int = 200) -> None:
    """The tip's paths of the first `shown` demonstrations, the peg drawn every 0.3 s, and the
    wall with its hole (Fig. 3.10, left)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from mg_envs.se2_peg import scene

    figure, axis = plt.subplots(figsize=(5.5, 6))
    for poses in demos.poses[:shown]:
        (line,) = axis.plot(poses[:, 0, 2], poses[:, 1, 2], lw=0.7, alpha=0.7)
        for pose in poses[::30]:
            start, direction = pose[:2, 2], pose[:2, 0]
            end = start + scene.PEG_LENGTH * direction
            axis.plot([start[0], end[0]], [start[1], end[1]], color=line.get_color(), lw=2, alpha=0.35)
    low, high = scene.WALL_Y_RANGE
    hole_low = scene.HOLE_CENTER_Y - scene.hole_half_width()
    hole_high = scene.HOLE_CENTER_Y + scene.hole_half_width()
    front, depth, thickness = scene.WALL_FRONT_X, scene.HOLE_DEPTH, scene.WALL_THICKNESS
    for x, y, width, height in (
        (front, low, thickness, hole_low - low),
        (front, hole_high, thickness, high - hole_high),
        (front + depth, hole_low, thickness - depth, hole_high - hole_low),
    ):
        axis.add_patch(Rectangle((x, y), width, height, color="0.55"))
    axis.plot(*demos.goal_pose[:2, 2], "k*", markersize=8)
    axis.set_aspect("equal")
    axis.set_xlim(-0.3, 1.1)
    axis.set_xlabel("x (m)")
    axis.set_ylabel("y (m)")
    axis.set_title(f"RRT-Connect demonstrations: {min(shown, len(demos))} of {len(demos)} (peg every 0.3 s)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
