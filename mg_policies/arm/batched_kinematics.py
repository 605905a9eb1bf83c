"""Batched, differentiable forward kinematics in torch, read from a robot's pinocchio model.

Trajectory optimisers (picking amidst clutter, thesis Eq. 5.7) need one frame's pose and the
collision spheres' centres at thousands of configurations at once, with gradients by autograd;
pinocchio (`mg_envs.robots.Robot`) answers one configuration at a time in numpy. For each
joint i of the robot (revolute or prismatic, one degree of freedom each) this module reads its
placement M_i in its parent joint's frame and its axis a_i once, and composes

    ᵒM_i(q) = ᵒM_parent(i)(q) · M_i · X_i(q_i),

X_i a rotation by q_i about a_i (Rodrigues: I + sin q [a]× + (1 − cos q) [a]×²) or a
translation by q_i a_i. The axis is measured on pinocchio's own model (its joint frame at
q_i = 1 against q_i = 0), so any one-degree-of-freedom joint type reads the same way.
`tests/mg_policies/test_batched_kinematics.py` keeps it equal to pinocchio.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import torch

from mg_envs.robots import Robot


def _joint_axis(robot: Robot, joint: int) -> tuple[np.ndarray, bool]:
    """(unit axis, revolute?) of pinocchio joint `joint`, in its own frame."""
    model = robot.pin_model
    if model.joints[joint].nq != 1 or model.joints[joint].nv != 1:
        raise ValueError(f"{robot.name}: joint {model.names[joint]!r} has not one degree of freedom")
    q = pin.neutral(model)
    q[model.joints[joint].idx_q] = 1.0
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    motion = model.jointPlacements[joint].inverse() * data.liMi[joint]
    rotation = pin.log3(motion.rotation)
    if np.linalg.norm(rotation) > 1e-9:
        return rotation / np.linalg.norm(rotation), True
    return motion.translation / np.linalg.norm(motion.translation), False


class BatchedKinematics:
    """Poses of a robot's frames and its collision spheres' centres for batches of q (module
    docstring), in `dtype` on `device`.

    Args:
        robot: the robot (`mg_envs.robots.load_robot`); q is its full configuration (nq,).
        frames: names of the frames `frame_pose` answers for (pinocchio frames of the robot).
    """

    def __init__(self, robot: Robot, frames: tuple[str, ...], dtype=torch.float64, device="cpu"):
        model = robot.pin_model
        self.robot = robot
        as_tensor = lambda array: torch.as_tensor(np.asarray(array), dtype=dtype, device=device)  # noqa: E731
        self.parents = [model.parents[j] for j in range(1, model.njoints)]
        self.placements = as_tensor([model.jointPlacements[j].homogeneous for j in range(1, model.njoints)])
        axes = [_joint_axis(robot, j) for j in range(1, model.njoints)]
        self.axes = as_tensor([axis for axis, _ in axes])
        self.revolute = [revolute for _, revolute in axes]
        self.q_index = [model.joints[j].idx_q for j in range(1, model.njoints)]
        self.frame_joints = {name: model.frames[robot.frame_id(name)].parentJoint for name in frames}
        self.frame_placements = {
            name: as_tensor(model.frames[robot.frame_id(name)].placement.homogeneous) for name in frames
        }
        spheres = robot.spheres
        self.sphere_joints = None if spheres is None else torch.as_tensor(spheres.joint_ids, device=device)
        self.sphere_local = None if spheres is None else as_tensor(spheres.local_centers)
        self.sphere_radii = None if spheres is None else as_tensor(spheres.radii)

    def _motion(self, joint: int, q: torch.Tensor) -> torch.Tensor:
        """X_i(q_i) (..., 4, 4) for joint index `joint` (0-based) and its coordinates q (...)."""
        axis = self.axes[joint]
        motion = torch.eye(4, dtype=q.dtype, device=q.device).expand(*q.shape, 4, 4).clone()
        if self.revolute[joint]:
            x, y, z = axis
            zero = torch.zeros((), dtype=q.dtype, device=q.device)
            cross = torch.stack([zero, -z, y, z, zero, -x, -y, x, zero]).reshape(3, 3)
            sin, cos = torch.sin(q)[..., None, None], torch.cos(q)[..., None, None]
            motion[..., :3, :3] = torch.eye(3, dtype=q.dtype, device=q.device) + sin * cross + (1 - cos) * cross @ cross
        else:
            motion[..., :3, 3] = q[..., None] * axis
        return motion

    def joint_poses(self, q: torch.Tensor) -> torch.Tensor:
        """ᵒM_j for every pinocchio joint j, the universe (j = 0, the identity) included:
        (..., njoints, 4, 4) at configurations q (..., nq)."""
        poses = [torch.eye(4, dtype=q.dtype, device=q.device).expand(*q.shape[:-1], 4, 4)]
        for joint, parent in enumerate(self.parents):
            poses.append(poses[parent] @ self.placements[joint] @ self._motion(joint, q[..., self.q_index[joint]]))
        return torch.stack(poses, dim=-3)

    def frame_pose(self, q: torch.Tensor, frame: str, joint_poses: torch.Tensor | None = None) -> torch.Tensor:
        """The world pose (..., 4, 4) of `frame` (one of the constructor's) at q (..., nq);
        `joint_poses` reuses a `joint_poses(q)` already computed."""
        poses = self.joint_poses(q) if joint_poses is None else joint_poses
        return poses[..., self.frame_joints[frame], :, :] @ self.frame_placements[frame]

    def sphere_centers(self, q: torch.Tensor, joint_poses: torch.Tensor | None = None) -> torch.Tensor:
        """World centres (..., S, 3) of the robot's collision spheres at q (..., nq)."""
        if self.sphere_local is None:
            raise ValueError(f"robot {self.robot.name!r} has no collision spheres")
        poses = (self.joint_poses(q) if joint_poses is None else joint_poses)[..., self.sphere_joints, :, :]
        return (poses[..., :3, :3] @ self.sphere_local[..., None])[..., 0] + poses[..., :3, 3]
