"""The structured-policy wrappers by the names `mg train --wrapper` takes."""

from __future__ import annotations

import gymnasium as gym

from mg_policies.wrappers.cep_action import CEPAction
from mg_policies.wrappers.cep_velocity import CEPVelocity
from mg_policies.wrappers.direct_osc import DirectOSC
from mg_policies.wrappers.grasp_cost import GraspCost
from mg_policies.wrappers.iflow_goal import IFlowGoal
from mg_policies.wrappers.residual_osc import ResidualOSC

WRAPPER_NAMES = ("none", "cep", "direct-osc", "residual-osc", "iflow-goal", "grasp-cost")


def structured_wrapper(name: str, env: gym.Env, **kwargs) -> gym.Env:
    """`env` wrapped by the structured policy `name` with its keyword arguments.

    `cep` is CEP conditioned by the agent: `CEPVelocity` (ψ, the tip's velocity) on
    `mg/PuckHit-v0`, `CEPAction` (a target offset and metric scale) on `mg/CageReach-v0`;
    `direct-osc` `DirectOSC`, `residual-osc` `ResidualOSC`, `iflow-goal` `IFlowGoal`,
    `grasp-cost` `GraspCost` (on `mg/PickClutter-v0`); `none`
    leaves the env as it is (the agent acts on its native action space).
    """
    if name not in WRAPPER_NAMES:
        raise ValueError(f"unknown wrapper {name!r}; choose from {WRAPPER_NAMES}")
    if name == "none":
        if kwargs:
            raise ValueError(f"the wrapper 'none' takes no arguments, got {sorted(kwargs)}")
        return env
    if name == "cep":
        wrapper = CEPVelocity if hasattr(env.unwrapped, "puck_position") else CEPAction
    else:
        wrappers = {
            "direct-osc": DirectOSC,
            "residual-osc": ResidualOSC,
            "iflow-goal": IFlowGoal,
            "grasp-cost": GraspCost,
        }
        wrapper = wrappers[name]
    return wrapper(env, **kwargs)
