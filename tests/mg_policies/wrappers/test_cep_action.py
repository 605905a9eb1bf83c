"""The CEPAction wrapper: its space, its checks, and that a neutral action is plain CEP."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mg_envs  # noqa: F401
from mg_policies.cep.reach import cep_policy
from mg_policies.wrappers import CEPAction


def test_neutral_action_reproduces_plain_cep():
    inner_steps, agent_steps = 5, 20
    wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=inner_steps)
    obs, _ = wrapped.reset(seed=3)
    for _ in range(agent_steps):
        obs, *_ = wrapped.step(np.zeros(4, dtype=np.float32))
    plain = gym.make("mg/CageReach-v0", scene="one_obstacle")
    plain_obs, _ = plain.reset(seed=3)
    policy = cep_policy(plain, seed=3)
    for _ in range(agent_steps * inner_steps):
        plain_obs, *_ = plain.step(policy(plain_obs))
    np.testing.assert_array_equal(obs["observation"], plain_obs["observation"])


def test_unseeded_resets_draw_new_cep_noise_and_seeded_ones_repeat_it():
    """CEPAction reseeded CEP's sampler with its fixed seed at every unseeded reset, so every
    episode reused the same CEP noise."""
    wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=3)
    wrapped.reset(seed=5)
    seeded = wrapped.controller.generator.get_state()
    wrapped.step(np.zeros(4, dtype=np.float32))
    wrapped.reset()
    assert not np.array_equal(wrapped.controller.generator.get_state(), seeded)
    first = wrapped.step(np.zeros(4, dtype=np.float32))[0]["observation"]
    wrapped.reset()
    assert not np.array_equal(wrapped.step(np.zeros(4, dtype=np.float32))[0]["observation"], first)
    wrapped.reset(seed=5)
    assert np.array_equal(wrapped.controller.generator.get_state(), seeded)


def test_target_offset_moves_where_cep_goes():
    wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=1, offset_range=0.1)
    wrapped.reset(seed=0)
    wrapped.step(np.array([1.0, -1.0, 0.5, 0.0], dtype=np.float32))
    np.testing.assert_allclose(
        wrapped.controller.target_position - wrapped.env.unwrapped.scene.target_position, [0.1, -0.1, 0.05]
    )
    wrapped.step(np.array([0.0, 0.0, 0.0, 1.0], dtype=np.float32))
    assert wrapped.controller.energies.target_metric == pytest.approx(10.0 * wrapped._base_energies.target_metric)


def test_offset_fade_shrinks_the_offset_with_the_distance_to_the_target_and_is_off_by_default():
    actions = [np.array([1.0, -1.0, 0.5, 0.0], dtype=np.float32)] * 30
    targets = {}
    for fade in (None, 0.7):  # the flange comes from 0.89 m to 0.53 m of the target
        wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=5, offset_fade=fade)
        obs, _ = wrapped.reset(seed=0)
        target = wrapped.env.unwrapped.scene.target_position
        targets[fade] = []
        for action in actions:
            distance = np.linalg.norm(obs["achieved_goal"] - target)  # at the agent step's start
            obs, *_ = wrapped.step(action)
            targets[fade].append((distance, wrapped.controller.target_position - target))
    for _, offset in targets[None]:
        np.testing.assert_allclose(offset, [0.1, -0.1, 0.05], rtol=1e-6)
    for distance, offset in targets[0.7]:
        np.testing.assert_allclose(offset, np.array([0.1, -0.1, 0.05]) * min(1.0, distance / 0.7), rtol=1e-6)
    distances = [distance for distance, _ in targets[0.7]]
    assert max(distances) > 0.7 > min(distances)  # the offset as asked, then faded


def test_gymnasium_checker_passes_on_the_wrapped_env():
    wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle", disable_env_checker=True), inner_steps=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker always notes that a wrapper is not the raw env; that is the point here
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(wrapped, skip_render_check=True)


def test_nan_action_and_wrong_env_are_rejected():
    wrapped = CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"))
    wrapped.reset(seed=0)
    with pytest.raises(ValueError, match=r"indices \[3\]"):
        wrapped.step(np.array([0, 0, 0, np.nan], dtype=np.float32))
    with pytest.raises(TypeError, match="CageReach"):
        CEPAction(gym.make("Pendulum-v1"))
