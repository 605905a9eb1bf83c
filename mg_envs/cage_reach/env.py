"""`mg/CageReach-v0`: the 7-DoF arm reaches a target through obstacle spheres."""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np

from mg_envs.cage_reach.scenes import ReachScene, check_reachable, load_scene
from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.goal_env import GoalEnv
from mg_envs.core.rewards import reach_reward
from mg_envs.core.scene import arm_scene, geom_ids
from mg_envs.lie.numpy_fast import quaternion_angle
from mg_envs.robots import load_robot
from mg_envs.small_vectors import norm3

GOALS = ("position", "pose")
HOME = np.array([1.2, 0.1, 0.0, -1.1, 0.0, 1.3, 0.0])
START_SPREAD = 0.25
START_CLEARANCE = 0.02
POSITION_TOLERANCE = 0.01
ANGLE_TOLERANCE = 0.05
WORKSPACE_HALF_WIDTH = 1.5  # m: the flange stays in this cube around the base (reach 1.31 m)


def matrix_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation).reshape(9))
    return quat


class FlangeState(NamedTuple):
    """The flange at configuration q: position, the first two columns of its rotation (clipped
    to [-1, 1] against rounding), achieved goal, distance (m) and angle (rad) to the target.
    (A NamedTuple: built on the hot path, where a frozen dataclass costs microseconds.)"""

    q: np.ndarray
    position: np.ndarray
    axes: np.ndarray
    achieved_goal: np.ndarray
    distance: float
    angle: float


