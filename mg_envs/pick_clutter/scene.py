"""Seeded layouts of `mg/PickClutter-v0`: a mug on the table amidst floating obstacles
(thesis Sec. 5.5.2, Fig. 5.6), and the MuJoCo scene of one layout.

The robot (`iiwa14_gripper`: the 7-DoF arm with the parallel-jaw gripper) stands on the
table, its base at the world's origin; the table's top is the plane z = 0. A mug of the
procedural family (`mg_envs.grasp_mug.family`) stands upright on it at `MUG_REGION` with a
random yaw. The obstacles are static spheres floating over the table (the thesis's "flying
obstacles"), by level (`LEVELS`):

- `near` of them around the mug, their surfaces `gap` (a range) from the sphere that bounds
  the mug, at elevations from the table's height to nearly overhead: they block some ways in;
- the rest anywhere over the table between the robot and the mug (`FREE_REGION`);
- none touches the table, the arm at its start, or another obstacle.

A layout is kept only when the pick can be done (`feasible_rim_grasps`): at least
`MIN_FEASIBLE_GRASPS` rim grasps (the open jaw straddling the mug's wall at its rim, approached
from above and tilted outwards, at 16 azimuths) have an inverse-kinematics solution within the
joint limits whose collision spheres clear the obstacles and the table. Each draw is seeded,
and a rejected draw moves to the next, so a seed always gives the same layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mg_envs.core.scene import Obstacle, arm_scene
from mg_envs.grasp_mug.grasp_check import TCP_OFFSET
from mg_envs.grasp_mug.mug import MugShape
from mg_envs.robots import Robot


@dataclass(frozen=True)
class Level:
    """How many obstacles a layout has, how many `near` the mug and their `gap` range (m)."""

    obstacles: int
    near: int
    gap: tuple[float, float]
    radius: tuple[float, float] = (0.04, 0.07)


LEVELS = {
    "easy": Level(obstacles=2, near=1, gap=(0.10, 0.20)),
    "medium": Level(obstacles=4, near=2, gap=(0.06, 0.14)),
    "hard": Level(obstacles=6, near=4, gap=(0.03, 0.09)),
}
MUG_REGION = ((0.5, 0.7), (-0.25, 0.25))  # x, y ranges of the mug's base centre (m)
FREE_REGION = ((0.25, 0.8), (-0.45, 0.45), (0.08, 0.7))  # x, y, z ranges of the other obstacles' centres
START_Q = np.array([0.0, 0.0, 0.0, -1.9, 0.0, 1.2, 0.0])  # the arm's start (the gripper above, open)
START_JITTER = 0.1  # rad: uniform noise on each start joint
START_CLEARANCE = 0.05  # m between an obstacle and the start configuration's spheres
MIN_FEASIBLE_GRASPS = 2
RIM_AZIMUTHS, RIM_TILTS = 16, (0.0, math.pi / 6, math.pi / 3)
GRASP_CLEARANCE = 0.01  # m between the spheres of a feasible grasp and any obstacle or the table
MAX_DRAWS = 200
TCP_IN_PALM = np.eye(4)  # the tool centre point in the palm's frame
TCP_IN_PALM[2, 3] = TCP_OFFSET
TABLE_FROM_JOINT = 2  # pinocchio joint id from which the spheres move over the table


@dataclass(frozen=True)
class Layout:
    """One scene: the mug (its family index, base position, yaw), the obstacles and the arm's
    start configuration (7 joints)."""

    mug_index: int
    mug_position: tuple[float, float, float]
    mug_yaw: float
    obstacles: tuple[Obstacle, ...]
    start: tuple[float, ...]

    def mug_pose(self) -> np.ndarray:
        """H_w^o, the mug's frame (base centre, z up) in the world (4x4)."""
        c, s = math.cos(self.mug_yaw), math.sin(self.mug_yaw)
        pose = np.eye(4)
        pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        pose[:3, 3] = self.mug_position
        return pose


def rim_grasps(mug: MugShape) -> np.ndarray:
    """(RIM_AZIMUTHS · len(RIM_TILTS), 4, 4) palm poses in the mug's frame: the tool centre
    point 1.5 cm below the rim's middle, the jaw closing across the wall (y radial), the
    approach (z) down and tilted outwards by each of `RIM_TILTS`."""
    poses = []
    depth = min(0.015, mug.height / 3)
    for k in range(RIM_AZIMUTHS):
        azimuth = 2 * math.pi * k / RIM_AZIMUTHS
        radial = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
        tangent = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
        tcp = (mug.radius - mug.wall_thickness / 2) * radial + np.array([0.0, 0.0, mug.height - depth])
        for tilt in RIM_TILTS:
            approach = math.cos(tilt) * np.array([0.0, 0.0, -1.0]) + math.sin(tilt) * -radial  # from outside, in
            closing = np.cross(approach, tangent)  # in the plane of the approach and the radius
            pose = np.eye(4)
            pose[:3, :3] = np.stack([tangent, closing, approach], axis=1)
            pose[:3, 3] = tcp - TCP_OFFSET * approach
            poses.append(pose)
    return np.asarray(poses)


def over_table(robot: Robot) -> np.ndarray:
    """(S,) True for the collision spheres that can meet the table: those the arm moves beyond
    its shoulder (the base's and the first link's stand on the table)."""
    return robot.spheres.joint_ids >= TABLE_FROM_JOINT


