"""`ArmFieldPolicy`: a vector field on an arm's end-effector pose, or on its joints, as a controller.

In task space (`space="task"`, the thesis's peg and pouring experiments, Sec. 3.4.2-3.4.3) the
field gives the end effector's velocity at its pose x towards the goal pose, world-aligned
(ṫ, ω) as the charts give it (`mg_policies.iflow.charts`), and operational-space control
(`mg_envs.core.osc`, the damped Jacobian pseudoinverse with the goal configuration as the
null-space posture) turns it into joint velocities. In joint space (`space="joint"`, the
configuration-space baseline) the field's velocity at q towards the goal configuration is the
joint velocity itself. In Euler-angle space (`space="euler"`, the pouring task's baseline: a
field on R⁶ of the position and roll, pitch, yaw, `mg_envs.lie.euler`) the field's velocity
at the pose's principal angles is integrated over one control step into the next desired pose,
which position control reaches: its inverse kinematics from the current joints, as the joint
velocity (q_d - q)/dt. Either way the joint velocity is divided by the robot's velocity
limits and, where a joint would exceed its limit, scaled down as a whole (the direction kept),
which is the env's normalised velocity action.

The env provides `tip_pose()` (the end effector's pose: 3x3 for SE(2), 4x4 for SE(3)),
`goal_pose`, `goal_configuration`, `q`, `robot` and velocity control (`mg/SE2Peg-v0` and
`mg/SE3Pour-v0` do), and `tip_offset` where the controlled frame is not the robot's end effector
(the pouring task's cup). The goal is the env's `goal_pose` at each query, so a goal that moves
(the pouring task's moving pot) is followed.
An env may bound the end effector's speed (`tip_speed_limits = (m/s, rad/s)`, the pouring task
does): a twist beyond either bound is scaled down as a whole, so the field's paths stay the
same, only slower (far from its data a field can ask for metres per second); in Euler-angle
space the bounds apply to the position's speed and to the angles' rates.

`actions(envs)` serves many envs with one batched field query (evaluations step their
episodes in lockstep). A bounded stable field on SE(3) or SE(2) is queried through its compiled
snapshot `FastSE3Field` / `FastSE2Field` instead, one pose at a time in float64 (equal to the
float64 torch field to ~1e-12, and ~40x faster than torch at the control loop's one pose; a
float32 field's velocities differ from its float32 torch evaluation by float32 rounding); the
snapshot is taken when the policy is made.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch

from mg_envs.core.osc import OperationalSpaceController
from mg_envs.lie.euler import matrix_to_rpy, rpy_to_matrix
from mg_policies.iflow.charts import EuclideanChart, SE2Chart, SE3Chart
from mg_policies.iflow.fast_field import FastSE2Field, FastSE3Field
from mg_policies.iflow.field import StableVectorField
from mg_policies.iflow.flows import BoundedFlow

SPACES = ("task", "joint", "euler")
IK_ITERATIONS = 20  # for the Euler-angle space's position control, from the current joints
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
        self.osc = None
        self.fast = _fast_field(field) if space == "task" else None
        self.speed_limits = getattr(inner, "tip_speed_limits", None)
        tip_offset = getattr(inner, "tip_offset", None)
        self.flange_from_tip = None if tip_offset is None else np.linalg.inv(tip_offset)  # for the IK targets
        if space == "euler" and inner.goal_pose.shape != (4, 4):
            raise ValueError(f"the Euler-angle space needs an SE(3) goal pose, got shape {inner.goal_pose.shape}")
        _check_chart(field, space, inner)
        if space == "task":
            task = OSC_TASKS[tuple(inner.goal_pose.shape)]
            self.osc = OperationalSpaceController(
                inner.robot, task=task, rest=inner.goal_configuration, tool_offset=getattr(inner, "tip_offset", None)
            )

    def _velocities(self, points: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """The field at a batch of points towards `goals` (one, or one per point), float64 out."""
        with torch.no_grad():
            x = torch.as_tensor(points, dtype=self.dtype)
            goal = torch.as_tensor(np.asarray(goals, dtype=float), dtype=self.dtype)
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
            goals = np.stack([inner.goal_configuration for inner in inners]) if goal is None else goal
            return np.stack([self._normalised(v) for v in self._velocities(qs, goals)])
        goals = np.stack([inner.goal_pose for inner in inners]) if goal is None else goal
        poses = np.stack([inner.tip_pose() for inner in inners])
        if self.space == "euler":
            return self._euler_actions(inners, qs, poses, goals)
        if self.fast is not None:
            goals = np.broadcast_to(goals, poses.shape)
            twists = np.stack([self.fast.velocity(pose, g) for pose, g in zip(poses, goals)])
        else:
            twists = self._velocities(poses, goals)
        if self.speed_limits is not None:
            twists = _within_speed_limits(twists, *self.speed_limits)
        return np.stack([self._normalised(self.osc.joint_velocity(q, v)) for q, v in zip(qs, twists)])

    def _euler_actions(self, inners, qs: np.ndarray, poses: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """Position control along the Euler-angle field (module docstring)."""

        def coordinates(pose: np.ndarray) -> np.ndarray:
            return np.concatenate([pose[..., :3, 3], matrix_to_rpy(pose[..., :3, :3])], -1)

        points = coordinates(poses)
        velocities = self._velocities(points, coordinates(np.broadcast_to(goals, poses.shape)))
        if self.speed_limits is not None:  # the position's speed and the angles' rates
            velocities = _within_speed_limits(velocities, *self.speed_limits)
        actions = []
        for inner, q, point, velocity in zip(inners, qs, points, velocities):
            desired = point + velocity * inner.control_dt
            target = np.eye(4)
            target[:3, :3], target[:3, 3] = rpy_to_matrix(desired[3:]), desired[:3]
            flange = target if self.flange_from_tip is None else target @ self.flange_from_tip
            q_desired, _ = inner.robot.inverse_kinematics(flange, q, iterations=IK_ITERATIONS)
            actions.append(self._normalised((q_desired - q) / inner.control_dt))
        return np.stack(actions)

    def __call__(self, obs=None, goal: np.ndarray | None = None) -> np.ndarray:
        """The action for the policy's own env now, towards `goal` (default the env's): it reads
        the state (the pose and joints the observation holds) from the env, at full precision."""
        return self.actions([self.env], goal)[0]


def _check_chart(field: torch.nn.Module, space: str, inner) -> None:
    """ValueError unless the field's chart is the one `space` of the env moves on: SE(2) or
    SE(3) as its goal pose, Rⁿ of its arm joints (joint space) or of the pose's 6 Euler
    coordinates."""
    chart = getattr(field, "chart", None)
    if space == "task":
        expected = {(3, 3): SE2Chart, (4, 4): SE3Chart}[tuple(inner.goal_pose.shape)]
        fits = isinstance(chart, expected)
        needed = expected.__name__
    else:
        dim = inner.n_arm if space == "joint" else 6
        fits = isinstance(chart, EuclideanChart) and chart.dim == dim
        needed = f"EuclideanChart of {dim} dimensions"
    if not fits:
        found = type(chart).__name__ + (f" of {chart.dim} dimensions" if isinstance(chart, EuclideanChart) else "")
        raise ValueError(f"the field is on a {found}; this env's {space} space needs a {needed}")


def _within_speed_limits(twists: np.ndarray, linear: float, angular: float) -> np.ndarray:
    """Twists (..., 6) scaled down where their speed exceeds `linear` (m/s) or their rotation
    rate `angular` (rad/s)."""
    speeds = np.linalg.norm(twists[..., :3], axis=-1) / linear
    rates = np.linalg.norm(twists[..., 3:], axis=-1) / angular
    return twists / np.maximum(1.0, np.maximum(speeds, rates))[..., None]


def _fast_field(field: torch.nn.Module) -> FastSE2Field | FastSE3Field | None:
    """The compiled snapshot of a bounded stable field on SE(2) or SE(3), None for other fields."""
    if isinstance(field, StableVectorField) and isinstance(field.flow, BoundedFlow):
        if isinstance(field.chart, SE3Chart):
            return FastSE3Field(field)
        if isinstance(field.chart, SE2Chart):
            return FastSE2Field(field)
    return None


def arm_field_policy(env: gym.Env, seed: int, checkpoint: str | None = None) -> ArmFieldPolicy:
    """The field fitted in `checkpoint` (a `save_checkpoint` file whose config names its
    `space`, as `mg eval peg` writes them) as a policy of `env` (the runner's factory
    signature, `training.runner`); deterministic, `seed` is unused."""
    if checkpoint is None:
        raise ValueError("the arm's field policy needs a checkpoint: pass checkpoint=PATH (mg eval peg writes them)")
    from mg_policies.iflow.training import load_checkpoint

    field, config = load_checkpoint(checkpoint)
    return ArmFieldPolicy(field, env, space=config.get("space", "task"))
