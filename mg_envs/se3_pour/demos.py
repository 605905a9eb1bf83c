"""The pouring demonstrations: human-like pours from seeded starts, checked in the physics, cached.

A demonstration, as a person would show it by guiding the arm (the thesis's 30 kinesthetic
demonstrations), from a start of the `demo` set (`poses.draw_start`: the cup upright 10-90 cm
from the pouring pose, heading within 90 degrees):

1. **transport**: the cup's position follows a cubic Bézier curve from the start up and over to
   the pre-pour pose (its control points lifted 5-20 cm above the start and the pre-pour pose,
   drawn per demonstration), its rotation turns along the geodesic to the upright pre-pour
   rotation, both on one minimum-jerk time scale lasting `distance / speed + angle / turn rate`
   (speed 0.25-0.4 m/s, turn rate 0.8-1.2 rad/s, at least 1.5 s);
2. **late tilt**: the cup turns by the pouring tilt about the flange's axis (`poses`), in 1.2-2 s
   on its own minimum-jerk scale, starting up to 0.4 s before the transport ends;
3. the arm follows this pose path by resolved rates (`mg_envs.core.osc`, feed-forward twist
   plus a proportional correction, the goal configuration as the null-space posture): the
   joint path, every `DT`, within the joint ranges and 2 cm clear of the table, the pot and the
   floor and 1 cm between the links at every sample;
4. **replayed** in `mg/SE3Pour-v0` (joint velocity tracking, then 1.5 s at the pouring pose):
   kept when the robot touched nothing and 3 or more balls ended in the pot.

A start whose demonstration fails a check is replaced by the next attempt's (seed sequence
(seed, i, attempt)), so the set is deterministic for a seed. It is cached (`mg_envs.core.cache`)
under the count, the seed and the hash of this generator's source (this module, `poses`,
`scene`), so editing the generator regenerates it.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from mg_envs.core import cache
from mg_envs.robots import Robot
from mg_envs.se3_pour import poses, scene

DT = 0.01  # s between samples: the env's control step
MAX_ATTEMPTS = 20
MIN_BALLS = 3
PATH_CLEARANCE, PATH_SELF_CLEARANCE = 0.02, 0.01  # m
LIFT = (0.05, 0.20)  # m: the Bézier control points above the start and the pre-pour pose
SPEED, TURN_RATE = (0.25, 0.4), (0.8, 1.2)  # m/s, rad/s
MIN_TRANSPORT = 1.5  # s
TILT_DURATION, TILT_LEAD = (1.2, 2.0), (0.0, 0.4)  # s
TRACKING_GAIN = 5.0  # 1/s: the resolved rates' pose correction and the replay's joint correction
SETTLE = 1.5  # s at the pouring pose in the replay
CONVERGED = 1e-3  # m (and rotation-matrix entries): the joint path ends this close to the pouring pose
MAX_CONVERGENCE = 2.0  # s at most after the pose path


@dataclass(frozen=True)
class PourDemonstrations:
    """Demonstrations i = 0 ... n-1: `configurations[i]` (T_i, 7) joint positions and `poses[i]`
    (T_i, 4, 4) the cup's poses, every `dt` seconds, each from rest to rest at the pouring pose
    `goal_pose` (configuration about `goal_configuration`); `balls[i]` the balls it poured into the
    pot when replayed, `attempts[i]` the attempt that succeeded (0 for the first)."""

    configurations: list[np.ndarray]
    poses: list[np.ndarray]
    dt: float
    goal_pose: np.ndarray
    goal_configuration: np.ndarray
    balls: np.ndarray
    attempts: np.ndarray

    def __len__(self) -> int:
        return len(self.poses)

    def subset(self, count: int) -> PourDemonstrations:
        """The first `count` demonstrations."""
        if not 1 <= count <= len(self):
            raise ValueError(f"count must be in 1 ... {len(self)}, got {count}")
        return PourDemonstrations(
            self.configurations[:count], self.poses[:count], self.dt, self.goal_pose,
            self.goal_configuration, self.balls[:count], self.attempts[:count],
        )  # fmt: skip


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """10 s³ - 15 s⁴ + 6 s⁵ of s clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def _bezier(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The cubic Bézier curve of 4 control points at parameters s, (len(s), 3)."""
    s = s[:, None]
    weights = [(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s), s**3]
    return sum(w * p for w, p in zip(weights, points))


def pose_path(rng: np.random.Generator, start: np.ndarray) -> tuple[np.ndarray, int]:
    """The cup's poses (T, 4, 4) every DT from the start pose to the pouring pose (module
    docstring, steps 1-2), with this demonstration's random choices drawn from `rng`, and the
    index of the first sample of the tilt."""
    pre_pour, goal = poses.pre_pour_pose(), poses.pour_pose()
    lift_start, lift_end = rng.uniform(*LIFT, size=2)
    controls = np.array([
        start[:3, 3], start[:3, 3] + [0, 0, lift_start], pre_pour[:3, 3] + [0, 0, lift_end], pre_pour[:3, 3],
    ])  # fmt: skip
    turn = pin.log3(pre_pour[:3, :3] @ start[:3, :3].T)  # world axes
    length = float(np.sum(np.linalg.norm(np.diff(controls, axis=0), axis=1)))  # bounds the curve's length
    transport = max(MIN_TRANSPORT, length / rng.uniform(*SPEED) + float(np.linalg.norm(turn)) / rng.uniform(*TURN_RATE))
    tilt_duration, lead = rng.uniform(*TILT_DURATION), rng.uniform(*TILT_LEAD)
    tilt_start = transport - lead
    times = np.arange(0.0, tilt_start + tilt_duration + DT / 2, DT)
    s_transport, s_tilt = minimum_jerk(times / transport), minimum_jerk((times - tilt_start) / tilt_duration)
    positions = _bezier(controls, s_transport)
    axis = pre_pour[:3, 0]  # the flange's axis at the pre-pour pose, world
    path = np.tile(np.eye(4), (len(times), 1, 1))
    for k, (a, b) in enumerate(zip(s_transport, s_tilt)):
        path[k, :3, :3] = pin.exp3(b * poses.POUR_TILT * axis) @ pin.exp3(a * turn) @ start[:3, :3]
        path[k, :3, 3] = positions[k]
    path[-1] = goal  # equal up to rounding already
    return path, int(np.argmax(s_tilt > 0.0))


def joint_path(robot: Robot, checker, q_start: np.ndarray, path: np.ndarray, tilt_start: int) -> np.ndarray | None:
    """The arm's joints following the pose path by resolved rates (module docstring, step 3),
    the pre-pour configuration as the null-space posture until the tilt and the goal
    configuration from then on, and then on at the pouring pose until the cup is within
    `CONVERGED` of it: (T', 7), T' >= T. None where they leave the joint ranges or come too
    close to something."""
    from mg_envs.core.osc import OperationalSpaceController, twist_towards

    offset = scene.cup_offset_from_flange()
    controllers = [
        OperationalSpaceController(robot, "se3", rest=rest, tool_offset=offset) for rest in poses.pour_configurations()
    ]
    targets = np.concatenate([path, np.repeat(path[-1:], int(round(MAX_CONVERGENCE / DT)), axis=0)])
    q = np.asarray(q_start, dtype=float).copy()
    joints = [q.copy()]
    for k, (now, following) in enumerate(zip(targets[:-1], targets[1:])):
        pose = robot.fk(q) @ offset
        if k >= len(path) - 1 and np.abs(pose - path[-1]).max() < CONVERGED:
            return np.array(joints)
        feed_forward = twist_towards(now, following, 1.0 / DT)  # (Δp, Log ΔR) / DT, world axes
        osc = controllers[int(k >= tilt_start)]
        q = q + DT * osc.joint_velocity(q, feed_forward + twist_towards(pose, now, TRACKING_GAIN))
        if np.any(q < robot.q_lower) or np.any(q > robot.q_upper):
            return None
        if not checker.is_clear(q, PATH_CLEARANCE, PATH_SELF_CLEARANCE):
            return None
        joints.append(q.copy())
    return None  # not converged


def replay(env, joints: np.ndarray) -> tuple[int, bool]:
    """(balls in the pot, collided) after tracking the joint path in `env` (an `SE3PourEnv`,
    reset) from its first configuration, then holding the last for SETTLE seconds."""
    env.set_robot_state(joints[0])
    scene.place_balls_in_cup(env.model, env.data)
    limits = env.robot.velocity_limits
    targets = np.concatenate([joints[1:], np.repeat(joints[-1:], int(round(SETTLE / DT)), axis=0)])
    q_planned = joints[0]
    for target in targets:
        velocity = (target - q_planned) / DT + TRACKING_GAIN * (q_planned - env.q)
        _, _, terminated, _, info = env.step(velocity / limits)
        if terminated:
            return info["balls_in_pot"], True
        q_planned = target
    return info["balls_in_pot"], info["collision"]


def _attempt(env, seed: int, index: int, attempt: int) -> tuple[np.ndarray, np.ndarray, int] | None:
    rng = np.random.default_rng([seed, index, attempt])
    robot = env.robot
    q_start = poses.draw_start(rng, "demo", robot, env.checker)
    path, tilt_start = pose_path(rng, robot.fk(q_start) @ scene.cup_offset_from_flange())
    joints = joint_path(robot, env.checker, q_start, path, tilt_start)
    if joints is None:
        return None
    path = np.array([robot.fk(q) @ scene.cup_offset_from_flange() for q in joints])  # the poses the arm took
    env.reset(seed=int(rng.integers(2**31)))
    balls, collided = replay(env, joints)
    if collided or balls < MIN_BALLS:
        return None
    return joints, path, balls


def _generate(count: int, seed: int, progress: bool) -> dict[str, np.ndarray]:
    from mg_envs.se3_pour.env import SE3PourEnv

    env = SE3PourEnv(start="demo")
    found = []
    for index in tqdm(range(count), desc="pour demos", disable=not progress):
        for attempt in range(MAX_ATTEMPTS):
            result = _attempt(env, seed, index, attempt)
            if result is not None:
                found.append((*result, attempt))
                break
        else:
            raise RuntimeError(f"no demonstration {index} in {MAX_ATTEMPTS} attempts")
    return {
        "configurations": np.concatenate([joints for joints, _, _, _ in found]),
        "poses": np.concatenate([path for _, path, _, _ in found]),
        "lengths": np.array([len(path) for _, path, _, _ in found]),
        "balls": np.array([balls for _, _, balls, _ in found]),
        "attempts": np.array([attempt for _, _, _, attempt in found]),
    }


def pour_demonstrations(count: int = 30, seed: int = 0, *, progress: bool = True) -> PourDemonstrations:
    """`count` demonstrations for `seed` (module docstring), from the cache when it has them."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    key = {
        "count": int(count), "seed": int(seed), "dt": DT,
        "generator": cache.source_version(scene, poses, sys.modules[__name__]),
    }  # fmt: skip
    arrays = cache.cached_arrays("se3_pour_demos", key, lambda: _generate(count, seed, progress))
    splits = np.cumsum(arrays["lengths"])[:-1]
    return PourDemonstrations(
        configurations=np.split(arrays["configurations"], splits),
        poses=np.split(arrays["poses"], splits),
        dt=DT,
        goal_pose=poses.pour_pose(),
        goal_configuration=poses.goal_configuration(),
        balls=arrays["balls"],
        attempts=arrays["attempts"],
    )
