"""`mg train iflow`: a stable vector field fitted to the user's own demonstrations.

Demonstrations are one `.npy` (N, T, ...) or `.npz` (one array per trajectory) file
(`mg_policies.iflow.load_demos`), in one of two formats:

- `matrix`: the points themselves: unit 3-vectors (T, 3) on S², homogeneous matrices (T, 3, 3)
  on SE(2) or (T, 4, 4) on SE(3);
- `xyzrpy` (SE(3)): rows (T, 6) of x, y, z, roll, pitch, yaw (m, rad), the rotation
  R = Rz(yaw)·Ry(pitch)·Rx(roll) (`xyzrpy_to_matrix`).

`--demos` also takes the name of a shipped set (`SHIPPED_DEMOS`): `lieflows-pouring`, the 63
kinesthetic pouring demonstrations of the authors' LieFlows repository (MIT licence, its notice
beside the file), rows x, y, z, roll, pitch, yaw at 100 Hz (`--format xyzrpy --dt 0.01`).

Real demonstrations can be prepared first (`mg_policies.iflow.preprocess`: outliers left out,
rest at the ends trimmed, noise smoothed, ends aligned with the goal); by default nothing is.
The goal is the Karcher mean of the kept demonstrations' final points
(`mg_policies.iflow.preprocess.karcher_mean`, the default `mean-final`) or read from a file
holding one point in the demonstrations' format. The field (`bounded`: the stable field
through the bounded flow, `coupling`, or `mlp`) is fitted by velocity matching
(`mg_policies.iflow.fit`, with its progress bar); the SE(n) charts' box on the translational
log coordinates is `box_margin` (default 1.5) times the demonstrations' largest |ρ| per axis
(at least 1 cm): the bounded flow is the identity on the box's faces and deforms little near
them, so a wider box lets it bend the demonstrations' starts further. The checkpoint records
the goal (`config["goal"]`, nested lists), the chart and the training settings, so
`load_checkpoint(path)` gives the field and everything needed to run it.

Bad input is a `UsageError` naming the problem: a missing or unreadable file, arrays of the
wrong shape, NaN or infinite entries, rotations that are not orthonormal, or demonstrations
reaching the chart's excluded set (a rotation half a turn from the goal, the goal's antipode on S²).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mg_envs.errors import UsageError
from mg_envs.lie.euler import rpy_to_matrix
from mg_policies.iflow import S2Chart, SE2Chart, SE3Chart, fit, load_demos, save_checkpoint
from mg_policies.iflow.charts import UNIT_TOLERANCE
from mg_policies.iflow.field import MLPVectorField, StableVectorField
from mg_policies.iflow.models import BOUNDED_HIDDEN, BOUNDED_STEPS
from mg_policies.iflow.models import build_field as build_named_field
from mg_policies.iflow.preprocess import NO_PREPARATION, Preparation, PreparedDemos, goal_coordinates, prepare
from mg_policies.iflow.training import TrainingLog

CHARTS = ("s2", "se2", "se3")
FORMATS = ("matrix", "xyzrpy")
MODELS = ("bounded", "coupling", "mlp")
POINT_SHAPES = {"s2": (3,), "se2": (3, 3), "se3": (4, 4)}
BOX_MARGIN = 1.5
SHIPPED_DEMOS = {"lieflows-pouring": "demos/lieflows_pouring.npz"}  # name -> file in mg_envs.assets


def xyzrpy_to_matrix(rows: np.ndarray) -> np.ndarray:
    """(..., 6) rows x, y, z, roll, pitch, yaw -> (..., 4, 4) poses with R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    rows = np.asarray(rows, dtype=float)
    pose = np.zeros((*rows.shape[:-1], 4, 4))
    pose[..., :3, :3] = rpy_to_matrix(rows[..., 3:])
    pose[..., :3, 3] = rows[..., :3]
    pose[..., 3, 3] = 1.0
    return pose


def demonstrations_file(path: str) -> Path:
    """`path`, or the file of a shipped set named in SHIPPED_DEMOS (`lieflows-pouring`)."""
    if path in SHIPPED_DEMOS:
        from importlib.resources import files

        return Path(str(files("mg_envs.assets").joinpath(SHIPPED_DEMOS[path])))
    return Path(path)


