"""Collision-free peg insertions planned in configuration space: the demonstrations' generator.

One demonstration (`InsertionPlanner.plan`) is:

1. **approach**: RRT-Connect (OMPL, `ompl.geometric.RRTConnect`) in the 5-D joint space from the
   start to the pre-insertion configuration (the peg aligned with the hole's axis, its end
   20 cm before the wall), every state keeping `APPROACH_CLEARANCE` (15 cm) from the walls
   and 1 cm between the arm's links by the scene's own MuJoCo model (`scene.clearance_checker`),
   and the peg's heading within 90 degrees of the hole's axis (`MAX_HEADING`),
   so that the demonstrations come to the hole's axis through free space: planned paths run
   along the edge of the free space, and with 1.5 cm they slid along the wall, which the
   fields learnt from them then struck; the search stops after
   a fixed number of collision checks (not of seconds), so its result does not depend on the
   machine's speed;
2. **shortcutting**: `SHORTCUT_ROUNDS` random pairs of points along the path, joined by a straight
   segment wherever that segment is clear (numpy's generator: deterministic);
3. **insertion**: the tip moved along the hole's axis to the insertion pose by inverse kinematics
   at 1 mm steps (a straight line in SE(2)), each step checked 1 mm clear;
4. **smoothing**: Chaikin corner cutting of the approach (while the cut path stays clear);
5. **time parameterisation**: the fastest speed along the path within joint speed
   `MAX_JOINT_SPEED` (half the arm's limit), joint acceleration `MAX_JOINT_ACCELERATION` and a tip
   speed that slows towards the hole (`tip_speed_limit`), from rest to rest, sampled every `dt`.

Every segment check samples the path finely enough that no point of the robot moves more than
a quarter of the clearance between two samples (`SWEEP_RADII`), so a path whose samples keep a
clearance keeps at least half of it everywhere in between. The time-parameterised trajectory
lies on the checked path; its samples are checked once more (1 mm from everything).

OMPL draws its random numbers from one process-wide seed that can be set only before its first
use (`ompl.util.RNG.setSeed`): `plan_insertion` therefore runs in a fresh process per
demonstration (`mg_envs.se2_peg.demos` forks one) and refuses to run where OMPL's generator
has already been used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mg_envs.core.clearance import ClearanceChecker
from mg_envs.robots import Robot
from mg_envs.se2_peg.scene import (
    IK_TOLERANCE,
    PEG_HALF_WIDTH,
    PEG_LENGTH,
    insertion_pose,
    pose_from_se2,
    se2_from_pose,
)

APPROACH_CLEARANCE = 0.15  # m from the walls during RRT-Connect and shortcutting
APPROACH_SELF_CLEARANCE = 0.01  # m between the arm's non-adjacent links, likewise
FINAL_CLEARANCE = 0.001  # m, for the whole executed trajectory (the hole leaves 3 mm per side)
# m the tip stands back from the insertion pose along the axis: the peg's end 20 cm before the wall
PRE_INSERTION_BACKOFF = 0.26
INSERTION_STEP = 0.001  # m between the IK poses of the insertion
PLANNER_CHECK_BUDGET = 3_000_000  # collision checks before RRT-Connect gives up
SHORTCUT_ROUNDS = 200
CHAIKIN_ROUNDS = 3
MAX_JOINT_SPEED = 1.0  # rad/s
MAX_JOINT_ACCELERATION = 4.0  # rad/s^2
MAX_TIP_SPEED = 0.5  # m/s
# rad: the peg's heading stays within 90 degrees of the hole's axis all along (as at the starts), so
# the demonstrations stay well inside the first cover of SE(2)'s chart (|θ| < π); unconstrained,
# RRT-Connect's paths swung the peg round to 3.14 rad
MAX_HEADING = math.pi / 2
# the farthest any point of the robot (the peg's far end) is from each joint's axis, joints 1 ... 5
# being 1.25 ... 0.25 m from the tip site: a joint step Δq moves no point of the robot more than
# SWEEP_RADII · |Δq| metres, nor changes any distance between two of its points by more than that
SWEEP_RADII = np.array([0.25 * k + PEG_LENGTH + PEG_HALF_WIDTH for k in range(5, 0, -1)])


def heading_within(q: np.ndarray) -> bool:
    """Whether the tip's heading, the sum of the planar arm's joint angles (all about +z, heading
    0 at q = 0), is within MAX_HEADING of the hole's axis."""
    return abs(float(np.sum(q))) <= MAX_HEADING


def tip_speed_limit(distance_to_goal: np.ndarray) -> np.ndarray:
    """m/s: 2 cm/s plus twice the distance to the insertion pose, at most 0.5 m/s (a human
    demonstrator slows down before the hole)."""
    return np.minimum(MAX_TIP_SPEED, 0.02 + 2.0 * distance_to_goal)


@dataclass(frozen=True)
class Trajectory:
    """A demonstration: joint positions (T, 5) and the tip's SE(2) poses (T, 3, 3) every dt."""

    configurations: np.ndarray
    poses: np.ndarray
    dt: float


