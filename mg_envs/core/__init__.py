"""MuJoCo plumbing shared by the tasks: the base arm env (joint groups, computed torque), scene
building, rendering, the validation of what users pass in, and operational-space control
(`osc`), which the demonstration generators and the policies share."""

from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.scene import Obstacle, arm_scene
from mg_envs.core.validation import validated_action

__all__ = ["ArmEnv", "Obstacle", "arm_scene", "validated_action"]
