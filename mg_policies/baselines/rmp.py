"""Riemannian Motion Policies (RMPflow) for reaching through obstacles: the RMP baseline of
thesis Sec. 4.5.2, written as CEP with Gaussian leaves (Sec. 4.3.1).

An RMP on a task space x = phi(q) is a desired task acceleration a(x, xdot) with a metric
A(x, xdot) (Ratliff et al. 2018). With xddot ~ J qddot (Eq. 4.2, curvature term dropped, as for
CEP) each RMP pulls back to the configuration space as J^T A J and J^T A a (Eq. 4.3), and the
RMPs resolve to

    qddot = (sum_k J_k^T A_k J_k)^+ sum_k J_k^T A_k a_k                          (Eq. 4.4)

(Cheng et al. 2018, "RMPflow", with a flat tree: every leaf maps straight from q). That is
the mean of the product of the Gaussian experts N(a_k, A_k) pulled back to q (Eqs. 4.27-4.30):
an RMP is a `QuadraticLeaf` E(qddot) = -w ||R qddot - g||^2 with w R^T R = J^T A J and
w R^T g = J^T A a (`gaussian_expert`), and `resolve` is the argmax of the product of such
experts. So the RMP controller below builds its leaves exactly as CEP does (`leaves`), from
the same task maps (`mg_policies.arm.task_maps`), and replaces CEP's sampling optimiser and
its hard (uniform) experts by the closed form of Eq. 4.30.

Leaves (the standard RMPflow forms, `RMPGains` holds their parameters):

- goal attractor on the flange position (RMPflow's GoalAttractorUni): x = p - p_g,
  a = -gain s(|x|) x/|x| - damping xdot - xi/w with the soft normalisation
  s(z) = tanh(softness z), and an isotropic metric w(|x|) I that grows from metric_min far away
  to metric_max at the goal (a Gaussian bump of radius metric_radius); xi is the curvature
  term of that position-dependent metric, (grad w . xdot) xdot - |xdot|^2 grad w / 2;
- for a pose goal the same attractor on theta = Log(R_g^T R) in so(3) (`orientation_error`),
  driving theta to 0;
- collision avoidance (RMPflow's CollisionAvoidance) for every body sphere x obstacle sphere
  pair, on the 1-D normalised distance x = d / r - 1 with d the centre distance and
  r = r_body + r_obstacle + margin: metric G = w(x) u(xdot) with w(x) = (1 - x/x_w)_+^2 / x^4
  (RMPflow's 1/x^4, cut off at the influence distance x_w) and u = epsilon + min(0, xdot)^2,
  which grows as x -> 0 and when the sphere moves towards the obstacle; the RMP is the
  geometric dynamics of that metric with potential repulsion * w^2 / 2 and damping
  damping * G xdot: M = w (epsilon + 2 min(0, xdot)^2), f = -grad Phi - xi - B xdot with
  xi = u w' xdot^2 / 2, a = f / M. Pairs at or beyond x_w contribute nothing and are pruned
  before any Jacobian work; the rest are one vectorised numpy pass;
- joint-limit avoidance: the same 1-D barrier RMP on the distance (rad) of each joint to each
  of its limits (a barrier-metric version of RMPflow's joint-limit handling);
- joint damping: a = -gain qdot with metric weight * I, which also keeps the resolve
  well-posed in the arm's null space.

Where the resolved acceleration leaves the admissible box (|qddot| <= max_acceleration and the
next step's velocity limits, as the env enforces them), the controller takes the point of the
box nearest to it in the resolved metric sum_k J_k^T A_k J_k (`box_qp`): the mode of the same
product of Gaussian experts times the box as a uniform expert (CEP's bound leaves). Per-joint
clipping instead let the arm collide: a barrier's braking acceleration is orders of magnitude
outside the box, and clipping (or scaling) it while a joint sits at its speed limit loses the
braking direction; the metric projection keeps what the high-metric (barrier) rows ask for.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from mg_policies.arm.experts import QuadraticLeaf
from mg_policies.arm.reach import ReachPolicy, TunedReachController
from mg_policies.arm.task_maps import arm_state, orientation_error

MIN_BARRIER_DISTANCE = 1e-2  # barrier distances are clamped here (at or past contact)


@dataclass(frozen=True)
class RMPGains:
    """Parameters of the RMP leaves (units: m, rad, s; accelerations of the task space).

    goal_gain, goal_softness, goal_damping: the flange attractor's largest pull (m/s^2), the
        slope (1/m) of its soft normalisation tanh(softness |x|) (linear within ~1/softness =
        20 cm of the goal, stiffness gain * softness = 40 /s^2), and its damping (1/s), about
        critical for that stiffness; far from the goal the flange cruises at gain / damping
        ~ 0.67 m/s, slow enough for the barriers to brake within the 10 rad/s^2 of the env.
    goal_metric_min, goal_metric_max, goal_metric_radius: the attractor's metric rises from
        min far away to max at the goal over a Gaussian of this radius (m) (GoalAttractorUni's
        w_l, w_u, sigma). Metrics only matter relative to each other: 10-30 lets the goal
        outweigh the barriers of obstacles that are near but not approached (their metric
        w(x) epsilon) often enough to slide past them (1-10 got stuck more on three_obstacles).
    orientation_*: the same for the so(3) attractor of a pose goal (rad/s^2, 1/rad, 1/s, rad),
        weaker than the position's so that the position leads.
    obstacle_margin: clearance (m) added to r_body + r_obstacle, as in CEP's ReachEnergies.
    obstacle_influence: x_w, the normalised distance d / r - 1 beyond which a pair has no
        effect; 1.0 is a surface gap of one contact distance r (11 to 23 cm in the bundled
        scenes): with 0.5 the arm entered the influence too fast to brake and collided.
    obstacle_repulsion, obstacle_damping, obstacle_epsilon: the barrier's potential gain (alpha
        of RMPflow's CollisionAvoidance, 1e-5 there too: the 1/x^4 geometry, not the
        potential, does the braking), its damping eta, and epsilon, the metric's floor for a
        sphere that is not approaching (RMPflow's 0.2).
    limit_influence, limit_repulsion, limit_damping, limit_epsilon: the same barrier on each
        joint's distance (rad) to its limits.
    max_barrier_metric: the barrier metrics are capped here (RMPflow clips its collision
        metric at 1e5), which keeps the resolve well conditioned at contact.
    damping_gain, damping_weight: the joint damping leaf, a = -gain qdot (1/s), metric
        weight * I: small, so it mostly acts in the arm's null space.
    """

    goal_gain: float = 8.0
    goal_softness: float = 5.0
    goal_damping: float = 12.0
    goal_metric_min: float = 10.0
    goal_metric_max: float = 30.0
    goal_metric_radius: float = 0.1
    orientation_gain: float = 10.0
    orientation_softness: float = 4.0
    orientation_damping: float = 12.0
    orientation_metric_min: float = 0.1
    orientation_metric_max: float = 1.0
    orientation_metric_radius: float = 0.3
    obstacle_margin: float = 0.01
    obstacle_influence: float = 1.0
    obstacle_repulsion: float = 1e-5
    obstacle_damping: float = 1.0
    obstacle_epsilon: float = 0.2
    limit_influence: float = 0.3
    limit_repulsion: float = 1e-5
    limit_damping: float = 1.0
    limit_epsilon: float = 0.2
    max_barrier_metric: float = 1e5
    damping_gain: float = 2.0
    damping_weight: float = 0.02


# --- the Gaussian-expert view of RMPs -----------------------------------------------------
def precision_and_moment(leaves: Sequence[QuadraticLeaf]) -> tuple[np.ndarray, np.ndarray]:
    """sum_k w_k R_k^T R_k (the product's precision, sum of the pulled-back metrics J^T A J)
    and sum_k w_k R_k^T g_k (sum of the pulled-back forces J^T A a)."""
    if not leaves:
        raise ValueError("needs at least one leaf")
    n = leaves[0].rows.shape[1]
    precision, moment = np.zeros((n, n)), np.zeros(n)
    for leaf in leaves:
        weighted = leaf.weight * leaf.rows.T
        precision += weighted @ leaf.rows
        moment += weighted @ leaf.goal
    return precision, moment


def resolve(leaves: Sequence[QuadraticLeaf], rcond: float = 1e-12) -> np.ndarray:
    """The RMP resolve (Eq. 4.4) = the mean of the product of Gaussian experts (Eqs. 4.29-4.30):
    argmax_a sum_k -w_k ||R_k a - g_k||^2 = (sum_k w_k R_k^T R_k)^+ sum_k w_k R_k^T g_k.

    The pseudo-inverse (eigenvalues below rcond times the largest dropped) gives the least-norm
    maximiser when the experts leave some directions free.
    """
    precision, moment = precision_and_moment(leaves)
    return np.linalg.pinv(precision, rtol=rcond, hermitian=True) @ moment


def box_qp(
    precision: np.ndarray, moment: np.ndarray, lower: np.ndarray, upper: np.ndarray, start: np.ndarray
) -> np.ndarray:
    """argmin_a a^T P a / 2 - m^T a over lower <= a <= upper (P positive definite), by the
    primal active-set method (Nocedal & Wright, Alg. 16.3) from the feasible `start`: the mode
    of the product of Gaussian experts restricted to the box (a uniform expert)."""
    n = len(moment)
    a = np.clip(start, lower, upper)
    at_lower, at_upper = a <= lower, a >= upper
    for _ in range(20 * n):
        held = at_lower | at_upper
        free = ~held
        # the minimiser on the face the working set holds
        face = a.copy()
        if free.any():
            rows = precision[free]
            face[free] = np.linalg.solve(rows[:, free], moment[free] - rows[:, held] @ a[held])
        step = face - a
        room = np.full(n, np.inf)  # the fraction of the step each free joint can take
        down, up = free & (step < 0), free & (step > 0)
        room[down] = (lower[down] - a[down]) / step[down]
        room[up] = (upper[up] - a[up]) / step[up]
        blocking = int(np.argmin(room))
        if room[blocking] < 1.0:  # a bound blocks the way: stop on it and hold it
            a = a + room[blocking] * step
            at_lower[blocking], at_upper[blocking] = step[blocking] < 0, step[blocking] > 0
            a[blocking] = lower[blocking] if step[blocking] < 0 else upper[blocking]
            continue
        a = face
        # optimal if every held bound holds the gradient back; else release the worst
        gradient = precision @ a - moment
        multiplier = np.where(at_lower, gradient, np.where(at_upper, -gradient, np.inf))
        worst = int(np.argmin(multiplier))
        if multiplier[worst] >= 0.0:
            return a
        at_lower[worst] = at_upper[worst] = False
    return np.clip(a, lower, upper)


def gaussian_expert(jacobian: np.ndarray, acceleration: np.ndarray, metric: float | np.ndarray) -> QuadraticLeaf:
    """The RMP (a, A) on a task space with Jacobian J (d, n), pulled back to q as a Gaussian
    expert (Eq. 4.28) whose rows R, goal g and weight w have w R^T R = J^T A J and
    w R^T g = J^T A a.

    metric: a scalar m (A = m I: R = J, g = a, w = m), a (d,) vector (A diagonal: each row
    scaled by sqrt(m_i), w = 1; d independent 1-D RMPs stacked in one leaf), or a (d, d)
    positive semi-definite matrix (A = L L^T with L = V sqrt(Lambda) from its eigenvectors:
    R = L^T J, g = L^T a, w = 1).
    """
    metric = np.asarray(metric, dtype=float)
    if metric.ndim == 0:
        return QuadraticLeaf(jacobian, acceleration, float(metric))
    if metric.ndim == 1:
        root = np.sqrt(metric)
        return QuadraticLeaf(root[:, None] * jacobian, root * acceleration, 1.0)
    eigenvalues, eigenvectors = np.linalg.eigh(metric)
    root_t = np.sqrt(np.maximum(eigenvalues, 0.0))[:, None] * eigenvectors.T  # L^T
    return QuadraticLeaf(root_t @ jacobian, root_t @ acceleration, 1.0)


# --- leaf RMPs in their task spaces -------------------------------------------------------
def goal_attractor(
    x: np.ndarray,
    xdot: np.ndarray,
    gain: float,
    softness: float,
    damping: float,
    metric_min: float,
    metric_max: float,
    metric_radius: float,
) -> tuple[np.ndarray, float]:
    """RMPflow's GoalAttractorUni on x = (position - goal): (desired acceleration, metric
    scalar w; the metric is w I)."""
    distance = float(np.linalg.norm(x))
    bump = np.exp(-0.5 * distance**2 / metric_radius**2)
    weight = (metric_max - metric_min) * bump + metric_min
    grad_weight = -(metric_max - metric_min) * bump / metric_radius**2 * x
    # tanh(softness |x|) x / |x|, with its limit softness * x at the goal
    pull = np.tanh(softness * distance) / distance * x if distance > 1e-9 else softness * x
    curvature = (grad_weight @ xdot) * xdot - 0.5 * (xdot @ xdot) * grad_weight
    return -gain * pull - damping * xdot - curvature / weight, float(weight)


def barrier(
    x: np.ndarray,
    xdot: np.ndarray,
    influence: float,
    repulsion: float,
    damping: float,
    epsilon: float,
    max_metric: float,
) -> tuple[np.ndarray, np.ndarray]:
    """RMPflow's 1-D CollisionAvoidance RMP, element-wise over distances x >= 0 and their rates:
    (desired accelerations, metrics). Zero metric at and beyond the influence distance."""
    x = np.maximum(x, MIN_BARRIER_DISTANCE)
    cutoff = np.maximum(1.0 - x / influence, 0.0)
    weight = cutoff**2 / x**4
    grad_weight = -2.0 * cutoff / (influence * x**4) - 4.0 * weight / x
    approach = np.minimum(xdot, 0.0)
    velocity_gate = epsilon + approach**2  # u = epsilon + min(0, xdot) xdot
    inertia = weight * (epsilon + 2.0 * approach**2)  # G + xdot dG/dxdot / 2
    force = (
        -repulsion * weight * grad_weight  # -grad of repulsion * w^2 / 2
        - 0.5 * xdot**2 * velocity_gate * grad_weight  # -xi, the curvature term
        - damping * weight * velocity_gate * xdot
    )
    acceleration = np.divide(force, inertia, out=np.zeros_like(force), where=inertia > 0)
    return acceleration, np.minimum(inertia, max_metric)


# --- the controller -------------------------------------------------------------------------
class RMPReachController(TunedReachController):
    """Joint accelerations of RMPflow for an arm that reaches a target while avoiding spheres:
    `RMPReachController(problem, gains=RMPGains(...))`."""

    gains_type = RMPGains

    def leaves(self, q: np.ndarray, qdot: np.ndarray) -> list[QuadraticLeaf]:
        """Every RMP at (q, qdot), pulled back to q as a Gaussian expert."""
        g, n = self.gains, self.robot.nv
        state = arm_state(self.robot, q, qdot)
        jacobian = state.ee_jacobian
        goal = goal_attractor(
            state.ee_position - self.target_position,
            state.ee_velocity,
            g.goal_gain,
            g.goal_softness,
            g.goal_damping,
            g.goal_metric_min,
            g.goal_metric_max,
            g.goal_metric_radius,
        )
        leaves = [
            gaussian_expert(jacobian[:3], *goal),
            gaussian_expert(np.eye(n), -g.damping_gain * qdot, g.damping_weight),
        ]
        if self.target_rotation is not None:
            theta, theta_dot, to_theta = orientation_error(state, self.target_rotation)
            orientation = goal_attractor(
                theta,
                theta_dot,
                g.orientation_gain,
                g.orientation_softness,
                g.orientation_damping,
                g.orientation_metric_min,
                g.orientation_metric_max,
                g.orientation_metric_radius,
            )
            leaves.append(gaussian_expert(to_theta @ jacobian[3:], *orientation))
        gap, rate, rows, contact = self.near_pairs(state, g.obstacle_margin, g.obstacle_influence, relative=True)
        if len(gap):  # x = d / r - 1 = gap / r, and its rows and rate scale by 1 / r too
            leaves.append(
                gaussian_expert(
                    rows / contact[:, None],
                    *barrier(
                        gap / contact,
                        rate / contact,
                        g.obstacle_influence,
                        g.obstacle_repulsion,
                        g.obstacle_damping,
                        g.obstacle_epsilon,
                        g.max_barrier_metric,
                    ),
                )
            )
        # distances to the lower and upper limits, xdot = +-qdot, rows +-I
        distance, sign, joint = self.near_limits(q, g.limit_influence)
        if len(distance):
            limit = barrier(
                distance,
                sign * qdot[joint],
                g.limit_influence,
                g.limit_repulsion,
                g.limit_damping,
                g.limit_epsilon,
                g.max_barrier_metric,
            )
            leaves.append(gaussian_expert(sign[:, None] * np.eye(n)[joint], *limit))
        return leaves

    def joint_acceleration(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The resolved RMP (Eq. 4.4) at (q, qdot), rad/s^2; where it leaves the admissible box,
        the point of the box nearest to it in the resolved metric (`box_qp`)."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        precision, moment = precision_and_moment(self.leaves(q, qdot))
        acceleration = np.linalg.solve(precision, moment)  # the damping leaf makes it definite
        lower, upper = self.acceleration_box(qdot)
        if np.all((lower <= acceleration) & (acceleration <= upper)):
            return acceleration
        return box_qp(precision, moment, lower, upper, self.into_box(acceleration, qdot))


def rmp_policy(env: gym.Env, seed: int, **gains) -> ReachPolicy:
    """RMPflow as a policy of a CageReach env, with `RMPGains(**gains)`. The controller is
    deterministic: `seed` (the runner's episode seed) is not used."""
    return RMPReachController.policy(env, gains)
