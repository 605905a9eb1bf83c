"""The pouring scene (thesis Sec. 3.4.3, Fig. 3.11): the 7-DoF arm holds a cup of 4 balls above
a table with a pot; the scene of `mg/SE3Pour-v0`. Its physics is tested on its own
(`tests/mg_envs/se3_pour/test_pour_scene.py`: an upright cup keeps its balls, a tilted one
empties, balls dropped over the pot stay in it).

Geometry, metres, in the world (= arm base) frame:

- the cup: inner radius 4 cm, walls 10 cm tall, 16 box staves 4 mm thick on a 4 mm base, held
  by its side as a hand holds a glass: its axis along link 7's -x axis, `CUP_OFFSET` beyond the
  flange along the flange's z axis, its mid-height at the flange's axis, on a visual-only grip.
  Turning the last joint pours it, and an upright cup has the wrist beside it, not below it
  (held on the flange's axis, an upright cup over the table put the wrist into the table). Its
  geoms are link 7's own, so they never touch link 6 (as a separate body the cup struck link 6
  when tilted); its frame is the site `cup` at the centre of its base, z along its axis;
- the balls: 4 free spheres of radius 12 mm and 10 g (`ball_<i>`), sliding friction 0.5, their
  centres of mass set at their centres: MjSpec gives an explicit inertial without `ipos` the
  body's initial position as its centre of mass, and balls whose mass sat 1-4 m below them
  jumped out of a still cup (a joint armature had hidden it);
- the table: a box whose top is `TABLE_TOP` high, in front of the arm;
- the pot: on the table at `POT_CENTER`, inner radius 10 cm, walls 8 cm tall (16 staves), its
  base 2 cm thick sunk into the table (a ball falling onto a 4 mm base sank into it and stuck
  between it and the table, pushed down by the cylinder's bottom face); a
  mocap body, so that the env can slide it over the table (`pot_position` reads where it is).

`cup_pose(data, model)` gives the cup frame's 4x4 pose; `balls_in_cup` and `balls_in_pot` count
the balls whose centres lie inside each container; `place_balls_in_cup` puts the balls at rest on
the cup's base for the arm's configuration now.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mg_envs.core.scene import arm_scene
from mg_envs.robots import Robot

CUP_RADIUS, CUP_HEIGHT, WALL = 0.04, 0.10, 0.004
CUP_OFFSET = 0.07  # m from the flange to the cup's axis
FLANGE_Z = 0.045  # the flange site's z in link 7 (assets/iiwa14.xml)
BALLS, BALL_RADIUS, BALL_MASS = 4, 0.012, 0.01
BALL_FRICTION = (0.5, 0.005, 0.0001)  # sliding, torsional, rolling: a smooth ball
TABLE_TOP = 0.40
TABLE_CENTER, TABLE_HALF = (0.65, 0.0), (0.35, 0.6)
POT_CENTER = (0.6, -0.35)
POT_RADIUS, POT_HEIGHT = 0.10, 0.08
POT_BASE = 0.02  # m: the pot's base reaches 16 mm into the table (a 4 mm one let a falling ball sink into it)
STAVES = 16
IDENTITY = np.eye(4)
CUP_RGBA = (0.8, 0.85, 0.95, 0.7)
POT_RGBA = (0.35, 0.5, 0.35, 1.0)
BALL_RGBA = (0.95, 0.4, 0.1, 1.0)
TABLE_RGBA = (0.55, 0.42, 0.3, 1.0)
# ball offsets in the cup's base plane: a square 3 cm wide (no two balls touch)
BALL_OFFSETS = ((-0.015, -0.015), (0.015, -0.015), (-0.015, 0.015), (0.015, 0.015))


def _frame_quaternion(rotation: np.ndarray) -> np.ndarray:
    quaternion = np.zeros(4)
    mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(rotation).ravel())
    return quaternion


def _add_container(
    body, prefix: str, radius: float, height: float, rgba, frame: np.ndarray = IDENTITY, base: float = WALL
) -> None:
    """A round container of box staves on a cylindrical base `base` thick, in `frame` (4x4, in
    the body): its axis along the frame's z, the top of its base at z = WALL."""
    rotation, origin = frame[:3, :3], frame[:3, 3]
    frame_quaternion = _frame_quaternion(rotation)

    def add(name: str, geom_type, size, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        composed = np.zeros(4)
        mujoco.mju_mulQuat(composed, frame_quaternion, np.asarray(quat, dtype=float))
        body.add_geom(
            name=name, type=geom_type, size=size, pos=list(rotation @ np.asarray(pos) + origin),
            quat=list(composed), rgba=list(rgba),
        )  # fmt: skip

    add(f"{prefix}_base", mujoco.mjtGeom.mjGEOM_CYLINDER, [radius + WALL, base / 2, 0], [0, 0, WALL - base / 2])
    half_width = (radius + WALL) * math.tan(math.pi / STAVES) + 0.001  # staves overlap at the corners
    for k in range(STAVES):
        angle = 2 * math.pi * k / STAVES
        add(
            f"{prefix}_stave_{k}",
            mujoco.mjtGeom.mjGEOM_BOX,
            [WALL / 2, half_width, height / 2],
            [(radius + WALL / 2) * math.cos(angle), (radius + WALL / 2) * math.sin(angle), WALL + height / 2],
            (math.cos(angle / 2), 0, 0, math.sin(angle / 2)),
        )


def cup_frame_in_link7() -> np.ndarray:
    """The cup frame's 4x4 pose in link 7 (module docstring): axis along link 7's -x, held at
    its mid-height, `CUP_OFFSET` beyond the flange."""
    frame = np.eye(4)
    frame[:3, :3] = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]  # z_cup = -x_7, x_cup = z_7
    frame[:3, 3] = [(WALL + CUP_HEIGHT) / 2, 0.0, FLANGE_Z + CUP_OFFSET]
    return frame


