"""The peg-in-hole scene (thesis Fig. 3.10): the planar arm holds a peg; a wall has a blind hole.

Geometry, in metres in the world (= arm base) frame; the arm moves in the plane z = 0.1:

- the peg: a capsule 10 cm long and 3 cm thick, fixed to link 5 beyond the tip site along the
  link (its far end 10 cm past the tip); it is part of the robot, so its contacts are the robot's;
- the wall: 20 cm thick, its front face at x = 0.85 from y = -0.8 to y = 1.0, 20 cm tall;
- the hole: in the wall's front face, centred on y = 0.25, 3.6 cm wide (3 mm clearance on each
  side of the peg) and 6 cm deep, its axis along +x; the wall's boxes are `wall_*` geoms.

The wall's boxes and the insertion site belong to the static body `wall`, at the world's origin
as built: `wall_transform` gives the pose of a wall moved and turned about the centre of the
hole's mouth, `place_wall` puts a compiled scene's wall there (the env's varied layouts).

The task's end effector is the arm's `tip` site (the peg's root), its SE(2) pose the 3x3 matrix
[[cos θ, -sin θ, x], [sin θ, cos θ, y], [0, 0, 1]] of the tip's position and heading θ (the
direction of link 5 and the peg). The insertion pose puts the peg's end `INSERTION_GAP` short of
the hole's bottom, heading 0 (into the wall). `goal_configuration` is one joint configuration at
that pose, the least bent (smallest ‖q‖) of collision-free inverse-kinematics solutions.

`draw_start` draws the start configurations of the env and of the demonstrations.
`clearance_checker` measures the robot's clearance to the walls and between its own links
(`mg_envs.core.clearance`): the planner's and the start sampler's check.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from mg_envs.core.clearance import ClearanceChecker
from mg_envs.core.scene import arm_scene
from mg_envs.robots import Robot, load_robot

PEG_LENGTH = 0.10
PEG_HALF_WIDTH = 0.015
WALL_FRONT_X = 0.85
WALL_THICKNESS = 0.20
WALL_Y_RANGE = (-0.8, 1.0)
WALL_HEIGHT = 0.20
HOLE_CENTER_Y = 0.25
HOLE_CLEARANCE = 0.003  # per side
HOLE_DEPTH = 0.06
INSERTION_GAP = 0.002  # the peg's end short of the hole's bottom at the insertion pose
PLANE_Z = 0.1
WALL_RGBA = (0.62, 0.64, 0.68, 1.0)
HOLE_BOTTOM_RGBA = (0.3, 0.31, 0.35, 1.0)  # darker: the hole shows from above
PEG_RGBA = (0.15, 0.4, 0.9, 1.0)
START_SPREAD = 0.8  # rad: start configurations are drawn uniformly within this of the goal configuration
START_MAX_X = WALL_FRONT_X - 0.40  # the start's tip at least 40 cm before the wall's face,
START_MAX_LATERAL = 0.6  # within 60 cm of the hole's axis (in front of the hole, not beside it)
START_MAX_HEADING = math.pi / 2  # and heading at most 90 degrees away from the hole's axis
START_CLEARANCE = 0.15  # m between the robot (peg included) and the walls at the start
START_SELF_CLEARANCE = 0.02  # m between the robot's non-adjacent links at the start
CHECK_MARGIN = 0.2  # contact margin of the checker's copy: clearances up to 20 cm can be asked
IK_TOLERANCE = 1e-5  # m (and rad): an IK solution this close counts as reaching its pose


def hole_half_width() -> float:
    return PEG_HALF_WIDTH + HOLE_CLEARANCE


def se2_matrix(x: float, y: float, heading: float) -> np.ndarray:
    """The 3x3 homogeneous matrix of an SE(2) pose."""
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_from_pose(pose: np.ndarray) -> np.ndarray:
    """The SE(2) matrix of a 4x4 pose in the arm's plane (its x, y and rotation about z)."""
    return se2_matrix(pose[0, 3], pose[1, 3], float(np.arctan2(pose[1, 0], pose[0, 0])))


def pose_from_se2(pose: np.ndarray) -> np.ndarray:
    """The 4x4 pose in the arm's plane (z = PLANE_Z) of an SE(2) matrix: an IK target."""
    target = np.eye(4)
    target[:2, :2], target[:2, 3], target[2, 3] = pose[:2, :2], pose[:2, 2], PLANE_Z
    return target


def insertion_pose() -> np.ndarray:
    """The tip's SE(2) pose with the peg inserted (module docstring)."""
    bottom_x = WALL_FRONT_X + HOLE_DEPTH
    return se2_matrix(bottom_x - INSERTION_GAP - PEG_LENGTH, HOLE_CENTER_Y, 0.0)


def hole_mouth() -> np.ndarray:
    """The centre of the hole's mouth in the plane, (x, y): the point the wall turns about."""
    return np.array([WALL_FRONT_X, HOLE_CENTER_Y])


def wall_transform(shift: np.ndarray, turn: float) -> np.ndarray:
    """The SE(2) matrix that moves the built wall by `shift` (m, x and y) and turns it by `turn`
    (rad) about the centre of the hole's mouth: a point p of the wall goes to R(turn)(p - c) + c
    + shift. The moved wall's insertion pose is this matrix times `insertion_pose()`."""
    mouth = hole_mouth()
    transform = se2_matrix(0.0, 0.0, turn)
    transform[:2, 2] = mouth + np.asarray(shift, dtype=float) - transform[:2, :2] @ mouth
    return transform


