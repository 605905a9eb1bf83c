"""mg/SE2Peg-v0 with a per-episode layout (`wall_shift`, `wall_turn`): the wall, its hole and the
goal move together, in the physics and in the checker, and the agent sees where."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mg_envs.se2_peg import scene
from mg_envs.se2_peg.env import se2_goal_vector

LAYOUT = {"wall_shift": 0.03, "wall_turn": math.radians(5)}


@pytest.fixture
def env():
    return gym.make("mg/SE2Peg-v0", **LAYOUT).unwrapped


def configuration_at(env, pose: np.ndarray) -> np.ndarray:
    q, residual = env.robot.inverse_kinematics(scene.pose_from_se2(pose), env.goal_configuration)
    assert residual < scene.IK_TOLERANCE
    return q


def lateral_offset(env) -> float:
    """How far the moved hole's axis passes beside the unmoved insertion point (m)."""
    goal, nominal = env.goal_pose, env.nominal_goal_pose
    return float((np.linalg.inv(goal) @ nominal)[1, 2])


def test_the_layout_is_drawn_per_episode_within_its_range_and_repeats_under_a_seed(env):
    layouts = []
    for seed in range(20):
        env.reset(seed=seed)
        shift = env.wall_pose @ np.r_[scene.hole_mouth(), 1.0]  # where the mouth's centre went
        assert np.abs(shift[:2] - scene.hole_mouth()).max() <= LAYOUT["wall_shift"] + 1e-12
        assert abs(math.atan2(env.wall_pose[1, 0], env.wall_pose[0, 0])) <= LAYOUT["wall_turn"]
        layouts.append(env.wall_pose.copy())
    env.reset(seed=3)
    np.testing.assert_array_equal(env.wall_pose, layouts[3])
    assert len({pose.tobytes() for pose in layouts}) == 20


def test_goal_hole_and_observation_move_with_the_wall(env):
    obs, _ = env.reset(seed=1)
    np.testing.assert_allclose(env.goal_pose, env.wall_pose @ scene.insertion_pose(), atol=1e-15)
    np.testing.assert_array_equal(env.nominal_goal_pose, scene.insertion_pose())
    np.testing.assert_array_equal(obs["desired_goal"], se2_goal_vector(env.goal_pose))
    np.testing.assert_array_equal(obs["observation"][14:], se2_goal_vector(env.hole_pose()))
    # the insertion pose sits on the hole's axis, the peg's length short of the bottom
    in_hole = np.linalg.inv(env.hole_pose()) @ env.goal_pose
    depth = scene.HOLE_DEPTH - scene.INSERTION_GAP - scene.PEG_LENGTH
    np.testing.assert_allclose(in_hole[:2, 2], [depth, 0.0], atol=1e-12)
    assert env.observation_space["observation"].shape == (18,)
    assert gym.make("mg/SE2Peg-v0").observation_space["observation"].shape == (14,)


def test_the_peg_goes_into_the_moved_hole_and_hits_the_wall_at_the_unmoved_one(env):
    seed = next(s for s in range(50) if env.reset(seed=s) and abs(lateral_offset(env)) > 0.01)
    env.reset(seed=seed)
    env.set_robot_state(configuration_at(env, env.goal_pose))
    info = env.evaluate()
    assert info["success"] and not info["collision"]
    assert 0.0 < env.checker.distance(env.q) <= scene.INSERTION_GAP + 1e-6  # the moved hole's bottom
    env.reset(seed=seed)
    env.set_robot_state(configuration_at(env, env.nominal_goal_pose))
    assert env.checker.distance(env.q) < 0.0  # the peg inside the wall beside the moved hole
    assert any("peg" in pair and any(name.startswith("wall_") for name in pair) for pair in env.contacts())


def test_starts_keep_their_clearance_to_the_moved_wall(env):
    for seed in range(10):
        env.reset(seed=seed)
        walls, _ = env.checker.clearances(env.q)
        assert walls >= scene.START_CLEARANCE
        assert not env.evaluate()["collision"]


def test_gymnasiums_checker_and_observations_inside_the_space_over_random_rollouts():
    env = gym.make("mg/SE2Peg-v0", **LAYOUT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for _ in range(300):
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            obs, _ = env.reset()


@pytest.mark.parametrize("kwargs", [{"wall_shift": -0.01}, {"wall_shift": 0.2}, {"wall_turn": 0.5}])
def test_a_layout_range_out_of_bounds_is_refused(kwargs):
    with pytest.raises(ValueError, match="wall_shift"):
        gym.make("mg/SE2Peg-v0", **kwargs)