def read_demonstrations(path: str, fmt: str, chart: str) -> list[np.ndarray]:
    """The demonstrations of `path` (a file or a shipped set's name) as points of `chart`
    (module docstring); UsageError if bad."""
    if fmt == "xyzrpy" and chart != "se3":
        raise UsageError(f"--format xyzrpy gives SE(3) poses: it needs --chart se3, not {chart}")
    path = demonstrations_file(path)
    if not path.is_file():
        raise UsageError(f"--demos {path}: no such file")
    try:
        demos = load_demos(path)
    except (ValueError, OSError, EOFError) as error:
        raise UsageError(f"--demos {path}: {error}") from None
    if not demos:
        raise UsageError(f"--demos {path} holds no demonstrations")
    return [_as_points(demo, fmt, chart, f"demonstration {i}") for i, demo in enumerate(demos)]


def _as_points(array: np.ndarray, fmt: str, chart: str, name: str) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    row_shape = (6,) if fmt == "xyzrpy" else POINT_SHAPES[chart]
    if array.shape[1:] != row_shape or len(array) < 2:
        raise UsageError(f"{name} has shape {array.shape}; {fmt} demonstrations on {chart} are (T >= 2, {row_shape})")
    if not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(array.reshape(len(array), -1)).all(axis=1)).ravel()
        raise UsageError(f"{name} has NaN or infinite entries at rows {bad[:10].tolist()}")
    if fmt == "xyzrpy":
        return xyzrpy_to_matrix(array)
    _check_on_manifold(array, chart, name)
    return array


def _check_on_manifold(points: np.ndarray, chart: str, name: str) -> None:
    """Unit vectors on S²; on SE(n) a last row (0, ..., 0, 1) and orthonormal rotations, det +1."""
    if chart == "s2":
        off = np.abs(np.linalg.norm(points, axis=-1) - 1.0) > UNIT_TOLERANCE
        if off.any():
            raise UsageError(f"{name}: rows {np.flatnonzero(off)[:10].tolist()} are not unit vectors (points on S²)")
        return
    bottom = np.zeros(points.shape[-1])
    bottom[-1] = 1.0
    rotations = points[:, :-1, :-1]
    error = np.abs(np.swapaxes(rotations, -1, -2) @ rotations - np.eye(len(bottom) - 1)).max(axis=(-1, -2))
    bad = (error > UNIT_TOLERANCE) | (np.linalg.det(rotations) <= 0) | (np.abs(points[:, -1] - bottom).max(-1) > 0)
    if bad.any():
        raise UsageError(
            f"{name}: rows {np.flatnonzero(bad)[:10].tolist()} are not rigid motions (orthonormal rotation, det +1, "
            f"last row {bottom.astype(int).tolist()})"
        )


