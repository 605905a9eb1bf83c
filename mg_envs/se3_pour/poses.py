"""The poses of the pouring task: the pouring pose, the goal configuration and the start sets.

All poses are the cup frame's (`scene.cup_pose`: the centre of the cup's base, z along its
axis), 4x4 in the world frame.

- **Upright frames** `upright_frame(azimuth)`: the cup's axis vertical and its x axis (the
  flange's axis, `scene.cup_frame_in_link7`) horizontal at `azimuth` (rad from the world's x).
- **The pouring pose** `pour_pose(pot)`: the upright frame at `POUR_AZIMUTH`, the default
  pot's azimuth seen from the arm's base (the hand reaching out towards the pot), turned by
  `POUR_TILT` (140 degrees) about the flange's axis, the rim's centre `RIM_HEIGHT` above the
  pot's bottom centre (11 cm above the pot's rim). Turned by 120 degrees the cup kept some
  balls (friction); by 135 degrees or more all 4 fell into the pot at any tilt speed from 1 to
  3 s. With a moving pot the pose translates with it (the thesis's LogMap origin at the current
  target); its rotation stays.
- **The goal configuration**: the arm at the pouring pose for the default pot, reached from the
  elbow-up posture `NOMINAL_POSTURE` by resolved rates through the upright pre-pour pose (the
  pouring pose untilted), each refined by inverse kinematics: the same joints on every call.
- **Start sets** (`draw_start`), the cup upright within `START_MAX_TILT` so that it holds its
  balls, the robot `START_CLEARANCE` from the table, the pot, the floor and itself, the arm in
  the goal configuration's status (`arm_status`: the signs of joints 2, 4 and 6, which a
  robot programmer fixes for a task; from another status the field's motion ended with the
  elbow or the wrist turned over and the last joint at its limit before the pour) and able to
  pour from there by resolved rates (`can_pour_from`):
  - `close`: the cup 10-25 cm from the pouring pose's position, heading (the azimuth of its x
    axis) within 45 degrees of the pre-pour pose's;
  - `far`: the cup 45-90 cm from it, any heading;
  - `random`: joint angles uniform over the joint ranges, redrawn until the cup is upright, the
    robot clear, and the cup above the table top by 15 cm;
  - `demo`: the demonstrations' starts, 10-90 cm away, heading within 90 degrees.
  `close`, `far` and `demo` draw the cup's pose in the workspace box `START_BOX` and solve its
  inverse kinematics from the goal configuration and the nominal posture.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from mg_envs.core.clearance import ClearanceChecker
from mg_envs.robots import Robot, load_robot
from mg_envs.se3_pour import scene

POUR_TILT = math.radians(140.0)
RIM_HEIGHT = 0.19  # m above the pot's bottom centre (its rim is 8 cm high)
POUR_LEAD = 0.085  # m: the balls leave along the cup's axis and land this far beyond the rim's centre
DEFAULT_POT = np.array([*scene.POT_CENTER, scene.TABLE_TOP])
POUR_AZIMUTH = math.atan2(DEFAULT_POT[1], DEFAULT_POT[0])  # the default pot's, seen from the base
NOMINAL_POSTURE = np.array([0.0, 0.7, 0.0, -1.4, 0.0, -0.5, 0.0])  # elbow up, flange horizontal
START_SETS = ("close", "far", "random", "demo")
START_MAX_TILT = math.radians(15.0)
START_CLEARANCE = 0.05  # m from the table, the pot and the floor
START_SELF_CLEARANCE = 0.01  # m between non-adjacent links
START_BOX = ((0.15, 0.85), (-0.7, 0.6), (0.6, 1.0))  # m: where start cups are drawn (x, y, z of the base)
START_DISTANCES = {"close": (0.10, 0.25), "far": (0.45, 0.90), "demo": (0.10, 0.90)}
START_HEADINGS = {"close": math.radians(45.0), "far": math.pi, "demo": math.pi / 2}
RANDOM_START_HEIGHT = scene.TABLE_TOP + 0.15
IK_TOLERANCE = 1e-4
RESOLVED_RATE_STEPS = 600
REACHABILITY_STEPS = 300
REACHED = 0.01  # m (and rotation-matrix entries)


def upright_frame(azimuth: float) -> np.ndarray:
    """The 3x3 rotation of an upright cup whose x axis points horizontally at `azimuth`."""
    u = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    return np.column_stack([u, [-u[1], u[0], 0.0], [0.0, 0.0, 1.0]])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    rotation = np.zeros(9)
    quaternion = np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]
    mujoco.mju_quat2Mat(rotation, quaternion)
    return rotation.reshape(3, 3)


def pre_pour_pose(pot: np.ndarray = DEFAULT_POT) -> np.ndarray:
    """The pouring pose untilted: the cup upright where the pouring pose has its base."""
    pose = pour_pose(pot)
    pose[:3, :3] = upright_frame(POUR_AZIMUTH)
    return pose


@functools.cache
def _pour_orientation() -> tuple[np.ndarray, np.ndarray]:
    """(the pouring pose's rotation, the horizontal direction its cup's mouth looks in): the
    same for every pot, computed once (read-only)."""
    upright = upright_frame(POUR_AZIMUTH)
    rotation = _axis_rotation(upright[:, 0], POUR_TILT) @ upright
    axis = rotation[:, 2]
    ahead = np.array([axis[0], axis[1], 0.0]) / math.hypot(axis[0], axis[1])
    rotation.flags.writeable = ahead.flags.writeable = False
    return rotation, ahead


def pour_pose(pot: np.ndarray = DEFAULT_POT) -> np.ndarray:
    """The pouring pose for a pot whose bottom centre is at `pot` (module docstring)."""
    rotation, ahead = _pour_orientation()
    pose = np.eye(4)
    pose[:3, :3] = rotation
    axis = pose[:3, 2]
    rim = np.asarray(pot, dtype=float) + [0.0, 0.0, RIM_HEIGHT] - POUR_LEAD * ahead
    pose[:3, 3] = rim - (scene.CUP_HEIGHT + scene.WALL) * axis
    return pose


def pour_checker(model: mujoco.MjModel, qpos_ids: np.ndarray) -> ClearanceChecker:
    """Clearances to the table, the pot and the floor, and between the links (balls left out)."""
    return ClearanceChecker(model, qpos_ids, obstacles=("table", "pot_", "floor"), ignored=("ball_",))


def resolved_rates(
    robot: Robot, q: np.ndarray, target: np.ndarray, rest: np.ndarray, steps: int = RESOLVED_RATE_STEPS
) -> np.ndarray | None:
    """The joints after `steps` kinematic steps (10 ms) of operational-space control towards the
    cup pose `target`, with `rest` as the null-space posture; None if they left the joint ranges."""
    from mg_envs.core.osc import OperationalSpaceController, twist_towards

    offset = scene.cup_offset_from_flange()
    osc = OperationalSpaceController(robot, "se3", rest=rest, tool_offset=offset)
    q = np.asarray(q, dtype=float).copy()
    for _ in range(steps):
        q = q + 0.01 * osc.joint_velocity(q, twist_towards(robot.fk(q) @ offset, target, 3.0))
        if np.any(q < robot.q_lower) or np.any(q > robot.q_upper):
            return None
    return q


def can_pour_from(robot: Robot, q: np.ndarray) -> bool:
    """Whether resolved rates from q to the pre-pour pose, then to the pouring pose (3 s each,
    the pre-pour and the goal configuration as the postures) stay within the joint ranges and
    end within `REACHED` of the pouring pose: kinematically, the arm can pour from q without
    turning its wrist over (a start on the other wrist branch needs more turn of the last joint
    than its range has)."""
    pre_pour_q, goal_q = pour_configurations()
    q = resolved_rates(robot, q, pre_pour_pose(), pre_pour_q, steps=REACHABILITY_STEPS)
    q = None if q is None else resolved_rates(robot, q, pour_pose(), goal_q, steps=REACHABILITY_STEPS)
    return q is not None and np.abs(robot.fk(q) @ scene.cup_offset_from_flange() - pour_pose()).max() < REACHED


@functools.cache
def pour_configurations() -> tuple[np.ndarray, np.ndarray]:
    """The arm at the pre-pour and at the pouring pose (module docstring), computed once per
    process: the pose path's null-space postures of the demonstrations."""
    robot = load_robot("iiwa14")
    offset_inverse = np.linalg.inv(scene.cup_offset_from_flange())
    configurations = []
    q = NOMINAL_POSTURE
    for target in (pre_pour_pose(), pour_pose()):
        q, error = robot.inverse_kinematics(target @ offset_inverse, resolved_rates(robot, q, target, NOMINAL_POSTURE))
        if error > IK_TOLERANCE:
            raise RuntimeError(f"the pose {target} was not reached (error {error:.2g})")
        configurations.append(q)
    return configurations[0], configurations[1]


