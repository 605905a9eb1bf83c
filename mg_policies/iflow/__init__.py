"""ImitationFlows on Lie groups and S² (thesis Sec. 3.3): stable vector fields pulled back
through bounded neural-ODE flows between first covers, coupling-layer baselines, training.

* ``charts``: first-cover charts at a query-time goal (S², SO(2), SO(3), SE(2), SE(3)), and a box of Rⁿ.
* ``flows``: ``BoundedFlow`` (Eqs. 3.23-3.27), ``CouplingFlow``, ``KernelCouplingFlow``.
* ``field``: ``StableVectorField`` (Eqs. 3.19-3.22) and the ``MLPVectorField`` baseline.
* ``training``: ``fit`` (velocity matching), ``load_demos``, checkpoints.
* ``models``: ``build_field(chart, model)``, the experiments' models by name.
"""

from mg_policies.iflow.charts import EuclideanChart, S2Chart, SE2Chart, SE3Chart, SO2Chart, SO3Chart, chart_from_config
from mg_policies.iflow.field import MLPVectorField, StableVectorField
from mg_policies.iflow.flows import BoundedFlow, CouplingFlow, KernelCouplingFlow, flow_from_config
from mg_policies.iflow.training import (
    TrainingLog,
    chart_velocities,
    field_from_config,
    fit,
    load_checkpoint,
    load_demos,
    save_checkpoint,
)

__all__ = [
    "BoundedFlow",
    "EuclideanChart",
    "CouplingFlow",
    "KernelCouplingFlow",
    "MLPVectorField",
    "S2Chart",
    "SE2Chart",
    "SE3Chart",
    "SO2Chart",
    "SO3Chart",
    "StableVectorField",
    "TrainingLog",
    "chart_from_config",
    "chart_velocities",
    "field_from_config",
    "fit",
    "flow_from_config",
    "load_checkpoint",
    "load_demos",
    "save_checkpoint",
]
