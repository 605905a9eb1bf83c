"""`mg/PuckHit-v0`: the 7-DoF arm hits a puck into a target region (thesis Sec. 4.5.3)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np

from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.goal_env import GoalEnv
from mg_envs.puck_hit import scene
from mg_envs.robots import load_robot
from mg_envs.small_vectors import norm3

REWARDS = ("r1", "r2", "r3")
TABLE_PENALTY = -100.0  # r_T of r2 and r3
HOME = np.array([0.0, 0.5, 0.0, -1.6, 0.0, 1.05, 0.0])  # the mallet upright, its tip 10 cm above the table
PUCK_REGION = ((0.65, 0.8), (-0.2, 0.2))  # m: x, y of the puck's start
TARGET_REGION = ((0.95, 1.1), (-0.3, 0.3))  # m: x, y of the target's centre
AT_REST = 0.02  # m/s: the puck's speed below which it counts as at rest
EE_BOUNDS = (np.array([-1.6, -1.6, -0.5]), np.array([1.6, 1.6, 2.0]))  # beyond the mallet's reach
PUCK_BOUNDS = (np.array([-3.0, -3.0, 0.0]), np.array([3.0, 3.0, 2.0]))  # the puck's position is clipped to it
SPEED_BOUND = 10.0  # m/s: the puck's and the tip's velocities are clipped to it
_PUCK_BOUNDS = (PUCK_BOUNDS[0].tolist(), PUCK_BOUNDS[1].tolist())


class PuckState(NamedTuple):
    """What a step's observation, reward and outcome read at one state (`PuckHitEnv._now`); the
    puck clipped into PUCK_BOUNDS where the goals and the observation hold it."""

    observation: np.ndarray  # (18,)
    achieved: np.ndarray  # (6,)
    desired: np.ndarray  # (6,)
    goal_distance: float  # the clipped puck to the target
    offset_distance: float  # the tip to the clipped puck
    tip_puck_distance: float  # the tip to the puck
    puck_target_distance: float
    puck_target_offset: tuple[float, float]  # x, y of the puck from the target
    puck_speed: float


def _table_contacts(info, shape: tuple[int, ...]) -> np.ndarray:
    """`info["table_contact"]` of one info dict, or of each of a sequence of them (SB3's HER), as
    floats shaped like the rewards; 0 where the key is missing."""
    if isinstance(info, Mapping):
        return np.broadcast_to(float(info.get("table_contact", False)), shape)
    values = [float(entry.get("table_contact", False)) for entry in np.asarray(info, dtype=object).ravel()]
    return np.asarray(values).reshape(shape)


class PuckHitEnv(ArmEnv, GoalEnv):
    """The 7-DoF arm strikes a puck on a table with a mallet so that it comes to rest on a target.

    Thesis Sec. 4.5.3 (Fig. 4.12-4.13), the reinforcement-learning benchmark of structured
    policies (CEP, direct and residual operational-space control, `mg_policies.wrappers`). The
    scene (`mg_envs.puck_hit.scene`): a 15 cm mallet on the flange, a table 15 cm high, a
    100 g puck of radius 4 cm sliding on it (friction 0.2) and a target disc of radius 8 cm.

    ## Action Space
    `Box(-1, 1, (7,), float32)`: joint accelerations, scaled by `max_joint_acceleration`
    (rad/s²), executed by computed torque at 250 Hz (two 2 ms physics steps), braking ahead of
    the joint limits (`mg_envs.core.arm_env`). This is the low-level loop: the structured
    policies' wrappers act 10 times slower (an agent step of 10 env steps, 300 agent steps per
    episode as in the thesis).

    ## Observation Space
    `Dict` (a `GoalEnv`):
    - `observation` (18,), the thesis's state: the mallet tip's position x_ee (3), the puck's
      position x_puck (3), their difference x_ee − x_puck (3), the puck's velocity (3), the
      tip's velocity (3) and the target's position (3). Bounds: beyond the mallet's reach; the
      puck's position clipped to |x|, |y| <= 3 m, 0 <= z <= 2 m; velocities clipped to 10 m/s;
      the target on the table.
    - `achieved_goal` (6,): the puck's position and the tip's offset from it, x_ee − x_puck.
    - `desired_goal` (6,): the target's centre and zeros (the tip on the puck). The rewards are
      distances between the two (below), so HER's relabelled goals get rewards of the same form.
    `env.unwrapped.tip_pose()` is the mallet tip's 4x4 pose, `tip_offset` its pose in the flange
    frame.

    ## Rewards
    `reward` (kwarg), with d the distances (m):
    - `r1`: −d(tip, puck) − d(puck, target);
    - `r2`: r1, and a touch of the table by the robot (the mallet included) ends the episode
      with r_T = −100;
    - `r3`: −d(puck, target), and the same terminal penalty.
    `compute_reward(achieved, desired, info)` gives them for any goals, vectorised; r_T comes from
    `info["table_contact"]` (SB3's HER passes the stored infos; without the key it is 0).
    `info`: `tip_puck_distance`, `puck_target_distance`, `table_contact` (this step),
    `table_contacts` (steps with one so far in the episode, for every reward).

    ## Starting State
    The arm at rest at a fixed posture (the mallet upright, its tip 10 cm above the table), the
    puck at rest at a point drawn uniformly in x 0.65-0.8 m, y ±0.2 m, the target's centre in
    x 0.95-1.1 m, y ±0.3 m.

    ## Episode End
    Terminates at a table contact under `r2` and `r3`, or when the simulation diverges
    (`info["diverged"]`); truncated after 12 s (3000 steps, from `register`). Success
    (`info["success"]`, also `info["is_success"]`): the puck at rest (slower than 2 cm/s) with
    its centre inside the target disc. Success does not end the episode.

    ## Arguments
    - `reward`: `"r1"` (default), `"r2"` or `"r3"`.
    - `max_joint_acceleration`: rad/s² for a unit action (default 10).
    - `render_mode`: `None`, `"rgb_array"` or `"human"`; `width`, `height`: image size.

    ## Version History
    - v0: initial version.
    """

    failure_flags = ("diverged",)

    def __init__(
        self,
        reward: str = "r1",
        max_joint_acceleration: float = 10.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")
        self.reward = reward
        robot = load_robot("iiwa14")
        model = scene.puck_hit_scene(robot).compile()
        super().__init__(
            robot,
            model,
            control="acceleration",
            control_dt=0.004,
            max_joint_acceleration=max_joint_acceleration,
            render_mode=render_mode,
            width=width,
            height=height,
            camera={"lookat": (0.7, 0.0, 0.2), "distance": 2.2, "azimuth": 150.0, "elevation": -35.0},
        )
        self.tip_offset = scene.tip_offset_from_flange()
        self._table_mask = self.geom_mask([model.geom("table").id])
        puck_joint = model.joint("puck")
        self._puck_qpos = slice(int(puck_joint.qposadr[0]), int(puck_joint.qposadr[0]) + 7)
        self._puck_qvel = slice(int(puck_joint.dofadr[0]), int(puck_joint.dofadr[0]) + 6)
        self._target_mocap = model.body("target").mocapid[0]
        self._table_contacts = 0
        self.observation_space = self._observation_space()

    def _observation_space(self) -> gym.spaces.Dict:
        table_low = np.array([scene.TABLE_CENTER[0] - scene.TABLE_HALF[0], -scene.TABLE_HALF[1], scene.TABLE_TOP])
        table_high = np.array([scene.TABLE_CENTER[0] + scene.TABLE_HALF[0], scene.TABLE_HALF[1], scene.TABLE_TOP])
        table_high[2] += 1e-3  # a Box with equal bounds draws a warning from the checkers
        speed = np.full(3, SPEED_BOUND)
        low = np.concatenate([EE_BOUNDS[0], PUCK_BOUNDS[0], EE_BOUNDS[0] - PUCK_BOUNDS[1], -speed, -speed, table_low])
        high = np.concatenate([EE_BOUNDS[1], PUCK_BOUNDS[1], EE_BOUNDS[1] - PUCK_BOUNDS[0], speed, speed, table_high])
        offset_low, offset_high = EE_BOUNDS[0] - PUCK_BOUNDS[1], EE_BOUNDS[1] - PUCK_BOUNDS[0]
        return gym.spaces.Dict(
            {
                "observation": gym.spaces.Box(low, high, dtype=np.float64),
                "achieved_goal": gym.spaces.Box(
                    np.concatenate([PUCK_BOUNDS[0], offset_low]),
                    np.concatenate([PUCK_BOUNDS[1], offset_high]),
                    dtype=np.float64,
                ),
                "desired_goal": gym.spaces.Box(
                    np.concatenate([table_low, offset_low]),
                    np.concatenate([table_high, offset_high]),
                    dtype=np.float64,
                ),
            }
        )

    # --- state -----------------------------------------------------------------------------
    def tip_pose(self) -> np.ndarray:
        """The mallet tip's pose now (4x4), by pinocchio's kinematics of the arm."""
        return self.robot.fk(self.q) @ self.tip_offset

    def tip_velocity(self) -> np.ndarray:
        """The mallet tip's linear velocity (world axes)."""
        return self.robot.frame_jacobian(self.q, point=self.tip_offset[:3, 3])[:3] @ self.qdot

    def _tip_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """(`tip_pose()[:3, 3]`, `tip_velocity()`) from one pinocchio pass, bitwise the same."""
        flange, jacobian = self.robot.frame_pose_and_jacobian(self.q, point=self.tip_offset[:3, 3])
        return (flange @ self.tip_offset)[:3, 3], jacobian[:3] @ self.qdot

    def puck_position(self) -> np.ndarray:
        return self.data.qpos[self._puck_qpos][:3].copy()

    def puck_velocity(self) -> np.ndarray:
        return self.data.qvel[self._puck_qvel][:3].copy()

    def target_position(self) -> np.ndarray:
        return self.data.mocap_pos[self._target_mocap].copy()

    # --- episode ---------------------------------------------------------------------------
    def reset_model(self) -> None:
        self._table_contacts = 0
        self.set_robot_state(HOME)
        rng = self.np_random
        puck = [rng.uniform(*PUCK_REGION[0]), rng.uniform(*PUCK_REGION[1]), scene.TABLE_TOP + scene.PUCK_HALF_HEIGHT]
        self.data.qpos[self._puck_qpos] = [*puck, 1.0, 0.0, 0.0, 0.0]
        self.data.qvel[self._puck_qvel] = 0.0
        target = [rng.uniform(*TARGET_REGION[0]), rng.uniform(*TARGET_REGION[1]), scene.TABLE_TOP]
        self.data.mocap_pos[self._target_mocap] = target

    def _now(self) -> PuckState:
        """This state's observation, goals and distances, once per state."""
        return self._once_per_state("now", self._state_now)

    def _state_now(self) -> PuckState:
        """`PuckState` in Python floats: the same IEEE operations as numpy's clip, concatenate
        and norm on 3-vectors (bitwise), without numpy's per-call overhead (a few µs a call)."""
        tip, tip_velocity = (vector.tolist() for vector in self._tip_kinematics())
        raw, velocity, target = (
            v.tolist() for v in (self.puck_position(), self.puck_velocity(), self.target_position())
        )
        puck = [min(max(x, low), high) for x, low, high in zip(raw, *_PUCK_BOUNDS)]  # np.clip
        offset = [a - b for a, b in zip(tip, puck)]
        speed = [min(max(v, -SPEED_BOUND), SPEED_BOUND) for v in velocity]
        tip_speed = [min(max(v, -SPEED_BOUND), SPEED_BOUND) for v in tip_velocity]
        return PuckState(
            observation=np.array(tip + puck + offset + speed + tip_speed + target),
            achieved=np.array(puck + offset),
            desired=np.array(target + [0.0, 0.0, 0.0]),
            goal_distance=norm3([a - b for a, b in zip(puck, target)]),
            offset_distance=norm3([a - 0.0 for a in offset]),  # achieved[3:] - desired[3:], as compute_reward
            tip_puck_distance=norm3([a - b for a, b in zip(tip, raw)]),
            puck_target_distance=norm3([a - b for a, b in zip(raw, target)]),
            puck_target_offset=(raw[0] - target[0], raw[1] - target[1]),
            puck_speed=norm3(velocity),
        )

    def _get_obs(self) -> dict[str, np.ndarray]:
        now = self._now()
        return {"observation": now.observation.copy(), "achieved_goal": now.achieved.copy(),
                "desired_goal": now.desired.copy()}  # fmt: skip

    # --- rewards and outcomes --------------------------------------------------------------
    def compute_reward(self, achieved_goal, desired_goal, info):
        """The env's reward (class docstring) for any goals, vectorised over leading dimensions."""
        achieved, desired = np.asarray(achieved_goal), np.asarray(desired_goal)
        reward = -np.linalg.norm(achieved[..., :3] - desired[..., :3], axis=-1)
        if self.reward != "r3":
            reward = reward - np.linalg.norm(achieved[..., 3:] - desired[..., 3:], axis=-1)
        if self.reward != "r1":
            reward = reward + TABLE_PENALTY * _table_contacts(info, reward.shape)
        return reward

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return bool(info["diverged"] or (self.reward != "r1" and info["table_contact"]))

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return False

    def _distances(self) -> dict[str, float]:
        now = self._now()
        return {"tip_puck_distance": now.tip_puck_distance, "puck_target_distance": now.puck_target_distance}

    def _table_contact(self) -> bool:
        """Whether the robot touched the table during the last step (once per step)."""
        return self._once_per_contacts("table", lambda: self.robot_touches(self._table_mask))

    def _get_reward(self, action: np.ndarray) -> tuple[float, dict[str, float]]:
        """`compute_reward` of this step's goals, in floats (bitwise the same)."""
        now = self._now()
        reward = -now.goal_distance
        if self.reward != "r3":
            reward = reward - now.offset_distance
        if self.reward != "r1":
            reward = reward + TABLE_PENALTY * float(self._table_contact())
        return reward, self._distances()

    def evaluate(self) -> dict[str, Any]:
        touching = self._table_contact()
        self._table_contacts += int(touching)
        now = self._now()
        at_rest = now.puck_speed < AT_REST
        success = bool(at_rest and np.hypot(*now.puck_target_offset) < scene.TARGET_RADIUS)
        return {
            "success": success,
            "is_success": success,
            "table_contact": touching,
            "table_contacts": self._table_contacts,
        }

    def _terminated(self, info: dict[str, Any]) -> bool:
        return self.compute_terminated(None, None, info)

    def _reset_info(self) -> dict[str, Any]:
        return {**self._distances(), **self.evaluate(), "diverged": False}