class CageReachEnv(ArmEnv, GoalEnv):
    """The 7-DoF arm (KUKA LBR iiwa 14 kinematics) reaches a target through obstacle spheres.

    Thesis Sec. 4.5.2: six scenes of increasing difficulty, from one obstacle to a cage of 62
    spheres around the target. Straight-line motion from the start region to the target
    collides in every scene.

    ## Action Space
    `Box(-1, 1, (7,), float32)`: joint accelerations, scaled by `max_joint_acceleration`
    (rad/s^2), executed by computed torque in MuJoCo at 250 Hz (two 2 ms physics steps per
    env step), limited so that joint speeds stay within the arm's velocity limits and the
    joints brake ahead of their limits (`mg_envs.core.arm_env`). In free motion the speeds stay
    within the limits (to 1e-3 relative: MuJoCo integrates the joint damping implicitly); the
    impulse of a contact can push them past (up to 1.1x seen with random actions in cage_1).

    ## Observation Space
    `Dict` (a `GoalEnv`):
    - `observation` (23,): joint positions (7), joint velocities (7), flange position (3) and
      the first two columns of the flange rotation matrix (6). Bounds: the joint ranges widened
      by 0.1 rad (MuJoCo's limits are soft), 10x the velocity limits (beyond either the step
      counts as diverged), the 1.5 m cube around the base, and [-1, 1].
    - `achieved_goal`: the flange position (3,) for `goal="position"`; position and unit
      quaternion (w, x, y, z) (7,) for `goal="pose"`.
    - `desired_goal`: the target, in the same form.

    ## Rewards
    `exp(-d / 0.1 - theta)` in (0, 1], with d the flange-to-target distance (m) and theta the
    rotation angle to the target orientation (rad; 0 for `goal="position"`). It is positive, so
    ending an episode early by a collision loses reward. `info` holds `distance` and `angle`.

    ## Starting State
    The arm at rest at a configuration drawn uniformly within +-0.25 rad of a home posture
    high and left of the obstacles (flange near (0.18, 0.46, 0.82)), redrawn until no robot geom
    touches anything and every collision sphere of the arm keeps 2 cm from every obstacle.

    ## Episode End
    Terminates when the arm touches an obstacle (`info["collision"] = True`) or the
    simulation diverges (`info["diverged"] = True`); truncated after 30 s (7500 steps, from
    `register`). Success (`info["success"]`, also `info["is_success"]` for SB3): the flange
    within 1 cm of the target, and within 0.05 rad of its orientation for `goal="pose"`.
    Reaching the target does not end the episode.

    ## Arguments
    - `scene`: one of `one_obstacle`, `three_obstacles`, `cross`, `double_cross`, `cage_1`,
      `cage_2`, a scene dict, or the path of a scene JSON file (format in
      `mg_envs.cage_reach.scenes`).
    - `goal`: `"position"` (3D) or `"pose"` (6D).
    - `max_joint_acceleration`: rad/s^2 for a unit action (default 10).
    - `render_mode`: `None`, `"rgb_array"` or `"human"`; `width`, `height`: image size.

    ## Version History
    - v0: initial version. Fixed before the first release: the joints brake ahead of their
      limits (random actions struck them and threw other joints to 1.7x their speed limits),
      the observation bounds allow MuJoCo's soft-limit overshoot, and divergence includes
      MuJoCo's own resets (bad qpos / qvel warnings) and joints far beyond their ranges.
    """

    failure_flags = ("collision", "diverged")

    def __init__(
        self,
        scene: str | dict = "cage_1",
        goal: str = "position",
        max_joint_acceleration: float = 10.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        if goal not in GOALS:
            raise ValueError(f"goal must be one of {GOALS}, got {goal!r}")
        self.scene: ReachScene = load_scene(scene)
        self.goal = goal
        robot = load_robot("iiwa14")
        check_reachable(self.scene, robot)
        spec = arm_scene(robot, list(self.scene.obstacles))
        spec.worldbody.add_site(
            name="target",
            pos=self.scene.target_position.tolist(),
            size=[0.015, 0, 0],
            rgba=[0.1, 0.8, 0.2, 0.8],
            quat=matrix_to_quaternion(self.scene.target_rotation).tolist(),
        )
        super().__init__(
            robot,
            spec.compile(),
            control="acceleration",
            control_dt=0.004,
            max_joint_acceleration=max_joint_acceleration,
            render_mode=render_mode,
            width=width,
            height=height,
        )
        self.obstacle_geoms = geom_ids(self.model, "obstacle_")
        self._obstacle_mask = self.geom_mask(self.obstacle_geoms)
        self._obstacle_centers = np.array([o.center for o in self.scene.obstacles]).reshape(-1, 3)
        self._obstacle_radii = np.array([o.radius for o in self.scene.obstacles])
        self._target_quat = matrix_to_quaternion(self.scene.target_rotation)
        self._desired_goal = self._goal_vector(self.scene.target_position, self._target_quat)
        self._collided = False
        self.observation_space = self._observation_space()

    def _observation_space(self) -> gym.spaces.Dict:
        """Bounds: the base env's joint-state bounds (the joint limits with MuJoCo's soft-limit
        margin, the divergence speed), the workspace cube, unit vectors."""
        joints_low, joints_high = self.joint_state_bounds()
        low = np.concatenate([joints_low, np.full(3, -WORKSPACE_HALF_WIDTH), -np.ones(6)])
        goal_low = (
            np.full(3, -WORKSPACE_HALF_WIDTH)
            if self.goal == "position"
            else np.r_[[-WORKSPACE_HALF_WIDTH] * 3, -np.ones(4)]
        )
        upper = np.concatenate([joints_high, np.full(3, WORKSPACE_HALF_WIDTH), np.ones(6)])
        goal = gym.spaces.Box(goal_low, -goal_low, dtype=np.float64)
        return gym.spaces.Dict(
            {"observation": gym.spaces.Box(low, upper, dtype=np.float64), "achieved_goal": goal, "desired_goal": goal}
        )

    def _goal_vector(self, position: np.ndarray, quat: np.ndarray | None) -> np.ndarray:
        return position.copy() if self.goal == "position" else np.concatenate([position, quat])

    # --- starting state --------------------------------------------------------------------
    def _clear_of_obstacles(self, q: np.ndarray, clearance: float = START_CLEARANCE) -> bool:
        """Whether every collision sphere of the arm at q keeps `clearance` from every obstacle."""
        if not len(self._obstacle_radii):
            return True
        centers = self.robot.sphere_centers(q)
        gaps = np.linalg.norm(centers[:, None] - self._obstacle_centers[None], axis=-1)
        gaps -= self.robot.spheres.radii[:, None] + self._obstacle_radii[None]
        return bool(gaps.min() >= clearance)

    def reset_model(self) -> None:
        self._collided = False
        for _ in range(1000):
            q = np.clip(
                HOME + self.np_random.uniform(-START_SPREAD, START_SPREAD, 7), self.robot.q_lower, self.robot.q_upper
            )
            if not self._clear_of_obstacles(q):
                continue
            self.set_robot_state(q)
            if not self.robot_in_contact():
                return
        raise RuntimeError(f"scene {self.scene.name}: no collision-free start found in 1000 draws")

    # --- observation, reward, outcome ------------------------------------------------------
    def _flange(self) -> FlangeState:
        """The flange pose and its error to the target at the arm's configuration now,
        computed once per state (observation, reward and outcome all read it)."""
        return self._once_per_state("flange", self._flange_now)

    def _flange_now(self) -> FlangeState:
        q = self.q
        pose = self.robot.fk(q)
        position, rotation = pose[:3, 3], pose[:3, :3]
        quat = np.clip(matrix_to_quaternion(rotation), -1.0, 1.0) if self.goal == "pose" else None
        achieved = self._goal_vector(position, quat)
        distance = norm3((achieved[:3] - self._desired_goal[:3]).tolist())  # np.linalg.norm's, bitwise
        angle = 0.0 if self.goal == "position" else float(quaternion_angle(quat, self._desired_goal[3:]))
        axes = np.minimum(np.maximum(rotation[:, :2].T.reshape(6), -1.0), 1.0)  # unit vectors, to rounding
        return FlangeState(q, position, axes, achieved, distance, angle)

    def _get_obs(self) -> dict[str, np.ndarray]:
        flange = self._flange()
        observation = np.concatenate([flange.q, self.qdot, flange.position, flange.axes])
        return {
            "observation": observation,
            "achieved_goal": flange.achieved_goal.copy(),
            "desired_goal": self._desired_goal.copy(),
        }

    def _distance_and_angle(self, achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        distance = np.linalg.norm(achieved[..., :3] - desired[..., :3], axis=-1)
        if self.goal == "position":
            return distance, np.zeros_like(distance)
        return distance, quaternion_angle(achieved[..., 3:], desired[..., 3:])

    def compute_reward(self, achieved_goal, desired_goal, info):
        """exp(-d / 0.1 - theta), vectorised over leading dimensions (for HER)."""
        distance, angle = self._distance_and_angle(np.asarray(achieved_goal), np.asarray(desired_goal))
        return reach_reward(distance, angle)

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return bool(info["collision"] or info["diverged"])

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return False

    def _get_reward(self, action: np.ndarray) -> tuple[float, dict[str, float]]:
        flange = self._flange()
        reward = float(reach_reward(flange.distance, flange.angle))
        return reward, {"distance": flange.distance, "angle": flange.angle}

    def evaluate(self) -> dict[str, Any]:
        flange = self._flange()
        self._collided = self._collided or self.robot_touches(self._obstacle_mask)
        success = bool(flange.distance < POSITION_TOLERANCE and flange.angle < ANGLE_TOLERANCE)
        return {"success": success, "is_success": success, "collision": self._collided}

    def _terminated(self, info: dict[str, Any]) -> bool:
        return self.compute_terminated(None, None, info)

    def _reset_info(self) -> dict[str, Any]:
        return {**self.evaluate(), "diverged": False}
