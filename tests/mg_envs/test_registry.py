"""Tests every registered `mg/` id: an env joins this suite by being registered."""

import pickle
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from mg_envs.core.goal_env import GoalEnv
from training.registry import mg_env_ids

ENV_IDS = mg_env_ids()


def env_class(env_id):
    module, _, name = gym.spec(env_id).entry_point.partition(":")
    return getattr(__import__(module, fromlist=[name]), name)


GOAL_ENV_IDS = [env_id for env_id in ENV_IDS if issubclass(env_class(env_id), GoalEnv)]
# random-action steps of the long rollouts: 4000 (gymnasium) and 400 (torchrl), fewer where every
# step is a whole episode of seconds of physics and a new scene (mg/PickClutter-v0: a pick, 6 s)
LONG_ROLLOUT_STEPS = {"mg/PickClutter-v0": 60}
# the long rollouts of the one-step envs (a grasp test or a pick per step) and of the pour (5
# physics steps of a 7-DoF arm and 4 balls per env step) take tens of seconds:
# .ci/run's second pass (`slow`) runs them
SLOW_ROLLOUTS = ("mg/GraspMug-v0", "mg/PickClutter-v0", "mg/SE3Pour-v0")
LONG_ROLLOUT_IDS = [pytest.param(i, marks=pytest.mark.slow) if i in SLOW_ROLLOUTS else i for i in ENV_IDS]


def rollout(env, seed, steps=30):
    """Observations, rewards and flags of `steps` seeded random-action steps."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        trace.append((obs, reward, terminated, truncated))
        if terminated or truncated:
            break
    return trace


def flatten(trace):
    leaves = []
    for item in trace:
        if isinstance(item, dict):
            leaves += [np.asarray(item[k]) for k in sorted(item)]
        elif isinstance(item, tuple):
            leaves += flatten(list(item))
        else:
            leaves.append(np.asarray(item))
    return leaves


def assert_same_trace(a, b):
    leaves_a, leaves_b = flatten(a), flatten(b)
    assert len(leaves_a) == len(leaves_b)
    for x, y in zip(leaves_a, leaves_b):
        np.testing.assert_array_equal(x, y)


def test_registry_is_not_empty():
    assert "mg/CageReach-v0" in ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_entry_point_resolves_to_an_env_class(env_id):
    assert issubclass(env_class(env_id), gym.Env)


CHECKERS = {
    # render modes are checked below: gymnasium's checker would also open a `human` window
    "gymnasium": lambda env: gymnasium_check_env(env, skip_render_check=True),
    "sb3": lambda env: sb3_check_env(env, warn=True),
}


@pytest.mark.parametrize("checker", CHECKERS)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checkers_pass_without_warnings(env_id, checker):
    env = gym.make(env_id, disable_env_checker=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CHECKERS[checker](env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", GOAL_ENV_IDS)
def test_sb3_checker_needs_the_unwrapped_goal_env_as_for_fetchreach(env_id):
    """SB3 2.9.2's check_env calls compute_reward on the env it is given, and gymnasium 1.x
    wrappers (the TimeLimit of gym.make) do not forward it: it fails the same way on
    gymnasium-robotics' FetchReach-v4 (whose unwrapped env then fails SB3's float-reward check,
    which mg's envs pass). Check the unwrapped env, as the test above does. When SB3 fixes
    this, this test fails: drop the note in the README then."""
    with pytest.raises(AttributeError, match="'TimeLimit' object has no attribute 'compute_reward'"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sb3_check_env(gym.make(env_id, disable_env_checker=True), warn=True)


@pytest.mark.parametrize("env_id", LONG_ROLLOUT_IDS)
def test_long_random_rollouts_stay_inside_the_observation_space(env_id):
    """gymnasium's passive checker looks only at the first step; MuJoCo's soft joint limits once
    put ~9 % of CageReach's random-action observations outside its space."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    outside = 0
    for _ in range(LONG_ROLLOUT_STEPS.get(env_id, 4000)):
        outside += not env.observation_space.contains(obs)
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            outside += not env.observation_space.contains(obs)
            obs, _ = env.reset()
    assert outside == 0


