"""`mg/SE3Pour-v0`: the 7-DoF arm pours 4 balls from a cup into a pot (thesis Sec. 3.4.3)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mg_envs import kernels
from mg_envs.core.arm_goal_env import ArmGoalEnv
from mg_envs.robots import load_robot
from mg_envs.se3_pour import events, poses, scene
from mg_envs.se3_pour.scene import CUP_HEIGHT, CUP_RADIUS, POT_HEIGHT, POT_RADIUS

TIP_SPEED_LIMITS = (0.5, 1.5)  # m/s and rad/s for a field's twist of the cup (ArmFieldPolicy)
POSITION_TOLERANCE = 0.02  # m
ANGLE_TOLERANCE = 0.1  # rad
CUP_BOUNDS = (np.array([-1.6, -1.6, -1.6]), np.array([1.6, 1.6, 2.0]))  # m: beyond the arm's reach with the cup
BALL_BOUNDS = (np.array([-3.0, -3.0, 0.0]), np.array([3.0, 3.0, 2.0]))  # m: ball positions are clipped to it
POT_BOUNDS = (np.array([0.3, -0.6, 0.0]), np.array([1.0, 0.6, 1.0]))  # m: over the table (z is its top)


def pose_goal_vector(pose: np.ndarray) -> np.ndarray:
    """(x, y, z, R row by row) of a 4x4 pose: the goal form of the env's observations, (12,)."""
    return np.concatenate([pose[:3, 3], np.clip(pose[:3, :3].ravel(), -1.0, 1.0)])


