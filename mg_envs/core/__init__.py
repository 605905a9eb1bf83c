"""MuJoCo plumbing shared by the arm tasks: the base env, scene building and rendering."""

from mg_envs.core.arm_env import ArmEnv, validated_action
from mg_envs.core.scene import Obstacle, arm_scene

__all__ = ["ArmEnv", "Obstacle", "arm_scene", "validated_action"]
