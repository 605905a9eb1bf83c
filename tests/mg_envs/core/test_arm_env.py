"""The base arm env: computed-torque execution of joint accelerations and velocities, the
velocity limits, divergence handling and state get/set, on the real 7-DoF arm in MuJoCo."""

import mujoco
import numpy as np
import pytest
from support.arm_tasks import JointStateTask

from mg_envs.core import ArmEnv, arm_scene
from mg_envs.robots import load_robot

POSTURE = np.array([0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1])


def FreeArm(control="acceleration"):
    """The arm alone on the floor, at rest at POSTURE."""
    robot = load_robot("iiwa14")
    return JointStateTask(robot, arm_scene(robot).compile(), POSTURE, control=control, control_dt=0.004)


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


@pytest.mark.parametrize(("field", "index", "value"), [("qvel", 2, 1e11), ("qpos", 4, np.nan), ("qvel", 0, np.inf)])
def test_a_state_mujoco_resets_by_itself_is_flagged_as_diverged(field, index, value):
    """MuJoCo resets the simulation on a bad qpos/qvel (|x| > 1e10 or not finite) and raises
    only a warning; without reading it the arm teleported to q = 0 and the episode went on."""
    env = FreeArm()
    env.reset(seed=0)
    env.step(np.full(7, 0.2))
    q_before = env.q
    getattr(env.data, field)[index] = value  # written straight into MuJoCo, as a user or a bug might
    obs, _, terminated, _, info = env.step(np.zeros(7))
    assert terminated and info["diverged"]
    assert np.isfinite(obs).all()
    if np.isfinite(value):  # the state before the step is restored, not MuJoCo's reset state q = 0
        np.testing.assert_array_equal(obs[:7], q_before)


def test_a_diverged_step_does_not_flag_the_next_good_one():
    env = FreeArm()
    env.reset(seed=0)
    env.data.qvel[1] = 1e11
    assert env.step(np.zeros(7))[4]["diverged"]
    env.reset(seed=0)
    assert not env.step(np.zeros(7))[4]["diverged"]
    env.set_robot_state(POSTURE)  # MuJoCo's warning counters are not reset here, only the state
    assert not env.step(np.zeros(7))[4]["diverged"]


def test_set_state_rejects_non_finite_values():
    env = FreeArm()
    env.reset(seed=0)
    state = env.get_state()
    state["qvel"][5] = np.nan
    with pytest.raises(ValueError, match=r"qvel has non-finite entries at indices \[5\]"):
        env.set_state(**state)
    with pytest.raises(ValueError, match=r"q has non-finite entries at indices \[0\]"):
        env.set_robot_state(np.r_[np.inf, POSTURE[1:]])


def test_joints_brake_ahead_of_their_limits_and_keep_their_speed_limits():
    """Random actions struck the soft joint limits, whose impulse threw other joints to 1.7x their
    velocity limits and the joint itself 0.04 rad past its range."""
    env = FreeArm()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    limits, robot = env.robot.velocity_limits, env.robot
    speed, overshoot, at_limit = np.zeros(7), np.zeros(7), 0
    for _ in range(6000):
        env.step(rng.uniform(-1, 1, 7))
        if env.robot_in_contact():  # a contact's impulse is physics the controller does not see
            continue
        speed = np.maximum(speed, np.abs(env.qdot) / limits)
        overshoot = np.maximum(overshoot, np.maximum(env.q - robot.q_upper, robot.q_lower - env.q))
        at_limit += int(np.any(np.minimum(robot.q_upper - env.q, env.q - robot.q_lower) < 0.05))
    assert speed.max() <= 1.001, speed
    assert overshoot.max() < 1e-3, overshoot
    assert at_limit > 100  # the random walk did press the joints against their limits


def test_render_after_close_opens_the_renderer_again():
    robot = load_robot("iiwa14")
    env = ArmEnv(robot, arm_scene(robot).compile(), "acceleration", 0.004, render_mode="rgb_array", width=32, height=24)
    first = env.render()
    env.close()
    assert env.render().shape == first.shape == (24, 32, 3)
    env.close()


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
    with pytest.raises(ValueError, match="must be an integer >= 1, got 0"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.004, render_mode="rgb_array", width=0)
    with pytest.raises(ValueError, match="exceeds the offscreen buffer 1024 x 1024"):
        ArmEnv(robot, model, control="acceleration", control_dt=0.004, render_mode="rgb_array", width=1920)
    spec = arm_scene(robot)
    spec.actuators[2].ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE  # MuJoCo then clips nothing
    with pytest.raises(ValueError, match=r"the motors of arm joints \('j3',\)|\['j3'\] have no ctrlrange"):
        ArmEnv(robot, spec.compile(), control="acceleration", control_dt=0.004)
    with pytest.raises(ValueError, match="expected qpos"):
        env = FreeArm()
        env.set_state(np.zeros(3), np.zeros(7))
