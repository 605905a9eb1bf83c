"""The base arm env: computed-torque execution of joint accelerations and velocities, the
velocity limits, divergence handling and state get/set, on the real 7-DoF arm in MuJoCo."""

import gymnasium as gym
import numpy as np
import pytest

from mg_envs.core import ArmEnv, arm_scene
from mg_envs.robots import load_robot

POSTURE = np.array([0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1])


class FreeArm(ArmEnv):
    """The arm alone on the floor: the smallest task the hooks allow."""

    def __init__(self, control="acceleration"):
        robot = load_robot("iiwa14")
        super().__init__(robot, arm_scene(robot).compile(), control=control, control_dt=0.004)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (14,), np.float64)

    def reset_model(self):
        self.set_robot_state(POSTURE)

    def _get_obs(self):
        return np.concatenate([self.q, self.qdot])

    def _get_reward(self, action):
        return 0.0, {}

    def evaluate(self):
        return {"success": False}


def test_acceleration_action_is_executed_by_computed_torque():
    env = FreeArm()
    env.reset(seed=0)
    action = np.array([0.5, -0.3, 0.2, 0.4, -0.6, 0.1, 0.3])
    qdot_before = env.qdot
    env.step(action)
    measured = (env.qdot - qdot_before) / env.control_dt
    np.testing.assert_allclose(measured, action * env.max_joint_acceleration, rtol=0.02, atol=0.05)


def test_velocity_action_reaches_the_commanded_speed_in_one_step():
    env = FreeArm(control="velocity")
    env.reset(seed=0)
    action = np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.05, 0.1])
    env.step(action)
    np.testing.assert_allclose(env.qdot, action * env.robot.velocity_limits, rtol=0.02, atol=0.01)


def test_velocity_limits_hold_under_full_acceleration():
    env = FreeArm()
    env.reset(seed=0)
    peak = np.zeros(7)
    for _ in range(150):
        env.step(np.ones(7))
        peak = np.maximum(peak, np.abs(env.qdot))
    assert np.all(peak <= env.robot.velocity_limits * 1.01)
    assert np.all(peak >= env.robot.velocity_limits * 0.5)  # the limit is reached on most joints


def test_runaway_velocity_ends_the_episode_without_returning_bad_observations():
    env = FreeArm()
    env.reset(seed=0)
    state = env.get_state()
    state["qvel"][3] = 1e4
    env.set_state(**state)
    before = env.get_state()
    obs, _, terminated, _, info = env.step(np.zeros(7))
    assert terminated and info["diverged"]
    assert np.all(np.isfinite(obs))
    np.testing.assert_array_equal(env.get_state()["qpos"], before["qpos"])


def test_state_round_trip_reproduces_the_next_step():
    env = FreeArm()
    env.reset(seed=0)
    env.step(np.full(7, 0.3))
    saved = env.get_state()
    first = env.step(np.full(7, -0.2))[0]
    env.set_state(**saved)
    np.testing.assert_array_equal(env.step(np.full(7, -0.2))[0], first)


def test_bad_arguments_are_rejected():
    robot = load_robot("iiwa14")
    model = arm_scene(robot).compile()
    with pytest.raises(ValueError, match="control must be"):
        FreeArm(control="torque")
    with pytest.raises(ValueError, match="not a multiple of the timestep"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.003)
    with pytest.raises(ValueError, match="max_joint_acceleration must be positive"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.004, max_joint_acceleration=-1.0)
    with pytest.raises(ValueError, match="at least 1 pixel"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.004, render_mode="rgb_array", width=0)
    with pytest.raises(ValueError, match="exceeds the offscreen buffer 1024 x 1024"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.004, render_mode="rgb_array", width=1920)
    with pytest.raises(ValueError, match="expected qpos"):
        env = FreeArm()
        env.set_state(np.zeros(3), np.zeros(7))