def place_wall(model: mujoco.MjModel, transform: np.ndarray) -> None:
    """Put the compiled scene's `wall` body at an SE(2) `transform` (`wall_transform`); the
    data see it at their next `mj_kinematics` (a static body's pose is read from the model)."""
    body = model.body("wall")
    body.pos[:2] = transform[:2, 2]
    heading = math.atan2(transform[1, 0], transform[0, 0])
    body.quat[:] = (math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2))


def _add_box(spec: mujoco.MjSpec, name: str, x: tuple[float, float], y: tuple[float, float], rgba=WALL_RGBA) -> None:
    spec.body("wall").add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(x[1] - x[0]) / 2, (y[1] - y[0]) / 2, WALL_HEIGHT / 2],
        pos=[(x[0] + x[1]) / 2, (y[0] + y[1]) / 2, WALL_HEIGHT / 2],
        rgba=list(rgba),
    )


def peg_scene(robot: Robot) -> mujoco.MjSpec:
    """The arm with its peg on a floor before the wall with the hole (module docstring)."""
    spec = arm_scene(robot)
    # link 1 turns on top of the pedestal, 1 cm above it whatever q: MuJoCo's parent-child filter
    # skips pairs only below a moving parent, and the pedestal is fixed to the world
    spec.add_exclude(bodyname1="link0", bodyname2="link1")
    tip_x = 0.25  # link 5 is 0.25 m long: the tip site's x in its frame
    spec.body("link5").add_geom(
        name="peg",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=[PEG_HALF_WIDTH, 0, 0],
        fromto=[tip_x + PEG_HALF_WIDTH, 0, 0, tip_x + PEG_LENGTH - PEG_HALF_WIDTH, 0, 0],
        rgba=list(PEG_RGBA),
    )
    spec.worldbody.add_body(name="wall")  # static, at the origin: its geoms where the module docstring says
    back = WALL_FRONT_X + WALL_THICKNESS
    hole_low, hole_high = HOLE_CENTER_Y - hole_half_width(), HOLE_CENTER_Y + hole_half_width()
    _add_box(spec, "wall_below_hole", (WALL_FRONT_X, back), (WALL_Y_RANGE[0], hole_low))
    _add_box(spec, "wall_above_hole", (WALL_FRONT_X, back), (hole_high, WALL_Y_RANGE[1]))
    _add_box(spec, "wall_hole_bottom", (WALL_FRONT_X + HOLE_DEPTH, back), (hole_low, hole_high), HOLE_BOTTOM_RGBA)
    spec.body("wall").add_site(
        name="insertion",
        pos=[insertion_pose()[0, 2] + PEG_LENGTH, HOLE_CENTER_Y, PLANE_Z],
        size=[0.006, 0, 0],
        rgba=[0.1, 0.8, 0.2, 0.9],
    )
    return spec


def clearance_checker(model: mujoco.MjModel, qpos_ids: np.ndarray) -> ClearanceChecker:
    """The robot's clearances to the walls (`wall_*` geoms) and between its links, with the
    floor left out (the links pass 7 cm above it: its contacts would only cost time)."""
    return ClearanceChecker(model, qpos_ids, obstacles=("wall_",), ignored=("floor",), margin=CHECK_MARGIN)


def goal_configuration(robot: Robot, checker: ClearanceChecker, attempts: int = 200) -> np.ndarray:
    """The least bent collision-free IK solution at the insertion pose (module docstring), from
    `attempts` initial guesses drawn by a fixed seed: the same configuration on every call."""
    target = pose_from_se2(insertion_pose())
    guesses = np.random.default_rng(0).uniform(-2.0, 2.0, (attempts, robot.nq))
    best = None
    for guess in guesses:
        q, residual = robot.inverse_kinematics(target, guess)
        if residual < IK_TOLERANCE and checker.is_clear(q, 0.0) and (best is None or q @ q < best @ best):
            best = q
    if best is None:
        raise RuntimeError("no collision-free configuration reaches the insertion pose")
    return best


def draw_start(rng: np.random.Generator, robot: Robot, checker: ClearanceChecker, center: np.ndarray) -> np.ndarray:
    """A start configuration drawn with `rng`: joint angles uniform within START_SPREAD of
    `center` (the goal configuration) and the joint limits, redrawn until the start constraints
    hold (`SE2PegEnv`'s docstring, Starting State)."""
    for _ in range(10_000):
        q = np.clip(center + rng.uniform(-START_SPREAD, START_SPREAD, robot.nq), robot.q_lower, robot.q_upper)
        pose = se2_from_pose(robot.fk(q))
        heading = math.atan2(pose[1, 0], pose[0, 0])
        if (
            pose[0, 2] < START_MAX_X
            and abs(pose[1, 2] - HOLE_CENTER_Y) <= START_MAX_LATERAL
            and abs(heading) <= START_MAX_HEADING
            and checker.is_clear(q, START_CLEARANCE, START_SELF_CLEARANCE)
        ):
            return q
    raise RuntimeError("no start configuration found in 10,000 draws")


@functools.cache
def planar_robot_and_goal() -> tuple[Robot, np.ndarray]:
    """The planar arm and its goal configuration, computed once per process (200 IK solves)."""
    robot = load_robot("planar5")
    model = peg_scene(robot).compile()
    checker = clearance_checker(model, qpos_ids(model, robot))
    return robot, goal_configuration(robot, checker)


def qpos_ids(model: mujoco.MjModel, robot: Robot) -> np.ndarray:
    """The qpos addresses of the robot's joints in a compiled scene."""
    return np.array([model.joint(name).qposadr[0] for name in robot.joint_names])
