"""MuJoCo plumbing shared by the arm tasks: the base env, scene building and rendering."""

from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.scene import Obstacle, arm_scene
from mg_envs.core.validation import validated_action

__all__ = ["ArmEnv", "Obstacle", "arm_scene", "validated_action"]
