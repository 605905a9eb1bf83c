"""DirectOSC (thesis Eq. 4.36): the agent's action is the tip's velocity, tracked by OSC."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mg_envs  # noqa: F401
from mg_policies.wrappers import DirectOSC


def make(**kwargs) -> DirectOSC:
    return DirectOSC(gym.make("mg/PuckHit-v0"), **kwargs)


def test_the_tip_moves_at_the_velocity_the_agent_asks_for():
    env = make(inner_steps=10, max_speed=0.5)
    env.reset(seed=0)
    inner = env.unwrapped
    action = np.array([0.4, -0.6, 0.2], dtype=np.float32)  # 0.2, -0.3, 0.1 m/s
    env.step(action)  # the first agent step accelerates
    start = inner.tip_pose()[:3, 3]
    for _ in range(5):
        env.step(action)
    velocity = (inner.tip_pose()[:3, 3] - start) / (5 * 10 * inner.control_dt)
    np.testing.assert_allclose(velocity, 0.5 * action, atol=0.01)
    np.testing.assert_allclose(inner.tip_velocity(), 0.5 * action, atol=0.01)


def test_the_neutral_action_holds_the_tip_still():
    env = make()
    env.reset(seed=1)
    start = env.unwrapped.tip_pose()[:3, 3]
    for _ in range(30):
        _, _, terminated, _, _ = env.step(np.zeros(3, dtype=np.float32))
        assert not terminated
    np.testing.assert_allclose(env.unwrapped.tip_pose()[:3, 3], start, atol=2e-3)


def test_the_checkers_pass_and_the_spec_rebuilds_the_wrapper():
    env = make(inner_steps=5, max_speed=0.8)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    rebuilt = gym.make(env.spec)
    assert isinstance(rebuilt, DirectOSC) and rebuilt.max_speed == 0.8 and rebuilt.inner_steps == 5
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        gymnasium_check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)


def test_bad_uses_are_rejected():
    with pytest.raises(TypeError, match="joint-acceleration control"):
        DirectOSC(gym.make("mg/SE2Peg-v0"))
    with pytest.raises(TypeError, match="action of the arm's joint accelerations"):
        DirectOSC(gym.make("mg/PickClutter-v0"))  # an ArmEnv whose action is a whole trajectory
    with pytest.raises(ValueError, match="max_speed must be a finite number > 0"):
        make(max_speed=0.0)
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.array([np.nan, 0.0, 0.0], dtype=np.float32))
