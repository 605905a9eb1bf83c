"""`mg train iflow`: a stable vector field fitted to the user's own demonstrations.

Demonstrations are one `.npy` (N, T, ...) or `.npz` (one array per trajectory) file
(`mg_policies.iflow.load_demos`), in one of two formats:

- `matrix`: the points themselves: unit 3-vectors (T, 3) on S², homogeneous matrices (T, 3, 3)
  on SE(2) or (T, 4, 4) on SE(3);
- `xyzrpy` (SE(3)): rows (T, 6) of x, y, z, roll, pitch, yaw (m, rad), the rotation
  R = Rz(yaw)·Ry(pitch)·Rx(roll) (`xyzrpy_to_matrix`).

The goal is the Karcher mean of the demonstrations' final points (`karcher_mean`, the default
`mean-final`) or read from a file holding one point in the demonstrations' format. The field
(`bounded`: the stable field through the bounded flow, `coupling`, or `mlp`) is fitted by
velocity matching (`mg_policies.iflow.fit`, with its progress bar); the SE(n) charts' box on the
translational log coordinates is 1.5 times the demonstrations' largest |ρ| per axis (at least
1 cm). The checkpoint records the goal (`config["goal"]`, nested lists), the chart and the
training settings, so `load_checkpoint(path)` gives the field and everything needed to run it.

Bad input is a `UsageError` naming the problem: a missing or unreadable file, arrays of the
wrong shape, NaN or infinite entries, rotations that are not orthonormal, or demonstrations
reaching the chart's excluded set (a rotation half a turn from the goal, the goal's antipode on S²).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from mg_envs.errors import UsageError
from mg_envs.lie import s2, se2, se3
from mg_envs.lie.euler import rpy_to_matrix
from mg_policies.iflow import S2Chart, SE2Chart, SE3Chart, fit, load_demos, save_checkpoint
from mg_policies.iflow.charts import UNIT_TOLERANCE
from mg_policies.iflow.models import build_field as build_named_field

CHARTS = ("s2", "se2", "se3")
FORMATS = ("matrix", "xyzrpy")
MODELS = ("bounded", "coupling", "mlp")
POINT_SHAPES = {"s2": (3,), "se2": (3, 3), "se3": (4, 4)}
GROUPS = {"se2": se2, "se3": se3}
BOX_MARGIN = 1.5
KARCHER_ITERATIONS = 100


def xyzrpy_to_matrix(rows: np.ndarray) -> np.ndarray:
    """(..., 6) rows x, y, z, roll, pitch, yaw -> (..., 4, 4) poses with R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    rows = np.asarray(rows, dtype=float)
    pose = np.zeros((*rows.shape[:-1], 4, 4))
    pose[..., :3, :3] = rpy_to_matrix(rows[..., 3:])
    pose[..., :3, 3] = rows[..., :3]
    pose[..., 3, 3] = 1.0
    return pose


def karcher_mean(points: np.ndarray, chart: str) -> np.ndarray:
    """The Karcher (Fréchet) mean of points on S², SE(2) or SE(3): m ← m·Exp(mean Log(m⁻¹xᵢ))
    (on S², m ← Exp_m(mean Log_m xᵢ)) from the first point, until the step is below 1e-12."""
    x = torch.as_tensor(np.asarray(points, dtype=float))
    mean = x[0]
    for _ in range(KARCHER_ITERATIONS):
        if chart == "s2":
            step = s2.log(mean.expand_as(x), x).mean(0)
            mean = s2.exp(mean, step)
        else:
            group = GROUPS[chart]
            step = group.log(group.inverse(mean) @ x).mean(0)
            mean = mean @ group.exp(step)
        if float(step.norm()) < 1e-12:
            break
    return mean.numpy()


def read_demonstrations(path: str, fmt: str, chart: str) -> list[np.ndarray]:
    """The demonstrations of `path` as points of `chart` (module docstring); UsageError if bad."""
    if fmt == "xyzrpy" and chart != "se3":
        raise UsageError(f"--format xyzrpy gives SE(3) poses: it needs --chart se3, not {chart}")
    if not Path(path).is_file():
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


def read_goal(goal: str, demos: list[np.ndarray], fmt: str, chart: str) -> np.ndarray:
    """`mean-final` (the Karcher mean of the final points) or a file with one point."""
    if goal == "mean-final":
        return karcher_mean(np.stack([demo[-1] for demo in demos]), chart)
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


def _check_speeds(demos: list[np.ndarray], dt: float) -> None:
    """UsageError if `dt` makes the demonstrations' finite differences overflow (an inf MSE)."""
    steps = max(float(np.abs(np.diff(demo, axis=0)).max()) for demo in demos)
    if not steps / dt < 1e150:  # the MSE squares the velocities: well within float64's 1.8e308
        raise UsageError(f"--dt {dt} s between samples makes the demonstrations' velocities overflow ({steps} / {dt})")


def build_field(model: str, chart_name: str, demos: list[np.ndarray], goal: np.ndarray, steps: int, seed: int):
    """A fresh field (`mg_policies.iflow.models`) on a chart sized to the demonstrations (module docstring)."""
    if chart_name == "s2":
        chart = S2Chart()
    else:
        group = GROUPS[chart_name]
        rho = group.log(group.inverse(torch.as_tensor(goal)) @ torch.as_tensor(np.concatenate(demos)))
        dims = 2 if chart_name == "se2" else 3
        box = np.maximum(BOX_MARGIN * rho[:, :dims].abs().max(0).values.numpy(), 0.01)
        chart = (SE2Chart if chart_name == "se2" else SE3Chart)(half_extents=box.tolist())
    return build_named_field(chart, model, steps=steps, seed=seed)


def train_iflow(
    demos_path: str,
    fmt: str,
    chart: str,
    goal: str,
    dt: float,
    out: str,
    model: str = "bounded",
    iterations: int = 3000,
    steps: int = 20,
    seed: int = 0,
) -> dict:
    """Read, fit and save (module docstring); returns the checkpoint's config."""
    torch.set_num_threads(1)  # small networks: one thread is fastest
    demos = read_demonstrations(demos_path, fmt, chart)
    _check_speeds(demos, dt)
    goal_point = read_goal(goal, demos, fmt, chart)
    field = build_field(model, chart, demos, goal_point, steps, seed)
    try:
        log = fit(field, demos, goal_point, dt=dt, iterations=iterations, seed=seed)
    except ValueError as error:  # off the manifold, not orthonormal, in the excluded set
        raise UsageError(f"--demos {demos_path}: {error}") from None
    config = {
        "goal": goal_point.tolist(), "chart": chart, "model": model, "demos": str(demos_path), "format": fmt,
        "dt": dt, "iterations": iterations, "seed": seed, "mse_before": log.mse_before, "mse_after": log.mse_after,
        "diverged_at": log.diverged_at, "restored_from": log.restored_from,
    }  # fmt: skip
    save_checkpoint(out, field, config)
    return config
