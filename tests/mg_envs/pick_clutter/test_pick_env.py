"""mg/PickClutter-v0: seeded feasible layouts, the action ↔ waypoints mapping, a pick by
inverse kinematics that lifts the mug, contacts counted, and the cubic reference."""

import gymnasium as gym
import numpy as np
import pytest

import mg_envs  # noqa: F401
from mg_envs.grasp_mug.family import is_held_out
from mg_envs.pick_clutter.env import WAYPOINTS, action_to_waypoints, cubic_reference, waypoints_to_action
from mg_envs.pick_clutter.scene import LEVELS, MIN_FEASIBLE_GRASPS, feasible_rim_grasps, spheres_clear


def pick_by_inverse_kinematics(env):
    """Waypoints to the first feasible rim grasp: straight in joint space to a pre-grasp 8 cm
    back along the approach, then onto the grasp."""
    grasp = feasible_rim_grasps(env.robot, env.layout, env.mug)[0]
    tcp = env.robot.fk(grasp, "gripper_tcp")
    before = tcp.copy()
    before[:3, 3] -= 0.08 * tcp[:3, 2]
    q_before, _ = env.robot.inverse_kinematics(before, grasp)
    start = np.asarray(env.layout.start)
    approach = [start + (q_before[:7] - start) * (k + 1) / (WAYPOINTS - 3) for k in range(WAYPOINTS - 3)]
    waypoints = approach + [q_before[:7] + (grasp[:7] - q_before[:7]) * f for f in (0.5, 1.0, 1.0)]
    return waypoints_to_action(np.asarray(waypoints), env.joint_low, env.joint_high)


@pytest.mark.parametrize("level", list(LEVELS))
def test_layouts_are_seeded_feasible_and_clear_of_the_start(level):
    env = gym.make("mg/PickClutter-v0", level=level).unwrapped
    first, _ = env.reset(seed=5)
    layout = env.layout
    assert len(layout.obstacles) == LEVELS[level].obstacles and not is_held_out(layout.mug_index)
    assert len(feasible_rim_grasps(env.robot, layout, env.mug)) >= MIN_FEASIBLE_GRASPS
    start = np.concatenate([layout.start, [0.04, 0.04]])
    assert spheres_clear(env.robot, env.robot.sphere_centers(start), layout.obstacles, 0.0)
    again, _ = env.reset(seed=5)
    np.testing.assert_array_equal(first, again)
    other, _ = env.reset(seed=6)
    assert not np.array_equal(first, other)


def test_action_and_waypoints_map_onto_each_other():
    env = gym.make("mg/PickClutter-v0").unwrapped
    action = np.random.default_rng(0).uniform(-1, 1, WAYPOINTS * 7).astype(np.float32)
    waypoints = action_to_waypoints(action, env.joint_low, env.joint_high)
    assert waypoints.shape == (WAYPOINTS, 7)
    assert (waypoints >= env.joint_low).all() and (waypoints <= env.joint_high).all()
    np.testing.assert_allclose(waypoints_to_action(waypoints, env.joint_low, env.joint_high), action, atol=1e-6)


def test_the_cubic_starts_and_ends_at_rest_through_every_waypoint():
    rng = np.random.default_rng(1)
    start, waypoints = rng.normal(size=3), rng.normal(size=(4, 3))
    q, qd, _ = cubic_reference(start, waypoints, 2.0, 0.0)
    np.testing.assert_allclose(q, start)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    for k, waypoint in enumerate(waypoints):
        np.testing.assert_allclose(cubic_reference(start, waypoints, 2.0, 0.5 * (k + 1))[0], waypoint, atol=1e-12)
    np.testing.assert_allclose(cubic_reference(start, waypoints, 2.0, 2.0)[1], 0.0, atol=1e-12)
    h = 1e-6  # the velocity is the position's derivative
    numeric = cubic_reference(start, waypoints, 2.0, 0.7 + h)[0] - cubic_reference(start, waypoints, 2.0, 0.7 - h)[0]
    np.testing.assert_allclose(cubic_reference(start, waypoints, 2.0, 0.7)[1], numeric / (2 * h), atol=1e-6)


def test_a_pick_by_inverse_kinematics_lifts_the_mug_and_the_open_hand_does_not():
    env = gym.make("mg/PickClutter-v0").unwrapped
    env.reset(seed=0)
    action = pick_by_inverse_kinematics(env)
    _, reward, terminated, _, info = env.step(action)
    assert terminated and reward == 1.0 and info["success"]
    assert info["mug_height"] > 0.10 and info["obstacle_contacts"] == 0 and info["table_contacts"] == 0
    assert info["tracking_error"] < 0.05
    env.reset(seed=0)
    above = action_to_waypoints(action, env.joint_low, env.joint_high)
    above[-3:] = above[-4]  # stop at the pre-grasp: the fingers close on nothing
    _, reward, _, _, info = env.step(waypoints_to_action(above, env.joint_low, env.joint_high))
    assert reward == 0.0 and not info["success"] and abs(info["mug_height"]) < 0.01


def test_contacts_with_an_obstacle_are_counted():
    env = gym.make("mg/PickClutter-v0").unwrapped
    env.reset(seed=0)
    obstacle = env.layout.obstacles[0]
    # the tool centre point driven through the first obstacle's centre
    target = np.eye(4)
    target[:3, :3] = env.robot.fk(np.r_[env.layout.start, 0.04, 0.04], "gripper_tcp")[:3, :3]
    target[:3, 3] = obstacle.center
    q, _ = env.robot.inverse_kinematics(target, np.r_[env.layout.start, 0.04, 0.04], position_only=True)
    _, _, _, _, info = env.step(waypoints_to_action(np.tile(q[:7], (WAYPOINTS, 1)), env.joint_low, env.joint_high))
    assert info["obstacle_contacts"] > 0 and not info["success"]


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="level must be one of"):
        gym.make("mg/PickClutter-v0", level="extreme")
    with pytest.raises(ValueError, match="mugs must be one of"):
        gym.make("mg/PickClutter-v0", mugs="some")
