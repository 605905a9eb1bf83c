"""Operational-space control by resolved rates: a desired end-effector twist becomes joint
velocities (the peg-in-hole and pouring tasks drive their arms by the Jacobian pseudoinverse,
thesis Sec. 3.4.2), or joint accelerations that track them.

    qdot* = J⁺ v + (I - J⁺ J) k (q_rest - q),        J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹

J holds the rows of the end-effector Jacobian (pinocchio, `Robot.frame_jacobian`: rows (linear;
angular), world axes) that the task controls: all six for SE(3), (x, y, yaw) for the planar arm's
SE(2), the linear three for a position task; λ damps the inverse near singularities (damped
least squares); the second term pulls towards a rest posture inside the task's null space, where
it does not disturb v (exactly so as λ -> 0). The controlled frame may sit at a fixed offset from
the end effector (`tool_offset`, e.g. the pouring task's cup beyond the flange): its Jacobian
is the end effector's with the linear rows shifted by the lever arm r (world axes),
J_v' = J_v - [r]× J_ω (`Robot.frame_jacobian`'s `point`). qdot* is then scaled as a whole into the robot's
velocity limits, so the end effector keeps the twist's direction when it saturates.
`joint_acceleration` gives a* = k_v (qdot* - qdot) for acceleration-controlled envs.

`twist_towards(pose, target, gain)` is the proportional twist that moves a pose to a target:
v = gain (p_t - p), ω = gain Log(R_t Rᵀ) (world axes), the stable field of the simplest
operational-space task.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mg_envs.robots import Robot

TASK_ROWS = {"se3": (0, 1, 2, 3, 4, 5), "se2": (0, 1, 5), "position": (0, 1, 2)}


@dataclass(frozen=True)
class OSCGains:
    """damping λ (of the singular values, in the task's units), posture gain k (1/s) and the
    velocity-tracking gain k_v (1/s) of `joint_acceleration`."""

    damping: float = 0.01
    posture_gain: float = 1.0
    tracking_gain: float = 50.0

    def __post_init__(self):
        if not (self.damping >= 0 and self.posture_gain >= 0 and self.tracking_gain > 0):
            raise ValueError(f"need damping >= 0, posture_gain >= 0 and tracking_gain > 0, got {self}")


class OperationalSpaceController:
    """Joint velocities (or accelerations) that realise a desired end-effector twist.

    Args:
        robot: the arm (`mg_envs.robots.load_robot`); the controller moves its arm joints, any
            tool joints stay still.
        task: "se3", "se2" (the twist is (vx, vy, ω_z)) or "position" (v only).
        rest: the posture the null-space term pulls towards (default: mid-range).
        gains: `OSCGains` (defaults if None).
        frame: the robot frame the controlled frame is fixed to (default: its end effector).
        tool_offset: the controlled frame's 4x4 pose in `frame` (default: identity); only its
            translation matters to the Jacobian.
    """

    def __init__(
        self,
        robot: Robot,
        task: str = "se3",
        rest: np.ndarray | None = None,
        gains: OSCGains | None = None,
        frame: str | None = None,
        tool_offset: np.ndarray | None = None,
    ):
        if task not in TASK_ROWS:
            raise ValueError(f"task must be one of {tuple(TASK_ROWS)}, got {task!r}")
        self.robot, self.task, self.frame = robot, task, frame
        self.tool_point = None if tool_offset is None else np.asarray(tool_offset, dtype=float)[:3, 3].copy()
        if self.tool_point is not None and not np.any(self.tool_point):
            self.tool_point = None
        self.rows = list(TASK_ROWS[task])
        self.n_arm = len(robot.arm_joint_names)
        self.gains = gains or OSCGains()
        middle = 0.5 * (robot.q_lower + robot.q_upper)[: self.n_arm]
        self.rest = middle if rest is None else np.asarray(rest, dtype=float)[: self.n_arm]
        self.velocity_limits = robot.velocity_limits[: self.n_arm]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The task rows of the end-effector Jacobian over the arm joints, (len(rows), n_arm)."""
        return self.robot.frame_jacobian(q, self.frame, point=self.tool_point)[self.rows, : self.n_arm]

    def joint_velocity(self, q: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """qdot* (module docstring) for the desired twist, within the velocity limits."""
        q = np.asarray(q, dtype=float)
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (len(self.rows),):
            raise ValueError(f"a {self.task} twist has {len(self.rows)} components, got shape {twist.shape}")
        jacobian = self.jacobian(q)
        damped = jacobian @ jacobian.T + self.gains.damping**2 * np.eye(len(self.rows))
        pseudo_inverse = np.linalg.solve(damped, jacobian).T  # Jᵀ (J Jᵀ + λ² I)⁻¹
        posture = self.gains.posture_gain * (self.rest - q[: self.n_arm])
        velocity = pseudo_inverse @ twist + posture - pseudo_inverse @ (jacobian @ posture)
        excess = float(np.max(np.abs(velocity) / self.velocity_limits))
        return velocity / excess if excess > 1.0 else velocity

    def joint_acceleration(self, q: np.ndarray, qdot: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """a* = k_v (qdot* - qdot): tracks the resolved velocities (rad/s^2, arm joints)."""
        qdot = np.asarray(qdot, dtype=float)[: self.n_arm]
        return self.gains.tracking_gain * (self.joint_velocity(q, twist) - qdot)


def twist_towards(pose: np.ndarray, target: np.ndarray, gain: float = 1.0, task: str = "se3") -> np.ndarray:
    """gain · (p_t - p, Log(R_t Rᵀ)) in world axes for 4x4 poses, as the task's twist
    (`TASK_ROWS`: (vx, vy, ω_z) for "se2", v for "position")."""
    error = np.concatenate([target[:3, 3] - pose[:3, 3], pin.log3(target[:3, :3] @ pose[:3, :3].T)])
    return gain * error[list(TASK_ROWS[task])]