@pytest.mark.parametrize("env_id", LONG_ROLLOUT_IDS)
def test_torchrl_rollout_stays_inside_the_specs(env_id):
    from torchrl.envs import GymEnv

    env = GymEnv(env_id)
    env.set_seed(0)
    rollout = env.rollout(LONG_ROLLOUT_STEPS.get(env_id, 400), break_when_any_done=False)
    assert env.full_observation_spec.is_in(rollout["next"].select(*env.full_observation_spec.keys(True, True)))
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_identical_rollouts(env_id):
    first, second = gym.make(env_id), gym.make(env_id)
    assert_same_trace(rollout(first, seed=7), rollout(second, seed=7))
    different = rollout(first, seed=8)
    assert not np.array_equal(flatten(different)[0], flatten(rollout(second, seed=7))[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickled_env_continues_identically(env_id):
    env = gym.make(env_id)
    *_, (_, _, terminated, truncated) = rollout(env, seed=3, steps=5)
    if terminated or truncated:  # a one-step env: pickled at the start of its next episode
        env.reset(seed=4)
    clone = pickle.loads(pickle.dumps(env))
    env.action_space.seed(11)
    actions = [env.action_space.sample() for _ in range(10)]
    for i, action in enumerate(actions):
        step, clone_step = env.step(action), clone.step(action)
        assert_same_trace([step[:4]], [clone_step[:4]])
        if step[2] or step[3]:  # an episode's end (every step of a one-step env): both start the next one
            assert_same_trace([env.reset(seed=20 + i)[0]], [clone.reset(seed=20 + i)[0]])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_render(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (48, 64, 3) and image.dtype == np.uint8
    assert image.std() > 0, "a blank image"
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_action_raises_value_error_naming_entries(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    action[1] = bad
    with pytest.raises(ValueError, match=r"indices \[1\]"):
        env.step(action)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_human_render_without_a_display_raises_instead_of_ending_the_process(env_id, monkeypatch):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        gym.make(env_id, render_mode="human")
    with pytest.warns(UserWarning, match="not in the possible render_modes"):  # gym.make's own check
        with pytest.raises(ValueError, match="render_mode must be one of"):
            gym.make(env_id, render_mode="ansi")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_action_of_the_wrong_size_raises_value_error_naming_the_shape(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    expected = env.action_space.shape
    with pytest.raises(ValueError, match=rf"action must have shape \({expected[0]},\), got \({expected[0] + 1},\)"):
        env.step(np.zeros(expected[0] + 1, dtype=np.float32))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_gym_env_passes_check_env_specs(env_id):
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id)
    check_env_specs(env, seed=0)  # raises if the rollout's data leave the specs
    rollout = env.rollout(5, break_when_any_done=False)  # mg/GraspMug-v0's episodes are one step
    assert rollout.batch_size == (5,) and rollout["action"].shape == (5, *env.action_spec.shape)
    env.close()


@pytest.mark.parametrize("env_id", GOAL_ENV_IDS)
def test_sb3_her_relabels_goals_with_the_envs_vectorised_reward(env_id, one_torch_thread):
    """A GoalEnv's compute_reward must serve SB3's HER: batched, with relabelled goals."""
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make(env_id, max_episode_steps=20)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, learning_starts=40, batch_size=32, seed=0)
    model.learn(60)
    true_goal = env.reset(seed=0)[0]["desired_goal"]
    batch = model.replay_buffer.sample(64)
    achieved = batch.next_observations["achieved_goal"].numpy()
    desired = batch.observations["desired_goal"].numpy()
    assert not np.allclose(desired, true_goal)  # some goals were relabelled with achieved ones
    expected = env.unwrapped.compute_reward(achieved, desired, [{}] * 64)
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0], expected, rtol=1e-5, atol=1e-6)  # stored as float32
