"""The thin MuJoCo base of every arm task.

`ArmEnv` owns the MuJoCo plumbing: the compiled scene, the mapping of the robot's joints into
it, stepping, state get/set, contact queries and rendering. A task subclasses it and fills the
hooks `reset_model`, `_get_obs`, `_get_reward(action) -> (reward, terms)`, `evaluate()` and,
where the task ends early, `_terminated(info)`.

The robot's joints form named groups, each with its own controller, and the action is one
flat Box in [-1, 1] whose named parts `action_slices` are the groups' actions (the pattern of
ManiSkill's combined controllers):

- `"arm"` (`Robot.arm_joint_names`): one entry per joint, driven by computed torque (below);
- `"gripper"` (`Robot.tool_joint_names`, with `tool_control="position"`): one entry, the
  target opening of the tool's position servo, -1 closed to +1 fully open (the servo's
  ctrlrange), approached at the tool's velocity limit (the target moves by at most that speed
  times the control step per step, as a real gripper's controller ramps it); the servo's gain
  and force limit are its MJCF actuator's (`assets/gripper.xml`: kp 1000 N/m, 40 N). With
  `tool_control=None` a tool keeps the servo target it has.

Arm actions are joint accelerations (`control="acceleration"`, scaled by
`max_joint_acceleration`) or joint velocities (`control="velocity"`, scaled by the robot's
velocity limits, reached within one control step). Either way the commanded acceleration a*
is executed by computed torque from MuJoCo's model,

    tau = M(q) a* + c(q, qdot) - tau_passive(q, qdot),     clipped to the torque limits,

recomputed at every physics substep and applied through the robot's motors, so contacts and
joint limits act physically on the arm. The commanded acceleration is first limited so that
the next velocity stays within the robot's velocity limits and, near a joint limit, within the
speed from which the joint can still stop before the limit at `max_joint_acceleration`
(`sqrt(2 a d)`, d the distance left): the arm brakes ahead of its limits instead of striking
MuJoCo's soft limit constraint, whose impulse the computed torque does not see and which
threw the other joints past their velocity limits (1.7x with random actions).

A control step is flagged as diverged (`info["diverged"]`, the state restored to the one before
the step where that one was finite, the episode terminated) when the state is not finite,
MuJoCo raised a bad-qpos, bad-qvel or bad-qacc warning during it (MuJoCo then resets the simulation by itself), a joint
is faster than `DIVERGENCE_VELOCITY_FACTOR` times its velocity limit, or a joint is more than
`JOINT_LIMIT_MARGIN` beyond its range: so the arm's state always lies in the bounds the tasks
give their observation spaces.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from mg_envs import kernels
from mg_envs.core.rendering import SceneRenderer, check_image_size, check_render_mode
from mg_envs.core.validation import require_finite, validated_action
from mg_envs.robots import Robot

CONTROL_MODES = ("acceleration", "velocity")
TOOL_CONTROL_MODES = (None, "position")
DIVERGENCE_VELOCITY_FACTOR = 10.0
JOINT_LIMIT_MARGIN = 0.1  # rad beyond its range (MuJoCo's limits are soft) at which a joint counts as diverged
# MuJoCo's bad-qpos, bad-qvel and bad-qacc warnings, adjacent in mjtWarning
BAD_QPOS, BAD_QVEL, BAD_QACC = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)
SIMULATION_WARNINGS = slice(BAD_QPOS, BAD_QACC + 1)


class ArmEnv(gym.Env):
    """A robot arm in a MuJoCo scene, driven by normalised joint accelerations or velocities.

    Args:
        robot: the robot (from `mg_envs.robots.load_robot`).
        model: the compiled scene that contains the robot's joints and motors (same names).
        control: "acceleration" or "velocity".
        control_dt: seconds per env step; a multiple of the model's timestep.
        max_joint_acceleration: rad/s^2 for a unit action in acceleration control (scalar or
            one per arm joint).
        tool_control: None, or "position" for a `"gripper"` group driving the tool's servo.
        render_mode: None, "rgb_array" or "human".
        width, height: rendered image size in pixels.
        camera: free-camera pose overrides (keys of `rendering.DEFAULT_CAMERA`).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}
    failure_flags: tuple[str, ...] = ("diverged",)  # `info` keys that flag a failed episode

    def __init__(
        self,
        robot: Robot,
        model: mujoco.MjModel,
        control: str,
        control_dt: float,
        max_joint_acceleration: float | np.ndarray = 10.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera: dict | None = None,
        tool_control: str | None = None,
    ):
        if control not in CONTROL_MODES:
            raise ValueError(f"control must be one of {CONTROL_MODES}, got {control!r}")
        if tool_control not in TOOL_CONTROL_MODES:
            raise ValueError(f"tool_control must be one of {TOOL_CONTROL_MODES}, got {tool_control!r}")
        if tool_control is not None and not robot.tool_joint_names:
            raise ValueError(f"tool_control={tool_control!r}, but robot {robot.name!r} has no tool")
        check_render_mode(render_mode, self.metadata["render_modes"])
        check_image_size(width, height, model.vis.global_.offwidth, model.vis.global_.offheight)
        substeps = control_dt / model.opt.timestep
        if substeps < 1 or abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(f"control_dt={control_dt} is not a multiple of the timestep {model.opt.timestep}")
        self.robot = robot
        self.model = model
        self.data = mujoco.MjData(model)
        self.control = control
        self.control_dt = float(control_dt)
        self.substeps = int(round(substeps))
        self.n_arm = len(robot.arm_joint_names)
        if np.asarray(max_joint_acceleration).dtype.kind not in "iuf":  # not a string, a bool, an object
            expected = f"a number or {self.n_arm} numbers"
            raise ValueError(f"max_joint_acceleration must be {expected}, got {max_joint_acceleration!r}")
        self.max_joint_acceleration = np.broadcast_to(np.asarray(max_joint_acceleration, float), (self.n_arm,)).copy()
        if not np.all((self.max_joint_acceleration > 0) & np.isfinite(self.max_joint_acceleration)):
            raise ValueError(f"max_joint_acceleration must be positive and finite, got {max_joint_acceleration}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.control_dt))}
        self._renderer = SceneRenderer(model, width, height, render_mode, camera) if render_mode else None

        self.qpos_ids = self._joint_addresses(model.jnt_qposadr)  # every robot joint, arm then tool
        self.dof_ids = self._joint_addresses(model.jnt_dofadr)
        self.arm_qpos_ids, self.arm_dof_ids = self.qpos_ids[: self.n_arm], self.dof_ids[: self.n_arm]
        self.actuator_ids = self._arm_motors()  # one motor per arm joint, in joint order
        # the same ids for the hot path: slices (views, no copies) where they are contiguous
        self._qpos_index, self._dof_index = _fast_index(self.qpos_ids), _fast_index(self.dof_ids)
        self._arm_qpos_index, self._arm_dof_index = _fast_index(self.arm_qpos_ids), _fast_index(self.arm_dof_ids)
        self.tool_control = tool_control
        self._tool_servo = self._tool_servo_actuator() if tool_control else None
        self._tool_speed = float(robot.velocity_limits[self.n_arm]) if tool_control else 0.0
        self.robot_geoms = self._robot_geoms()
        self._robot_geom_mask = self.geom_mask(self.robot_geoms)
        self._runaway_speed = DIVERGENCE_VELOCITY_FACTOR * robot.velocity_limits
        self._q_low, self._q_high = robot.q_lower - JOINT_LIMIT_MARGIN, robot.q_upper + JOINT_LIMIT_MARGIN
        self._arm_velocity_limits = robot.velocity_limits[: self.n_arm]
        self._arm_upper, self._arm_lower = robot.q_upper[: self.n_arm].copy(), robot.q_lower[: self.n_arm].copy()
        self._braking = 2.0 * self.max_joint_acceleration
        self._velocity_control = control == "velocity"
        self._arm_acceleration = np.zeros(self.n_arm)
        self._acc_command = np.zeros(model.nv)
        self._torque = np.zeros(model.nv)
        self._qpos_before, self._qvel_before = np.zeros(model.nq), np.zeros(model.nv)
        self._per_state: dict[str, Any] = {}  # see _once_per_state
        self._per_state_key = b""
        self._per_contacts: dict[str, Any] = {}  # see _once_per_contacts
        self._per_contacts_of: np.ndarray | None = None
        self._view_data()
        self._no_contacts = np.zeros((0, 2), dtype=int)
        self._step_contacts = self._no_contacts
        self._arm_slice = slice(0, self.n_arm)
        self.action_slices = {"arm": self._arm_slice}
        if tool_control:
            self.action_slices["gripper"] = slice(self.n_arm, self.n_arm + 1)
        size = sum(part.stop - part.start for part in self.action_slices.values())
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)

    # --- mapping the robot into the scene ---------------------------------------------------
    def _joint_addresses(self, addresses: np.ndarray) -> np.ndarray:
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.robot.joint_names]
        if min(ids) < 0:
            raise ValueError(f"the scene lacks some of the joints {self.robot.joint_names}")
        return addresses[ids].copy()

    def _actuators_by_dof(self) -> dict[int, int]:
        model = self.model
        return {model.jnt_dofadr[model.actuator_trnid[a, 0]]: a for a in range(model.nu)}

    def _arm_motors(self) -> np.ndarray:
        """The motor (a direct force actuator) of each arm joint, for the computed torque."""
        by_dof = self._actuators_by_dof()
        arm_joints = self.robot.arm_joint_names
        missing = [n for n, dof in zip(arm_joints, self.arm_dof_ids) if dof not in by_dof]
        if missing:
            raise ValueError(f"the scene has no motor on joints {missing}")
        motors = np.asarray([by_dof[dof] for dof in self.arm_dof_ids])
        model = self.model
        servos = [arm_joints[i] for i, a in enumerate(motors) if model.actuator_biastype[a]]
        if servos:
            raise ValueError(f"arm joints {servos} have servos, not motors: computed torque needs motors")
        limited = model.actuator_ctrllimited[motors] | model.actuator_forcelimited[motors]
        unlimited = [joint for joint, has_limit in zip(arm_joints, limited) if not has_limit]
        if unlimited:
            raise ValueError(f"the motors of arm joints {unlimited} have no ctrlrange or forcerange: no torque limit")
        return motors

    def _tool_servo_actuator(self) -> int:
        """The tool's one position servo (e.g. the gripper's `fingers`)."""
        by_dof = self._actuators_by_dof()
        servos = [by_dof[dof] for dof in self.dof_ids[self.n_arm :] if dof in by_dof]
        if len(servos) != 1 or self.model.actuator_biastype[servos[0]] != mujoco.mjtBias.mjBIAS_AFFINE:
            raise ValueError(f"tool_control='position' needs one position servo on the tool, found actuators {servos}")
        return servos[0]

    def _robot_geoms(self) -> np.ndarray:
        """Collision geoms on the robot's bodies (the bodies that its joints move, and its base)."""
        robot_bodies = {
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f.name) for f in self.robot.pin_model.frames
        }
        robot_bodies.discard(-1)
        return np.asarray(
            [
                g
                for g in range(self.model.ngeom)
                if self.model.geom_bodyid[g] in robot_bodies and self.model.geom_contype[g]
            ]
        )

    # --- state -----------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """The robot's joint positions (a copy)."""
        return np.array(self.data.qpos[self._qpos_index])  # a view where the ids are consecutive, copied

    @property
    def qdot(self) -> np.ndarray:
        """The robot's joint velocities (a copy)."""
        return np.array(self.data.qvel[self._dof_index])

    def get_state(self) -> dict[str, np.ndarray | float]:
        """The full simulator state (every body, not only the robot)."""
        return {"qpos": self.data.qpos.copy(), "qvel": self.data.qvel.copy(), "time": float(self.data.time)}

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray, time: float | None = None) -> None:
        """Set the full simulator state and recompute everything derived from it."""
        qpos, qvel = np.asarray(qpos, float), np.asarray(qvel, float)
        if qpos.shape != (self.model.nq,) or qvel.shape != (self.model.nv,):
            raise ValueError(
                f"expected qpos ({self.model.nq},) and qvel ({self.model.nv},), got {qpos.shape} and {qvel.shape}"
            )
        require_finite(qpos=qpos, qvel=qvel)
        self.data.qpos[:], self.data.qvel[:] = qpos, qvel
        if time is not None:
            self.data.time = time
        self._forward()

    def _forward(self) -> None:
        """Recompute everything derived from the state, contacts included."""
        mujoco.mj_forward(self.model, self.data)
        self._step_contacts = self._touching_now()

    def _once_per_state(self, name: str, compute: Callable[[], Any]) -> Any:
        """`compute()`, computed once per simulator state (positions, velocities, mocap bodies)
        and kept under `name` until the state changes: a step's observation, reward and outcome
        often read the same kinematics. The state is compared by value, so a state written
        straight into `data` is seen too."""
        data = self.data
        key = data.qpos.tobytes() + data.qvel.tobytes() + data.mocap_pos.tobytes()
        if key != self._per_state_key:
            self._per_state.clear()
            self._per_state_key = key
        try:
            return self._per_state[name]
        except KeyError:
            value = self._per_state[name] = compute()
            return value

    def set_robot_state(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        """Set the robot's joints (and velocities, default zero), leaving the rest of the scene."""
        require_finite(q=q, qdot=0.0 if qdot is None else qdot)
        self.data.qpos[self.qpos_ids] = q
        self.data.qvel[self.dof_ids] = 0.0 if qdot is None else qdot
        self._forward()

    def joint_state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (low, high) of (q, qdot) that hold at every observation: a step that would
        leave them counts as diverged and is undone (`_diverged`)."""
        return np.concatenate([self._q_low, -self._runaway_speed]), np.concatenate([self._q_high, self._runaway_speed])

    # --- contacts --------------------------------------------------------------------------
    def _touching_now(self) -> np.ndarray:
        """(n, 2) geom ids of the contacts now that touch or penetrate (distance <= 0)."""
        if not self.data.ncon:
            return self._no_contacts
        contact = self.data.contact
        return kernels.touching_pairs(contact.geom, contact.dist)

    def _touching_pairs(self) -> np.ndarray:
        """Geom pairs that touched at any physics substep of the last step (or since the last
        reset / set_state)."""
        return self._step_contacts

    def _once_per_contacts(self, name: str, compute: Callable[[], Any]) -> Any:
        """`compute()`, computed once per set of step contacts (`_touching_pairs`) and kept under
        `name` until the next step, reset or `set_state` (a step's reward and outcome both ask
        whether the robot touched something)."""
        if self._step_contacts is not self._per_contacts_of:
            self._per_contacts.clear()
            self._per_contacts_of = self._step_contacts
        try:
            return self._per_contacts[name]
        except KeyError:
            value = self._per_contacts[name] = compute()
            return value

    def contacts(self) -> list[tuple[str, str]]:
        """Names of the geom pairs that touched during the last step (penetrating or touching)."""
        return [(self.model.geom(g1).name, self.model.geom(g2).name) for g1, g2 in self._touching_pairs()]

    def geom_mask(self, geoms: np.ndarray) -> np.ndarray:
        """Boolean mask over all geoms, True at `geoms` (for the contact queries below)."""
        mask = np.zeros(self.model.ngeom, dtype=bool)
        mask[np.asarray(geoms, dtype=int)] = True
        return mask

    def robot_contacts_with(self, geom_mask: np.ndarray) -> list[tuple[str, str]]:
        """(robot geom, other geom) names of contacts between the robot and the masked geoms."""
        pairs = self._touching_pairs()
        robot, others = self._robot_geom_mask[pairs], geom_mask[pairs]
        found = []
        for (g1, g2), (r1, r2), (o1, o2) in zip(pairs, robot, others):
            if r1 and o2 or r2 and o1:
                robot_geom, other_geom = (g1, g2) if r1 and o2 else (g2, g1)
                found.append((self.model.geom(robot_geom).name, self.model.geom(other_geom).name))
        return found

    def robot_in_contact(self) -> bool:
        """Whether any robot geom touched anything (itself included) during the last step."""
        return bool(self._robot_geom_mask[self._touching_pairs()].any())

    def robot_touches(self, geom_mask: np.ndarray) -> bool:
        """Whether any robot geom touched any of the masked geoms during the last step."""
        return kernels.pairs_between(self._touching_pairs(), self._robot_geom_mask, geom_mask)

    # --- stepping --------------------------------------------------------------------------
    def _commanded_acceleration(self, action: np.ndarray) -> np.ndarray:
        """Arm joint accelerations a* for a normalised arm action: the next velocity within the
        velocity limits and within sqrt(2 a d) towards each joint limit, d the distance left to it."""
        kernels.commanded_acceleration(
            action,
            self._velocity_control,
            self.max_joint_acceleration,
            self._arm_velocity_limits,
            self.control_dt,
            self.data.qpos[self._arm_qpos_index],
            self.data.qvel[self._arm_dof_index],
            self._arm_upper,
            self._arm_lower,
            self._braking,
            self._arm_acceleration,
        )
        return self._arm_acceleration

    def _command_tool(self, action: float) -> None:
        """The gripper's servo target, towards -1 its lowest ctrl (closed), +1 its highest (open),
        at the tool's velocity limit."""
        low, high = self.model.actuator_ctrlrange[self._tool_servo]
        wanted = low + 0.5 * (action + 1.0) * (high - low)
        current = self.data.ctrl[self._tool_servo]
        step = self._tool_speed * self.control_dt
        self.data.ctrl[self._tool_servo] = current + np.clip(wanted - current, -step, step)

    def _apply_computed_torque(self) -> None:
        """tau = M a* + c - tau_passive on the robot's motors (after mj_step1), a* the
        commanded acceleration of this step; MuJoCo clips it to the motors' ranges, the torque
        limits (`_arm_motors` checks that every arm motor has one)."""
        torque = self._torque
        mujoco.mj_mulM(self.model, self.data, torque, self._acc_command)
        kernels.computed_torque(
            torque, self._qfrc_bias, self._qfrc_passive, self.arm_dof_ids, self.actuator_ids, self._ctrl
        )

    def do_simulation(self, action: np.ndarray) -> bool:
        """Run one control step; returns False (and restores the state) if it diverged."""
        model, data = self.model, self.data
        np.copyto(self._qpos_before, data.qpos)
        np.copyto(self._qvel_before, data.qvel)
        time_before = data.time
        self._warning_counts[SIMULATION_WARNINGS] = 0  # counted afresh each step: MuJoCo keeps them until a reset
        self._acc_command[self._arm_dof_index] = self._commanded_acceleration(action[self._arm_slice])
        if self.tool_control:
            self._command_tool(float(action[self.action_slices["gripper"]][0]))  # other dofs' a* stay 0
        touching = []
        for _ in range(self.substeps):
            mujoco.mj_step1(model, data)  # collision detection for the current state
            if data.ncon:
                touching.append(self._touching_now())
            self._apply_computed_torque()
            mujoco.mj_step2(model, data)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        if data.ncon:
            touching.append(self._touching_now())
        self._step_contacts = np.concatenate(touching) if touching else self._no_contacts
        if self._diverged():
            # back to the state before the step; one written in non-finite leaves MuJoCo's reset state
            if np.isfinite(self._qpos_before).all() and np.isfinite(self._qvel_before).all():
                self.set_state(self._qpos_before, self._qvel_before, time_before)
            return False
        return True

    def _diverged(self) -> bool:
        """Whether the step just taken diverged (see the module docstring)."""
        data, counts = self.data, self._warning_counts
        if counts[BAD_QPOS] or counts[BAD_QVEL] or counts[BAD_QACC]:
            return True  # MuJoCo found a bad qpos, qvel or qacc and reset the simulation itself
        # a NaN or inf (or a number beyond 1e150) in the state, a runaway joint, one past its range
        return kernels.state_out_of_bounds(
            data.qpos, data.qvel, self.qpos_ids, self.dof_ids, self._q_low, self._q_high, self._runaway_speed
        )

    def _view_data(self) -> None:
        """Live views of the MuJoCo data arrays the step reads and writes (a view costs less to
        use than the attribute lookup that makes one), taken again after unpickling."""
        data = self.data
        self._warning_counts = data.warning.number
        self._qfrc_bias, self._qfrc_passive, self._ctrl = data.qfrc_bias, data.qfrc_passive, data.ctrl

    def __setstate__(self, state: dict[str, Any]) -> None:
        """An unpickled env views its own (unpickled) MuJoCo data."""
        self.__dict__.update(state)
        self._view_data()

    def step(self, action):
        action = validated_action(action, self.action_space.shape)
        ok = self.do_simulation(np.minimum(np.maximum(action, -1.0), 1.0))  # np.clip, without its overhead
        reward, terms = self._get_reward(action)
        info = {**terms, **self.evaluate(), "diverged": not ok}
        terminated = (not ok) or self._terminated(info)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.reset_model()
        self._forward()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._reset_info()

    # --- hooks -----------------------------------------------------------------------------
    def reset_model(self) -> None:
        """Place the robot and the scene for a new episode, using only `self.np_random`."""
        raise NotImplementedError

    def _get_obs(self):
        raise NotImplementedError

    def _get_reward(self, action: np.ndarray) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def evaluate(self) -> dict[str, Any]:
        """Task outcome now, at least {"success": bool}."""
        raise NotImplementedError

    def _terminated(self, info: dict[str, Any]) -> bool:
        return False

    def _reset_info(self) -> dict[str, Any]:
        return self.evaluate()

    # --- rendering -------------------------------------------------------------------------
    def render(self):
        if self._renderer is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to the constructor")
            return None
        return self._renderer.render(self.data)

    def close(self):
        """Release the rendering contexts; a later `render()` opens them again."""
        if self._renderer is not None:
            self._renderer.close()


def _fast_index(ids: np.ndarray) -> slice | np.ndarray:
    """`ids` as a slice where they are consecutive (indexing by it gives a view), else as they are."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids
