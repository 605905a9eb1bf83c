"""`mg/PickClutter-v0`: the 7-DoF arm with the parallel-jaw gripper picks a mug amidst floating
obstacles (thesis Sec. 5.5.2, Fig. 5.6).

Each episode is one step: the agent's action is a whole joint trajectory, executed in MuJoCo,
after which the gripper closes and the arm lifts (`PickClutterEnv`'s docstring has the spaces,
rewards and arguments).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from mg_envs.core.arm_env import ArmEnv
from mg_envs.core.rendering import check_image_size, check_render_mode
from mg_envs.core.scene import geom_ids
from mg_envs.core.validation import validated_action
from mg_envs.grasp_mug.env import checked_family, mug_feature_bounds, mug_features, mug_set
from mg_envs.grasp_mug.mug import MugShape
from mg_envs.pick_clutter.scene import LEVELS, MUG_REGION, Layout, pick_scene, sample_layout
from mg_envs.robots import load_robot

WAYPOINTS = 12
MOVE_S, CLOSE_S, LIFT_S, HOLD_S = 3.0, 0.8, 1.5, 0.5
LIFT, SUCCESS_HEIGHT = 0.15, 0.10  # m
REACH_SLACK = 0.05  # m: beyond it from the mug's bounding sphere the grasp is not tried
CONTROL_DT = 0.01  # s: the servo's rate (5 physics steps)
SERVO_OMEGA = 25.0  # rad/s
MAX_JOINT_ACCELERATION = 40.0  # rad/s²
MAX_OBSTACLES = max(level.obstacles for level in LEVELS.values())
FRAME_EVERY = 4  # control steps between kept frames (25 fps)
OBSTACLE_BOUNDS = ((-1.5, -1.5, 0.0, 0.0), (1.5, 1.5, 1.5, 0.1))  # (x, y, z, radius) low and high
CAMERA = {"lookat": (0.5, 0.0, 0.25), "distance": 1.25, "azimuth": 150.0, "elevation": -20.0}


def action_to_waypoints(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(WAYPOINTS, 7) configurations of a normalised action (Action Space), clipped to [-1, 1]."""
    scaled = np.clip(np.asarray(action, dtype=float), -1.0, 1.0).reshape(WAYPOINTS, -1)
    return (high + low) / 2 + (high - low) / 2 * scaled


