"""`mg eval lasa-s2` and `mg eval lasa-2d`: vector fields learnt from LASA.

`lasa-s2`: stable vector fields on S² (thesis Sec. 3.4.1, Fig. 3.8-3.9).

For every shape and model a field is fitted by behavioural cloning (`mg_policies.iflow.fit`) to
the shape's demonstrations on S² (`mg_envs.s2_field.lasa.lasa_on_sphere`: 3 demonstrations of 250
points, the farthest `radius` rad from the goal at the north pole, dt 0.01 s), then
- reproduces each demonstration from its first point for its duration (`rollout_s2`), compared
  in the goal's tangent coordinates (rad): `mse`, `area` (swept area), `dtw`, means over the
  demonstrations;
- is rolled out from 500 uniform starts on the whole sphere (exact antipodes excluded) for
  `HORIZON_S` seconds: `instability_pct` is the share that ends farther than `TOLERANCE` rad
  from the goal.

Models: `bounded` (the thesis's bounded neural-ODE flow between first covers, here of a
time-dependent field ψ(x, t), see `BoundedFlow`), `coupling`
(affine coupling INN on R²) and `kernel` (random-Fourier-feature coupling INN), all inside the
same stable architecture (Eq. 3.19-3.22), and `mlp`, an unconstrained tangent-space field.
Rows: `{"model", "shape", "mse", "area", "dtw", "instability_pct", "train_time_s"}`.

`radius` defaults to π − 0.1, the scaling of the authors' training scripts (LieFlows
``V_S2LASA``): the demonstrations then pass within 0.1 rad of the first cover's boundary, the
antipode, where the bounded flow is pinned to the identity (its displacement at distance d
from the boundary is at most ((1 + γ)^K − 1)·d), so shapes that first move away from the goal
are hard for it. The S² LASA files stored in the same repository (``data/LASA_S2_dataset``, 24
shapes) place the farthest point 1.0 to 2.5 rad from the goal.

`lasa-2d`: the Euclidean ImitationFlow (Sec. 3.2.2) on the planar shapes: all 7 demonstrations,
`PLANAR_POINTS` points each, positions and velocities divided by the shape's largest |coordinate|
(so the units are that of a unit box), trained by velocity (Alg. 5) or density (Alg. 4)
matching. Rows: `{"model": "iflow", "training", "shape", "seds_velocity_error", "mse", "dtw",
"train_time_s"}`: the SEDS error of the field's velocities at the demonstrated points, and MSE /
DTW of its noise-free reproductions from each demonstration's start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mg_envs.lie import s2
from mg_envs.s2_field.lasa import LIEFLOWS_RADIUS, lasa_on_sphere, load_lasa
from mg_policies.iflow import MLPVectorField, S2Chart, StableVectorField, fit, metrics, save_checkpoint
from mg_policies.iflow.euclidean import EuclideanIFlow, fit_euclidean
from mg_policies.iflow.models import build_field as build_named_field
from training.experiments.lieflows_peer import LieFlowsPeer

STARTS = 500
ROLLOUT_DT = 0.05  # s, Euler step on S² of the instability roll-outs
HORIZON_S = 20.0  # 8x the demonstrations' 2.5 s
TOLERANCE = 0.05  # rad
# Training iterations per model when `mg eval lasa-s2` is not given --iterations (why these:
# docs/results/design_choices.md).
DEFAULT_ITERATIONS = {"bounded": 1000, "coupling": 3000, "kernel": 3000, "mlp": 3000}


def build_field(model: str, seed: int) -> StableVectorField | MLPVectorField:
    """A fresh S² field of the named model (float32, `mg_policies.iflow.models`)."""
    return build_named_field(S2Chart(), model, seed=seed)


@dataclass(frozen=True)
class LasaS2Job:
    """One fit-and-evaluate of a model on a shape; picklable for the runner's workers."""

    model: str
    shape: str
    seed: int
    iterations: int
    checkpoint_dir: str | None = None
    radius: float = LIEFLOWS_RADIUS


