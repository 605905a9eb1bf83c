"""The reach problem every reaching controller (CEP, RMP, APF) shares: the scene it avoids,
the target, the arm's limits and the box of admissible joint accelerations; built from a
`mg/CageReach-v0` env by `reach_problem`, and run as the env's policy by `ReachPolicy`."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from mg_envs.robots import Robot
from mg_policies.arm.task_maps import ArmState, obstacle_pairs, pair_projection


@dataclass(frozen=True)
class ReachProblem:
    """A reaching task as a controller sees it.

    robot: the arm, with collision spheres; obstacle_centers, obstacle_radii: (O, 3) and (O,)
    obstacle spheres in the base frame; target_position: (3,); target_rotation: (3, 3), or
    None for a position-only goal; max_acceleration: rad/s^2 bound of each joint acceleration
    (scalar or (n,)); control_dt: the control period, for the next step's velocity limits.
    """

    robot: Robot
    obstacle_centers: np.ndarray
    obstacle_radii: np.ndarray
    target_position: np.ndarray
    target_rotation: np.ndarray | None
    max_acceleration: float | np.ndarray
    control_dt: float


def acceleration_box(
    robot: Robot, max_acceleration: np.ndarray, qdot: np.ndarray, control_dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """The admissible joint accelerations: within ±max_acceleration, and keeping the next
    velocity within the robot's velocity limits (as the env enforces)."""
    vlim = robot.velocity_limits
    lower = np.maximum(-max_acceleration, (-vlim - qdot) / control_dt)
    return lower, np.minimum(max_acceleration, (vlim - qdot) / control_dt)


class ReachController:
    """What the CEP, RMP and APF reaching controllers share: the scene, the limits, the box.
    `target_position` may be changed between steps (e.g. by `CEPAction`)."""

    def __init__(self, problem: ReachProblem):
        robot = problem.robot
        if robot.spheres is None:
            raise ValueError(f"robot {robot.name!r} has no collision spheres")
        self.robot = robot
        self.control_dt = problem.control_dt
        self.obstacle_centers = np.asarray(problem.obstacle_centers, dtype=float).reshape(-1, 3)
        self.obstacle_radii = np.asarray(problem.obstacle_radii, dtype=float).reshape(-1)
        self.target_position = np.asarray(problem.target_position, dtype=float).copy()
        rotation = problem.target_rotation
        self.target_rotation = None if rotation is None else np.asarray(rotation, dtype=float)
        self.max_acceleration = np.broadcast_to(np.asarray(problem.max_acceleration, dtype=float), (robot.nv,)).copy()

    def acceleration_box(self, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`acceleration_box` of this controller's robot, bound and control period."""
        return acceleration_box(self.robot, self.max_acceleration, qdot, self.control_dt)

    def into_box(self, acceleration: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """`acceleration` in the admissible box: scaled down as a whole (direction kept) until
        every joint is within +-max_acceleration, then clipped per joint to the velocity limits
        of the next step (`acceleration_box`).

        Scaling rather than clipping the acceleration bound keeps the direction of a large
        avoidance acceleration, which clipping would turn towards a corner of the box; the
        velocity limits are left to clipping, as a joint at its speed limit would otherwise
        stop every joint."""
        excess = float(np.max(np.abs(acceleration) / self.max_acceleration))
        scaled = acceleration / excess if excess > 1.0 else acceleration
        return np.clip(scaled, *self.acceleration_box(qdot))

    def near_limits(self, q: np.ndarray, influence: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The joint limits within `influence` (rad) of q: their distance, the sign of the
        direction away from them (+1 from a lower limit, -1 from an upper one) and the joint."""
        n = self.robot.nv
        distance = np.concatenate([q - self.robot.q_lower, self.robot.q_upper - q])
        near = distance < influence
        return distance[near], np.repeat([1.0, -1.0], n)[near], np.tile(np.arange(n), 2)[near]

    def near_pairs(self, state: ArmState, margin: float, influence: float, relative: bool):
        """The body x obstacle sphere pairs whose surface gap d - r (r = r_body + r_obstacle +
        margin, d the centre distance) is below `influence` (times r if `relative`): their
        (gap, its rate, rows (K, n) mapping qddot to the gap's acceleration, r)."""
        pairs = obstacle_pairs(state, self.robot.spheres.radii, self.obstacle_centers, self.obstacle_radii, margin)
        gap = pairs.distance - pairs.alpha
        sphere, obstacle = np.nonzero(gap < (influence * pairs.alpha if relative else influence))
        rows = pair_projection(state, pairs, sphere, obstacle)
        return gap[sphere, obstacle], pairs.rate[sphere, obstacle], rows, pairs.alpha[sphere, obstacle]


class TunedReachController(ReachController):
    """A closed-form reaching controller (RMP, APF) whose parameters are one dataclass of gains,
    `gains_type` (its defaults where `gains` is None)."""

    gains_type: type

    def __init__(self, problem: ReachProblem, gains=None):
        super().__init__(problem)
        self.gains = gains if gains is not None else self.gains_type()

    @classmethod
    def policy(cls, env: gym.Env, gains: dict) -> ReachPolicy:
        """The controller with `gains_type(**gains)` as a policy of a CageReach env."""
        problem = reach_problem(env)
        return ReachPolicy(cls(problem, cls.gains_type(**gains)), problem.max_acceleration)


def reach_problem(env: gym.Env) -> ReachProblem:
    """The robot, obstacles, target and limits of a CageReach env (wrapped or not)."""
    arm = env.unwrapped
    scene = arm.scene
    return ReachProblem(
        robot=arm.robot,
        obstacle_centers=np.array([o.center for o in scene.obstacles]).reshape(-1, 3),
        obstacle_radii=np.array([o.radius for o in scene.obstacles]),
        target_position=scene.target_position,
        target_rotation=scene.target_rotation if arm.goal == "pose" else None,
        max_acceleration=arm.max_joint_acceleration,
        control_dt=arm.control_dt,
    )


class ReachPolicy:
    """Wraps a controller with `joint_acceleration(q, qdot)` as a CageReach policy
    `policy(obs) -> action` (the normalised joint accelerations)."""

    def __init__(self, controller, max_acceleration: np.ndarray):
        self.controller = controller
        self.max_acceleration = np.asarray(max_acceleration, dtype=float)

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        state = obs["observation"]
        n = len(self.max_acceleration)
        acceleration = self.controller.joint_acceleration(state[:n], state[n : 2 * n])
        return np.clip(acceleration / self.max_acceleration, -1.0, 1.0).astype(np.float32)