def waypoints_to_action(waypoints: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The action of (WAYPOINTS, 7) configurations, the inverse of `action_to_waypoints`."""
    scaled = (np.asarray(waypoints, dtype=float) - (high + low) / 2) / ((high - low) / 2)
    return np.clip(scaled, -1.0, 1.0).reshape(-1).astype(np.float32)


def cubic_reference(start: np.ndarray, waypoints: np.ndarray, duration: float, t: float) -> tuple:
    """(q, q̇, q̈) at time t of the C¹ cubic through start and the waypoints at equal
    intervals over `duration` (Catmull-Rom tangents, zero at both ends)."""
    knots = np.vstack([start, waypoints])
    segments = len(knots) - 1
    h = duration / segments
    tangents = np.zeros_like(knots)
    tangents[1:-1] = (knots[2:] - knots[:-2]) / (2 * h)
    k = min(int(t / h), segments - 1)
    s = min(max(t / h - k, 0.0), 1.0)
    p0, p1, m0, m1 = knots[k], knots[k + 1], tangents[k] * h, tangents[k + 1] * h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
    e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    q = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
    qd = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h
    qdd = (e00 * p0 + e10 * m0 + e01 * p1 + e11 * m1) / h**2
    return q, qd, qdd


def observation_bounds(robot) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation (Observation Space)."""
    mug_low, mug_high = mug_feature_bounds()
    obstacle_low, obstacle_high = np.tile(OBSTACLE_BOUNDS[0], MAX_OBSTACLES), np.tile(OBSTACLE_BOUNDS[1], MAX_OBSTACLES)
    (x_low, x_high), (y_low, y_high) = MUG_REGION
    low = np.concatenate([robot.q_lower[:7], [x_low, y_low, -1.0, -1.0], mug_low, obstacle_low])
    high = np.concatenate([robot.q_upper[:7], [x_high, y_high, 1.0, 1.0], mug_high, obstacle_high])
    return low, high


class PickClutterEnv(ArmEnv):
    """Pick a mug amidst floating obstacles with one planned joint trajectory.

    ## Action Space
    `Box(-1, 1, (WAYPOINTS * 7,), float32)`: `WAYPOINTS` arm configurations, waypoint-major, each
    joint scaled to its range (q = mid + half_range · a, `action_to_waypoints`; inverse
    `waypoints_to_action`). The last waypoint is the grasp configuration.

    ## Execution
    1. **move** (`MOVE_S`): from the start through the waypoints at equal intervals along a C¹
       cubic (Catmull-Rom tangents, at rest at both ends), tracked by a critically damped joint
       servo (ω = `SERVO_OMEGA`) through the base env's computed torque (`mg_envs.core.arm_env`:
       accelerations limited to `MAX_JOINT_ACCELERATION`, velocity and joint limits kept); the
       gripper open;
    2. **close** (`CLOSE_S`): the arm holds the last waypoint, the fingers close (skipped, with
       3, when the tool centre point ends more than `REACH_SLACK` from the mug's bounding sphere);
    3. **lift** (`LIFT_S`): the tool centre point rises `LIFT` m straight up (resolved rate,
       q̇ = J⁺ v, J the tool's 6 × 7 Jacobian), then **holds** (`HOLD_S`).

    ## Observation Space
    `Box((46,), float64)`: the start configuration (7), the mug's base position on the table (x, y)
    and its yaw as cos and sin, its 11 dimensions (`mg_envs.grasp_mug.env.mug_features`), and `MAX_OBSTACLES`
    obstacles as (x, y, z, radius), zero rows where a level has fewer.

    ## Rewards
    1 when the pick succeeded, else 0.

    ## Starting State
    A seeded layout (`mg_envs.pick_clutter.scene`): a mug of the family on the table at a random
    place and yaw, `level` easy / medium / hard floating sphere obstacles, the arm's start
    configuration; a layout is kept only when at least two rim grasps are reachable without
    collision.

    ## Episode End
    After the one step (terminated). `info`: `success` (the mug's base ≥ `SUCCESS_HEIGHT` above
    the table at the end, touching both fingers' pads), `obstacle_contacts` and `table_contacts`
    (control steps in which the arm or gripper touched an obstacle, or the table), `mug_height`,
    `grasp_pose` (the palm's pose in the mug's frame when the move ended), `tracking_error` (the
    largest joint error during the move, rad), `diverged`. `mg record` shows the execution:
    with `render_mode="rgb_array"` the step keeps a frame every `FRAME_EVERY` control steps in
    `step_frames`.

    ## Arguments
    `level` ("easy", "medium", "hard"), `mugs` ("train", "held-out", "all" of the family of
    `family_size`, `family_seed`: those of the grasp dataset and the shipped SE(3)-DiF),
    `render_mode`, `width`, `height`.

    ## Version History
    - v0: initial version.

    A new layout has a new MuJoCo model (its mug and obstacles), so `reset` builds the scene
    and sets the base env up on it again (`ArmEnv.__init__`, which only reads the model); the
    base env's `control_dt` is the servo's (one step simulates the whole pick).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 25}
    failure_flags = ("diverged",)
    step_seconds = MOVE_S + CLOSE_S + LIFT_S + HOLD_S  # simulated by one step: the whole pick
    step_frame_seconds = FRAME_EVERY * CONTROL_DT  # between the frames of `step_frames`

    def __init__(
        self,
        level: str = "easy",
        mugs: str = "train",
        family_size: int = 40,
        family_seed: int = 0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        if not isinstance(level, str) or level not in LEVELS:
            raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
        self.family = checked_family(family_size, family_seed)
        self.mug_indices = mug_set(self.family, mugs)
        check_render_mode(render_mode, self.metadata["render_modes"])
        check_image_size(width, height)
        self.level, self.mugs = level, mugs
        self.robot = load_robot("iiwa14_gripper")
        self._render_settings = (render_mode, width, height)
        self.layout = sample_layout(np.random.default_rng(0), level, self.mug_indices, self.family, self.robot)
        self._load_layout(self.layout)
        self.step_frames: list[np.ndarray] = []
        self._picked = False  # True after the episode's one step, until the next reset

    @property
    def mug(self) -> MugShape:
        return self.family[self.layout.mug_index]

    @property
    def joint_low(self) -> np.ndarray:
        return self.robot.q_lower[:7]

    @property
    def joint_high(self) -> np.ndarray:
        return self.robot.q_upper[:7]

    def _load_layout(self, layout: Layout) -> None:
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
        render_mode, width, height = self._render_settings
        model = pick_scene(self.robot, layout, self.family[layout.mug_index])
        ArmEnv.__init__(
            self, self.robot, model, "acceleration", CONTROL_DT, MAX_JOINT_ACCELERATION, render_mode, width, height,
            CAMERA, tool_control="position",
        )  # fmt: skip
        self.metadata = {**self.metadata, "render_fps": round(1 / (FRAME_EVERY * CONTROL_DT))}
        low, high = observation_bounds(self.robot)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(WAYPOINTS * 7,), dtype=np.float32)
        self._obstacle_mask = self.geom_mask(geom_ids(model, "obstacle_"))
        self._table_mask = self.geom_mask(geom_ids(model, "floor"))
        self._mug_mask = self.geom_mask(geom_ids(model, "mug_"))
        self._pad_masks = [self.geom_mask(geom_ids(model, f"gripper_finger_{side}_pad")) for side in ("left", "right")]
        self._tcp_site = model.site(self.robot.ee_frame).id
        self._mug_body = model.body("mug").id
        self._palm_body = model.body("gripper_palm").id

    # --- the episode ------------------------------------------------------------------------
    def reset_model(self) -> None:
        self.data.qpos[self.arm_qpos_ids] = self.layout.start
        self.data.qpos[self.qpos_ids[7:]] = 0.04
        self.data.ctrl[self._tool_servo] = self.model.actuator_ctrlrange[self._tool_servo, 1]  # open

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)
        self.layout = sample_layout(self.np_random, self.level, self.mug_indices, self.family, self.robot)
        self._load_layout(self.layout)
        mujoco.mj_resetData(self.model, self.data)
        self.reset_model()
        self._forward()
        self.step_frames = []
        self._picked = False
        return self._get_obs(), self._reset_info()

    def _get_obs(self) -> np.ndarray:
        layout = self.layout
        obstacles = np.zeros((MAX_OBSTACLES, 4))
        for row, obstacle in zip(obstacles, layout.obstacles):
            row[:3], row[3] = obstacle.center, obstacle.radius
        pose = [*layout.mug_position[:2], math.cos(layout.mug_yaw), math.sin(layout.mug_yaw)]
        return np.concatenate([layout.start, pose, mug_features(self.mug), obstacles.ravel()])

    def _reset_info(self) -> dict[str, Any]:
        return {"mug_index": self.layout.mug_index, "level": self.level}

    def step(self, action):
        if self._picked:  # the state is the pick's end: a second pick would start from the lifted mug
            raise gym.error.ResetNeeded("the episode's one pick is done: call env.reset() before env.step()")
        action = validated_action(action, self.action_space.shape)
        self._picked = True
        waypoints = action_to_waypoints(action, self.joint_low, self.joint_high)
        start = np.asarray(self.layout.start)
        self.step_frames = [self.render()] if self.render_mode else []
        self._counts = {"obstacle_contacts": 0, "table_contacts": 0}
        self._control_steps = 0
        tracking_error, ok = 0.0, True
        for k in range(round(MOVE_S / CONTROL_DT)):
            q_ref, qd_ref, qdd_ref = cubic_reference(start, waypoints, MOVE_S, (k + 1) * CONTROL_DT)
            tracking_error = max(tracking_error, float(np.abs(q_ref - self.data.qpos[self.arm_qpos_ids]).max()))
            ok = ok and self._servo_step(q_ref, qd_ref, qdd_ref, gripper=1.0)
        grasp_pose = np.linalg.inv(self.layout.mug_pose()) @ self._palm_pose()
        if self._within_reach_of_the_mug():
            hold = waypoints[-1]
            for _ in range(round(CLOSE_S / CONTROL_DT)):
                ok = ok and self._servo_step(hold, np.zeros(7), np.zeros(7), gripper=-1.0)
            ok = ok and self._lift(hold)
            for _ in range(round(HOLD_S / CONTROL_DT)):
                ok = ok and self._servo_step(self._q_ref, np.zeros(7), np.zeros(7), gripper=-1.0)
        height = float(self.data.xpos[self._mug_body][2] - self.layout.mug_position[2])
        success = ok and height >= SUCCESS_HEIGHT and all(self._mug_touches(pads) for pads in self._pad_masks)
        info = {"success": bool(success), **self._counts, "mug_height": height, "grasp_pose": grasp_pose,
                "tracking_error": tracking_error, "diverged": not ok, **self._reset_info()}  # fmt: skip
        return self._get_obs(), float(success), True, False, info

    def _servo_step(self, q_ref: np.ndarray, qd_ref: np.ndarray, qdd_ref: np.ndarray, gripper: float) -> bool:
        """One control step of the joint servo towards (q_ref, q̇_ref, q̈_ref), the gripper's
        action +1 open or -1 closed; counts the contacts and keeps the frames."""
        q, qd = self.data.qpos[self.arm_qpos_ids], self.data.qvel[self.arm_dof_ids]
        acceleration = qdd_ref + SERVO_OMEGA**2 * (q_ref - q) + 2 * SERVO_OMEGA * (qd_ref - qd)
        self._q_ref = q_ref
        ok = self.do_simulation(np.append(np.clip(acceleration / self.max_joint_acceleration, -1.0, 1.0), gripper))
        self._counts["obstacle_contacts"] += self.robot_touches(self._obstacle_mask)
        self._counts["table_contacts"] += self.robot_touches(self._table_mask)
        self._control_steps += 1
        if self.render_mode and self._control_steps % FRAME_EVERY == 0:
            self.step_frames.append(self.render())
        return ok

    def _lift(self, q_start: np.ndarray) -> bool:
        """Raise the tool centre point `LIFT` m in `LIFT_S` along a minimum-jerk profile by
        resolved rate from q_start (module docstring)."""
        q_ref, ok = q_start.copy(), True
        steps = round(LIFT_S / CONTROL_DT)
        for k in range(steps):
            s = (k + 0.5) / steps
            rate = LIFT / LIFT_S * 30 * s**2 * (1 - s) ** 2  # d/dt of LIFT (10 s³ - 15 s⁴ + 6 s⁵)
            jacobian = self.robot.frame_jacobian(np.concatenate([q_ref, [0.04, 0.04]]))[:, :7]
            twist = np.array([0.0, 0.0, rate, 0.0, 0.0, 0.0])
            qd_ref = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-6 * np.eye(6), twist)
            q_ref = q_ref + qd_ref * CONTROL_DT
            ok = ok and self._servo_step(q_ref, qd_ref, np.zeros(7), gripper=-1.0)
        return ok

    def _within_reach_of_the_mug(self) -> bool:
        """Whether the tool centre point is within `REACH_SLACK` of the mug's bounding sphere:
        farther, the fingers close on nothing, and the close, lift and hold are skipped."""
        middle = self.layout.mug_pose() @ np.array([0.0, 0.0, self.mug.height / 2, 1.0])
        distance = np.linalg.norm(self.data.site_xpos[self._tcp_site] - middle[:3])
        return bool(distance < self.mug.bounding_radius() + REACH_SLACK)

    def _palm_pose(self) -> np.ndarray:
        """The palm's (the flange's) world pose now, 4x4."""
        pose = np.eye(4)
        pose[:3, :3] = self.data.xmat[self._palm_body].reshape(3, 3)
        pose[:3, 3] = self.data.xpos[self._palm_body]
        return pose

    def _mug_touches(self, pads: np.ndarray) -> bool:
        """Whether the mug touched the masked pad geoms during the last control step."""
        pairs = self._touching_pairs()
        mug = self._mug_mask
        return bool(len(pairs)) and bool(
            np.any(mug[pairs[:, 0]] & pads[pairs[:, 1]] | mug[pairs[:, 1]] & pads[pairs[:, 0]])
        )
