"""The puck-hitting scene (thesis Sec. 4.5.3, Fig. 4.12): the 7-DoF arm with a mallet, a table,
a puck that slides on it and a target region.

Geometry, metres, in the world (= arm base) frame:

- the mallet: a capsule of link 7 along the flange's axis, `MALLET_LENGTH` long from the
  flange, radius `MALLET_RADIUS`; its tip (the site `mallet`, the task's end effector) is the
  centre of the capsule's far end cap, `tip_offset_from_flange()` in the flange frame;
- the table: a box whose top is `TABLE_TOP` high, in front of the arm (`TABLE_CENTER`,
  `TABLE_HALF`); its sliding friction with the puck `PUCK_FRICTION`;
- the puck: a free cylinder (`puck`), radius `PUCK_RADIUS`, 2 cm thick, 100 g, resting on the
  table: struck at 1 m/s it slides about 25 cm;
- the target: a disc drawn on the table (no contacts), radius `TARGET_RADIUS`, moved by the env
  (a mocap body).
"""

from __future__ import annotations

import mujoco
import numpy as np

from mg_envs.core.scene import arm_scene
from mg_envs.robots import Robot

FLANGE_Z = 0.045  # the flange site's z in link 7 (assets/iiwa14.xml)
MALLET_LENGTH, MALLET_RADIUS = 0.15, 0.02
TABLE_TOP = 0.15
TABLE_CENTER, TABLE_HALF = (0.8, 0.0), (0.5, 0.6)
PUCK_RADIUS, PUCK_HALF_HEIGHT, PUCK_MASS = 0.04, 0.01, 0.1
PUCK_FRICTION = (0.2, 0.005, 0.0001)  # sliding, torsional, rolling
TARGET_RADIUS = 0.08
MALLET_RGBA = (0.2, 0.2, 0.25, 1.0)
TABLE_RGBA = (0.35, 0.45, 0.6, 1.0)
PUCK_RGBA = (0.9, 0.15, 0.15, 1.0)
TARGET_RGBA = (0.1, 0.8, 0.2, 0.5)


def tip_offset_from_flange() -> np.ndarray:
    """The mallet tip's 4x4 pose in the flange frame: along the flange's z axis."""
    offset = np.eye(4)
    offset[2, 3] = MALLET_LENGTH - MALLET_RADIUS
    return offset


def puck_hit_scene(robot: Robot) -> mujoco.MjSpec:
    """The arm with its mallet, the table, the puck and the target disc (module docstring)."""
    spec = arm_scene(robot)
    link7 = spec.body("link7")
    start, end = FLANGE_Z, FLANGE_Z + MALLET_LENGTH - MALLET_RADIUS
    link7.add_geom(
        name="mallet", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[MALLET_RADIUS, 0, 0],
        fromto=[0, 0, start, 0, 0, end], rgba=list(MALLET_RGBA),
    )  # fmt: skip
    link7.add_site(name="mallet", pos=[0, 0, end], size=[0.005, 0, 0])
    world = spec.worldbody
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[*TABLE_HALF, TABLE_TOP / 2],
        pos=[*TABLE_CENTER, TABLE_TOP / 2], rgba=list(TABLE_RGBA), friction=list(PUCK_FRICTION),
    )  # fmt: skip
    puck = world.add_body(name="puck", pos=[TABLE_CENTER[0], 0.0, TABLE_TOP + PUCK_HALF_HEIGHT])
    puck.add_freejoint(name="puck")
    puck.mass, puck.explicitinertial = PUCK_MASS, True  # the arm's MJCF does not infer inertias from geoms
    puck.ipos = [0.0, 0.0, 0.0]  # the centre of mass at the puck's centre (unset, it took the body's pos)
    side = PUCK_MASS * (3 * PUCK_RADIUS**2 + (2 * PUCK_HALF_HEIGHT) ** 2) / 12  # a solid cylinder
    puck.inertia = [side, side, PUCK_MASS * PUCK_RADIUS**2 / 2]
    puck.add_geom(
        name="puck", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[PUCK_RADIUS, PUCK_HALF_HEIGHT, 0],
        friction=list(PUCK_FRICTION), rgba=list(PUCK_RGBA),
    )  # fmt: skip
    target = world.add_body(name="target", pos=[1.0, 0.0, TABLE_TOP], mocap=True)
    target.add_geom(
        name="target", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[TARGET_RADIUS, 0.001, 0],
        contype=0, conaffinity=0, rgba=list(TARGET_RGBA),
    )  # fmt: skip
    return spec
