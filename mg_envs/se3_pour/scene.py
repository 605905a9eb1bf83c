"""The pouring scene (thesis Sec. 3.4.3, Fig. 3.11): the 7-DoF arm holds a cup of 4 balls above
a table with a pot. The scene of the coming `mg/SE3Pour-v0`; its physics is tested on its own
(`tests/mg_envs/se3_pour/test_pour_scene.py`: an upright cup keeps its balls, a tilted one
empties, balls dropped over the pot stay in it).

Geometry, metres, in the world (= arm base) frame:

- the cup: inner radius 4 cm, walls 10 cm tall, 16 box staves 4 mm thick on a 4 mm base, geoms
  of link 7 with its base `CUP_OFFSET` beyond the flange along the flange's z axis (a cup at the
  flange itself would overlap the collision capsules of links 6 and 7; as link 7's own geoms it
  does not touch link 6, which as a separate body it struck when tilted), on a visual-only stem;
  its frame is the site `cup` at the centre of its base, z along the cup's axis;
- the balls: 4 free spheres of radius 12 mm and 10 g (`ball_<i>`), sliding friction 0.5, with
  joint armature `BALL_ARMATURE`: without it these light balls gained energy in contact and
  jumped out of even a static cup within 0.3 s (frictionless ones too); with friction 1 they
  stuck to the wall of a cup tilted to 115 degrees;
- the table: a box whose top is `TABLE_TOP` high, in front of the arm;
- the pot: on the table at `POT_CENTER`, inner radius 10 cm, walls 8 cm tall (16 staves).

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
CUP_OFFSET = 0.10  # m from the flange to the cup's base
FLANGE_Z = 0.045  # the flange site's z in link 7 (assets/iiwa14.xml)
BALLS, BALL_RADIUS, BALL_MASS = 4, 0.012, 0.01
BALL_ARMATURE = 1e-3
BALL_FRICTION = (0.5, 0.005, 0.0001)  # sliding, torsional, rolling: a smooth ball
TABLE_TOP = 0.40
TABLE_CENTER, TABLE_HALF = (0.65, 0.0), (0.35, 0.6)
POT_CENTER = (0.6, -0.35)
POT_RADIUS, POT_HEIGHT = 0.10, 0.08
STAVES = 16
CUP_RGBA = (0.8, 0.85, 0.95, 0.7)
POT_RGBA = (0.35, 0.5, 0.35, 1.0)
BALL_RGBA = (0.95, 0.4, 0.1, 1.0)
TABLE_RGBA = (0.55, 0.42, 0.3, 1.0)
# ball offsets in the cup's base plane: a square 3 cm wide (no two balls touch)
BALL_OFFSETS = ((-0.015, -0.015), (0.015, -0.015), (-0.015, 0.015), (0.015, 0.015))


def _add_container(body, prefix: str, radius: float, height: float, rgba, base_z: float = 0.0) -> None:
    """A round container of box staves on a cylindrical base: the base's top at base_z + WALL."""
    body.add_geom(
        name=f"{prefix}_base", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[radius + WALL, WALL / 2, 0], pos=[0, 0, base_z + WALL / 2], rgba=list(rgba),
    )  # fmt: skip
    half_width = (radius + WALL) * math.tan(math.pi / STAVES) + 0.001  # staves overlap at the corners
    for k in range(STAVES):
        angle = 2 * math.pi * k / STAVES
        body.add_geom(
            name=f"{prefix}_stave_{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[WALL / 2, half_width, height / 2],
            pos=[
                (radius + WALL / 2) * math.cos(angle),
                (radius + WALL / 2) * math.sin(angle),
                base_z + WALL + height / 2,
            ],
            quat=[math.cos(angle / 2), 0, 0, math.sin(angle / 2)],
            rgba=list(rgba),
        )


def pour_scene(robot: Robot) -> mujoco.MjSpec:
    """The arm with its cup, the balls, the table and the pot (module docstring)."""
    spec = arm_scene(robot)
    link7 = spec.body("link7")  # the cup's geoms belong to link 7: no contacts with link 6, its parent
    base = FLANGE_Z + CUP_OFFSET
    link7.add_geom(
        name="cup_stem", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.012, CUP_OFFSET / 2, 0],
        pos=[0, 0, FLANGE_Z + CUP_OFFSET / 2], contype=0, conaffinity=0, rgba=list(CUP_RGBA),
    )  # fmt: skip
    _add_container(link7, "cup", CUP_RADIUS, CUP_HEIGHT, CUP_RGBA, base_z=base)
    link7.add_site(name="cup", pos=[0, 0, base], size=[0.005, 0, 0])
    world = spec.worldbody
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[*TABLE_HALF, TABLE_TOP / 2],
        pos=[*TABLE_CENTER, TABLE_TOP / 2], rgba=list(TABLE_RGBA),
    )  # fmt: skip
    pot = world.add_body(name="pot", pos=[*POT_CENTER, TABLE_TOP])
    _add_container(pot, "pot", POT_RADIUS, POT_HEIGHT, POT_RGBA)
    for i in range(BALLS):
        ball = world.add_body(name=f"ball_{i}", pos=[0.0, 0.0, -1.0 - i])  # placed by place_balls_in_cup
        ball.add_freejoint(name=f"ball_{i}")
        ball.joints[0].armature = BALL_ARMATURE
        ball.mass, ball.explicitinertial = BALL_MASS, True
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


def _ball_positions(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    return np.array([data.xpos[model.body(f"ball_{i}").id] for i in range(BALLS)])


def _inside(points: np.ndarray, frame: np.ndarray, radius: float, height: float) -> int:
    local = (points - frame[:3, 3]) @ frame[:3, :3]
    radial = np.linalg.norm(local[:, :2], axis=1)
    return int(np.sum((radial < radius) & (local[:, 2] > 0) & (local[:, 2] < WALL + height)))


def balls_in_cup(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    return _inside(_ball_positions(model, data), cup_pose(model, data), CUP_RADIUS, CUP_HEIGHT)


def balls_in_pot(model: mujoco.MjModel, data: mujoco.MjData) -> int:
    frame = np.eye(4)
    frame[:3, 3] = [*POT_CENTER, TABLE_TOP]
    return _inside(_ball_positions(model, data), frame, POT_RADIUS, POT_HEIGHT)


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