def goal_configuration() -> np.ndarray:
    """The arm at the pouring pose for the default pot (module docstring)."""
    return pour_configurations()[1].copy()


def cup_tilt(pose: np.ndarray) -> float:
    """The angle (rad) between the cup's axis and the vertical."""
    return math.acos(min(1.0, max(-1.0, pose[2, 2])))


def heading(pose: np.ndarray) -> float:
    """The azimuth (rad) of the cup's x axis."""
    return math.atan2(pose[1, 0], pose[0, 0])


def _draw_cup_pose(rng: np.random.Generator, kind: str, goal: np.ndarray) -> np.ndarray:
    """An upright cup pose of a start set (module docstring), before its kinematics are checked."""
    low_distance, high_distance = START_DISTANCES[kind]
    while True:
        position = np.array([rng.uniform(*bounds) for bounds in START_BOX])
        if low_distance <= np.linalg.norm(position - goal[:3, 3]) <= high_distance:
            break
    azimuth = POUR_AZIMUTH + rng.uniform(-START_HEADINGS[kind], START_HEADINGS[kind])
    tilt_axis = rng.normal(size=3) * [1.0, 1.0, 0.0]
    tilt_axis /= np.linalg.norm(tilt_axis)
    pose = np.eye(4)
    pose[:3, :3] = _axis_rotation(tilt_axis, rng.uniform(0.0, START_MAX_TILT)) @ upright_frame(azimuth)
    pose[:3, 3] = position
    return pose