def read_goal(goal: str, fmt: str, chart: str) -> np.ndarray | None:
    """None for `mean-final` (the Karcher mean of the final points, once the outliers are out:
    `prepare`), or the point of a goal file."""
    if goal == "mean-final":
        return None
    if not Path(goal).is_file():
        raise UsageError(f"--goal takes mean-final or a .npy file of one point, and {goal} is no file")
    try:
        point = np.load(goal, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:  # text, pickled objects, truncated
        raise UsageError(f"--goal {goal} is not a .npy file of one point: {error}") from None
    if not isinstance(point, np.ndarray):  # an .npz archive
        point.close()
        raise UsageError(f"--goal {goal} is an .npz archive; it takes a .npy file of one point")
    if point.dtype.kind not in "fiu":
        raise UsageError(f"--goal {goal} holds {point.dtype} values, not numbers")
    return _as_points(np.stack([point, point]), fmt, chart, f"the goal in {goal}")[0]


def read_inputs(
    demos_path: str, fmt: str, chart: str, goal: str, dt: float
) -> tuple[list[np.ndarray], np.ndarray | None]:
    """(demonstrations, goal point or None for mean-final) of the command line, every check done
    (`read_demonstrations`, `_check_speeds`, `read_goal`) before any work."""
    demos = read_demonstrations(demos_path, fmt, chart)
    _check_speeds(demos, dt)
    return demos, read_goal(goal, fmt, chart)


def _check_speeds(demos: list[np.ndarray], dt: float) -> None:
    """UsageError if `dt` makes the demonstrations' finite differences overflow (an inf MSE)."""
    steps = max(float(np.abs(np.diff(demo, axis=0)).max()) for demo in demos)
    if not steps / dt < 1e150:  # the MSE squares the velocities: well within float64's 1.8e308
        raise UsageError(f"--dt {dt} s between samples makes the demonstrations' velocities overflow ({steps} / {dt})")


def build_field(
    model: str,
    chart_name: str,
    demos: list[np.ndarray],
    goal: np.ndarray,
    steps: int,
    seed: int,
    hidden: int = BOUNDED_HIDDEN,
    box_margin: float = BOX_MARGIN,
):
    """A fresh field (`mg_policies.iflow.models`) on a chart sized to the demonstrations (module docstring)."""
    if chart_name == "s2":
        chart = S2Chart()
    else:
        rho = goal_coordinates(np.concatenate(demos), goal, chart_name)
        dims = 2 if chart_name == "se2" else 3
        box = np.maximum(box_margin * np.abs(rho[:, :dims]).max(0), 0.01)
        chart = (SE2Chart if chart_name == "se2" else SE3Chart)(half_extents=box.tolist())
    return build_named_field(chart, model, steps=steps, seed=seed, hidden=hidden)


def fit_demonstrations(
    demos: list[np.ndarray],
    chart: str,
    goal: np.ndarray | None,
    dt: float,
    *,
    model: str = "bounded",
    iterations: int = 3000,
    steps: int = BOUNDED_STEPS,
    hidden: int = BOUNDED_HIDDEN,
    box_margin: float = BOX_MARGIN,
    seed: int = 0,
    preparation: Preparation = NO_PREPARATION,
    progress: bool = True,
    source: str = "--demos",
) -> tuple[StableVectorField | MLPVectorField, TrainingLog, PreparedDemos]:
    """Prepare (`mg_policies.iflow.preprocess`), build and fit a field; `goal` None: the Karcher
    mean of the kept demonstrations' ends. UsageError naming `source` for data a fit rejects."""
    torch.set_num_threads(1)  # small networks: one thread is fastest
    try:
        prepared = prepare(demos, chart, preparation, dt, goal)
        field = build_field(model, chart, prepared.demos, prepared.goal, steps, seed, hidden, box_margin)
        log = fit(field, prepared.demos, prepared.goal, dt=dt, iterations=iterations, seed=seed, progress=progress)
    except ValueError as error:  # off the manifold, not orthonormal, in the excluded set
        raise UsageError(f"{source}: {error}") from None
    return field, log, prepared


def train_iflow(
    demos_path: str,
    fmt: str,
    chart: str,
    goal: str,
    dt: float,
    out: str,
    model: str = "bounded",
    iterations: int = 3000,
    steps: int = BOUNDED_STEPS,
    seed: int = 0,
    preparation: Preparation = NO_PREPARATION,
    hidden: int = BOUNDED_HIDDEN,
    box_margin: float = BOX_MARGIN,
) -> dict:
    """Read, prepare, fit and save (module docstring); returns the checkpoint's config."""
    demos, goal_point = read_inputs(demos_path, fmt, chart, goal, dt)
    field, log, prepared = fit_demonstrations(
        demos, chart, goal_point, dt, model=model, iterations=iterations, steps=steps, hidden=hidden,
        box_margin=box_margin, seed=seed, preparation=preparation, source=f"--demos {demos_path}",
    )  # fmt: skip
    config = {
        "goal": prepared.goal.tolist(), "chart": chart, "model": model, "demos": str(demos_path), "format": fmt,
        "dt": dt, "iterations": iterations, "steps": steps, "hidden": hidden, "box_margin": box_margin, "seed": seed,
        "mse_before": log.mse_before, "mse_after": log.mse_after,
        "diverged_at": log.diverged_at, "restored_from": log.restored_from,
        "preparation": preparation.config, "left_out": prepared.left_out,
    }  # fmt: skip
    save_checkpoint(out, field, config)
    return config
