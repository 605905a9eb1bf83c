"""Behavioural cloning of a vector field from demonstrations, and checkpoints.

``fit`` is the deterministic form of thesis Alg. 5: velocity matching, the mean squared error
between the field's chart velocity x̂̇(x̂) and the demonstrations' finite-difference velocities
in the chart at the goal (``chart_velocities``). Defaults follow the authors' scripts
(LieFlows ``scripts/s2_svf``): Adamax, gradient-norm clipping at 0.1, batches of 64; they use
lr 1e-3, a SmoothL1 loss and 40 000 epochs; here lr is 5e-3 for budgets of ~1000 iterations.
The flows fix the origin structurally (f(0) = 0), so no pinning term is needed.

Demonstrations are a list of arrays, one per trajectory, of shape (T, *point_shape): unit
3-vectors for S², 2×2 / 3×3 rotation matrices for SO(2) / SO(3), 3×3 / 4×4 homogeneous matrices
for SE(2) / SE(3), sampled every ``dt`` seconds. ``load_demos`` reads them from ``.npy`` / ``.npz``.

Checkpoints hold the field's constructor config (``field.config``: chart, flow, gain), its
state_dict, its dtype and a plain ``config`` dict of the caller's (training settings, shape
name, goal ...); ``torch.load(path, weights_only=True)`` reads them.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from mg_policies.common.checkpoints import build_from_payload, plain_data, save_payload
from mg_policies.iflow.charts import Chart, chart_from_config
from mg_policies.iflow.field import MLPVectorField, StableVectorField
from mg_policies.iflow.flows import flow_from_config

OPTIMIZERS = {"adam": torch.optim.Adam, "adamax": torch.optim.Adamax}
SNAPSHOT_EVERY = 100  # iterations between the snapshots a diverging fit falls back to
CHECKPOINT_KIND = "iflow-field"


@dataclass
class TrainingLog:
    """Per-iteration minibatch losses, the full-data velocity MSE before and after, wall time,
    ``diverged_at``: the iteration where the fit stopped because its loss was not finite or the
    flow's Jacobian singular (None if it ran to the end), and ``restored_from``: the iteration
    whose weights it then went back to."""

    losses: list[float] = dataclass_field(default_factory=list)
    mse_before: float = float("nan")
    mse_after: float = float("nan")
    seconds: float = 0.0
    diverged_at: int | None = None
    restored_from: int | None = None


def _as_tensor(array, dtype: torch.dtype, name: str) -> torch.Tensor:
    if isinstance(array, torch.Tensor):
        return array.detach().to(dtype)
    try:
        return torch.as_tensor(np.asarray(array, dtype=np.float64), dtype=dtype)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a numeric array: {error}") from None


def chart_velocities(
    chart: Chart, demos: Sequence, goal, dt: float, dtype: torch.dtype = torch.float64
) -> tuple[torch.Tensor, torch.Tensor]:
    """(x̂, x̂̇), each (N, dim): every demonstration point in the chart at the goal and its
    velocity by central differences (one-sided at the ends, ``torch.gradient``).

    Raises ``ValueError`` for an empty list, a trajectory of fewer than 2 points, a wrong
    point shape, points off the manifold, points in the excluded set, or dt ≤ 0.
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if isinstance(demos, np.ndarray | torch.Tensor) or len(demos) == 0:
        raise ValueError("demos must be a non-empty list of arrays, one (T, *point_shape) array per trajectory")
    goal = _as_tensor(goal, dtype, "goal")
    chart.validate(goal, "goal")
    if goal.shape != chart.point_shape:
        raise ValueError(f"goal must have shape {chart.point_shape}, got {tuple(goal.shape)}")
    positions, velocities = [], []
    for i, demo in enumerate(demos):
        name = f"demos[{i}]"
        points = _as_tensor(demo, dtype, name)
        if points.shape[1:] != chart.point_shape or points.shape[0] < 2:
            raise ValueError(f"{name} must have shape (T >= 2, {chart.point_shape}), got {tuple(points.shape)}")
        chart.validate(points, name)
        x_hat = chart.log(points, goal)
        if chart.excluded(x_hat).any():
            raise ValueError(f"{name} reaches the excluded set of the chart at the goal (e.g. the antipode on S²)")
        positions.append(x_hat)
        velocities.append(torch.gradient(x_hat, spacing=dt, dim=0)[0])
    return torch.cat(positions), torch.cat(velocities)


class _BestSnapshot:
    """Copies of the weights taken every ``SNAPSHOT_EVERY`` iterations, keeping the one whose
    next ``SNAPSHOT_EVERY`` minibatch losses had the lowest mean (``fit``'s divergence fallback)."""

    def __init__(self, params: list[nn.Parameter]):
        self.params = params
        self.iterations = 0
        self.best: tuple[int, list[torch.Tensor]] | None = None
        self.best_loss = float("inf")
        self._start_candidate()

    def _start_candidate(self) -> None:
        self.candidate = (self.iterations, [p.detach().clone() for p in self.params])
        self.losses: list[float] = []

    def record(self, loss: float) -> None:
        """The loss of one iteration, called after its optimiser step."""
        self.iterations += 1
        self.losses.append(loss)
        if len(self.losses) == SNAPSHOT_EVERY:
            mean = sum(self.losses) / SNAPSHOT_EVERY
            if mean < self.best_loss:
                self.best, self.best_loss = self.candidate, mean
            self._start_candidate()

    @torch.no_grad()
    def restore(self) -> int:
        """Put the best snapshot (the first one, before any complete interval) into the weights;
        returns the iteration it was taken at."""
        iteration, saved = self.best or self.candidate
        for p, value in zip(self.params, saved):
            p.copy_(value)
        return iteration