def goal_errors(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and rotation angle (rad) between (..., 12) goal vectors."""
    distance = np.linalg.norm(achieved[..., :3] - desired[..., :3], axis=-1)
    trace = np.sum(achieved[..., 3:] * desired[..., 3:], axis=-1)  # tr(R_aᵀ R_d)
    return distance, np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))


class SE3PourEnv(ArmGoalEnv):
    """The 7-DoF arm holds a cup of 4 balls and pours them into a pot on a table.

    Thesis Sec. 3.4.3 (Fig. 3.11). The scene (`mg_envs.se3_pour.scene`): the iiwa arm holds a
    cup (inner radius 4 cm, 10 cm deep) by its side, 7 cm beyond the flange, with 4 free balls
    in it (12 mm radius, 10 g, real contacts); a table whose top is 40 cm high and on it a pot
    (inner radius 10 cm, walls 8 cm) at (0.6, -0.35). A stable vector field on SE(3) drives the
    cup's pose to the pouring pose (`mg_envs.se3_pour.poses`: above the pot, turned by 140
    degrees), executed by operational-space control (`mg_envs.core.osc`, the cup's frame at
    `tip_offset` from the flange).

    ## Action Space
    `Box(-1, 1, (7,), float32)`: joint velocities, scaled by the arm's velocity limits, reached
    within one 10 ms control step by computed torque (five 2 ms physics steps), braking ahead of
    the joint limits (`mg_envs.core.arm_env`).

    ## Observation Space
    `Dict` (a `GoalEnv`):
    - `observation` (41,): joint positions (7) and velocities (7), the cup's pose (position, 3,
      and rotation matrix row by row, 9), the pot's bottom centre (3) and the 4 balls' centres
      (12). Bounds: the joint ranges widened by 0.1 rad, 10x the velocity limits (beyond either
      the step counts as diverged), a box beyond the cup's reach, [-1, 1], the table's top, and
      for the balls the box |x|, |y| <= 3 m, 0 <= z <= 2 m (positions clipped to it).
    - `achieved_goal` (12,): the cup's pose, position and rotation as above.
    - `desired_goal` (12,): the pouring pose for the pot where it is now.
    `env.unwrapped.goal_pose` is the pouring pose (4x4) now, `goal_configuration` the arm's
    joints there for the default pot, `tip_pose()` the cup's pose now, `tip_offset` the cup
    frame's pose in the flange frame (the arm's end effector) and `tip_speed_limits` the cup's
    speed and turn rate (0.5 m/s, 1.5 rad/s) that `ArmFieldPolicy` keeps a field's twist within
    (the demonstrations move at 0.25-0.4 m/s; far from them a field asked for 2 m/s and 4 rad/s,
    and the arm swept into the table or itself).

    ## Rewards
    `exp(-d / 0.1 - theta)` in (0, 1], d the cup's distance to the pouring pose (m) and theta the
    rotation angle between them (rad); `info` holds `distance` and `angle`. A collision ends the
    episode and so forfeits the rest of the reward.

    ## Starting State
    The cup upright (within 15 degrees) with the balls at rest on its base, the arm at rest,
    clear of the table, pot and floor by 5 cm, its configuration from the start set `start`
    (`poses.draw_start`): `close` (10-25 cm from the pouring pose, heading within 45 degrees),
    `far` (45-90 cm, any heading), `random` (uniform joint angles, redrawn until the cup is
    upright, clear and 15 cm above the table top) or `demo` (the demonstrations' starts).

    ## Episode End
    Terminates when the robot (the cup included) touches anything but a ball (the table, the
    pot, the floor or itself: `info["collision"]`), or the simulation diverges
    (`info["diverged"]`); truncated after 15 s (1500 steps, from `register`). `info`:
    `balls_in_pot` and `balls_in_cup` (0-4, by the balls' centres), `success` (also
    `is_success`): the cup within 2 cm and 0.1 rad of the pouring pose. Success does not end
    the episode: the balls take their time to fall.

    ## Arguments
    - `start`: `"close"`, `"far"`, `"random"` (default) or `"demo"`.
    - `disturbance`: random force pulses on the arm's links (`mg_envs.se3_pour.events`).
    - `moving_target`: the pot slides 10-20 cm over the table mid-episode; the observation and
      `goal_pose` follow it (the thesis's LogMap origin at the current target).
    - `render_mode`: `None`, `"rgb_array"` or `"human"`; `width`, `height`: image size.

    ## Version History
    - v0: initial version.
    """

    goal_errors = staticmethod(goal_errors)

    def __init__(
        self,
        start: str = "random",
        disturbance: bool = False,
        moving_target: bool = False,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        if start not in poses.START_SETS:
            raise ValueError(f"start must be one of {poses.START_SETS}, got {start!r}")
        for name, flag in (("disturbance", disturbance), ("moving_target", moving_target)):
            if not isinstance(flag, (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {flag!r}")
        robot = load_robot("iiwa14")
        model = scene.pour_scene(robot).compile()
        super().__init__(
            robot,
            model,
            control="velocity",
            control_dt=0.01,
            render_mode=render_mode,
            width=width,
            height=height,
            camera={"lookat": (0.35, -0.15, 0.6), "distance": 2.4, "azimuth": 215.0, "elevation": -28.0},
        )
        self.start, self.disturbance, self.moving_target = start, bool(disturbance), bool(moving_target)
        self.checker = poses.pour_checker(model, self.qpos_ids)
        self.goal_configuration = poses.goal_configuration()
        self.tip_offset = scene.cup_offset_from_flange()
        self.tip_speed_limits = TIP_SPEED_LIMITS
        self._not_ball = ~self.geom_mask([model.geom(f"ball_{i}").id for i in range(scene.BALLS)])
        self._pulse_bodies = {name: model.body(name).id for name in events.PULSE_LINKS}
        self._pot_mocap = model.body("pot").mocapid[0]
        self._ball_bodies = np.array([model.body(f"ball_{i}").id for i in range(scene.BALLS)])
        self._pulses: events.ForcePulses | None = None
        self._pot_motion: events.PotMotion | None = None
        self._collided = False
        self.observation_space = self._observation_space()

    def _observation_space(self) -> gym.spaces.Dict:
        joints_low, joints_high = self.joint_state_bounds()
        rotation = np.ones(9)
        goal = gym.spaces.Box(
            np.concatenate([CUP_BOUNDS[0], -rotation]), np.concatenate([CUP_BOUNDS[1], rotation]), dtype=np.float64
        )
        low = np.concatenate([joints_low, goal.low, POT_BOUNDS[0], np.tile(BALL_BOUNDS[0], scene.BALLS)])
        high = np.concatenate([joints_high, goal.high, POT_BOUNDS[1], np.tile(BALL_BOUNDS[1], scene.BALLS)])
        observation = gym.spaces.Box(low, high, dtype=np.float64)
        return gym.spaces.Dict({"observation": observation, "achieved_goal": goal, "desired_goal": goal})

    # --- poses -----------------------------------------------------------------------------
    def tip_pose(self) -> np.ndarray:
        """The cup's pose now (4x4), by pinocchio's kinematics of the arm."""
        return self.robot.fk(self.q) @ self.tip_offset

    def pot_position(self) -> np.ndarray:
        """The pot's bottom centre now."""
        return self.data.mocap_pos[self._pot_mocap].copy()

    @property
    def goal_pose(self) -> np.ndarray:
        """The pouring pose for the pot where it is now (4x4)."""
        return poses.pour_pose(self.pot_position())

    # --- episode ---------------------------------------------------------------------------
    def reset_model(self) -> None:
        self._collided = False
        self.set_robot_state(poses.draw_start(self.np_random, self.start, self.robot, self.checker))
        scene.place_balls_in_cup(self.model, self.data)
        self._pulses = events.ForcePulses(self.np_random) if self.disturbance else None
        self._pot_motion = events.PotMotion(self.np_random, self.pot_position()) if self.moving_target else None

    def do_simulation(self, action: np.ndarray) -> bool:
        """One control step, the pot and the pushes first set for its start time."""
        time = self.data.time
        if self._pot_motion is not None:
            self.data.mocap_pos[self._pot_mocap] = self._pot_motion.position(time)
        if self._pulses is not None:
            self.data.xfrc_applied[:] = 0.0
            pulse = self._pulses.active(time)
            if pulse is not None:
                self.data.xfrc_applied[self._pulse_bodies[pulse.link], :3] = pulse.force
        return super().do_simulation(action)

    # --- observations and outcomes ---------------------------------------------------------
    # the goals and the balls are computed once per state: a step's observation, reward and
    # outcome all read them (`ArmEnv._once_per_state`)
    def _achieved_goal(self) -> np.ndarray:
        return self._once_per_state("achieved_goal", lambda: pose_goal_vector(self.tip_pose()))

    def _desired_goal_now(self) -> np.ndarray:
        return self._once_per_state("desired_goal", lambda: pose_goal_vector(self.goal_pose))

    def _balls_now(self) -> np.ndarray:
        """The balls' centres (BALLS, 3), as `scene.ball_positions`."""
        return self._once_per_state("balls", lambda: self.data.xpos[self._ball_bodies])

    def _errors(self) -> tuple[float, float]:
        return self._once_per_state("errors", super()._errors)

    def _get_obs(self) -> dict[str, np.ndarray]:
        achieved = self._achieved_goal()
        balls = np.minimum(np.maximum(self._balls_now(), BALL_BOUNDS[0]), BALL_BOUNDS[1]).ravel()  # np.clip, cheaper
        observation = np.concatenate([self.q, self.qdot, achieved, self.pot_position(), balls])
        desired = self._desired_goal_now()
        return {"observation": observation, "achieved_goal": achieved.copy(), "desired_goal": desired.copy()}

    def _robot_collides(self) -> bool:
        """Whether a robot geom touched anything but a ball during the last step."""
        return kernels.pairs_between(self._touching_pairs(), self._robot_geom_mask, self._not_ball)

    def evaluate(self) -> dict[str, Any]:
        distance, angle = self._errors()
        self._collided = self._collided or self._robot_collides()
        success = bool(distance < POSITION_TOLERANCE and angle < ANGLE_TOLERANCE)
        balls = self._balls_now()
        return {
            "success": success,
            "is_success": success,
            "collision": self._collided,
            "balls_in_pot": scene.count_inside(balls, scene.pot_frame(self.pot_position()), POT_RADIUS, POT_HEIGHT),
            "balls_in_cup": scene.count_inside(balls, scene.cup_pose(self.model, self.data), CUP_RADIUS, CUP_HEIGHT),
        }
