"""Task maps of the reaching controllers (thesis Eqs. 4.2, A.26), linearised once per step.

Every task-space acceleration is affine in the joint acceleration, xddot ~ J qddot (the
curvature term Jdot qdot is dropped, as in the thesis), so each task space contributes rows
to one matrix, and N joint-acceleration particles map to all task spaces by one product.
Kinematics come from pinocchio (`Robot.kinematics`); everything here is numpy on the CPU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mg_envs.robots import Robot


@dataclass(frozen=True)
class ArmState:
    """Task-space states and Jacobians of the arm at one configuration state (q, qdot)."""

    q: np.ndarray  # (n,)
    qdot: np.ndarray  # (n,)
    ee_position: np.ndarray  # (3,)
    ee_velocity: np.ndarray  # (3,)
    ee_rotation: np.ndarray  # (3, 3)
    ee_angular_velocity: np.ndarray  # (3,) world frame
    ee_jacobian: np.ndarray  # (6, n) rows (linear; angular), world axes
    sphere_centers: np.ndarray  # (S, 3)
    sphere_velocities: np.ndarray  # (S, 3)
    sphere_jacobians: np.ndarray  # (S, 3, n)


def arm_state(robot: Robot, q: np.ndarray, qdot: np.ndarray) -> ArmState:
    """Forward kinematics and Jacobians of the end effector and of every collision sphere."""
    kinematics = robot.kinematics(q)
    ee_twist = kinematics.ee_jacobian @ qdot
    return ArmState(
        q=q,
        qdot=qdot,
        ee_position=kinematics.ee_pose[:3, 3],
        ee_velocity=ee_twist[:3],
        ee_rotation=kinematics.ee_pose[:3, :3],
        ee_angular_velocity=ee_twist[3:],
        ee_jacobian=kinematics.ee_jacobian,
        sphere_centers=kinematics.sphere_centers,
        sphere_velocities=kinematics.sphere_jacobians @ qdot,
        sphere_jacobians=kinematics.sphere_jacobians,
    )


@dataclass(frozen=True)
class ObstaclePairs:
    """Body-sphere x obstacle-sphere pairs (Eqs. A.40-A.42), as (S, O) arrays: `distance`
    between centres, its `rate`, `alpha` the least allowed centre distance (r_body +
    r_obstacle + margin), and the `offset` vectors (3, S, O) from obstacle to body centre
    (coordinates first: numpy broadcasts far faster over the long axes)."""

    distance: np.ndarray
    rate: np.ndarray
    alpha: np.ndarray
    offset: np.ndarray


def obstacle_pairs(
    state: ArmState, body_radii: np.ndarray, obstacle_centers: np.ndarray, obstacle_radii: np.ndarray, margin: float
) -> ObstaclePairs:
    by_coordinate = np.ascontiguousarray  # (3, k) copies: broadcasting over strided views is slow
    offset = by_coordinate(state.sphere_centers.T)[:, :, None] - by_coordinate(obstacle_centers.T)[:, None, :]
    distance = np.sqrt((offset * offset).sum(0))
    rate = (offset * by_coordinate(state.sphere_velocities.T)[:, :, None]).sum(0) / distance
    return ObstaclePairs(distance, rate, body_radii[:, None] + obstacle_radii[None, :] + margin, offset)


def sphere_reach(state: ArmState, max_acceleration: np.ndarray) -> np.ndarray:
    """(S,) an upper bound on the acceleration of each sphere centre, in any direction, for
    joint accelerations |qddot_j| <= max_acceleration_j."""
    return np.sqrt((state.sphere_jacobians**2).sum(1)) @ max_acceleration


def pair_projection(state: ArmState, pairs: ObstaclePairs, sphere: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """(K, n) rows mapping joint accelerations to the acceleration of the body point along the
    pair's direction (Eq. A.42), for the pairs (sphere[k], obstacle[k])."""
    direction = pairs.offset[:, sphere, obstacle] / pairs.distance[sphere, obstacle]
    return np.einsum("ik,kij->kj", direction, state.sphere_jacobians[sphere])


def orientation_error(state: ArmState, target_rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta = Log(R_g^T R) in the target's Lie algebra (Eq. A.34), its rate, and the 3 x 3
    map from world angular accelerations to its acceleration.

    R = R_g Exp(theta) moves with R_g^T omega = J_l(theta) theta_dot, so theta_dot =
    J_l^-1(theta) R_g^T omega; the thesis takes J_l ~ I (Eq. A.36), exact only at the target.
    The same map, without its own derivative, takes angular accelerations to theta_ddot.
    pinocchio's Jlog3 is J_r^-1, and J_l^-1 = (J_r^-1)^T on SO(3).
    """
    relative = target_rotation.T @ state.ee_rotation
    to_theta = pin.Jlog3(relative).T @ target_rotation.T
    return pin.log3(relative), to_theta @ state.ee_angular_velocity, to_theta