def reproductions(field, demos) -> np.ndarray:
    """The field's roll-outs from each demonstration's first point for its duration, in the
    goal's tangent coordinates (rad), shaped like `demos.tangent`."""
    goal = torch.as_tensor(demos.goal, dtype=torch.float64)
    positions = torch.as_tensor(demos.positions, dtype=torch.float64)
    paths = metrics.rollout_s2(_float64_velocity(field), positions[:, 0], goal, demos.dt, positions.shape[1] - 1)
    return s2.log_coords(goal.expand_as(paths), paths).numpy()


def reproductions_path(checkpoint: Path) -> Path:
    """Where `run_lasa_s2_job` saves the reproductions of the field in `checkpoint`."""
    return checkpoint.with_name(checkpoint.stem + "_reproductions.npy")


def reproduction_errors(reproduced: np.ndarray, demos) -> dict[str, float]:
    """mse, area and dtw of reproductions (`reproductions`) of `demos` (a `SphereDemonstrations`)."""
    pairs = list(zip(reproduced, demos.tangent))
    return {
        "mse": float(np.mean([metrics.mse(r, d) for r, d in pairs])),
        "area": float(np.mean([metrics.swept_area(r, d) for r, d in pairs])),
        "dtw": float(np.mean([metrics.dtw(r, d) for r, d in pairs])),
    }


