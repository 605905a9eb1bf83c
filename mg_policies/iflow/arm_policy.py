"""`ArmFieldPolicy`: a vector field on an arm's end-effector pose, or on its joints, as a controller.

In task space (`space="task"`, the thesis's peg and pouring experiments, Sec. 3.4.2-3.4.3) the
field gives the end effector's velocity at its pose x towards the goal pose, world-aligned
(ṫ, ω) as the charts give it (`mg_policies.iflow.charts`), and operational-space control
(`mg_policies.arm.osc`, the damped Jacobian pseudoinverse with the goal configuration as the
null-space posture) turns it into joint velocities. In joint space (`space="joint"`, the
configuration-space baseline) the field's velocity at q towards the goal configuration is the
joint velocity itself. Either way the joint velocity is divided by the robot's velocity
limits and, where a joint would exceed its limit, scaled down as a whole (the direction kept),
which is the env's normalised velocity action.

The env provides `tip_pose()` (the end effector's pose: 3x3 for SE(2), 4x4 for SE(3)),
`goal_pose`, `goal_configuration`, `q`, `robot` and velocity control (`mg/SE2Peg-v0` does).
`actions(envs)` serves many envs with one batched field query (evaluations step their
episodes in lockstep).
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch

from mg_policies.arm.osc import OperationalSpaceController

SPACES = ("task", "joint")
OSC_TASKS = {(3, 3): "se2", (4, 4): "se3"}


class ArmFieldPolicy:
    """`policy(obs) -> action` for a velocity-controlled arm env from a field `velocity(x, goal)`.

    Args:
        field: a fitted field (`StableVectorField`, `MLPVectorField`) on the end-effector's
            group (task space) or on Rⁿ of the arm's joints (`EuclideanChart`, joint space).
        env: the env (wrapped or not); its pose, goal and robot are read from `env.unwrapped`.
        space: "task" or "joint".
    """

    def __init__(self, field: torch.nn.Module, env: gym.Env, space: str = "task"):
        if space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, got {space!r}")
        inner = env.unwrapped
        missing = [name for name in ("tip_pose", "goal_pose", "goal_configuration") if not hasattr(inner, name)]
        if missing or getattr(inner, "control", None) != "velocity":
            raise TypeError(f"ArmFieldPolicy needs a velocity-controlled arm env with {missing}, got {inner}")
        self.env, self.field, self.space = env, field, space
        self.dtype = next(field.parameters()).dtype
        self.velocity_limits = inner.robot.velocity_limits[: inner.n_arm]
        goal = inner.goal_pose if space == "task" else inner.goal_configuration
        self.goal = torch.as_tensor(np.asarray(goal, dtype=float), dtype=self.dtype)
        self.osc = None
        if space == "task":
            task = OSC_TASKS[tuple(inner.goal_pose.shape)]
            self.osc = OperationalSpaceController(inner.robot, task=task, rest=inner.goal_configuration)

    def _velocities(self, points: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
        """The field at a batch of points towards `goal` (default the env's), float64 out."""
        goal = self.goal if goal is None else torch.as_tensor(np.asarray(goal, dtype=float), dtype=self.dtype)
        with torch.no_grad():
            x = torch.as_tensor(points, dtype=self.dtype)
            return self.field.velocity(x, goal.expand_as(x)).to(torch.float64).numpy()

    def _normalised(self, joint_velocity: np.ndarray) -> np.ndarray:
        action = joint_velocity / self.velocity_limits
        return (action / max(1.0, float(np.abs(action).max()))).astype(np.float32)

    def actions(self, envs: Sequence[gym.Env], goal: np.ndarray | None = None) -> np.ndarray:
        """The actions of several envs (B, n_arm) from one batched field query, towards `goal`
        (default the env's: its goal pose, or its goal configuration in joint space)."""
        inners = [env.unwrapped for env in envs]
        qs = np.stack([inner.q[: inner.n_arm] for inner in inners])
        if self.space == "joint":
            return np.stack([self._normalised(v) for v in self._velocities(qs, goal)])
        twists = self._velocities(np.stack([inner.tip_pose() for inner in inners]), goal)
        return np.stack([self._normalised(self.osc.joint_velocity(q, v)) for q, v in zip(qs, twists)])

    def __call__(self, obs=None, goal: np.ndarray | None = None) -> np.ndarray:
        """The action for the policy's own env now, towards `goal` (default the env's): it reads
        the state (the pose and joints the observation holds) from the env, at full precision."""
        return self.actions([self.env], goal)[0]


def arm_field_policy(env: gym.Env, seed: int, checkpoint: str | None = None) -> ArmFieldPolicy:
    """The field fitted in `checkpoint` (a `save_checkpoint` file whose config names its
    `space`, as `mg eval peg` writes them) as a policy of `env` (the runner's factory
    signature, `training.runner`); deterministic, `seed` is unused."""
    if checkpoint is None:
        raise ValueError("the arm's field policy needs a checkpoint: pass checkpoint=PATH (mg eval peg writes them)")
    from mg_policies.iflow.training import load_checkpoint

    field, config = load_checkpoint(checkpoint)
    return ArmFieldPolicy(field, env, space=config.get("space", "task"))
