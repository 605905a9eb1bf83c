"""`mg/SE3Pour-v0`: its poses, start sets, collisions, pushes and the moving pot."""

import gymnasium as gym
import numpy as np
import pytest

import mg_envs  # noqa: F401  (registers the ids)
from mg_envs.se3_pour import events, poses, scene
from mg_envs.se3_pour.env import SE3PourEnv, goal_errors, pose_goal_vector


def make(**kwargs) -> SE3PourEnv:
    return gym.make("mg/SE3Pour-v0", **kwargs).unwrapped


def hold_still(env: SE3PourEnv, steps: int) -> dict:
    for _ in range(steps):
        _, _, terminated, _, info = env.step(np.zeros(7))
        assert not terminated, info
    return info


def test_the_cup_pose_of_pinocchio_is_the_simulated_one():
    env = make()
    env.reset(seed=0)
    np.testing.assert_allclose(env.tip_pose(), scene.cup_pose(env.model, env.data), atol=1e-12)


def test_the_goal_configuration_holds_the_cup_at_the_pouring_pose_clear_of_everything():
    env = make()
    env.reset(seed=0)
    env.set_robot_state(env.goal_configuration)
    np.testing.assert_allclose(env.tip_pose(), env.goal_pose, atol=1e-6)
    assert np.degrees(poses.cup_tilt(env.goal_pose)) == pytest.approx(140.0)
    axis = env.goal_pose[:3, 2]
    rim = env.goal_pose[:3, 3] + (scene.CUP_HEIGHT + scene.WALL) * axis
    lead = (poses.DEFAULT_POT + [0, 0, poses.RIM_HEIGHT] - rim) @ axis  # > 0: the rim set back from the mouth's way
    assert np.linalg.norm(rim[:2] - poses.DEFAULT_POT[:2]) == pytest.approx(poses.POUR_LEAD) and lead > 0
    assert rim[2] == pytest.approx(poses.DEFAULT_POT[2] + poses.RIM_HEIGHT)
    assert env.checker.clearances(env.goal_configuration)[0] > 0.05
    assert env.evaluate()["success"]


def test_the_pouring_pose_translates_with_the_pot():
    moved = poses.DEFAULT_POT + [0.1, -0.05, 0.0]
    difference = poses.pour_pose(moved) - poses.pour_pose()
    np.testing.assert_allclose(difference[:3, 3], [0.1, -0.05, 0.0], atol=1e-12)
    np.testing.assert_array_equal(difference[:3, :3], 0.0)


@pytest.mark.parametrize(
    ("start", "low", "high"),
    [("close", 0.10, 0.25), ("far", 0.45, 0.90), pytest.param("random", 0.0, 3.0, marks=pytest.mark.slow)],
)
def test_starts_hold_an_upright_cup_of_four_balls_at_their_distance(start, low, high):
    env = make(start=start)
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        distance, _ = goal_errors(obs["achieved_goal"], obs["desired_goal"])
        assert low <= distance <= high
        assert np.degrees(poses.cup_tilt(env.tip_pose())) <= 15.0 + 1e-6
        assert info["balls_in_cup"] == 4 and not info["collision"]
        assert env.checker.is_clear(env.q, poses.START_CLEARANCE, poses.START_SELF_CLEARANCE)
        assert poses.can_pour_from(env.robot, env.q)
    if start == "random":
        assert env.tip_pose()[2, 3] >= poses.RANDOM_START_HEIGHT


def test_an_arm_holding_still_keeps_its_balls_and_the_reward_is_the_goal_distance():
    env = make(start="far")
    env.reset(seed=1)
    info = hold_still(env, 200)
    assert info["balls_in_cup"] == 4 and info["balls_in_pot"] == 0
    _, reward, _, _, info = env.step(np.zeros(7))
    assert reward == pytest.approx(np.exp(-info["distance"] / 0.1 - info["angle"]))


def test_lowering_the_cup_into_the_pot_is_a_collision_that_ends_the_episode():
    env = make(start="close")
    env.reset(seed=2)
    env.set_robot_state(poses.pour_configurations()[0])
    scene.place_balls_in_cup(env.model, env.data)
    down = np.zeros(7)
    down[1] = 0.5  # the shoulder leans forward: the cup goes down onto the pot below it
    for _ in range(300):
        _, _, terminated, _, info = env.step(down)
        if terminated:
            break
    assert terminated and info["collision"]
    assert any(name.startswith(("table", "pot_")) for pair in env.contacts() for name in pair)


def test_pushes_move_the_arm_off_where_it_holds_still_and_replay_with_the_seed():
    def drift(disturbance: bool, seed: int) -> float:
        env = make(start="close", disturbance=disturbance)
        env.reset(seed=seed)
        start = env.tip_pose()[:3, 3]
        hold_still(env, 500)
        return float(np.linalg.norm(env.tip_pose()[:3, 3] - start)), env._pulses

    still, _ = drift(False, 3)
    pushed, pulses = drift(True, 3)
    assert pushed > still + 0.02  # 250 N pulses move the cup by centimetres
    assert len(pulses.pulses) >= 2 and all(np.linalg.norm(p.force) == pytest.approx(250.0) for p in pulses.pulses)
    _, again = drift(True, 3)
    assert again.pulses[0].start == pulses.pulses[0].start


def test_the_moving_pot_slides_once_and_the_goal_follows_it():
    env = make(start="close", moving_target=True)
    obs, _ = env.reset(seed=4)
    motion = env._pot_motion
    np.testing.assert_array_equal(obs["observation"][26:29], poses.DEFAULT_POT)
    for _ in range(int((motion.start_time + events.MOVE_DURATION) / env.control_dt) + 2):
        obs, *_ = env.step(np.zeros(7))
    pot = obs["observation"][26:29]
    np.testing.assert_allclose(pot, motion.target, atol=1e-12)
    assert events.MOVE_DISTANCE[0] <= np.linalg.norm(pot - poses.DEFAULT_POT) <= events.MOVE_DISTANCE[1]
    np.testing.assert_allclose(obs["desired_goal"], pose_goal_vector(poses.pour_pose(pot)), atol=1e-12)
    np.testing.assert_allclose(scene.pot_position(env.model, env.data), pot)


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="start must be one of"):
        SE3PourEnv(start="middle")
    with pytest.raises(TypeError, match="disturbance must be a bool"):
        SE3PourEnv(disturbance="yes")


def test_a_start_on_the_other_wrist_branch_cannot_pour():
    robot = SE3PourEnv().robot
    q = poses.pour_configurations()[0].copy()
    flipped = q + [0, 0, 0, 0, -np.pi, 0, np.pi]
    flipped[5] = -q[5]  # the same flange pose: joint 5 half a turn, joint 6 mirrored, joint 7 half a turn
    np.testing.assert_allclose(robot.fk(flipped), robot.fk(q), atol=1e-9)
    assert poses.can_pour_from(robot, q) and not poses.can_pour_from(robot, flipped)
