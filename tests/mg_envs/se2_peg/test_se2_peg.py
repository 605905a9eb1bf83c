"""mg/SE2Peg-v0: the scene's geometry, starts, success and collisions in MuJoCo."""

import math

import gymnasium as gym
import numpy as np
import pytest

from mg_envs.core.osc import OperationalSpaceController
from mg_envs.se2_peg import scene
from mg_envs.se2_peg.env import goal_errors, se2_goal_vector
from mg_envs.se2_peg.scene import (
    HOLE_CENTER_Y,
    START_CLEARANCE,
    START_MAX_LATERAL,
    START_MAX_X,
    START_SELF_CLEARANCE,
    START_SPREAD,
)


@pytest.fixture
def env():
    env = gym.make("mg/SE2Peg-v0").unwrapped
    env.reset(seed=0)
    return env


def shifted(pose: np.ndarray, dx: float = 0.0, dy: float = 0.0) -> np.ndarray:
    moved = pose.copy()
    moved[:2, 2] += [dx, dy]
    return moved


def configuration_at(env, pose: np.ndarray) -> np.ndarray:
    q, residual = env.robot.inverse_kinematics(scene.pose_from_se2(pose), env.goal_configuration)
    assert residual < scene.IK_TOLERANCE
    return q


def test_goal_configuration_puts_the_tip_at_the_insertion_pose_and_the_peg_in_the_hole(env):
    np.testing.assert_allclose(scene.se2_from_pose(env.robot.fk(env.goal_configuration)), env.goal_pose, atol=1e-6)
    np.testing.assert_allclose(env.goal_pose[:2, 2], [0.85 + 0.06 - 0.002 - 0.1, 0.25])
    env.set_robot_state(env.goal_configuration)
    info = env.evaluate()
    assert info["success"] and not info["collision"]
    assert 0.0 < env.checker.distance(env.goal_configuration) <= scene.INSERTION_GAP + 1e-6  # the hole's bottom


@pytest.mark.parametrize(("offset", "clear"), [(0.0025, True), (-0.0025, True), (0.0035, False), (-0.0035, False)])
def test_hole_is_three_millimetres_wider_than_the_peg_on_each_side(env, offset, clear):
    q = configuration_at(env, shifted(env.goal_pose, dx=-0.02, dy=offset))  # the peg 4 cm deep in the hole
    assert (env.checker.distance(q) > 0) == clear


def test_starts_keep_their_constraints_and_differ_by_seed(env):
    starts = []
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        x, y, cos, sin = obs["achieved_goal"]
        assert x < START_MAX_X and abs(y - HOLE_CENTER_Y) <= START_MAX_LATERAL
        assert abs(math.atan2(sin, cos)) <= math.pi / 2
        walls, links = env.checker.clearances(env.q)
        assert walls >= START_CLEARANCE and links >= START_SELF_CLEARANCE
        assert np.abs(env.q - env.goal_configuration).max() <= START_SPREAD
        assert not info["collision"] and not info["success"]
        np.testing.assert_array_equal(obs["observation"][5:10], 0.0)  # at rest
        starts.append(env.q)
    assert len({tuple(q) for q in starts}) == 30


def test_osc_along_the_hole_axis_inserts_the_peg_without_contact(env):
    """From 5 cm before the hole's mouth, a twist along the axis brings the peg to the bottom."""
    env.set_robot_state(configuration_at(env, shifted(env.goal_pose, dx=-0.10)))
    osc = OperationalSpaceController(env.robot, task="se2", rest=env.goal_configuration)
    for _ in range(400):
        pose = env.tip_pose()
        error = env.goal_pose[:2, 2] - pose[:2, 2]
        heading = math.atan2(pose[1, 0], pose[0, 0])
        twist = np.array([*np.clip(2.0 * error, -0.1, 0.1), -2.0 * heading])
        _, _, terminated, _, info = env.step(osc.joint_velocity(env.q, twist) / env.robot.velocity_limits)
        assert not terminated
    assert info["success"] and not info["collision"]


def test_peg_pushed_into_the_wall_beside_the_hole_collides_and_ends_the_episode(env):
    env.set_robot_state(configuration_at(env, shifted(env.goal_pose, dx=-0.10, dy=0.03)))
    osc = OperationalSpaceController(env.robot, task="se2", rest=env.goal_configuration)
    steps, terminated = 0, False
    while not terminated and steps < 300:
        _, _, terminated, _, info = env.step(osc.joint_velocity(env.q, np.array([0.1, 0.0, 0.0])) / 2.0)
        steps += 1
    assert terminated and info["collision"] and not info["success"]
    assert 40 <= steps <= 80  # the peg's end was 4 cm from the wall's face, at 0.1 m/s
    assert any("peg" in pair and any(name.startswith("wall_") for name in pair) for pair in env.contacts())


def test_goal_errors_wrap_the_heading_and_batch_like_single_calls():
    a = se2_goal_vector(scene.se2_matrix(0.1, 0.2, 3.1))
    b = se2_goal_vector(scene.se2_matrix(0.1, 0.5, -3.1))
    distance, angle = goal_errors(a, b)
    assert distance == pytest.approx(0.3) and angle == pytest.approx(2 * math.pi - 6.2)
    batch = np.stack([a, b, a])
    distances, angles = goal_errors(batch, b[None])
    np.testing.assert_allclose(distances, [0.3, 0.0, 0.3])
    np.testing.assert_allclose(angles, [2 * math.pi - 6.2, 0.0, 2 * math.pi - 6.2], atol=1e-12)


def test_reward_is_one_at_the_insertion_pose_and_vectorised(env):
    goal = se2_goal_vector(env.goal_pose)
    rewards = env.compute_reward(np.stack([goal, shifted_vector(goal, 0.1)]), goal[None], [{}, {}])
    np.testing.assert_allclose(rewards, [1.0, math.exp(-1.0)])


def shifted_vector(goal: np.ndarray, dx: float) -> np.ndarray:
    moved = goal.copy()
    moved[0] += dx
    return moved
