"""`ArmGoalEnv`: an arm task with a goal pose whose episode ends at the first collision.

The peg-in-hole and pouring tasks share this shape: a `GoalEnv` whose achieved and desired
goals are vectors of the end effector's pose, rewarded by `reach_reward` of the distance and
angle between them (vectorised, for HER), terminated by a collision or a diverged step, never
truncated by the env itself (the registered time limit does that). A task gives
`goal_errors(achieved, desired) -> (distance, angle)` for its goal vectors, `_achieved_goal()`
and `_desired_goal_now()`, and its own `evaluate()` with `collision` in it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.goal_env import GoalEnv
from mg_envs.core.rewards import reach_reward


class ArmGoalEnv(ArmEnv, GoalEnv):
    """The shared goal, reward and termination of the collision-ended arm tasks (module docstring)."""

    failure_flags = ("collision", "diverged")

    @staticmethod
    def goal_errors(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) and angle (rad) between goal vectors, over leading dimensions."""
        raise NotImplementedError

    def _achieved_goal(self) -> np.ndarray:
        raise NotImplementedError

    def _desired_goal_now(self) -> np.ndarray:
        raise NotImplementedError

    def compute_reward(self, achieved_goal, desired_goal, info):
        """exp(-d / 0.1 - theta), vectorised over leading dimensions (for HER)."""
        return reach_reward(*self.goal_errors(np.asarray(achieved_goal), np.asarray(desired_goal)))

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return bool(info["collision"] or info["diverged"])

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return False

    def _errors(self) -> tuple[float, float]:
        """(distance, angle) to the goal now."""
        distance, angle = self.goal_errors(self._achieved_goal(), self._desired_goal_now())
        return float(distance), float(angle)

    def _get_reward(self, action: np.ndarray) -> tuple[float, dict[str, float]]:
        distance, angle = self._errors()
        return float(reach_reward(distance, angle)), {"distance": distance, "angle": angle}

    def _terminated(self, info: dict[str, Any]) -> bool:
        return self.compute_terminated(None, None, info)

    def _reset_info(self) -> dict[str, Any]:
        return {**self.evaluate(), "diverged": False}
