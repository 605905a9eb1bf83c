"""Forward kinematics and Jacobians of a robot in one compiled (numba) call, read from its
pinocchio model: what `Robot.kinematics` answers, for the compiled controllers, which call
it from compiled code (one configuration, or a batch of them in a loop).

The chain is read once, as `mg_policies.arm.batched_kinematics` does (each joint's placement
M_i in its parent's frame, its axis a_i, one degree of freedom each), and composed as
pinocchio does, ᵒM_i(q) = ᵒM_parent(i)(q) · (M_i · X_i(q_i)): X_i a rotation by q_i about a_i,
in pinocchio's own form (the exact cos / sin matrix about a coordinate axis, and
cos q I + sin q [a]× + (1 − cos q) a aᵀ about any other), or a translation by q_i a_i. The
world-frame Jacobian column of joint i is (ω_i × (x − p_i); ω_i) at a point x for a
revolute joint (ω_i = R_i a_i, p_i its origin) and (R_i a_i; 0) for a prismatic one, over the
joints that support x. `tests/mg_policies/test_compiled_kinematics.py` keeps it within 1e-12
of pinocchio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from mg_envs.robots import Robot
from mg_policies.arm.batched_kinematics import _joint_axis

REVOLUTE_X, REVOLUTE_Y, REVOLUTE_Z, REVOLUTE, PRISMATIC = range(5)


@dataclass(frozen=True)
class Chain:
    """A robot's kinematic chain as arrays (module docstring); joint 0 is the universe."""

    parents: np.ndarray  # (J,) int: parent of joint i + 1 (0 = the universe)
    placements: np.ndarray  # (J, 4, 4) M_i
    axes: np.ndarray  # (J, 3) a_i, unit
    kinds: np.ndarray  # (J,) int: REVOLUTE_X ... PRISMATIC
    dofs: np.ndarray  # (J,) int: the coordinate of q (and of q̇) of joint i + 1
    support: np.ndarray  # (J + 1, nv): 1 where dof j moves joint i's frame
    frame_joint: int  # the joint that carries the end-effector frame
    frame_placement: np.ndarray  # (4, 4) the frame in that joint's frame
    sphere_joints: np.ndarray  # (S,) int
    sphere_local: np.ndarray  # (S, 3) the spheres' centres in their joints' frames
    nv: int


def _kind(axis: np.ndarray, revolute: bool) -> int:
    if not revolute:
        return PRISMATIC
    for index in range(3):
        if abs(abs(axis[index]) - 1.0) < 1e-12:
            return (REVOLUTE_X, REVOLUTE_Y, REVOLUTE_Z)[index]
    return REVOLUTE


def chain_of(robot: Robot) -> Chain:
    """`robot`'s chain, its end-effector frame and its collision spheres (if any)."""
    model = robot.pin_model
    axes = [_joint_axis(robot, j) for j in range(1, model.njoints)]
    kinds = [_kind(axis, revolute) for axis, revolute in axes]
    # an axis along a coordinate is exactly that unit vector (its sign kept), as pinocchio's RX, RY, RZ
    unit = [
        np.sign(axis) * (np.abs(axis) > 0.5) if kind <= REVOLUTE_Z else axis for (axis, _), kind in zip(axes, kinds)
    ]
    frame = model.frames[robot.frame_id(robot.ee_frame)]
    spheres = robot.spheres
    return Chain(
        parents=np.array([model.parents[j] for j in range(1, model.njoints)], dtype=np.int64),
        placements=np.array([model.jointPlacements[j].homogeneous for j in range(1, model.njoints)]),
        axes=np.array(unit, dtype=float),
        kinds=np.array(kinds, dtype=np.int64),
        dofs=np.array([model.joints[j].idx_v for j in range(1, model.njoints)], dtype=np.int64),
        support=robot._support_mask.copy(),
        frame_joint=int(frame.parentJoint),
        frame_placement=frame.placement.homogeneous,
        sphere_joints=np.zeros(0, np.int64) if spheres is None else spheres.joint_ids.astype(np.int64),
        sphere_local=np.zeros((0, 3)) if spheres is None else np.asarray(spheres.local_centers, dtype=float),
        nv=robot.nv,
    )


@numba.njit(cache=True)
def _joint_motion(kind: int, axis: np.ndarray, q: float, out: np.ndarray) -> None:
    """X_i(q) (4x4) into `out`."""
    out[:] = 0.0
    out[3, 3] = 1.0
    if kind == PRISMATIC:
        for r in range(3):
            out[r, r] = 1.0
            out[r, 3] = q * axis[r]
        return
    s, c = math.sin(q), math.cos(q)
    if kind == REVOLUTE:
        x, y, z = axis[0], axis[1], axis[2]
        k = 1.0 - c
        out[0, 0], out[0, 1], out[0, 2] = c + k * x * x, k * x * y - s * z, k * x * z + s * y
        out[1, 0], out[1, 1], out[1, 2] = k * x * y + s * z, c + k * y * y, k * y * z - s * x
        out[2, 0], out[2, 1], out[2, 2] = k * x * z - s * y, k * y * z + s * x, c + k * z * z
        return
    a = kind  # the axis's coordinate; b, d the other two, in cyclic order
    b, d = (a + 1) % 3, (a + 2) % 3
    s *= axis[a]  # a rotation about −e_a by q is one about e_a by −q
    out[a, a] = 1.0
    out[b, b], out[b, d] = c, -s
    out[d, b], out[d, d] = s, c