def arm_status(q: np.ndarray) -> tuple[bool, bool, bool]:
    """KUKA's configuration status of an arm configuration: the signs of joints 2, 4 and 6
    (shoulder, elbow and wrist branch). Moving continuously, the arm changes it only through a
    singularity, where the joint is 0."""
    return bool(q[1] >= 0), bool(q[3] >= 0), bool(q[5] >= 0)


def _start_is_valid(robot: Robot, checker: ClearanceChecker, q: np.ndarray) -> bool:
    pose = robot.fk(q) @ scene.cup_offset_from_flange()
    return (
        cup_tilt(pose) <= START_MAX_TILT + 1e-6
        and arm_status(q) == arm_status(goal_configuration())
        and checker.is_clear(q, START_CLEARANCE, START_SELF_CLEARANCE)
        and can_pour_from(robot, q)
    )


def draw_start(rng: np.random.Generator, kind: str, robot: Robot, checker: ClearanceChecker) -> np.ndarray:
    """A start configuration of the set `kind` (module docstring), drawn with `rng`."""
    if kind not in START_SETS:
        raise ValueError(f"start must be one of {START_SETS}, got {kind!r}")
    offset_inverse = np.linalg.inv(scene.cup_offset_from_flange())
    guesses = (goal_configuration(), NOMINAL_POSTURE)
    for _ in range(10_000):
        if kind == "random":
            q = rng.uniform(robot.q_lower, robot.q_upper)
            if (robot.fk(q) @ scene.cup_offset_from_flange())[2, 3] < RANDOM_START_HEIGHT:
                continue
            if _start_is_valid(robot, checker, q):
                return q
            continue
        target = _draw_cup_pose(rng, kind, pour_pose()) @ offset_inverse
        for guess in guesses:
            q, error = robot.inverse_kinematics(target, guess)
            if error < IK_TOLERANCE and _start_is_valid(robot, checker, q):
                return q
    raise RuntimeError(f"no {kind!r} start configuration found in 10,000 draws")
