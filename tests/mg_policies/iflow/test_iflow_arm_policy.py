"""ArmFieldPolicy: a field on the end effector's pose (via OSC) or on the joints drives the peg env."""

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest
import torch

from mg_envs.se2_peg import scene
from mg_policies.iflow import CouplingFlow, EuclideanChart, SE2Chart, StableVectorField, save_checkpoint
from mg_policies.iflow.arm_policy import ArmFieldPolicy, arm_field_policy


def latent_field(chart, gain: float = 3.0) -> StableVectorField:
    """The stable field with Φ = identity (a zeroed coupling flow): x̂̇ = -gain·x̂, straight to the goal."""
    flow = CouplingFlow(chart.dim)
    for parameter in flow.parameters():
        parameter.data.zero_()
    return StableVectorField(chart, flow, gain=gain, learn_gain=False, speed_hidden=0)


@pytest.fixture
def env():
    env = gym.make("mg/SE2Peg-v0")
    env.reset(seed=0)
    return env


def start_before_the_hole(env, backoff: float) -> np.ndarray:
    target = env.unwrapped.goal_pose.copy()
    target[0, 2] -= backoff
    q, residual = env.unwrapped.robot.inverse_kinematics(scene.pose_from_se2(target), env.unwrapped.goal_configuration)
    assert residual < scene.IK_TOLERANCE
    return q


def run(policy, env, steps: int) -> dict:
    for _ in range(steps):
        _, _, terminated, _, info = env.step(policy(None))
        assert not terminated
    return info


def test_task_space_latent_field_inserts_the_peg_through_osc(env):
    env.unwrapped.set_robot_state(start_before_the_hole(env, 0.08))
    policy = ArmFieldPolicy(latent_field(SE2Chart(half_extents=(2.5, 2.5))).double(), env, space="task")
    info = run(policy, env, 300)
    assert info["success"] and not info["collision"]


def test_joint_space_latent_field_reaches_the_goal_configuration(env):
    env.unwrapped.set_robot_state(start_before_the_hole(env, 0.05))
    robot = env.unwrapped.robot
    chart = EuclideanChart(half_extents=(robot.q_upper - robot.q_lower).tolist())
    info = run(ArmFieldPolicy(latent_field(chart).double(), env, space="joint"), env, 300)
    assert info["success"] and not info["collision"]
    np.testing.assert_allclose(env.unwrapped.q, env.unwrapped.goal_configuration, atol=1e-3)


def test_batched_actions_equal_single_ones_and_stay_normalised(env):
    others = [gym.make("mg/SE2Peg-v0") for _ in range(3)]
    for seed, other in enumerate(others):
        other.reset(seed=seed + 1)
    policy = ArmFieldPolicy(latent_field(SE2Chart(half_extents=(2.5, 2.5)), gain=50.0).double(), env)
    batch = policy.actions(others)
    for action, other in zip(batch, others):
        np.testing.assert_allclose(action, ArmFieldPolicy(policy.field, other)(None), rtol=1e-6, atol=1e-7)
    assert np.abs(batch).max() == pytest.approx(1.0)  # a gain of 50 saturates: scaled as a whole


def test_a_bounded_se2_field_is_queried_through_its_compiled_snapshot(env):
    from mg_policies.iflow import BoundedFlow
    from mg_policies.iflow.fast_field import FastSE2Field

    chart = SE2Chart(half_extents=(1.5, 1.5))
    field = StableVectorField(chart, BoundedFlow(chart, steps=5, seed=1)).double().eval()
    policy = ArmFieldPolicy(field, env)
    assert isinstance(policy.fast, FastSE2Field)
    inner = env.unwrapped
    with torch.no_grad():
        twist = field.velocity(torch.from_numpy(inner.tip_pose()), torch.from_numpy(inner.goal_pose)).numpy()
    expected = policy._normalised(policy.osc.joint_velocity(inner.q, twist))
    np.testing.assert_allclose(policy(None), expected, rtol=0, atol=1e-9)


