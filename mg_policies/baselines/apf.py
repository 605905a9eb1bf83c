"""Artificial potential fields (Khatib 1986) for reaching through obstacles: the APF baseline
of thesis Sec. 4.5.2 (Eq. 4.5), over the same task maps as CEP and the RMP baseline.

Every term is a task-space force F_k = Lambda_k g_k on a task space with Jacobian J_k, and the
terms superpose without any metric normalisation,

    tau = sum_k J_k^T F_k                                                           (Eq. 4.5)

In the Gaussian-expert form of `mg_policies.baselines.rmp` a term is the leaf
E(qddot) = -||J_k qddot - F_k||^2 (weight 1), and `superpose` returns sum_k w_k R_k^T g_k:
half the gradient of the composed energy at qddot = 0, where the RMP resolve (Eq. 4.4) would
take the full Newton step (sum_k w_k R_k^T R_k)^-1 sum_k w_k R_k^T g_k.

The generalised force is used directly as the joint-acceleration command (unit inertia in the
configuration space, tau = qddot): the env executes joint accelerations by computed torque,
so this is APF on the kinematic double integrator the other controllers see, and the gains
below are in accelerations. The command is brought into the admissible box like the RMP's
(`ReachController.into_box`: scaled to the acceleration bound, clipped to the velocity limits).

Terms (`APFGains` holds their parameters):

- attraction of the flange position: Khatib's PD with velocity saturation,
  F = -damping (xdot - nu xdot_d), xdot_d = (gain / damping) (x_g - x),
  nu = min(1, max_speed / |xdot_d|): a PD near the goal, a cruise at max_speed far away;
- for a pose goal the same on theta = Log(R_g^T R) in so(3), driven to 0;
- repulsion (FIRAS) of every body sphere x obstacle sphere pair whose surface gap
  rho = d - (r_body + r_obstacle + margin) is within the influence distance rho_0:
  F = gain (1/rho - 1/rho_0) / rho^2 along the unit vector from the obstacle to the body
  sphere (pairs beyond rho_0 are pruned; the rest are one vectorised numpy pass);
- the same FIRAS repulsion from each joint limit, on the distance (rad) to it;
- joint damping, tau = -gain qdot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from mg_policies.arm.experts import QuadraticLeaf
from mg_policies.arm.reach import ReachPolicy, TunedReachController
from mg_policies.arm.task_maps import arm_state, orientation_error

MIN_GAP = 1e-3  # FIRAS gaps are clamped here (at or past contact)


@dataclass(frozen=True)
class APFGains:
    """Parameters of the APF terms (units: m, rad, s; forces per unit mass, i.e. accelerations).

    position_gain, position_damping, max_speed: the flange attraction's stiffness (1/s^2),
        damping (1/s; critical for that stiffness) and Khatib's speed limit (m/s; the cruise
        speed, close to the RMP's).
    orientation_gain, orientation_damping, max_angular_speed: the same in so(3) (critical).
    obstacle_margin: clearance (m) added to r_body + r_obstacle, as in CEP's ReachEnergies.
    obstacle_influence, obstacle_gain: FIRAS's rho_0 (m of surface gap) and eta (m^4/s^2):
        0.7 m/s^2 of push at a 7 cm gap, 16 m/s^2 at 4 cm: a stiff wall a few cm out.
    limit_influence, limit_gain: the same on each joint's distance (rad) to its limits.
    damping_gain: joint damping (1/s). Low: without a metric to normalise it, joint damping
        competes with the attraction wherever the arm moves the flange poorly (J J^T small);
        at 1.0 the free reach took twice as long.
    """

    position_gain: float = 100.0
    position_damping: float = 20.0
    max_speed: float = 0.5
    orientation_gain: float = 40.0
    orientation_damping: float = 12.0
    max_angular_speed: float = 0.6
    obstacle_margin: float = 0.01
    obstacle_influence: float = 0.08
    obstacle_gain: float = 2e-3
    limit_influence: float = 0.3
    limit_gain: float = 0.05
    damping_gain: float = 0.3


def superpose(leaves: Sequence[QuadraticLeaf]) -> np.ndarray:
    """The APF command (Eq. 4.5): sum_k w_k R_k^T g_k, no metric normalisation."""
    if not leaves:
        raise ValueError("superpose needs at least one leaf")
    return sum(leaf.weight * (leaf.rows.T @ leaf.goal) for leaf in leaves)


def saturated_attraction(x: np.ndarray, xdot: np.ndarray, gain: float, damping: float, max_speed: float) -> np.ndarray:
    """Khatib's attraction towards x = 0 with velocity saturation (force per unit mass)."""
    desired = -gain / damping * x
    speed = float(np.linalg.norm(desired))
    nu = min(1.0, max_speed / speed) if speed > 0 else 1.0
    return -damping * (xdot - nu * desired)


def firas(gap: np.ndarray, influence: float, gain: float) -> np.ndarray:
    """Khatib's FIRAS repulsion gain (1/rho - 1/rho_0) / rho^2, zero beyond rho_0, element-wise."""
    rho = np.maximum(gap, MIN_GAP)
    return np.where(rho < influence, gain * (1.0 / rho - 1.0 / influence) / rho**2, 0.0)


class APFReachController(TunedReachController):
    """Joint accelerations of artificial potential fields for an arm that reaches a target
    while avoiding spheres: `APFReachController(problem, gains=APFGains(...))`."""

    gains_type = APFGains

    def leaves(self, q: np.ndarray, qdot: np.ndarray) -> list[QuadraticLeaf]:
        """Every APF term at (q, qdot), as a weight-1 leaf (rows J_k, goal F_k)."""
        g, n = self.gains, self.robot.nv
        state = arm_state(self.robot, q, qdot)
        error = state.ee_position - self.target_position
        attraction = saturated_attraction(error, state.ee_velocity, g.position_gain, g.position_damping, g.max_speed)
        jacobian = state.ee_jacobian
        leaves = [QuadraticLeaf(jacobian[:3], attraction, 1.0), QuadraticLeaf(np.eye(n), -g.damping_gain * qdot, 1.0)]
        if self.target_rotation is not None:
            theta, theta_dot, to_theta = orientation_error(state, self.target_rotation)
            torque = saturated_attraction(
                theta, theta_dot, g.orientation_gain, g.orientation_damping, g.max_angular_speed
            )
            leaves.append(QuadraticLeaf(to_theta @ jacobian[3:], torque, 1.0))
        gap, _, rows, _ = self.near_pairs(state, g.obstacle_margin, g.obstacle_influence, relative=False)
        if len(gap):
            leaves.append(QuadraticLeaf(rows, firas(gap, g.obstacle_influence, g.obstacle_gain), 1.0))
        distance, sign, joint = self.near_limits(q, g.limit_influence)
        if len(distance):  # pushes each joint away from its lower (+) and upper (-) limits
            rows = sign[:, None] * np.eye(n)[joint]
            leaves.append(QuadraticLeaf(rows, firas(distance, g.limit_influence, g.limit_gain), 1.0))
        return leaves

    def joint_acceleration(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The APF command (Eq. 4.5) at (q, qdot), as rad/s^2, scaled into the admissible box."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        return self.into_box(superpose(self.leaves(q, qdot)), qdot)


def apf_policy(env: gym.Env, seed: int, **gains) -> ReachPolicy:
    """Artificial potential fields as a policy of a CageReach env, with `APFGains(**gains)`.
    The controller is deterministic: `seed` (the runner's episode seed) is not used."""
    return APFReachController.policy(env, gains)