def fit(
    field: StableVectorField | MLPVectorField,
    demos: Sequence,
    goal,
    *,
    dt: float,
    iterations: int = 1000,
    batch_size: int = 64,
    lr: float = 5e-3,
    seed: int = 0,
    optimizer: str = "adamax",
    clip: float = 0.1,
    progress: bool = True,
) -> TrainingLog:
    """Fit ``field`` in place to the demonstrations by velocity matching (module docstring).

    A flow with an ``initialise(paths)`` method is first started from the demonstrations' chart paths.
    A fit that diverges (a non-finite loss, or a singular flow Jacobian: the coupling INNs'
    unbounded scales can grow until exp(s) vanishes) stops there and leaves the field with the
    snapshot of its weights (one every ``SNAPSHOT_EVERY`` iterations) whose next
    ``SNAPSHOT_EVERY`` minibatch losses had the lowest mean; ``TrainingLog.diverged_at`` records
    the iteration. A fit that does not diverge ends with its last weights. Minibatches are drawn
    with replacement by a ``torch.Generator`` seeded with ``seed``, so a field built with the
    same seed and fitted with the same arguments ends with identical weights.
    """
    if optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {sorted(OPTIMIZERS)}, got {optimizer!r}")
    if iterations < 0 or batch_size < 1:
        raise ValueError(f"iterations must be >= 0 and batch_size >= 1, got {iterations}, {batch_size}")
    dtype = next(field.parameters()).dtype
    x_hat, target = chart_velocities(field.chart, demos, goal, dt, dtype)
    initialise = getattr(getattr(field, "flow", None), "initialise", None)
    if initialise is not None:  # a flow's data-dependent start (BoundedFlow's radial stretch)
        initialise(torch.split(x_hat, [len(demo) for demo in demos]))
    generator = torch.Generator().manual_seed(seed)
    params = [p for p in field.parameters() if p.requires_grad]
    opt = OPTIMIZERS[optimizer](params, lr=lr)

    def full_mse() -> float:
        with torch.no_grad():
            return float(((field.tangent_velocity(x_hat) - target) ** 2).mean())

    log = TrainingLog(mse_before=full_mse())
    start = time.perf_counter()
    bar = tqdm(range(iterations), desc="iflow fit", disable=not progress)
    snapshots = _BestSnapshot(params)
    for it in bar:
        index = torch.randint(len(x_hat), (batch_size,), generator=generator)
        try:
            loss = ((field.tangent_velocity(x_hat[index]) - target[index]) ** 2).mean()
        except torch.linalg.LinAlgError:  # a singular flow Jacobian
            loss = torch.tensor(float("nan"))
        if not torch.isfinite(loss):
            log.diverged_at, log.restored_from = it, snapshots.restore()
            break
        opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(params, clip)
        opt.step()
        log.losses.append(loss.item())
        snapshots.record(log.losses[-1])
        if it % 50 == 0:
            bar.set_postfix(loss=f"{log.losses[-1]:.4g}")
    log.seconds = time.perf_counter() - start
    log.mse_after = full_mse()
    return log


def load_demos(path: str | Path, *, allow_pickle: bool = False) -> list[np.ndarray]:
    """Demonstrations from ``.npy`` (one array (N, T, ...) whose first axis is the trajectory,
    or an object array of (T, ...) arrays: pass ``allow_pickle=True`` for a file you trust, as
    numpy requires) or ``.npz`` (one array per trajectory, in file order)."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=allow_pickle) as data:
            return [np.asarray(data[key], dtype=np.float64) for key in data.files]
    if path.suffix != ".npy":
        raise ValueError(f"demonstrations must be a .npy or .npz file, got {path.name}")
    array = np.load(path, allow_pickle=allow_pickle)
    if array.dtype == object:
        return [np.asarray(demo, dtype=np.float64) for demo in array]
    if array.ndim < 3:
        raise ValueError(f"a .npy of demonstrations must be (N, T, ...) with N trajectories, got {array.shape}")
    return [np.asarray(demo, dtype=np.float64) for demo in array]


def field_from_config(config: dict) -> StableVectorField | MLPVectorField:
    """Rebuild a field (untrained weights) from its ``config`` dict."""
    options = dict(config)
    kind = options.pop("kind")
    chart = chart_from_config(options.pop("chart"))
    if kind == "mlp":
        return MLPVectorField(chart, **options)
    if kind != "stable":
        raise ValueError(f"unknown field kind {kind!r}")
    return StableVectorField(chart, flow_from_config(options.pop("flow"), chart), **options)


def save_checkpoint(path: str | Path, field: StableVectorField | MLPVectorField, config: dict | None = None) -> None:
    """Write field config, state_dict, dtype and the caller's plain ``config`` dict to ``path``
    (its folder is created if missing; `mg_policies.common.checkpoints`)."""
    config = {} if config is None else config
    plain_data([field.config, config], "checkpoint configs")
    dtype = str(next(field.parameters()).dtype).removeprefix("torch.")
    payload = {"field": field.config, "dtype": dtype, "state_dict": field.state_dict(), "config": config}
    save_payload(path, CHECKPOINT_KIND, payload)


def load_checkpoint(path: str | Path) -> tuple[StableVectorField | MLPVectorField, dict]:
    """(field, config) from a ``save_checkpoint`` file, loaded with ``weights_only=True``."""

    def build(payload: dict) -> tuple[StableVectorField | MLPVectorField, dict]:
        if payload["dtype"] not in ("float32", "float64"):
            raise ValueError(f"dtype {payload['dtype']!r} is not float32 or float64")
        field = field_from_config(payload["field"]).to(getattr(torch, payload["dtype"]))
        field.load_state_dict(payload["state_dict"])
        return field, dict(payload["config"])

    return build_from_payload(path, CHECKPOINT_KIND, build)