def spheres_clear(robot: Robot, centers: np.ndarray, obstacles: tuple[Obstacle, ...], margin: float) -> bool:
    """Whether the robot's spheres at centres (S, 3) keep `margin` from every obstacle and, those
    `over_table`, from the table."""
    radii = robot.spheres.radii
    table = over_table(robot)
    if (centers[table, 2] - radii[table] < margin).any():
        return False
    for obstacle in obstacles:
        gaps = np.linalg.norm(centers - np.asarray(obstacle.center), axis=1) - radii - obstacle.radius
        if (gaps < margin).any():
            return False
    return True


def reachable_configurations(
    robot: Robot, mug_pose: np.ndarray, palms: np.ndarray, start, obstacles, tolerance: float, clearance: float
) -> tuple[list[np.ndarray], list[int]]:
    """(configurations (9,: arm, then both fingers open), indices) of the palm poses (N, 4, 4,
    the mug's frame at `mug_pose`) whose inverse kinematics from the arm's `start` (7,) brings
    the tool centre point within `tolerance` of theirs with the robot's spheres `clearance`
    from the obstacles and the table."""
    initial = np.concatenate([start, [0.04, 0.04]])
    configurations, indices = [], []
    for index, palm in enumerate(palms):
        q, error = robot.inverse_kinematics(mug_pose @ palm @ TCP_IN_PALM, initial)
        if error < tolerance and spheres_clear(robot, robot.sphere_centers(q), obstacles, clearance):
            configurations.append(q)
            indices.append(index)
    return configurations, indices


def feasible_rim_grasps(robot: Robot, layout: Layout, mug: MugShape) -> list[np.ndarray]:
    """The arm configurations (9,: arm, then both fingers open) of the rim grasps that can be
    reached clear of the obstacles and the table (module docstring)."""
    palms = rim_grasps(mug)
    return reachable_configurations(
        robot, layout.mug_pose(), palms, layout.start, layout.obstacles, 1e-4, GRASP_CLEARANCE
    )[0]


def _sphere_inside(rng: np.random.Generator, region) -> np.ndarray:
    return np.array([rng.uniform(*bounds) for bounds in region])


def _near_obstacle(rng: np.random.Generator, mug_middle: np.ndarray, bound: float, level: Level) -> Obstacle:
    radius = rng.uniform(*level.radius)
    distance = bound + rng.uniform(*level.gap) + radius
    azimuth, elevation = rng.uniform(0.0, 2 * math.pi), rng.uniform(0.0, math.radians(80.0))
    direction = np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                          math.sin(elevation)])  # fmt: skip
    return Obstacle(tuple(mug_middle + distance * direction), radius)


def _draw(rng: np.random.Generator, level: Level, mug_index: int, mug: MugShape, robot: Robot) -> Layout | None:
    """One candidate layout, or None where its obstacles overlap each other, the table or the
    arm's start."""
    position = (rng.uniform(*MUG_REGION[0]), rng.uniform(*MUG_REGION[1]), 0.0)
    yaw = rng.uniform(-math.pi, math.pi)
    start = START_Q + rng.uniform(-START_JITTER, START_JITTER, size=7)
    middle = np.array([position[0], position[1], mug.height / 2])
    bound = mug.bounding_radius()
    obstacles: list[Obstacle] = []
    for index in range(level.obstacles):
        if index < level.near:
            obstacle = _near_obstacle(rng, middle, bound, level)
        else:
            obstacle = Obstacle(tuple(_sphere_inside(rng, FREE_REGION)), rng.uniform(*level.radius))
            if np.linalg.norm(np.asarray(obstacle.center) - middle) < bound + obstacle.radius + level.gap[0]:
                return None
        center = np.asarray(obstacle.center)
        if center[2] - obstacle.radius < 0.02:
            return None
        if any(np.linalg.norm(center - np.asarray(o.center)) < obstacle.radius + o.radius for o in obstacles):
            return None
        obstacles.append(obstacle)
    start_spheres = robot.sphere_centers(np.concatenate([start, [0.04, 0.04]]))
    if not spheres_clear(robot, start_spheres, tuple(obstacles), START_CLEARANCE):
        return None
    return Layout(mug_index, position, float(yaw), tuple(obstacles), tuple(float(x) for x in start))


def sample_layout(
    rng: np.random.Generator, level: str, mug_indices: list[int], family: list[MugShape], robot: Robot
) -> Layout:
    """A feasible layout of `level` (module docstring) with a mug drawn from `mug_indices`."""
    if level not in LEVELS:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
    for _ in range(MAX_DRAWS):
        mug_index = mug_indices[int(rng.integers(len(mug_indices)))]
        mug = family[mug_index]
        layout = _draw(rng, LEVELS[level], mug_index, mug, robot)
        if layout is not None and len(feasible_rim_grasps(robot, layout, mug)) >= MIN_FEASIBLE_GRASPS:
            return layout
    raise RuntimeError(f"no feasible {level} layout in {MAX_DRAWS} draws")


def pick_scene(robot: Robot, layout: Layout, mug: MugShape) -> mujoco.MjModel:
    """The layout in MuJoCo: the robot, the table (the floor plane, z = 0), the obstacles
    (`obstacle_<i>`) and the mug, a free body (`mug`, geoms `mug_*`) at its pose."""
    spec = arm_scene(robot, list(layout.obstacles))
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, layout.mug_pose()[:3, :3].ravel())
    body = spec.worldbody.add_body(name="mug", pos=list(layout.mug_position), quat=list(quat))
    body.add_freejoint(name="mug")
    mug.add_geoms(body)
    return spec.compile()
