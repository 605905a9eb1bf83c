"""Energy leaves of Composable Energy Policies (thesis App. A.4.1, Table 4.1).

Each leaf is the optimal advantage of a one-step control problem whose transition is the
Euler step of a double integrator over a horizon dt (Eq. A.28),

    x' = x + dt xdot + dt^2 / 2 xddot,        xdot' = xdot + dt xddot,

and every task-space acceleration is linear in the joint acceleration a (xddot ~ J a, Eq.
4.2). So each leaf, given the state, is one of two kinds of expert over a:

- `QuadraticLeaf` (a Gaussian expert, `mg_policies.arm.experts`): E(a) = -weight * ||rows @ a - goal||^2;
- `BoundLeaf` (a uniform expert): E(a) = 0 if lower <= rows @ a <= upper, else -inf.

The functions below are the leaves' state halves: pure numpy functions of the task-space
state, run once per control step, each returning its expert. `ComposedEnergy` (in
`mg_policies.cep.composition`) sums the experts (Eq. 4.10) and scores N particles at once.

Two typos of the thesis are corrected by re-deriving the advantage from its reward: the
target truncation (A.33) uses min(|x_g - x|, alpha), which keeps the target in the alpha-ball
as the text says; and the joint-velocity target (A.52) is -qdot / dt, the acceleration that
zeroes the next velocity. Strict and non-strict bounds are not told apart (they differ on a
null set).
"""

from __future__ import annotations

import functools

import numpy as np

from mg_policies.arm.experts import BoundLeaf, QuadraticLeaf


@functools.cache
def _identity(n: int) -> np.ndarray:
    """The n x n identity, built once per n and read-only (it is shared by every call)."""
    eye = np.eye(n)
    eye.flags.writeable = False
    return eye


def truncated_target(x: np.ndarray, x_goal: np.ndarray, alpha: float) -> np.ndarray:
    """The goal moved onto the ball of radius alpha around x when it lies outside (Eq. A.33)."""
    offset = x_goal - x
    distance = np.linalg.norm(offset)
    return x + offset * min(1.0, alpha / distance) if distance > 0 else x.copy()


def target_acceleration(x: np.ndarray, xdot: np.ndarray, x_goal: np.ndarray, dt: float, alpha: float) -> np.ndarray:
    """The acceleration that reaches the truncated goal in one step (Eqs. A.32-A.33, A.39)."""
    return 2.0 / dt**2 * (truncated_target(x, x_goal, alpha) - x - dt * xdot)


def target_position(
    x: np.ndarray, xdot: np.ndarray, jacobian: np.ndarray, x_goal: np.ndarray, metric: float, dt: float, alpha: float
) -> QuadraticLeaf:
    """Reach a target position (Eqs. A.29-A.33): -||xddot - xddot_g||^2 under dt^4/4 Lambda,
    with Lambda = metric * I and xddot = jacobian @ a (jacobian: 3 x n, linear rows)."""
    return QuadraticLeaf(jacobian, target_acceleration(x, xdot, x_goal, dt, alpha), metric * dt**4 / 4.0)


def target_orientation(
    theta: np.ndarray, theta_dot: np.ndarray, jacobian: np.ndarray, metric: float, dt: float, alpha: float
) -> QuadraticLeaf:
    """Reach a target orientation (Eqs. A.34-A.39): theta = Log(R_g^T R) is driven to 0 in
    the target's Lie algebra; jacobian (3 x n) maps a to theta_ddot."""
    return QuadraticLeaf(jacobian, target_acceleration(theta, theta_dot, np.zeros(3), dt, alpha), metric * dt**4 / 4.0)


def joint_velocity(qdot: np.ndarray, metric: float, dt: float) -> QuadraticLeaf:
    """Keep joint speeds low (Eqs. A.50-A.52): -||a + qdot / dt||^2 under dt^2 Lambda."""
    return QuadraticLeaf(_identity(len(qdot)), -qdot / dt, metric * dt**2)


def obstacle_acceleration_bound(distance: np.ndarray, distance_rate: np.ndarray, alpha: np.ndarray, dt: float):
    """Least acceleration along the obstacle-to-body direction that keeps the next distance
    at least alpha (Eq. A.45); element-wise over pairs."""
    return 2.0 / dt**2 * (alpha - distance - dt * distance_rate)


def obstacle_avoidance(
    distance: np.ndarray, distance_rate: np.ndarray, alpha: np.ndarray, projection: np.ndarray, dt: float
) -> BoundLeaf:
    """Avoid obstacles (Eqs. A.40-A.46), one uniform expert per body-point x obstacle pair:
    distance between them, its rate, the least allowed distance alpha, and projection (P x n)
    mapping a to the body point's acceleration along the unit vector from the obstacle."""
    lower = obstacle_acceleration_bound(distance, distance_rate, alpha, dt)
    return BoundLeaf(projection, lower, np.full_like(lower, np.inf))


def joint_limits(q: np.ndarray, qdot: np.ndarray, q_lower: np.ndarray, q_upper: np.ndarray, dt: float) -> BoundLeaf:
    """Stay within the joint limits (Eqs. A.47-A.49): a between the accelerations that put
    the next configuration exactly on each limit."""
    lower, upper = 2.0 / dt**2 * (q_lower - q - dt * qdot), 2.0 / dt**2 * (q_upper - q - dt * qdot)
    return BoundLeaf(_identity(len(q)), lower, upper)