def _float64_velocity(field):
    """field.velocity on float64 points, evaluated in the field's own dtype."""
    dtype = next(field.parameters()).dtype

    def velocity(x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return field.velocity(x.to(dtype), goal.to(dtype)).to(torch.float64)

    return velocity


def run_lasa_s2_job(job: LasaS2Job) -> dict[str, Any]:
    """Fit `job.model` to `job.shape` and return its result row."""
    demos = lasa_on_sphere(job.shape, radius=job.radius)
    field = build_field(job.model, job.seed)
    log = fit(
        field, list(demos.positions), demos.goal, dt=demos.dt, iterations=job.iterations, seed=job.seed, progress=False
    )
    field.eval()
    goal = torch.as_tensor(demos.goal, dtype=torch.float64)
    unstable = metrics.instability_pct(
        _float64_velocity(field),
        goal,
        starts=STARTS,
        dt=ROLLOUT_DT,
        horizon_s=HORIZON_S,
        tolerance=TOLERANCE,
        seed=job.seed,
    )
    reproduced = reproductions(field, demos)
    if job.checkpoint_dir is not None:
        path = Path(job.checkpoint_dir) / f"{job.model}_{job.shape}.pt"
        path.parent.mkdir(parents=True, exist_ok=True)
        save_checkpoint(path, field, {"shape": job.shape, "seed": job.seed, "iterations": job.iterations})
        np.save(reproductions_path(path), reproduced)  # for the figures, without rolling out again
    return {
        "model": job.model,
        "shape": job.shape,
        **reproduction_errors(reproduced, demos),
        "instability_pct": unstable,
        "train_time_s": log.seconds,
        "diverged_at": log.diverged_at,  # None, or where fit stopped (mg_policies.iflow.fit)
    }


@dataclass(frozen=True)
class LieFlowsS2Job:
    """The authors' LieFlows S² model on one shape (`lieflows_peer`, in its own venv)."""

    shape: str
    seed: int
    python: str
    source: str
    epochs: int
    radius: float = LIEFLOWS_RADIUS
    reproductions_dir: str | None = None


def run_lieflows_s2_job(job: LieFlowsS2Job) -> dict[str, Any]:
    """Fit LieFlows' S² model by its own pipeline on the shape's tangent coordinates and measure
    it as `run_lasa_s2_job` does: reproductions from the demonstrations' starts (its own Euler
    steps in the tangent plane every `demos.dt`), and the share of the same `STARTS` uniform
    starts left further than `TOLERANCE` from the goal after `HORIZON_S` (its Euler steps every
    `ROLLOUT_DT`, as mg's fields are rolled out; ‖ξ‖ is the distance to the goal)."""
    demos = lasa_on_sphere(job.shape, radius=job.radius)
    goal = torch.as_tensor(demos.goal, dtype=torch.float64)
    starts = metrics.uniform_starts(STARTS, goal, torch.Generator().manual_seed(job.seed))
    start_coords = s2.log_coords(goal.expand_as(starts), starts).numpy()
    samples = demos.tangent.shape[1]
    fitted = LieFlowsPeer(job.python, job.source, job.epochs).fit_and_reproduce(
        list(demos.tangent), demos.tangent[:, 0], demos.dt, samples - 1, job.seed, chart="s2",
        far=(start_coords, round(HORIZON_S / ROLLOUT_DT), ROLLOUT_DT),
    )  # fmt: skip
    reproduced = fitted.paths
    if job.reproductions_dir is not None:
        Path(job.reproductions_dir).mkdir(parents=True, exist_ok=True)
        np.save(Path(job.reproductions_dir) / f"lieflows_{job.shape}_reproductions.npy", reproduced)
    final = np.linalg.norm(fitted.far_final, axis=1)
    return {
        "model": "lieflows",
        "shape": job.shape,
        **reproduction_errors(reproduced, demos),
        "instability_pct": float(100.0 * np.mean(~(final <= TOLERANCE))),  # a non-finite end did not arrive
        "train_time_s": fitted.fit_s,
        "diverged_at": None,
    }


def lasa_s2_iterations(models, iterations: int | None) -> dict[str, int]:
    """Training iterations per model: `iterations` for all, or `DEFAULT_ITERATIONS` if None."""
    return {model: DEFAULT_ITERATIONS[model] if iterations is None else iterations for model in models}


def lasa_s2_jobs(
    shapes, seed: int, iterations: dict[str, int], checkpoint_dir: str | None, radius: float = LIEFLOWS_RADIUS
) -> list[LasaS2Job]:
    """One job per shape and model; `iterations` maps each model to its training iterations."""
    return [LasaS2Job(m, s, seed, n, checkpoint_dir, radius) for s in shapes for m, n in iterations.items()]


# --- the Euclidean iFlow on planar LASA --------------------------------------------------------
PLANAR_POINTS = 100


@dataclass(frozen=True)
class LasaPlanarJob:
    shape: str
    seed: int
    iterations: int
    training: str = "velocity"
    reproductions_dir: str | None = None  # where to save the reproductions, for the figure


def planar_demonstrations(shape: str, points: int = PLANAR_POINTS) -> tuple[torch.Tensor, torch.Tensor, float]:
    """(positions, velocities) (7, points, 2) in units of the shape's largest |coordinate|, and dt."""
    demos = load_lasa(shape)
    every = len(demos[0].pos) // points
    positions = np.stack([d.pos[::every][:points] for d in demos])
    velocities = np.stack([d.vel[::every][:points] for d in demos])
    scale = np.abs(positions).max()
    dt = float(np.mean([d.dt for d in demos])) * every
    as_tensor = lambda a: torch.as_tensor(a / scale, dtype=torch.float32)  # noqa: E731
    return as_tensor(positions), as_tensor(velocities), dt


def run_lasa_2d_job(job: LasaPlanarJob) -> dict[str, Any]:
    """Train the Euclidean iFlow on one planar shape and return its result row."""
    positions, velocities, dt = planar_demonstrations(job.shape)
    model = EuclideanIFlow(2, seed=job.seed)
    start = time.perf_counter()
    fit_euclidean(model, positions, velocities, dt, training=job.training, iterations=job.iterations, progress=False)
    seconds = time.perf_counter() - start
    with torch.no_grad():
        predicted = model.vector_field(positions.reshape(-1, 2)).numpy()
        paths = model.sample(positions[:, 0], positions.shape[1] - 1, dt).numpy()
    demonstrated = positions.numpy()
    if job.reproductions_dir is not None:
        Path(job.reproductions_dir).mkdir(parents=True, exist_ok=True)
        np.save(Path(job.reproductions_dir) / f"{job.shape}.npy", paths)
    return {
        "model": "iflow",
        "training": job.training,
        "shape": job.shape,
        "seds_velocity_error": metrics.seds_velocity_error(predicted, velocities.reshape(-1, 2).numpy()),
        "mse": float(np.mean([metrics.mse(p, d) for p, d in zip(paths, demonstrated)])),
        "dtw": float(np.mean([metrics.dtw(p, d) for p, d in zip(paths, demonstrated)])),
        "train_time_s": seconds,
    }


# --- figures -------------------------------------------------------------------------------------
def save_figure(figure, title: str, path: Path, dpi: int) -> None:
    """Title, lay out and write `figure` to `path` (its folder created), then free it."""
    import matplotlib.pyplot as plt

    figure.suptitle(title)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=dpi)
    plt.close(figure)


