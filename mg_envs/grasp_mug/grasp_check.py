"""The MuJoCo grasp test of a parallel-jaw grasp on a mug: close, lift, shake (as Acronym's).

The scene (`grasp_scene`): the gripper of `assets/gripper.xml` floating, its palm a free body
welded (a stiff weld equality) to a mocap target that the test moves, gravity compensated; the
fingers on their slide joints and servo; and the mug, a free body of its own mass, without a
table. (A palm that is itself a mocap body teleports without a velocity, so its pads slid up a
held mug with no friction at all.) A grasp is the palm's 4x4 pose in the mug's frame (the
arm's flange frame: z the approach, y the closing direction, the tool centre point `TCP_OFFSET`
along z, midway between the pads).

`GraspChecker.check(pose)`:
1. the gripper, fully open, at the pose: any contact with the mug is a collision (the grasp is
   rejected without being run);
2. **close** for `CLOSE_S` with gravity off (the mug cannot fall before it is held), the servo's
   target ramped at the fingers' speed limit;
3. gravity on: **lift** the palm `LIFT` m in `LIFT_S`, then **shake** it for `SHAKE_S` (sinusoids
   of `SHAKE_AMPLITUDE` m along and `SHAKE_ANGLE` rad about each world axis at 2-3 Hz, faded
   in and out), then hold;
4. success: the mug still touches both fingers' pads and has moved less than `SLIP` m in the
   palm's frame since the fingers closed. A mug that no pad touches once the fingers have
   closed is a failure at once (slip NaN): at rest in zero gravity, it would only fall away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mg_envs.grasp_mug.mug import MugShape
from mg_envs.robots import ASSETS

TCP_OFFSET = 0.10  # m from the palm frame (the flange) to the tool centre point
OPEN, CLOSED = 0.04, -0.01  # the finger servo's targets (assets/gripper.xml)
FINGER_SPEED = 0.1  # m/s: the servo target's rate, the fingers' velocity limit
TIMESTEP = 0.002
CLOSE_S, LIFT_S, SHAKE_S, HOLD_S = 1.0, 0.5, 1.2, 0.3  # closing: ~0.6 s at the fingers' speed limit
LIFT = 0.10
SHAKE_AMPLITUDE, SHAKE_ANGLE = 0.02, 0.25
SHAKE_HZ = (2.0, 2.5, 3.0)  # one frequency per axis
SLIP = 0.02


def grasp_scene(mug: MugShape) -> mujoco.MjModel:
    """The floating gripper and the free mug (module docstring); the mug frame is the world's at
    the start."""
    spec = mujoco.MjSpec.from_file(str(ASSETS / "gripper.xml"))
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO  # the mug's from its geoms
    palm = spec.body("palm")
    palm.add_freejoint(name="palm")
    for name in ("palm", "finger_left", "finger_right"):
        spec.body(name).gravcomp = 1.0
    spec.worldbody.add_body(name="palm_target", mocap=True)
    spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1="palm", name2="palm_target",
                      solref=[0.004, 1.0])  # fmt: skip
    body = spec.worldbody.add_body(name="mug")
    body.add_freejoint(name="mug")
    mug.add_geoms(body)
    return spec.compile()


@dataclass(frozen=True)
class GraspOutcome:
    collision: bool
    success: bool
    slip: float  # m the mug moved in the palm's frame after closing (nan when not run)
    carried: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m the mug moved in the world after closing


def _rotation_vector(vector: np.ndarray) -> np.ndarray:
    """Exp of a rotation vector (3,) as a 3x3 matrix."""
    angle = float(np.linalg.norm(vector))
    if angle < 1e-12:
        return np.eye(3)
    quat, rotation = np.zeros(4), np.zeros(9)
    mujoco.mju_axisAngle2Quat(quat, vector / angle, angle)
    mujoco.mju_quat2Mat(rotation, quat)
    return rotation.reshape(3, 3)


class GraspChecker:
    """Runs the grasp test of one mug (module docstring); `check` is deterministic."""

    def __init__(self, mug: MugShape):
        self.mug = mug
        self.model = grasp_scene(mug)
        self.data = mujoco.MjData(self.model)
        model = self.model
        self._mocap = model.body("palm_target").mocapid[0]
        self._palm = model.body("palm").id
        self._palm_qpos = model.joint("palm").qposadr[0]
        self._mug_body = model.body("mug").id
        self._mug_qpos = model.joint("mug").qposadr[0]
        self._fingers = [model.joint(f"finger_{side}_slide").qposadr[0] for side in ("left", "right")]
        gripper_bodies = {model.body(name).id for name in ("palm", "finger_left", "finger_right")}
        self._gripper_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] in gripper_bodies}
        self._pads = {model.geom(f"finger_{side}_pad").id: side for side in ("left", "right")}
        self._gravity = model.opt.gravity.copy()

    # --- contacts ---------------------------------------------------------------------------
    def _mug_contacts(self) -> list[int]:
        """Gripper geoms touching the mug now."""
        data, model = self.data, self.model
        touching = []
        for contact in data.contact[: data.ncon]:
            bodies = model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]
            if self._mug_body in bodies and contact.dist < 0:
                touching.append(contact.geom2 if bodies[0] == self._mug_body else contact.geom1)
        return touching

    def in_collision(self, pose: np.ndarray) -> bool:
        """Whether the open gripper at `pose` (palm in the mug frame) penetrates the mug."""
        self._place(pose)
        mujoco.mj_forward(self.model, self.data)
        return bool(self._mug_contacts())

    # --- the test ---------------------------------------------------------------------------
    def _place(self, pose: np.ndarray) -> None:
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        data.qpos[self._mug_qpos : self._mug_qpos + 7] = [0, 0, 0, 1, 0, 0, 0]
        for address in self._fingers:
            data.qpos[address] = OPEN
        data.ctrl[:] = OPEN
        quat = self._set_palm(pose)
        data.qpos[self._palm_qpos : self._palm_qpos + 7] = [*pose[:3, 3], *quat]

    def _set_palm(self, pose: np.ndarray) -> np.ndarray:
        """Move the palm's mocap target to `pose`; returns its quaternion."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(pose[:3, :3]).ravel())
        self.data.mocap_pos[self._mocap] = pose[:3, 3]
        self.data.mocap_quat[self._mocap] = quat
        return quat

    def _run(self, seconds: float, palm_at=None) -> None:
        steps = int(round(seconds / TIMESTEP))
        for step in range(steps):
            if palm_at is not None:
                self._set_palm(palm_at((step + 1) / steps))
            mujoco.mj_step(self.model, self.data)

    def _close(self) -> None:
        """The servo target from open to closed at the fingers' speed limit, then held closed."""
        steps = int(round(CLOSE_S / TIMESTEP))
        for step in range(steps):
            self.data.ctrl[:] = max(CLOSED, OPEN - FINGER_SPEED * (step + 1) * TIMESTEP)
            mujoco.mj_step(self.model, self.data)

    def _mug_in_palm(self) -> np.ndarray:
        """The mug's position in the palm's frame."""
        rotation = self.data.xmat[self._palm].reshape(3, 3)
        return rotation.T @ (self.data.xpos[self._mug_body] - self.data.xpos[self._palm])

    def check(self, pose: np.ndarray) -> GraspOutcome:
        """The grasp test of the palm pose `pose` (4x4, mug frame); module docstring."""
        pose = np.asarray(pose, dtype=float)
        if self.in_collision(pose):
            return GraspOutcome(collision=True, success=False, slip=math.nan)
        self.model.opt.gravity[:] = 0.0
        self._close()
        if not any(g in self._pads for g in self._mug_contacts()):  # nothing to lift: it would fall away
            self.model.opt.gravity[:] = self._gravity
            return GraspOutcome(collision=False, success=False, slip=math.nan)
        held_at, closed_at = self._mug_in_palm(), self.data.xpos[self._mug_body].copy()
        self.model.opt.gravity[:] = self._gravity
        lifted = pose.copy()
        lifted[2, 3] += LIFT

        def lift(s: float) -> np.ndarray:
            at = pose.copy()
            at[2, 3] += LIFT * (0.5 - 0.5 * math.cos(math.pi * s))
            return at

        def shake(s: float) -> np.ndarray:
            t = s * SHAKE_S
            envelope = math.sin(math.pi * s) ** 2  # from rest to rest: no jump in the palm's velocity
            wave = envelope * np.array([math.sin(2 * math.pi * hz * t) for hz in SHAKE_HZ])
            at = lifted.copy()
            at[:3, 3] += SHAKE_AMPLITUDE * wave
            at[:3, :3] = _rotation_vector(SHAKE_ANGLE * wave) @ lifted[:3, :3]
            return at

        self._run(LIFT_S, lift)
        self._run(SHAKE_S, shake)
        self._run(HOLD_S, lambda s: lifted)
        slip = float(np.linalg.norm(self._mug_in_palm() - held_at))
        touching = {self._pads[g] for g in self._mug_contacts() if g in self._pads}
        carried = tuple(float(x) for x in self.data.xpos[self._mug_body] - closed_at)
        return GraspOutcome(
            collision=False, success=bool(slip < SLIP and len(touching) == 2), slip=slip, carried=carried
        )
