"""Wrappers whose action space is a structured policy's parameters."""

from mg_policies.wrappers.by_name import WRAPPER_NAMES, structured_wrapper
from mg_policies.wrappers.cep_action import CEPAction
from mg_policies.wrappers.cep_velocity import CEPVelocity
from mg_policies.wrappers.direct_osc import DirectOSC
from mg_policies.wrappers.grasp_cost import GraspCost
from mg_policies.wrappers.iflow_goal import IFlowGoal
from mg_policies.wrappers.residual_osc import ResidualOSC

__all__ = [
    "WRAPPER_NAMES",
    "CEPAction",
    "CEPVelocity",
    "DirectOSC",
    "GraspCost",
    "IFlowGoal",
    "ResidualOSC",
    "structured_wrapper",
]