class InsertionPlanner:
    """The planning problem of the peg scene: its checker, goal and pre-insertion configurations."""

    def __init__(self, robot: Robot, checker: ClearanceChecker, goal_configuration: np.ndarray):
        self.robot, self.checker = robot, checker
        self.goal = np.asarray(goal_configuration, dtype=float)
        self.insertion = self._insertion_path()
        self.pre_insertion = self.insertion[0]

    # --- geometry -----------------------------------------------------------------------------
    def _insertion_path(self) -> np.ndarray:
        """Joint configurations from the pre-insertion pose to the goal, the tip on the hole's
        axis every INSERTION_STEP (IK from the goal outwards, so on the goal's branch)."""
        steps = int(round(PRE_INSERTION_BACKOFF / INSERTION_STEP))
        path, q = [self.goal], self.goal
        for k in range(1, steps + 1):
            target = insertion_pose()
            target[0, 2] -= k * INSERTION_STEP  # back along the hole's axis (+x)
            q, residual = self.robot.inverse_kinematics(pose_from_se2(target), q)
            if residual > IK_TOLERANCE:
                raise RuntimeError(f"the insertion line leaves the arm's reach ({residual:.2g} m off)")
            path.append(q)
        path = np.array(path[::-1])
        if not all(self.segment_clear(a, b, FINAL_CLEARANCE) for a, b in zip(path[:-1], path[1:])):
            raise RuntimeError("the insertion line is not clear of the walls")
        return path

    def segment_clear(self, a: np.ndarray, b: np.ndarray, walls: float, links: float | None = None) -> bool:
        """Whether the straight joint-space segment a -> b keeps `walls` from the walls and
        `links` (default `walls`) between the links at samples so close that every point
        between them keeps at least half of that (module docstring, SWEEP_RADII)."""
        if not heading_within(b):  # the heading Σq is linear along the segment: its ends bound it
            return False
        links = walls if links is None else links
        sweep = float(SWEEP_RADII @ np.abs(b - a))  # the most any point moves (or distance changes) along it
        count = max(1, math.ceil(2 * sweep / min(walls, links)))  # between samples: at most a quarter
        return all(self.checker.is_clear(a + (b - a) * (k / count), walls, links) for k in range(1, count + 1))

    # --- the five stages ----------------------------------------------------------------------
    def rrt_connect(self, start: np.ndarray, seed: int) -> np.ndarray | None:
        """Waypoints (n, 5) from `start` to the pre-insertion configuration, or None when the
        search used up its check budget."""
        from ompl import base, geometric, util

        util.setLogLevel(util.LOG_NONE)
        util.RNG.setSeed(seed)
        if util.RNG.getSeed() != seed:
            raise RuntimeError(
                "OMPL's random generator was used before in this process, so its seed cannot be set: "
                "plan each demonstration in a fresh process (mg_envs.se2_peg.demos does)"
            )
        dim = self.robot.nq
        space = base.RealVectorStateSpace(dim)
        bounds = base.RealVectorBounds(dim)
        for i in range(dim):
            bounds.setLow(i, float(self.robot.q_lower[i]))
            bounds.setHigh(i, float(self.robot.q_upper[i]))
        space.setBounds(bounds)
        setup = geometric.SimpleSetup(space)
        checks = [0]
        q = np.zeros(dim)

        def valid(state) -> bool:
            checks[0] += 1
            for i in range(dim):
                q[i] = state[i]
            clear = heading_within(q) and self.checker.is_clear(q, APPROACH_CLEARANCE, APPROACH_SELF_CLEARANCE)
            return bool(clear)  # OMPL needs a Python bool

        setup.setStateValidityChecker(valid)
        info = setup.getSpaceInformation()
        # OMPL spaces its checks by the Euclidean norm, which bounds the sweep by ‖SWEEP_RADII‖·‖Δq‖
        resolution = min(APPROACH_CLEARANCE, APPROACH_SELF_CLEARANCE) / (2 * np.linalg.norm(SWEEP_RADII))
        info.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        setup.setPlanner(geometric.RRTConnect(info))
        start_state, goal_state = space.allocState(), space.allocState()
        for i in range(dim):
            start_state[i], goal_state[i] = float(start[i]), float(self.pre_insertion[i])
        setup.setStartAndGoalStates(start_state, goal_state)
        setup.solve(base.PlannerTerminationCondition(lambda: checks[0] > PLANNER_CHECK_BUDGET))
        if not setup.haveExactSolutionPath():
            return None
        path = setup.getSolutionPath()
        return np.array([[path.getState(k)[i] for i in range(dim)] for k in range(path.getStateCount())])

    def shortcut(self, path: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Join random pairs of points along the path by straight segments where clear."""
        path = np.asarray(path, dtype=float)
        for _ in range(SHORTCUT_ROUNDS):
            if len(path) < 3:
                break
            lengths = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
            s1, s2 = np.sort(rng.uniform(0.0, lengths[-1], 2))
            i1, i2 = np.searchsorted(lengths, [s1, s2], side="right")  # the segments they fall on
            if i1 == i2:
                continue
            a, b = _point_at(path, lengths, s1, i1), _point_at(path, lengths, s2, i2)
            if self.segment_clear(a, b, APPROACH_CLEARANCE, APPROACH_SELF_CLEARANCE):
                path = np.concatenate([path[:i1], [a, b], path[i2:]])
        return _drop_repeats(path)

    def smooth(self, approach: np.ndarray) -> np.ndarray:
        """Chaikin corner cutting of the approach, ends fixed, for as many rounds as the cut path
        keeps half the approach's clearances (what its straight segments guarantee)."""
        for _ in range(CHAIKIN_ROUNDS):
            cut = _chaikin(approach)
            segments = zip(cut[:-1], cut[1:])
            if not all(
                self.segment_clear(a, b, APPROACH_CLEARANCE / 2, APPROACH_SELF_CLEARANCE / 2) for a, b in segments
            ):
                break
            approach = cut
        return approach

    def time_parameterise(self, path: np.ndarray, dt: float) -> np.ndarray:
        """Joint positions every dt along `path`, rest to rest, within the speed limits
        (module docstring)."""
        dense = _resample(path, spacing=0.002)
        tangents = np.gradient(dense, axis=0)
        arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
        ds = np.maximum(np.gradient(arc), 1e-12)
        dq_ds = tangents / ds[:, None]
        tips = np.array([self.robot.fk(q)[:2, 3] for q in dense])
        goal_tip = insertion_pose()[:2, 2]
        tip_per_s = np.linalg.norm(np.gradient(tips, axis=0), axis=1) / ds
        speed = np.minimum(
            MAX_JOINT_SPEED / np.maximum(np.abs(dq_ds).max(axis=1), 1e-9),
            tip_speed_limit(np.linalg.norm(tips - goal_tip, axis=1)) / np.maximum(tip_per_s, 1e-9),
        )
        curvature = np.abs(np.gradient(dq_ds, axis=0) / ds[:, None]).max(axis=1)
        speed = np.minimum(speed, np.sqrt(MAX_JOINT_ACCELERATION / np.maximum(curvature, 1e-9)))
        speed[0] = speed[-1] = 0.0
        path_acceleration = MAX_JOINT_ACCELERATION / np.maximum(np.abs(dq_ds).max(axis=1), 1e-9)
        steps = np.diff(arc)
        for k in range(1, len(speed)):  # forward: accelerate no faster than allowed
            speed[k] = min(speed[k], math.sqrt(speed[k - 1] ** 2 + 2 * path_acceleration[k] * steps[k - 1]))
        for k in range(len(speed) - 2, -1, -1):  # backward: brake in time
            speed[k] = min(speed[k], math.sqrt(speed[k + 1] ** 2 + 2 * path_acceleration[k] * steps[k]))
        times = np.r_[0.0, np.cumsum(2 * steps / np.maximum(speed[:-1] + speed[1:], 1e-9))]
        samples = np.arange(0.0, times[-1], dt)
        trajectory = np.stack([np.interp(samples, times, dense[:, i]) for i in range(dense.shape[1])], axis=1)
        return np.concatenate([trajectory, dense[-1:]])

    def plan(self, start: np.ndarray, seed: int, dt: float) -> Trajectory | None:
        """One demonstration from `start` (module docstring); None if the planner found no path
        within its budget or the final trajectory is not clear."""
        approach = self.rrt_connect(start, seed)
        if approach is None:
            return None
        approach = self.smooth(self.shortcut(approach, np.random.default_rng(seed)))
        configurations = self.time_parameterise(np.concatenate([approach, self.insertion[1:]]), dt)
        if not all(self.checker.is_clear(q, FINAL_CLEARANCE) for q in configurations):
            return None
        poses = np.array([se2_from_pose(self.robot.fk(q)) for q in configurations])
        return Trajectory(configurations, poses, dt)


def _point_at(path: np.ndarray, lengths: np.ndarray, s: float, segment_end: int) -> np.ndarray:
    a, b = path[segment_end - 1], path[min(segment_end, len(path) - 1)]
    span = lengths[min(segment_end, len(path) - 1)] - lengths[segment_end - 1]
    return a + (b - a) * ((s - lengths[segment_end - 1]) / span if span > 0 else 0.0)


def _drop_repeats(path: np.ndarray) -> np.ndarray:
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12]
    return path[keep]


def _chaikin(path: np.ndarray) -> np.ndarray:
    """One round of Chaikin's corner cutting (points at 1/4 and 3/4 of each segment), ends kept."""
    a, b = path[:-1], path[1:]
    inner = np.stack([0.75 * a + 0.25 * b, 0.25 * a + 0.75 * b], axis=1).reshape(-1, path.shape[1])
    return np.concatenate([path[:1], inner[1:-1], path[-1:]])


def _resample(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the polyline at most `spacing` apart (joint-space norm), vertices kept."""
    pieces = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        count = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        pieces.append(a + (b - a) * (np.arange(1, count + 1) / count)[:, None])
    return np.concatenate(pieces)
