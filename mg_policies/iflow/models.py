"""The vector-field models by name, as the experiments and `mg train iflow` build them.

`build_field(chart, model, steps, seed)` on any chart:
- `bounded`: the stable field (Eqs. 3.19-3.22) through the bounded neural-ODE flow of a
  time-dependent ψ(x, t) with `steps` Euler steps (`BoundedFlow`), after a radial stretch
  (`STRETCH_UNITS` terms, `mg_policies.iflow.radial`) on the π-ball covers of S² and SO(n);
- `coupling`: the same stable field through an affine coupling INN (`CouplingFlow`);
- `kernel`: through a random-Fourier-feature coupling INN (`KernelCouplingFlow`);
- `mlp`: the unconstrained tangent-space field (`MLPVectorField`).
Weights are drawn from `seed` (float32).
"""

from __future__ import annotations

from mg_policies.iflow.charts import Chart
from mg_policies.iflow.field import MLPVectorField, StableVectorField
from mg_policies.iflow.flows import BoundedFlow, CouplingFlow, KernelCouplingFlow

MODELS = ("bounded", "coupling", "kernel", "mlp")
# Euler steps of the bounded flow (5 in the authors' code; why 20: docs/results/design_choices.md)
BOUNDED_STEPS = 20
STRETCH_UNITS = 16
BOUNDED_HIDDEN = 128  # units per hidden layer of the bounded flow's network


def build_field(
    chart: Chart, model: str, steps: int = BOUNDED_STEPS, seed: int = 0, hidden: int = BOUNDED_HIDDEN
) -> StableVectorField | MLPVectorField:
    """A fresh field of the named model on `chart` (module docstring); `hidden` is the width of
    the bounded flow's network (the others keep their own)."""
    if model == "mlp":
        return MLPVectorField(chart, seed=seed)
    ball_cover = getattr(chart, "ball_cover", False)
    flows = {
        "bounded": lambda: BoundedFlow(
            chart,
            steps=steps,
            hidden=hidden,
            time_dependent=True,
            stretch_units=STRETCH_UNITS if ball_cover else 0,
            seed=seed,
        ),
        "coupling": lambda: CouplingFlow(chart.dim, seed=seed),
        "kernel": lambda: KernelCouplingFlow(chart.dim, seed=seed),
    }
    if model not in flows:
        raise ValueError(f"unknown model {model!r}; choose from {list(MODELS)}")
    return StableVectorField(chart, flows[model](), seed=seed)
