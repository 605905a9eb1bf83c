"""Robot models: one MJCF file per robot, loaded once into MuJoCo and into pinocchio.

MuJoCo simulates the robot; pinocchio (`pin.buildModelFromMJCF`) gives the kinematics the
controllers use. Both read the same MJCF, and `tests/mg_envs/test_robots.py` keeps them equal.

Conventions
- Configurations `q` are numpy arrays of the robot's joint positions, in MJCF joint order.
- Frame poses are 4x4 homogeneous matrices in the world (robot base) frame.
- Frame Jacobians are 6 x nv, rows (linear; angular), both in world axes, the linear part
  being the velocity of the frame origin (pinocchio's LOCAL_WORLD_ALIGNED).
- Collision spheres are data (`assets/<robot>_spheres.json`): a body name, a centre in that
  body's frame, and a radius. `sphere_centers(q)` gives their world centres, and
  `sphere_jacobians(q)` the 3 x nv Jacobians of those centres, for all spheres at once.

Tools
- A robot may be an arm MJCF with a tool MJCF (e.g. `assets/gripper.xml`) attached at one of the
  arm's sites (`RobotSpec.attach`). MuJoCo combines the two (`MjSpec.attach`), every name of the
  tool taking the attachment's prefix; the combined model's text (`Robot.mjcf_xml`) is what both
  MuJoCo and pinocchio read (pinocchio after `_inline_frames`: its parser drops `<frame>`s).
  The tool's joints come after the arm's (`arm_joint_names`, `tool_joint_names`), so
  `q[:len(robot.arm_joint_names)]` is the arm's configuration. pinocchio ignores `<equality>`:
  the gripper's two finger joints are independent there, coupled (equal) only in MuJoCo.
"""

from __future__ import annotations

import functools
import importlib.resources
import json
import tempfile
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from mg_envs import kernels

# The MJCF/JSON files: the package mg_envs.assets, i.e. the checkout's assets/ in an editable install
# and site-packages/mg_envs/assets in a wheel install (pyproject.toml maps it; see assets/__init__.py).
ASSETS = Path(importlib.resources.files("mg_envs.assets"))
LEVI_CIVITA = np.zeros((3, 3, 3))
LEVI_CIVITA[0, 1, 2] = LEVI_CIVITA[1, 2, 0] = LEVI_CIVITA[2, 0, 1] = 1.0
LEVI_CIVITA[0, 2, 1] = LEVI_CIVITA[2, 1, 0] = LEVI_CIVITA[1, 0, 2] = -1.0


@dataclass(frozen=True)
class Attachment:
    """A tool MJCF fixed at a site of the robot's MJCF: the tool's world frame is put at the
    site, and every name in the tool file (bodies, joints, sites, classes, ...) gets `prefix`.
    `spheres` are the tool's collision spheres, body names as in the tool file."""

    mjcf: str
    site: str
    prefix: str
    spheres: str | None = None


@dataclass(frozen=True)
class RobotSpec:
    """Where a robot's files are and which frame is its end effector (with a tool attached,
    a name in the combined model, i.e. with the tool's prefix)."""

    mjcf: str
    ee_frame: str
    spheres: str | None = None
    attach: Attachment | None = None


ROBOTS: dict[str, RobotSpec] = {
    "iiwa14": RobotSpec(mjcf="iiwa14.xml", ee_frame="flange", spheres="iiwa14_spheres.json"),
    "iiwa14_gripper": RobotSpec(
        mjcf="iiwa14.xml",
        ee_frame="gripper_tcp",
        spheres="iiwa14_spheres.json",
        attach=Attachment(mjcf="gripper.xml", site="flange", prefix="gripper_", spheres="gripper_spheres.json"),
    ),
    "planar5": RobotSpec(mjcf="planar5.xml", ee_frame="tip"),
}


