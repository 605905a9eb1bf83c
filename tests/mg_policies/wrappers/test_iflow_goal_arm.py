"""`IFlowGoal` on the arm tasks: the agent's action offsets the goal pose of a field on SE(2)
(the peg) or SE(3) (the pour)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gymnasium_check_env

from mg_envs.lie import se2
from mg_envs.se2_peg import scene
from mg_policies.iflow import (
    CouplingFlow,
    EuclideanChart,
    SE2Chart,
    StableVectorField,
    load_checkpoint,
    save_checkpoint,
)
from mg_policies.iflow.arm_policy import ArmFieldPolicy
from mg_policies.wrappers import IFlowGoal

ENV_ID = "mg/SE2Peg-v0"


def latent_checkpoint(path, chart, space="task"):
    """The stable field with Φ = identity (a zeroed coupling flow), gain 3, saved as a checkpoint."""
    flow = CouplingFlow(chart.dim)
    for parameter in flow.parameters():
        parameter.data.zero_()
    field = StableVectorField(chart, flow, gain=3.0, learn_gain=False, speed_hidden=0).double()
    save_checkpoint(path, field, {"space": space})
    return str(path)


@pytest.fixture
def checkpoint(tmp_path):
    return latent_checkpoint(tmp_path / "field.pt", SE2Chart(half_extents=(1.5, 1.5)))


def start_before_the_hole(env, backoff: float = 0.3) -> None:
    inner = env.unwrapped
    target = inner.goal_pose.copy()
    target[0, 2] -= backoff
    q, _ = inner.robot.inverse_kinematics(scene.pose_from_se2(target), inner.goal_configuration)
    inner.set_robot_state(q)


def test_spaces_gymnasiums_checker_and_the_recorded_spec(checkpoint):
    env = IFlowGoal(gym.make(ENV_ID), checkpoint=checkpoint, inner_steps=5, max_offset=0.1, max_angle=0.2)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    assert env.observation_space == env.env.observation_space
    rebuilt = gym.make(env.spec)
    assert isinstance(rebuilt, IFlowGoal) and rebuilt.scale.tolist() == [0.1, 0.1, 0.2]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker always notes that a wrapper is not the raw env; that is the point here
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        gymnasium_check_env(env, skip_render_check=True)


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_the_neutral_action_reproduces_the_plain_field_policy_exactly(checkpoint):
    wrapped = IFlowGoal(gym.make(ENV_ID), checkpoint=checkpoint, inner_steps=10)
    plain = gym.make(ENV_ID)
    policy = ArmFieldPolicy(load_checkpoint(checkpoint)[0], plain)
    for env in (wrapped, plain):  # the latent field's straight path from here stays clear of the wall
        env.reset(seed=2)
        start_before_the_hole(env)
    for _ in range(10):
        obs_w, reward_w, *_ = wrapped.step(np.zeros(3, dtype=np.float32))
        for _ in range(10):
            obs_p, reward_p, *_ = plain.step(policy(None))
        np.testing.assert_array_equal(obs_w["observation"], obs_p["observation"])
        assert reward_w == reward_p  # the agent step's reward: its last inner step's


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_an_offset_action_moves_the_goal_pose_in_the_goal_frame(checkpoint):
    env = IFlowGoal(gym.make(ENV_ID), checkpoint=checkpoint, inner_steps=50, max_offset=0.2, max_angle=0.3)
    env.reset(seed=0)
    start_before_the_hole(env)
    action = np.array([-1.0, 0.5, 0.5], dtype=np.float32)  # back from the wall, sideways, turned
    for _ in range(10):
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
    goal = env.unwrapped.goal_pose
    expected = goal @ se2.exp(torch.tensor([-0.2, 0.1, 0.15], dtype=torch.float64)).numpy()
    np.testing.assert_allclose(info["offset_goal"], expected, atol=1e-12)
    np.testing.assert_allclose(env.unwrapped.tip_pose(), expected, atol=2e-3)  # the tip settled there
    assert not info["success"] and not info["collision"]


def test_on_a_moved_wall_the_offset_starts_at_the_demonstrations_goal(checkpoint):
    """The zero action keeps the field's own goal (the unmoved wall's); the action of the
    offset Log(g_nominal⁻¹ g) sends the field to the moved hole's insertion pose g."""
    env = IFlowGoal(
        gym.make(ENV_ID, wall_shift=0.03, wall_turn=0.08), checkpoint=checkpoint, inner_steps=1, max_offset=0.05,
        max_angle=0.1,
    )  # fmt: skip
    env.reset(seed=4)
    inner = env.unwrapped
    assert not np.allclose(inner.goal_pose, inner.nominal_goal_pose, atol=1e-3)
    *_, info = env.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_array_equal(info["offset_goal"], inner.nominal_goal_pose)
    offset = se2.log(torch.from_numpy(np.linalg.inv(inner.nominal_goal_pose) @ inner.goal_pose)).numpy()
    *_, info = env.step((offset / env.scale).astype(np.float32))
    np.testing.assert_allclose(info["offset_goal"], inner.goal_pose, atol=1e-6)  # float32 actions


def test_an_arm_env_needs_a_task_space_checkpoint(tmp_path):
    with pytest.raises(ValueError, match="needs a checkpoint"):
        IFlowGoal(gym.make(ENV_ID))
    robot = gym.make(ENV_ID).unwrapped.robot
    joints = latent_checkpoint(tmp_path / "q.pt", EuclideanChart(half_extents=(robot.q_upper - robot.q_lower)), "joint")
    with pytest.raises(ValueError, match="not 'joint'"):
        IFlowGoal(gym.make(ENV_ID), checkpoint=joints)
    with pytest.raises(ValueError, match="0 < max_angle < pi"):
        IFlowGoal(gym.make(ENV_ID), checkpoint=joints, max_angle=4.0)


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_on_the_pour_an_offset_action_moves_the_cups_goal_in_se3(tmp_path):
    from mg_envs.lie import se3
    from mg_policies.iflow import SE3Chart

    checkpoint = latent_checkpoint(tmp_path / "pour.pt", SE3Chart(half_extents=(1.5, 1.5, 1.5)))
    env = IFlowGoal(gym.make("mg/SE3Pour-v0", start="close"), checkpoint=checkpoint, inner_steps=50, max_offset=0.1)
    assert env.action_space.shape == (6,) and env.scale.tolist() == [0.1] * 3 + [0.5] * 3
    env.reset(seed=1)
    action = np.array([0.0, 0.5, -1.0, -0.4, 0.0, 0.0], dtype=np.float32)  # back along the cup's axis, less tilted
    for _ in range(8):
        _, _, terminated, _, info = env.step(action)
        assert not terminated, info
    u = torch.tensor([0.0, 0.05, -0.1, -0.2, 0.0, 0.0], dtype=torch.float64)
    expected = env.unwrapped.goal_pose @ se3.exp(u).numpy()
    np.testing.assert_allclose(info["offset_goal"], expected, atol=1e-12)
    np.testing.assert_allclose(env.unwrapped.tip_pose(), expected, atol=2e-3)  # the cup settled there


def test_the_arm_wrapper_pickles_and_its_copy_steps_the_same(checkpoint):
    import pickle

    env = IFlowGoal(gym.make(ENV_ID), checkpoint=checkpoint, inner_steps=3)
    env.reset(seed=2)
    copy = pickle.loads(pickle.dumps(env))
    action = np.array([0.4, -0.2, 0.3], dtype=np.float32)
    for _ in range(3):
        first, second = env.step(action)[0], copy.step(action)[0]
        assert all(np.array_equal(first[key], second[key]) for key in first)
