"""`mg/SE2Peg-v0`: the 5-DoF planar arm puts a peg into a hole in a wall (thesis Sec. 3.4.2)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from mg_envs.core.arm_goal_env import ArmGoalEnv
from mg_envs.se2_peg.scene import (
    clearance_checker,
    draw_start,
    hole_mouth,
    insertion_pose,
    peg_scene,
    place_wall,
    planar_robot_and_goal,
    se2_from_pose,
    se2_matrix,
    wall_transform,
)

POSITION_TOLERANCE = 0.004
ANGLE_TOLERANCE = 0.05
WORKSPACE_HALF_WIDTH = 1.3  # m: the tip stays in this square around the base (reach 1.25 m)
MAX_WALL_SHIFT = 0.1  # m: the starts keep 40 cm before the unmoved wall's face, 15 cm from the moved one
MAX_WALL_TURN = math.radians(15)


def se2_goal_vector(pose: np.ndarray) -> np.ndarray:
    """(x, y, cos θ, sin θ) of an SE(2) matrix: the goal form of the env's observations."""
    return np.array([pose[0, 2], pose[1, 2], pose[0, 0], pose[1, 0]])


def goal_errors(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and absolute heading difference (rad) between (..., 4) goal vectors."""
    distance = np.linalg.norm(achieved[..., :2] - desired[..., :2], axis=-1)
    cross = achieved[..., 2] * desired[..., 3] - achieved[..., 3] * desired[..., 2]
    dot = achieved[..., 2] * desired[..., 2] + achieved[..., 3] * desired[..., 3]
    return distance, np.abs(np.arctan2(cross, dot))


class SE2PegEnv(ArmGoalEnv):
    """The 5-DoF planar arm brings a peg held at its tip into a hole in a wall.

    Thesis Sec. 3.4.2 (Fig. 3.10). The scene (`mg_envs.se2_peg.scene`): a 10 cm peg, 3 cm
    wide, held by link 5 beyond the tip; a wall whose front face is at x = 0.85 m with a blind
    hole 6 cm deep and 3 mm wider than the peg on each side, centred on y = 0.25 m, axis +x. A
    stable vector field on SE(2) drives the tip's pose (x, y, heading) to the insertion pose,
    executed by operational-space control (`mg_envs.core.osc`, task "se2").

    ## Action Space
    `Box(-1, 1, (5,), float32)`: joint velocities, scaled by the arm's velocity limits (2 rad/s),
    reached within one 10 ms control step by computed torque in MuJoCo (five 2 ms physics steps),
    braking ahead of the joint limits (`mg_envs.core.arm_env`).

    ## Observation Space
    `Dict` (a `GoalEnv`):
    - `observation` (14,): joint positions (5), joint velocities (5), and the tip's pose as
      (x, y, cos θ, sin θ). Bounds: the joint ranges widened by 0.1 rad (MuJoCo's limits are
      soft), 10x the velocity limits (beyond either the step counts as diverged), the 1.3 m square
      around the base, and [-1, 1].
    - `achieved_goal` (4,): the tip's pose (x, y, cos θ, sin θ).
    - `desired_goal` (4,): the insertion pose in the same form: (0.808, 0.25, 1, 0).
    With a varied layout (`wall_shift` or `wall_turn`) the observation is (18,): the pose of the
    hole's mouth follows, (x, y, cos θ, sin θ) with θ the heading of the hole's axis, and
    `desired_goal` is the moved wall's insertion pose.
    `env.unwrapped.goal_pose` is this episode's insertion pose as a 3x3 SE(2) matrix,
    `nominal_goal_pose` the unmoved wall's (the demonstrations' goal), `goal_configuration` one
    joint configuration reaching the latter (the least bent one), `tip_pose()` the tip's pose now.

    ## Rewards
    `exp(-d / 0.1 - theta)` in (0, 1], d the tip's distance to the insertion pose (m) and theta
    the heading difference (rad); `info` holds `distance` and `angle`. A collision ends the
    episode and so forfeits the rest of the reward.

    ## Starting State
    With `wall_shift` s or `wall_turn` t, the wall and its hole are first moved by a shift drawn
    uniformly in [-s, s]² and turned by an angle uniform in [-t, t] about the centre of the hole's
    mouth (`mg_envs.se2_peg.scene.wall_transform`); the arm then starts as without them (the
    clearances measured to the moved wall). The arm at rest at joint angles drawn uniformly within
    0.8 rad of the goal configuration (and the joint ranges), redrawn until the tip is at least
    40 cm before the wall (x < 0.45 m) and within 60 cm of the hole's axis (|y - 0.25| <= 0.6 m),
    its heading within 90 degrees of the axis, every robot geom (peg included) 15 cm or more from
    the walls and its non-adjacent links 2 cm or more apart (`mg_envs.se2_peg.scene.draw_start`).

    ## Episode End
    Terminates when the robot touches anything, the walls or itself (`info["collision"]`), or
    the simulation diverges (`info["diverged"]`); truncated after 10 s (1000 steps, from
    `register`). Success (`info["success"]`, also `info["is_success"]`): the peg in the hole
    down to its bottom, the tip within 4 mm and 0.05 rad of the insertion pose (the peg's end
    then at most 6 mm from the hole's bottom). Success does not end the episode.

    ## Arguments
    - `render_mode`: `None`, `"rgb_array"` or `"human"`; `width`, `height`: image size (the
      camera looks down on the plane of the arm).
    - `wall_shift` (m, at most 0.1) and `wall_turn` (rad, at most 15 degrees): the per-episode
      layout's range (Starting State); 0 and 0 (the default) keep the thesis's wall.
      `set_curriculum(wall_shift, wall_turn)` narrows the range from the next reset on, within
      the constructor's (a training curriculum, `training.train.curriculum`); the observation
      keeps the hole's pose.

    ## Version History
    - v0: initial version.
    """

    goal_errors = staticmethod(goal_errors)

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        wall_shift: float = 0.0,
        wall_turn: float = 0.0,
    ):
        if not (0.0 <= wall_shift <= MAX_WALL_SHIFT and 0.0 <= wall_turn <= MAX_WALL_TURN):
            raise ValueError(
                f"need 0 <= wall_shift <= {MAX_WALL_SHIFT} m and 0 <= wall_turn <= {MAX_WALL_TURN:.4f} rad, "
                f"got {wall_shift}, {wall_turn}"
            )
        self.wall_shift, self.wall_turn = float(wall_shift), float(wall_turn)  # the range drawn from
        self.layout_range = (self.wall_shift, self.wall_turn)  # the constructor's: set_curriculum's bound
        robot, self.goal_configuration = planar_robot_and_goal()
        model = peg_scene(robot).compile()
        super().__init__(
            robot,
            model,
            control="velocity",
            control_dt=0.01,
            render_mode=render_mode,
            width=width,
            height=height,
            camera={"lookat": (0.25, 0.0, 0.1), "distance": 3.4, "azimuth": 90.0, "elevation": -89.0},
        )
        self.checker = clearance_checker(model, self.qpos_ids)
        self.nominal_goal_pose = insertion_pose()
        self.wall_pose = np.eye(3)  # the wall's SE(2) transform this episode (`wall_transform`)
        self.goal_pose = self.nominal_goal_pose.copy()  # moved with the wall; the nominal one never
        self._desired_goal = se2_goal_vector(self.goal_pose)
        self._collided = False
        self.observation_space = self._observation_space()

    def _observation_space(self) -> gym.spaces.Dict:
        joints_low, joints_high = self.joint_state_bounds()
        pose_bound = np.array([WORKSPACE_HALF_WIDTH, WORKSPACE_HALF_WIDTH, 1.0, 1.0])
        goal = gym.spaces.Box(-pose_bound, pose_bound, dtype=np.float64)
        poses = 2 if self.layout_varies else 1  # the tip's, and the hole's when it moves
        observation = gym.spaces.Box(
            np.concatenate([joints_low, *[-pose_bound] * poses]),
            np.concatenate([joints_high, *[pose_bound] * poses]),
            dtype=np.float64,
        )
        return gym.spaces.Dict({"observation": observation, "achieved_goal": goal, "desired_goal": goal})

    def tip_pose(self) -> np.ndarray:
        """The tip's SE(2) pose now, a 3x3 matrix."""
        return se2_from_pose(self.robot.fk(self.q))

    @property
    def layout_varies(self) -> bool:
        return self.layout_range[0] > 0.0 or self.layout_range[1] > 0.0

    def set_curriculum(self, wall_shift: float | None = None, wall_turn: float | None = None) -> None:
        """Draw the layouts of the next resets within `wall_shift` and `wall_turn` (Arguments);
        None keeps one as it is."""
        shift, turn = self.layout_range
        wall_shift = self.wall_shift if wall_shift is None else wall_shift
        wall_turn = self.wall_turn if wall_turn is None else wall_turn
        if not (0.0 <= wall_shift <= shift and 0.0 <= wall_turn <= turn):
            raise ValueError(f"need 0 <= wall_shift <= {shift} and 0 <= wall_turn <= {turn} (the env's range), "
                             f"got {wall_shift}, {wall_turn}")  # fmt: skip
        self.wall_shift, self.wall_turn = float(wall_shift), float(wall_turn)

    def _move_wall(self) -> None:
        """Draw this episode's wall (Starting State) and put it in the scene and the checker."""
        shift = self.np_random.uniform(-self.wall_shift, self.wall_shift, 2)
        self.wall_pose = wall_transform(shift, float(self.np_random.uniform(-self.wall_turn, self.wall_turn)))
        place_wall(self.model, self.wall_pose)
        place_wall(self.checker.model, self.wall_pose)
        self.goal_pose = self.wall_pose @ self.nominal_goal_pose
        self._desired_goal = se2_goal_vector(self.goal_pose)

    def hole_pose(self) -> np.ndarray:
        """The SE(2) pose of the hole's mouth this episode: its centre, heading along its axis."""
        return self.wall_pose @ se2_matrix(*hole_mouth(), 0.0)

    def reset_model(self) -> None:
        self._collided = False
        if self.layout_varies:
            self._move_wall()
        self.set_robot_state(draw_start(self.np_random, self.robot, self.checker, self.goal_configuration))

    def _achieved_goal(self) -> np.ndarray:
        vector = se2_goal_vector(self.tip_pose())
        vector[2:] = np.clip(vector[2:], -1.0, 1.0)
        return vector

    def _get_obs(self) -> dict[str, np.ndarray]:
        achieved = self._achieved_goal()
        hole = [se2_goal_vector(self.hole_pose())] if self.layout_varies else []
        return {
            "observation": np.concatenate([self.q, self.qdot, achieved, *hole]),
            "achieved_goal": achieved,
            "desired_goal": self._desired_goal.copy(),
        }

    def _desired_goal_now(self) -> np.ndarray:
        return self._desired_goal

    def evaluate(self) -> dict[str, Any]:
        distance, angle = self._errors()
        self._collided = self._collided or self.robot_in_contact()
        success = bool(distance < POSITION_TOLERANCE and angle < ANGLE_TOLERANCE)
        return {"success": success, "is_success": success, "collision": self._collided}