def plot_metric_bars(rows: list[dict], path: Path) -> None:
    """Fig. 3.8-style: per model, the median over shapes of MSE, area and instability, with the
    interquartile range as error bars and every shape as a dot (a few shapes dominate means)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(row["model"] for row in rows))
    colours = ["#3b7dd8", "#d8843b", "#5aa55a", "#a55a9d"][: len(models)]
    panels = (("mse", "MSE (rad²)"), ("area", "Area (rad²)"), ("instability_pct", "Instability %"))
    figure, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    for axis, (key, label) in zip(axes, panels):
        values = [np.array([row[key] for row in rows if row["model"] == m]) for m in models]
        medians = np.array([np.median(v) for v in values])
        quartiles = np.array([np.percentile(v, [25, 75]) for v in values])
        spread = np.stack([medians - quartiles[:, 0], quartiles[:, 1] - medians])
        positions = np.arange(len(models))
        axis.bar(positions, medians, yerr=spread, capsize=4, color=colours, alpha=0.8)
        for x, v in zip(positions, values):
            jitter = np.linspace(-0.25, 0.25, len(v))
            axis.plot(x + jitter, v, "k.", markersize=3, alpha=0.6)
        axis.set_xticks(positions, models)
        axis.set_title(label)
        axis.grid(axis="y", alpha=0.3)
    shapes = len({row["shape"] for row in rows})
    save_figure(figure, f"LASA on S², {shapes} shapes: median and interquartile range (dots: shapes)", path, dpi=120)


def plot_antipode_fields(fields: dict[str, Any], goal: torch.Tensor, path: Path, radius: float = 0.6) -> None:
    """Fig. 3.9-style: each model's field within `radius` rad of the antipode −goal, drawn in the
    antipode's tangent coordinates (arrows normalised; colour = speed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    antipode = -goal
    grid = torch.linspace(-radius, radius, 17, dtype=torch.float64)
    u = torch.stack(torch.meshgrid(grid, grid, indexing="xy"), -1).reshape(-1, 2)
    u = u[u.norm(dim=-1) <= radius]
    points = s2.exp_coords(antipode.expand(len(u), 3), u)
    basis = s2.tangent_basis(antipode)
    figure, axes = plt.subplots(1, len(fields), figsize=(3.6 * len(fields), 3.6), squeeze=False)
    for axis, (name, field) in zip(axes[0], fields.items()):
        with torch.no_grad():
            v = _float64_velocity(field)(points, goal.expand_as(points))
        # velocities at points near the antipode, expressed in its tangent frame
        planar = (v @ basis).numpy()
        speed = np.linalg.norm(planar, axis=-1)
        direction = planar / np.maximum(speed, 1e-12)[:, None]
        axis.quiver(u[:, 0], u[:, 1], direction[:, 0], direction[:, 1], speed, cmap="viridis", scale=25)
        axis.plot(0, 0, "rx")
        axis.set_title(name)
        axis.set_aspect("equal")
        axis.set_xticks([])
        axis.set_yticks([])
    save_figure(figure, "fields around the antipode of the goal (x: the antipode)", path, dpi=120)