@numba.njit(cache=True)
def compose(left: np.ndarray, right: np.ndarray, out: np.ndarray) -> None:
    """out = left @ right for 4x4 rigid transforms (last row 0 0 0 1)."""
    for r in range(3):
        for col in range(4):
            out[r, col] = left[r, 0] * right[0, col] + left[r, 1] * right[1, col] + left[r, 2] * right[2, col]
        out[r, 3] += left[r, 3]
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@numba.njit(cache=True)
def joint_poses(
    q: np.ndarray,
    parents: np.ndarray,
    placements: np.ndarray,
    axes: np.ndarray,
    kinds: np.ndarray,
    dofs: np.ndarray,
    poses: np.ndarray,
) -> None:
    """ᵒM_i for every joint, the universe (the identity) first, into `poses` (J + 1, 4, 4)."""
    motion, local = np.empty((4, 4)), np.empty((4, 4))
    poses[0] = np.eye(4)
    for i in range(parents.shape[0]):
        _joint_motion(kinds[i], axes[i], q[dofs[i]], motion)
        compose(placements[i], motion, local)
        compose(poses[parents[i]], local, poses[i + 1])


@numba.njit(cache=True)
def point_jacobian(
    point: np.ndarray,
    joint: int,
    poses: np.ndarray,
    axes: np.ndarray,
    kinds: np.ndarray,
    dofs: np.ndarray,
    support: np.ndarray,
    out: np.ndarray,
) -> None:
    """The world-frame Jacobian (3 or 6, nv) of `point` (world coordinates) on the body of
    `joint`: linear rows, and, if `out` has 6 rows, the angular rows."""
    out[:] = 0.0
    for i in range(kinds.shape[0]):
        dof = dofs[i]
        if support[joint, dof] == 0.0:
            continue
        pose = poses[i + 1]
        w0 = pose[0, 0] * axes[i, 0] + pose[0, 1] * axes[i, 1] + pose[0, 2] * axes[i, 2]
        w1 = pose[1, 0] * axes[i, 0] + pose[1, 1] * axes[i, 1] + pose[1, 2] * axes[i, 2]
        w2 = pose[2, 0] * axes[i, 0] + pose[2, 1] * axes[i, 1] + pose[2, 2] * axes[i, 2]
        if kinds[i] == PRISMATIC:
            out[0, dof], out[1, dof], out[2, dof] = w0, w1, w2
            continue
        r0, r1, r2 = point[0] - pose[0, 3], point[1] - pose[1, 3], point[2] - pose[2, 3]
        out[0, dof] = w1 * r2 - w2 * r1
        out[1, dof] = w2 * r0 - w0 * r2
        out[2, dof] = w0 * r1 - w1 * r0
        if out.shape[0] == 6:
            out[3, dof], out[4, dof], out[5, dof] = w0, w1, w2


@numba.njit(cache=True)
def sphere_kinematics(
    poses: np.ndarray,
    sphere_joints: np.ndarray,
    sphere_local: np.ndarray,
    axes: np.ndarray,
    kinds: np.ndarray,
    dofs: np.ndarray,
    support: np.ndarray,
    centers: np.ndarray,
    jacobians: np.ndarray,
) -> None:
    """The spheres' world centres (S, 3) and their Jacobians (S, 3, nv), into the outputs."""
    for s in range(sphere_joints.shape[0]):
        pose = poses[sphere_joints[s]]
        for r in range(3):
            centers[s, r] = (
                pose[r, 0] * sphere_local[s, 0] + pose[r, 1] * sphere_local[s, 1] + pose[r, 2] * sphere_local[s, 2]
            ) + pose[r, 3]
        point_jacobian(centers[s], sphere_joints[s], poses, axes, kinds, dofs, support, jacobians[s])


@numba.njit(cache=True)
def robot_kinematics(q, chain):
    """`Robot.kinematics` at q from a chain's arrays (`chain_arrays`): the end-effector pose
    (4, 4) and Jacobian (6, nv), the sphere centres (S, 3) and Jacobians (S, 3, nv)."""
    parents, placements, axes, kinds, dofs, support, frame_joint, frame_placement, sphere_joints, sphere_local = chain
    n, spheres = support.shape[1], sphere_joints.shape[0]
    poses, ee = np.empty((parents.shape[0] + 1, 4, 4)), np.empty((4, 4))
    joint_poses(q, parents, placements, axes, kinds, dofs, poses)
    compose(poses[frame_joint], frame_placement, ee)
    jacobian = np.empty((6, n))
    point_jacobian(ee[:3, 3], frame_joint, poses, axes, kinds, dofs, support, jacobian)
    centers, sphere_jacobians = np.empty((spheres, 3)), np.empty((spheres, 3, n))
    sphere_kinematics(poses, sphere_joints, sphere_local, axes, kinds, dofs, support, centers, sphere_jacobians)
    return ee, jacobian, centers, sphere_jacobians


def chain_arrays(chain: Chain) -> tuple:
    """`chain` as the tuple of arrays that the compiled kernels take."""
    return (
        chain.parents, chain.placements, chain.axes, chain.kinds, chain.dofs, chain.support,
        chain.frame_joint, chain.frame_placement, chain.sphere_joints, chain.sphere_local,
    )  # fmt: skip


class CompiledKinematics:
    """`Robot.kinematics` (end-effector pose and Jacobian, sphere centres and Jacobians) by the
    compiled chain of `robot`."""

    def __init__(self, robot: Robot):
        self.chain = chain_of(robot)
        self._arrays = chain_arrays(self.chain)

    def __call__(self, q: np.ndarray) -> CompiledKinematics:
        self.ee_pose, self.ee_jacobian, self.sphere_centers, self.sphere_jacobians = robot_kinematics(
            np.asarray(q, dtype=float), self._arrays
        )
        return self
