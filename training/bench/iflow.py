"""`mg bench iflow`: the query speed of the stable vector fields, per chart, model and batch.

A query is one `field.velocity(x, goal)` call without autograd on a batch of points drawn
uniformly in the chart's first cover (seeded), the field in float32 as the evals fit them.
Models: `bounded` (the stable field through the bounded flow of a time-dependent ψ: on S² and
SE(2) with 20 Euler steps as `mg eval lasa-s2` and `mg eval peg` fit it, on SE(3) the field of
`mg eval pour`, 10 steps on its 1.5 m chart box), `coupling` (the stable field through an affine
coupling INN), `mlp` (the unconstrained field), on SE(3) and SE(2) `bounded-compiled`: the same
bounded field through `FastSE3Field` / `FastSE2Field`, one pose per call, float64, as
`ArmFieldPolicy` queries it in `mg eval pour` and `mg eval peg`, and on SE(3) `bounded-numpy`:
`FastSE3Field`'s numpy reference path (`reference=True`) (a batch is a loop over its poses;
on other charts these are skipped). Every (chart, model,
batch) is timed in `rounds` turns of `calls` calls, the turns of the different settings
interleaved so that a slow spell of the host hits them all (`median_us` is the median over the
turns of the mean time per call). Weights are as built (seed 0): the cost does not depend on them.
Rows: `{"chart", "model", "batch", "median_us", "queries_per_s"}` (queries: points per second).
"""

from __future__ import annotations

import statistics
import time

import torch
from tqdm import tqdm

from mg_envs.lie import s2, se2, se3
from mg_policies.iflow import S2Chart, SE2Chart, SE3Chart, StableVectorField
from mg_policies.iflow.fast_field import FastSE2Field, FastSE3Field
from mg_policies.iflow.models import build_field
from training.experiments import pour

CHARTS = ("s2", "se2", "se3")
MODELS = ("bounded", "bounded-compiled", "bounded-numpy", "coupling", "mlp")
ONE_POSE_MODELS = {"bounded-compiled": False, "bounded-numpy": True}  # FastSE3Field's `reference`
ONE_POSE_CHARTS = {"bounded-compiled": ("se2", "se3"), "bounded-numpy": ("se3",)}


class _LoopedFastField:
    """The compiled snapshot of the bounded SE(3) or SE(2) field, with `velocity` over a batch as
    a loop."""

    def __init__(self, field: StableVectorField, reference: bool):
        if isinstance(field.chart, SE2Chart):
            self.fast = FastSE2Field(field.double())
        else:
            self.fast = FastSE3Field(field.double(), reference=reference)

    def eval(self):
        return self

    def velocity(self, x: torch.Tensor, goal: torch.Tensor) -> list:
        points, goals = x.double().numpy(), goal.double().numpy()
        return [self.fast.velocity(p, g) for p, g in zip(points, goals)]


def build(chart_name: str, model: str):
    """The model's field (`mg_policies.iflow.models`) on the chart, or its compiled snapshot's loop."""
    if model in ONE_POSE_MODELS:
        return _LoopedFastField(build(chart_name, "bounded"), ONE_POSE_MODELS[model])
    if chart_name == "se3":  # as `mg eval pour` builds them
        return build_field(SE3Chart(half_extents=pour.SE3_HALF_EXTENTS), model, steps=pour.BOUNDED_STEPS)
    chart = {"s2": S2Chart, "se2": lambda: SE2Chart(half_extents=(1.5, 1.5))}[chart_name]()
    return build_field(chart, model)


def query_points(chart_name: str, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(points, goal) in float32: a seeded batch near the identity's first cover and a goal."""
    generator = torch.Generator().manual_seed(0)
    sample = {
        "s2": lambda n: s2.random((n,), generator),
        "se2": lambda n: se2.random((n,), generator, scale=0.8),
        "se3": lambda n: se3.random((n,), generator, scale=0.5),
    }[chart_name]
    points, goal = sample(batch), sample(1)[0]
    return points.float(), goal.float().expand_as(points)


def bench_iflow(charts, models, batches, threads: int = 1, calls: int = 50, rounds: int = 5) -> list[dict]:
    """The rows of the module docstring."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    settings = [
        (c, m, b)
        for c in charts
        for m in models
        for b in batches
        if m not in ONE_POSE_MODELS or c in ONE_POSE_CHARTS[m]
    ]
    fields = {(c, m): build(c, m).eval() for c, m, _ in settings}
    inputs = {(c, b): query_points(c, b) for c in charts for b in batches}
    samples: dict[tuple, list[float]] = {setting: [] for setting in settings}
    try:
        with torch.no_grad():
            for c, m, b in settings:  # warm-up: the first calls allocate and cache
                fields[c, m].velocity(*inputs[c, b])
            for _ in tqdm(range(rounds), desc="bench iflow", unit="round"):
                for chart, model, batch in settings:
                    field, (x, goal) = fields[chart, model], inputs[chart, batch]
                    start = time.perf_counter()
                    for _ in range(calls):
                        field.velocity(x, goal)
                    samples[chart, model, batch].append((time.perf_counter() - start) / calls)
    finally:
        torch.set_num_threads(previous)
    rows = []
    for (chart, model, batch), times in samples.items():
        seconds = statistics.median(times)
        rows.append(
            {
                "chart": chart,
                "model": model,
                "batch": batch,
                "median_us": 1e6 * seconds,
                "queries_per_s": batch / seconds,
            }
        )
    return rows