def cup_offset_from_flange() -> np.ndarray:
    """The cup frame's 4x4 pose in the flange's frame (the arm's end effector)."""
    offset = cup_frame_in_link7()
    offset[2, 3] -= FLANGE_Z
    return offset


def pour_scene(robot: Robot) -> mujoco.MjSpec:
    """The arm with its cup, the balls, the table and the pot (module docstring)."""
    spec = arm_scene(robot)
    link7 = spec.body("link7")  # the cup's geoms belong to link 7: no contacts with link 6, its parent
    cup = cup_frame_in_link7()
    grip = FLANGE_Z + CUP_OFFSET - CUP_RADIUS - WALL  # the cup's wall nearest the flange
    link7.add_geom(
        name="cup_grip", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.012, (grip - FLANGE_Z) / 2, 0],
        pos=[0, 0, (FLANGE_Z + grip) / 2], contype=0, conaffinity=0, rgba=list(CUP_RGBA),
    )  # fmt: skip
    _add_container(link7, "cup", CUP_RADIUS, CUP_HEIGHT, CUP_RGBA, frame=cup)
    link7.add_site(name="cup", pos=list(cup[:3, 3]), quat=list(_frame_quaternion(cup[:3, :3])), size=[0.005, 0, 0])
    world = spec.worldbody
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[*TABLE_HALF, TABLE_TOP / 2],
        pos=[*TABLE_CENTER, TABLE_TOP / 2], rgba=list(TABLE_RGBA),
    )  # fmt: skip
    pot = world.add_body(name="pot", pos=[*POT_CENTER, TABLE_TOP], mocap=True)  # moved by the moving target
    _add_container(pot, "pot", POT_RADIUS, POT_HEIGHT, POT_RGBA, base=POT_BASE)
    for i in range(BALLS):
        ball = world.add_body(name=f"ball_{i}", pos=[0.0, 0.0, -1.0 - i])  # placed by place_balls_in_cup
        ball.add_freejoint(name=f"ball_{i}")
        ball.mass, ball.explicitinertial = BALL_MASS, True
        ball.ipos = [0.0, 0.0, 0.0]  # the centre of mass at the sphere's centre (unset, it took the body's pos)
        ball.inertia = [0.4 * BALL_MASS * BALL_RADIUS**2] * 3  # a solid sphere
        ball.add_geom(
            name=f"ball_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_RADIUS, 0, 0],
            friction=list(BALL_FRICTION), rgba=list(BALL_RGBA),
        )  # fmt: skip
    return spec


def cup_pose(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The cup frame's 4x4 pose (site `cup`: the centre of its base, z along its axis)."""
    site = model.site("cup").id
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = data.site_xmat[site].reshape(3, 3), data.site_xpos[site]
    return pose


def ball_positions(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    return np.array([data.xpos[model.body(f"ball_{i}").id] for i in range(BALLS)])


def count_inside(points: np.ndarray, frame: np.ndarray, radius: float, height: float) -> int:
    """How many of `points` (k, 3) lie inside a container of `radius` and wall `height` whose
    base frame is `frame` (4x4, z up its axis)."""
    local = (points - frame[:3, 3]) @ frame[:3, :3]
    radial = np.linalg.norm(local[:, :2], axis=1)
    return int(np.sum((radial < radius) & (local[:, 2] > 0) & (local[:, 2] < WALL + height)))


def balls_in_cup(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    return count_inside(ball_positions(model, data), cup_pose(model, data), CUP_RADIUS, CUP_HEIGHT)


def pot_position(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The centre of the pot's bottom now (it sits on the table: z = TABLE_TOP)."""
    return data.mocap_pos[model.body("pot").mocapid[0]].copy()


def pot_frame(position: np.ndarray) -> np.ndarray:
    """The pot's base frame (4x4, upright) for its bottom centre at `position`."""
    frame = np.eye(4)
    frame[:3, 3] = position
    return frame


def balls_in_pot(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    return count_inside(ball_positions(model, data), pot_frame(pot_position(model, data)), POT_RADIUS, POT_HEIGHT)


def place_balls_in_cup(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """The balls at rest on the cup's base, in a square, for the arm's configuration now (call
    after setting it; runs mj_forward)."""
    mujoco.mj_kinematics(model, data)
    pose = cup_pose(model, data)
    for i, (dx, dy) in enumerate(BALL_OFFSETS):
        joint = model.joint(f"ball_{i}")
        local = np.array([dx, dy, WALL + BALL_RADIUS + 0.001])
        data.qpos[joint.qposadr[0] : joint.qposadr[0] + 3] = pose[:3, :3] @ local + pose[:3, 3]
        data.qpos[joint.qposadr[0] + 3 : joint.qposadr[0] + 7] = [1.0, 0.0, 0.0, 0.0]
        data.qvel[joint.dofadr[0] : joint.dofadr[0] + 6] = 0.0
    mujoco.mj_forward(model, data)