@dataclass(frozen=True)
class CollisionSpheres:
    """Spheres fixed to the robot's bodies: `joint_ids[i]` is the pinocchio joint that
    carries sphere i, `local_centers[i]` its centre in that joint's frame."""

    body_names: tuple[str, ...]
    joint_ids: np.ndarray
    local_centers: np.ndarray
    radii: np.ndarray

    def __len__(self) -> int:
        return len(self.radii)


@dataclass(frozen=True)
class Kinematics:
    """What a reaching controller needs at one configuration (see `Robot.kinematics`)."""

    ee_pose: np.ndarray  # (4, 4)
    ee_jacobian: np.ndarray  # (6, nv), rows (linear; angular), world axes
    sphere_centers: np.ndarray  # (S, 3)
    sphere_jacobians: np.ndarray  # (S, 3, nv)


class Robot:
    """A robot loaded from its MJCF into MuJoCo (`mj_model`) and pinocchio (`pin_model`).

    Kinematic queries use a private pinocchio `Data`; a `Robot` is therefore not meant to be
    shared between threads. Get one through `load_robot(name)`, which caches it.
    """

    def __init__(self, name: str, spec: RobotSpec):
        self.name = name
        self.mjcf_path = ASSETS / spec.mjcf
        self.ee_frame = spec.ee_frame
        arm_spec = mujoco.MjSpec.from_file(str(self.mjcf_path))
        self.arm_joint_names = tuple(joint.name for joint in arm_spec.joints)
        if spec.attach is None:
            self.mjcf_xml = self.mjcf_path.read_text()
            self.tool_joint_names: tuple[str, ...] = ()
            self.mj_spec = arm_spec
            self.pin_model = pin.buildModelFromMJCF(str(self.mjcf_path))
        else:
            self.mjcf_xml, self.tool_joint_names = _attach_tool(arm_spec, spec.attach)
            self.mj_spec = mujoco.MjSpec.from_string(self.mjcf_xml)
            self.pin_model = _pinocchio_model_from_text(_inline_frames(self.mjcf_xml))
        self.mj_model = self.mj_spec.compile()
        self.pin_data = self.pin_model.createData()
        self._joint_placements = self.pin_data.oMi  # a live view; fetching it costs more than its items
        self.nq = self.pin_model.nq
        self.nv = self.pin_model.nv
        self.joint_names = tuple(self.pin_model.names[1:])
        if self.joint_names != self.arm_joint_names + self.tool_joint_names:
            raise ValueError(f"{name}: pinocchio's joints {self.joint_names} are not the arm's, then the tool's")
        self.q_lower = self.pin_model.lowerPositionLimit.copy()
        self.q_upper = self.pin_model.upperPositionLimit.copy()
        self.velocity_limits = self._numeric("velocity_limits")
        self.torque_limits = self._torque_limits()
        self.spheres = self._load_spheres(spec) if spec.spheres else None

    def __reduce__(self):
        """Pickle by name: unpickling returns the process's cached robot."""
        return load_robot, (self.name,)

    # --- data read from the MJCF ---------------------------------------------------------
    def _numeric(self, name: str) -> np.ndarray:
        numeric_id = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
        if numeric_id < 0:
            raise ValueError(f"{self.mjcf_path.name} has no <numeric name={name!r}>")
        start = self.mj_model.numeric_adr[numeric_id]
        return self.mj_model.numeric_data[start : start + self.mj_model.numeric_size[numeric_id]].copy()

    def _torque_limits(self) -> np.ndarray:
        """Largest actuator force on each joint, in joint order (each actuator drives one joint
        with gear 1): its forcerange where it has one, else a motor's ctrl range; inf for a joint
        without an actuator (the gripper's second finger, driven through its equality)."""
        model = self.mj_model
        limits = np.full(self.nv, np.inf)
        for actuator in range(model.nu):
            dof = model.jnt_dofadr[model.actuator_trnid[actuator, 0]]
            if model.actuator_forcelimited[actuator]:
                limits[dof] = model.actuator_forcerange[actuator, 1]
            elif model.actuator_biastype[actuator] == mujoco.mjtBias.mjBIAS_NONE:
                limits[dof] = model.actuator_ctrlrange[actuator, 1]
        return limits

    def _load_spheres(self, spec: RobotSpec) -> CollisionSpheres:
        entries = json.loads((ASSETS / spec.spheres).read_text())["spheres"]
        if spec.attach is not None and spec.attach.spheres:
            tool_entries = json.loads((ASSETS / spec.attach.spheres).read_text())["spheres"]
            entries += [{**entry, "body": spec.attach.prefix + entry["body"]} for entry in tool_entries]
        joint_ids, centers = [], []
        for entry in entries:
            frame = self.pin_model.frames[self.pin_model.getFrameId(entry["body"], pin.BODY)]
            joint_ids.append(frame.parentJoint)
            centers.append(frame.placement.act(np.asarray(entry["center"], dtype=float)))
        return CollisionSpheres(
            body_names=tuple(e["body"] for e in entries),
            joint_ids=np.asarray(joint_ids),
            local_centers=np.asarray(centers),
            radii=np.asarray([e["radius"] for e in entries], dtype=float),
        )

    # --- kinematics ------------------------------------------------------------------------
    def frame_id(self, frame: str) -> int:
        if not self.pin_model.existFrame(frame):
            raise ValueError(f"robot {self.name!r} has no frame {frame!r}")
        return self.pin_model.getFrameId(frame)

    def fk(self, q: np.ndarray, frame: str | None = None) -> np.ndarray:
        """Pose (4x4) of `frame` (default: the end effector) at configuration q."""
        frame_id = self._ee_frame_id if frame is None else self.frame_id(frame)
        pin.forwardKinematics(self.pin_model, self.pin_data, np.asarray(q, dtype=float))
        # that frame only (the same product as framesForwardKinematics gives it, in 60 % of the time)
        return pin.updateFramePlacement(self.pin_model, self.pin_data, frame_id).homogeneous.copy()

    def frame_jacobian(self, q: np.ndarray, frame: str | None = None, point: np.ndarray | None = None) -> np.ndarray:
        """6 x nv Jacobian of `frame` (default: the end effector), rows (linear; angular). With
        `point` (its coordinates in the frame, e.g. a tool's tip) the linear rows are that point's
        velocity instead of the frame origin's: J_v − [r]× J_ω, r the point's offset in world axes."""
        return self.frame_pose_and_jacobian(q, frame, point)[1]

    def frame_pose_and_jacobian(
        self, q: np.ndarray, frame: str | None = None, point: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(`fk(q, frame)`, `frame_jacobian(q, frame, point)`) from one pinocchio pass (its
        Jacobian call places the frame too, bitwise as `fk` does)."""
        frame_id = self._ee_frame_id if frame is None else self.frame_id(frame)
        jacobian = pin.computeFrameJacobian(
            self.pin_model, self.pin_data, np.asarray(q, dtype=float), frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        pose = self.pin_data.oMf[frame_id].homogeneous
        if point is not None:
            kernels.subtract_lever_cross(jacobian, pose[:3, :3] @ np.asarray(point, dtype=float))
        return pose, jacobian

    def inverse_kinematics(
        self, target: np.ndarray, q_init: np.ndarray, position_only: bool = False, iterations: int = 200
    ) -> tuple[np.ndarray, float]:
        """Damped least-squares IK of the end effector to the 4x4 `target`, from `q_init`,
        within the joint limits. Returns (q, remaining error norm; position only or the
        6-vector of position error and rotation log)."""
        q = np.asarray(q_init, dtype=float).copy()
        rows = slice(0, 3) if position_only else slice(0, 6)
        target_se3 = pin.SE3(target[:3, :3], target[:3, 3])
        error = np.inf
        for _ in range(iterations):
            current = pin.SE3(self.fk(q))
            error_vec = np.concatenate(
                [target_se3.translation - current.translation, pin.log3(target_se3.rotation @ current.rotation.T)]
            )[rows]
            error = float(np.linalg.norm(error_vec))
            if error < 1e-6:
                break
            jacobian = self.frame_jacobian(q)[rows]
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-4 * np.eye(len(error_vec)), error_vec)
            q = np.clip(q + step, self.q_lower, self.q_upper)
        return q, error

    def _sphere_centers_now(self) -> np.ndarray:
        """Sphere centres (S, 3) from the joint placements pinocchio last computed."""
        # one placement per joint (fewer than spheres), then every sphere at once
        placements = self._joint_placements
        poses = np.array([placements[i].homogeneous for i in range(len(placements))])[self._require_spheres().joint_ids]
        return (poses[:, :3, :3] @ self.spheres.local_centers[:, :, None])[:, :, 0] + poses[:, :3, 3]

    def _sphere_jacobians_now(self, joint_jacobians: np.ndarray, centers: np.ndarray) -> np.ndarray:
        """(S, 3, nv) from the world-frame joint Jacobians pinocchio last computed.

        With the world-frame spatial Jacobian (J_v; J_w) of the carrying joint, a point p
        moves with v_p = J_v qdot + J_w qdot x p, so J_p = J_v - [p]x J_w, restricted to the
        joints that support the sphere's body.
        """
        # [p]x J_w for every p at once: (p x w)_i = eps_ijk p_j w_k, with eps the Levi-Civita symbol
        angular_cross = np.einsum("ijk,kn->jin", LEVI_CIVITA, joint_jacobians[3:]).reshape(3, -1)
        cross = (centers @ angular_cross).reshape(-1, 3, self.nv)
        return (joint_jacobians[None, :3] - cross) * self._sphere_support

    def sphere_centers(self, q: np.ndarray) -> np.ndarray:
        """World centres (S, 3) of the collision spheres at configuration q."""
        self._require_spheres()
        pin.forwardKinematics(self.pin_model, self.pin_data, np.asarray(q, dtype=float))
        return self._sphere_centers_now()

    def sphere_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World centres (S, 3) of the collision spheres and their Jacobians (S, 3, nv)."""
        self._require_spheres()
        joint_jacobians = pin.computeJointJacobians(self.pin_model, self.pin_data, np.asarray(q, dtype=float))
        centers = self._sphere_centers_now()
        return centers, self._sphere_jacobians_now(joint_jacobians, centers)

    def kinematics(self, q: np.ndarray) -> Kinematics:
        """End-effector pose and Jacobian, and sphere centres and Jacobians, in one pass."""
        self._require_spheres()
        joint_jacobians = pin.computeJointJacobians(self.pin_model, self.pin_data, np.asarray(q, dtype=float))
        pin.updateFramePlacements(self.pin_model, self.pin_data)
        frame_id = self._ee_frame_id
        ee_jacobian = pin.getFrameJacobian(self.pin_model, self.pin_data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        centers = self._sphere_centers_now()
        return Kinematics(
            ee_pose=self.pin_data.oMf[frame_id].homogeneous.copy(),
            ee_jacobian=ee_jacobian,
            sphere_centers=centers,
            sphere_jacobians=self._sphere_jacobians_now(joint_jacobians, centers),
        )

    @functools.cached_property
    def _ee_frame_id(self) -> int:
        return self.frame_id(self.ee_frame)

    @functools.cached_property
    def _sphere_support(self) -> np.ndarray:
        """(S, 1, nv): 1 where dof j moves sphere s."""
        return self._support_mask[self._require_spheres().joint_ids][:, None, :]

    @functools.cached_property
    def _support_mask(self) -> np.ndarray:
        """(njoints, nv): 1 where dof j moves joint i's frame (the universe row is all 0)."""
        mask = np.zeros((self.pin_model.njoints, self.nv))
        for joint_id in range(1, self.pin_model.njoints):
            for support in self.pin_model.supports[joint_id][1:]:
                joint = self.pin_model.joints[support]
                mask[joint_id, joint.idx_v : joint.idx_v + joint.nv] = 1.0
        return mask

    def _require_spheres(self) -> CollisionSpheres:
        if self.spheres is None:
            raise ValueError(f"robot {self.name!r} has no collision spheres")
        return self.spheres


def _attach_tool(arm: mujoco.MjSpec, attachment: Attachment) -> tuple[str, tuple[str, ...]]:
    """The MJCF text of `arm` with the tool attached, and the tool's joint names (prefixed).

    Each file's `velocity_limits` numeric is in its own joint order; the combined model gets one
    `velocity_limits` numeric in the combined joint order, like any single-file robot.
    """
    tool = mujoco.MjSpec.from_file(str(ASSETS / attachment.mjcf))
    prefix = attachment.prefix
    limits = dict(zip([j.name for j in arm.joints], arm.numeric("velocity_limits").data, strict=True))
    tool_joints = tuple(prefix + j.name for j in tool.joints)
    limits |= dict(zip(tool_joints, tool.numeric("velocity_limits").data, strict=True))
    site = arm.site(attachment.site)
    if site is None:
        raise ValueError(f"{attachment.mjcf}: the arm has no site {attachment.site!r} to attach it to")
    arm.attach(tool, site=site, prefix=prefix)
    arm.delete(arm.numeric(prefix + "velocity_limits"))
    numeric = arm.numeric("velocity_limits")
    numeric.data = [limits[j.name] for j in arm.joints]
    numeric.size = len(numeric.data)
    return arm.to_xml(), tool_joints


def _inline_frames(mjcf_xml: str) -> str:
    """`mjcf_xml` with each `<frame>` replaced by its children, the frame's pose composed into
    theirs: pinocchio's MJCF parser skips `<frame>` elements with all they hold, and
    `MjSpec.attach` puts the tool's bodies in one. `MjSpec.to_xml` writes every pose as pos and
    quat, which is all this handles."""
    root = ElementTree.fromstring(mjcf_xml)

    def pose(element: ElementTree.Element, unsupported: set[str]) -> tuple[np.ndarray, np.ndarray]:
        if set(element.attrib) & unsupported:
            raise NotImplementedError(f"<{element.tag} {element.attrib}> in a <frame>")
        pos = np.array(element.get("pos", "0 0 0").split(), dtype=float)
        quat = np.array(element.get("quat", "1 0 0 0").split(), dtype=float)
        return pos, quat / np.linalg.norm(quat)

    def inline(parent: ElementTree.Element) -> None:
        children = []
        for child in parent:
            inline(child)
            if child.tag != "frame":
                children.append(child)
                continue
            frame_pos, frame_quat = pose(child, set(child.attrib) - {"name", "pos", "quat"})
            for element in child:
                pos, quat = pose(element, {"euler", "axisangle", "xyaxes", "zaxis", "fromto"})
                rotated, composed = np.zeros(3), np.zeros(4)
                mujoco.mju_rotVecQuat(rotated, pos, frame_quat)
                mujoco.mju_mulQuat(composed, frame_quat, quat)
                element.set("pos", " ".join(repr(float(x)) for x in frame_pos + rotated))
                element.set("quat", " ".join(repr(float(x)) for x in composed))
                children.append(element)
        parent[:] = children

    inline(root)
    return ElementTree.tostring(root, encoding="unicode")


def _pinocchio_model_from_text(mjcf_xml: str) -> pin.Model:
    """pinocchio's Python bindings read MJCF from a file only: write it to a scratch one."""
    with tempfile.TemporaryDirectory(prefix="mg_mjcf_") as directory:
        path = Path(directory) / "robot.xml"
        path.write_text(mjcf_xml)
        return pin.buildModelFromMJCF(str(path))


@functools.cache
def load_robot(name: str) -> Robot:
    """The robot `name` (a key of ROBOTS), loaded once per process."""
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known robots: {sorted(ROBOTS)}")
    return Robot(name, ROBOTS[name])