def test_factory_reads_the_space_from_the_checkpoint_and_needs_one(env, tmp_path):
    path = tmp_path / "field.pt"
    save_checkpoint(path, latent_field(SE2Chart(half_extents=(2.5, 2.5))), {"space": "task"})
    policy = arm_field_policy(env, seed=0, checkpoint=str(path))
    assert policy.space == "task" and policy.dtype == torch.float32
    with pytest.raises(ValueError, match="needs a checkpoint"):
        arm_field_policy(env, seed=0)


def test_a_non_arm_env_or_an_unknown_space_is_refused(env):
    field = latent_field(SE2Chart(half_extents=(2.5, 2.5)))
    with pytest.raises(TypeError, match="velocity-controlled arm env"):
        ArmFieldPolicy(field, gym.make("mg/CageReach-v0"))
    with pytest.raises(ValueError, match="space must be one of"):
        ArmFieldPolicy(field, env, space="chart")


def pour_env(**kwargs):
    env = gym.make("mg/SE3Pour-v0", start="close", **kwargs)
    env.reset(seed=5)
    return env


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_an_se3_latent_field_brings_the_cup_to_the_pouring_pose_and_follows_a_moving_pot():
    from mg_policies.iflow import SE3Chart

    env = pour_env(moving_target=True)
    policy = ArmFieldPolicy(latent_field(SE3Chart(half_extents=(1.5, 1.5, 1.5))).double(), env, space="task")
    info = run(policy, env, 600)
    inner = env.unwrapped
    moved = inner.pot_position()
    assert np.linalg.norm(moved - inner._pot_motion.origin) > 0.09  # the pot slid within the 6 s
    assert info["success"] and not info["collision"]
    np.testing.assert_allclose(inner.tip_pose(), inner.goal_pose, atol=2e-3)


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_an_euler_angle_field_reaches_the_pouring_pose_by_position_control():
    from mg_envs.lie.euler import matrix_to_rpy

    env = pour_env()
    chart = EuclideanChart(half_extents=[1.5] * 3 + [2 * np.pi] * 3)
    policy = ArmFieldPolicy(latent_field(chart).double(), env, space="euler")
    start = env.unwrapped.tip_pose()
    info = run(policy, env, 600)
    assert info["success"] and not info["collision"]
    goal = env.unwrapped.goal_pose
    roll_path = matrix_to_rpy(start[:3, :3])[0], matrix_to_rpy(goal[:3, :3])[0]
    assert abs(roll_path[1] - roll_path[0]) > 1.5  # the cup turned over on the way, by its roll


def test_the_euler_angle_space_needs_an_se3_goal(env):
    chart = EuclideanChart(half_extents=[1.0] * 6)
    with pytest.raises(ValueError, match="Euler-angle space needs an SE"):
        ArmFieldPolicy(latent_field(chart).double(), env, space="euler")


def test_the_pouring_cup_keeps_within_its_speed_limits_however_fast_the_field():
    from mg_policies.iflow import SE3Chart

    env = pour_env()
    inner = env.unwrapped
    policy = ArmFieldPolicy(latent_field(SE3Chart(half_extents=(1.5, 1.5, 1.5)), gain=50.0).double(), env)
    linear, angular = inner.tip_speed_limits
    shares = []  # of the limits: the larger of speed / linear and turn rate / angular
    for _ in range(30):
        before = inner.tip_pose()
        env.step(policy(None))
        after = inner.tip_pose()
        speed = np.linalg.norm(after[:3, 3] - before[:3, 3]) / inner.control_dt
        rate = np.linalg.norm(pin.log3(after[:3, :3] @ before[:3, :3].T)) / inner.control_dt
        shares.append(max(speed / linear, rate / angular))
    assert 0.9 < max(shares) < 1.05  # at a limit, not beyond it