def plot_reproductions(fields: dict[str, Any], reproduced: dict[str, np.ndarray], demos, path: Path) -> None:
    """Each model's field over the whole first cover in the goal's tangent coordinates (arrows
    scaled by speed), the demonstrations (black) and the field's reproductions from their
    starts (red, `reproduced[model]` from `reproductions`); the circle is the first cover's
    boundary ‖x̂‖ = π."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = torch.linspace(-3.0, 3.0, 25, dtype=torch.float64)
    u = torch.stack(torch.meshgrid(grid, grid, indexing="xy"), -1).reshape(-1, 2)
    u = u[u.norm(dim=-1) < 3.05]
    figure, axes = plt.subplots(1, len(fields), figsize=(3.8 * len(fields), 3.9), squeeze=False)
    for axis, (name, field) in zip(axes[0], fields.items()):
        dtype = next(field.parameters()).dtype
        with torch.no_grad():
            v = field.tangent_velocity(u.to(dtype)).double()
        axis.quiver(u[:, 0], u[:, 1], v[:, 0], v[:, 1], color="0.55", angles="xy", width=0.004)
        for demonstration, reproduction in zip(demos.tangent, reproduced[name]):
            axis.plot(demonstration[:, 0], demonstration[:, 1], "k-", lw=2)
            axis.plot(reproduction[:, 0], reproduction[:, 1], "r-", lw=1.3)
        axis.add_patch(plt.Circle((0, 0), np.pi, fill=False, lw=0.8))
        axis.plot(0, 0, "b*", markersize=9)
        axis.set_title(name)
        axis.set_aspect("equal")
        axis.set_xlim(-3.3, 3.3)
        axis.set_ylim(-3.3, 3.3)
    save_figure(
        figure, f"{demos.shape}: demonstrations (black), reproductions (red), goal's tangent plane (rad)", path, dpi=100
    )


def plot_planar_reproductions(rows: list[dict], reproductions_dir: Path, path: Path) -> None:
    """One panel per shape of `mg eval lasa-2d`: the demonstrations (black), the iFlow's
    noise-free reproductions from their starts (red, saved by `run_lasa_2d_job`), the goal
    (blue) and the SEDS velocity error in the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = min(6, len(rows))
    lines = -(-len(rows) // columns)
    figure, axes = plt.subplots(lines, columns, figsize=(2.3 * columns, 2.4 * lines), squeeze=False)
    for axis in axes.flat[len(rows) :]:
        axis.axis("off")
    for axis, row in zip(axes.flat, rows):
        demonstrated = planar_demonstrations(row["shape"])[0].numpy()
        for demonstration, reproduction in zip(demonstrated, np.load(reproductions_dir / f"{row['shape']}.npy")):
            axis.plot(demonstration[:, 0], demonstration[:, 1], "k-", lw=1.6)
            axis.plot(reproduction[:, 0], reproduction[:, 1], "r-", lw=0.9)
        axis.plot(0, 0, "b*", markersize=7)
        axis.set_title(f"{row['shape']} ({row['seds_velocity_error']:.2f})", fontsize=9)
        axis.set_aspect("equal")
        axis.set_xticks([])
        axis.set_yticks([])
    save_figure(
        figure, "planar LASA: demonstrations (black), iFlow reproductions (red), SEDS error in brackets", path, dpi=100
    )


def summary_rows(rows: list[dict]) -> list[dict]:
    """Per model: means over shapes, the worst instability, shapes with any instability, and
    fits that diverged (stopped early by ``fit``)."""
    out = []
    for model in dict.fromkeys(row["model"] for row in rows):
        mine = [row for row in rows if row["model"] == model]
        out.append(
            {
                "model": model,
                "shapes": len(mine),
                "mean_mse": float(np.mean([r["mse"] for r in mine])),
                "mean_area": float(np.mean([r["area"] for r in mine])),
                "mean_dtw": float(np.mean([r["dtw"] for r in mine])),
                "max_instability_pct": max(r["instability_pct"] for r in mine),
                "unstable_shapes": sum(r["instability_pct"] > 0 for r in mine),
                "mean_train_time_s": float(np.mean([r["train_time_s"] for r in mine])),
                "diverged_fits": sum(r["diverged_at"] is not None for r in mine),
            }
        )
    return out
