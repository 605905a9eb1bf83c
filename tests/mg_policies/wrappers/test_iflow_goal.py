"""`IFlowGoal`: the agent moves the attractor of a stable field on S² (here the exact latent
field, Φ = identity)."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import mg_envs  # noqa: F401  (registers the ids)
from mg_envs.lie import s2
from mg_envs.lie.numpy_fast import s2_distance as geodesic_distance
from mg_policies.iflow.policy import FieldPolicy, latent_field
from mg_policies.wrappers import IFlowGoal

ENV_ID = "mg/S2VectorField-v0"


def make(**kwargs):
    return IFlowGoal(gym.make(ENV_ID), **kwargs)  # no checkpoint: the latent field


def test_spaces_and_recorded_arguments():
    env = make(inner_steps=5, max_offset=0.3)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    assert env.observation_space == env.env.observation_space
    assert env._saved_kwargs["inner_steps"] == 5 and env._saved_kwargs["max_offset"] == 0.3


def test_the_neutral_action_reproduces_the_plain_field_policy_exactly():
    wrapped = make(inner_steps=10)
    plain = gym.make(ENV_ID)
    policy = FieldPolicy(latent_field, plain)
    obs_w, _ = wrapped.reset(seed=4)
    obs_p, _ = plain.reset(seed=4)
    for _ in range(30):
        obs_w, reward_w, *_ = wrapped.step(np.zeros(2, dtype=np.float32))
        for _ in range(10):
            obs_p, reward_p, *_ = plain.step(policy(obs_p))
        for key in obs_p:
            np.testing.assert_array_equal(obs_w[key], obs_p[key])
        assert reward_w == reward_p  # the agent step's reward: its last inner step's


@pytest.mark.parametrize("action", [[1.0, 0.0], [-0.6, 0.8], [0.3, -0.5]])
def test_an_offset_action_moves_the_attractor(action):
    env = make(inner_steps=50, max_offset=0.4)
    obs, _ = env.reset(seed=1)
    goal = obs["desired_goal"]
    for _ in range(20):  # 1000 env steps, the episode
        obs, reward, terminated, truncated, info = env.step(np.array(action, dtype=np.float32))
    u = 0.4 * np.array(action)
    expected = s2.exp_coords(torch.from_numpy(goal), torch.from_numpy(u)).numpy()
    np.testing.assert_allclose(info["offset_goal"], expected, atol=1e-15)
    assert geodesic_distance(goal, info["offset_goal"]) == pytest.approx(np.linalg.norm(u))
    assert truncated and not terminated
    # the point settles at the offset goal, not at the true goal; the reward is the true goal's
    assert geodesic_distance(obs["observation"], info["offset_goal"]) < 1e-3
    assert geodesic_distance(obs["observation"], goal) == pytest.approx(np.linalg.norm(u), abs=1e-3)
    assert reward == pytest.approx(-np.linalg.norm(u), rel=1e-3)  # the last inner step's, towards the true goal
    np.testing.assert_array_equal(obs["desired_goal"], goal)


def test_inner_steps_stop_at_the_time_limit():
    env = make(inner_steps=30)
    env.reset(seed=0)
    steps = 0
    while True:
        *_, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert steps == 34 and env.env._elapsed_steps == 1000  # 33 * 30 + 10


def test_bad_actions_and_calls():
    env = make()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"indices \[1\]"):
        env.step(np.array([0.0, np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="max_offset"):
        make(max_offset=4.0)


class WrongActionEnv(gym.Env):
    """A Dict-of-3-vectors observation, like the S² env, but a 2-D action."""

    def __init__(self):
        point = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float64)
        self.observation_space = gym.spaces.Dict({"observation": point, "achieved_goal": point, "desired_goal": point})
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.max_speed = 1.0


def test_unsuitable_inner_envs_raise_type_error():
    with pytest.raises(TypeError, match="Dict observation"):
        IFlowGoal(gym.make("Pendulum-v1"))
    with pytest.raises(TypeError, match="Box\\(3,\\) action"):
        IFlowGoal(WrongActionEnv())


def test_a_callable_is_no_checkpoint():
    with pytest.raises(TypeError, match="checkpoint must be the path of a save_checkpoint file"):
        IFlowGoal(gym.make(ENV_ID), checkpoint=latent_field)


def test_a_fitted_field_from_its_checkpoint_drives_the_point_as_field_policy_does(tmp_path):
    from mg_policies.iflow import BoundedFlow, S2Chart, StableVectorField, save_checkpoint

    field = StableVectorField(S2Chart(), BoundedFlow(S2Chart(), steps=2, hidden=16)).to(torch.float32)
    path = tmp_path / "field.pt"
    save_checkpoint(path, field)
    wrapped = IFlowGoal(gym.make(ENV_ID), checkpoint=path, inner_steps=4)
    plain = gym.make(ENV_ID)
    policy = FieldPolicy(field.velocity, plain, dtype=torch.float32)
    obs_w, _ = wrapped.reset(seed=2)
    obs_p, _ = plain.reset(seed=2)
    for _ in range(5):
        obs_w, *_ = wrapped.step(np.zeros(2, dtype=np.float32))
        for _ in range(4):
            obs_p, *_ = plain.step(policy(obs_p))
    np.testing.assert_array_equal(obs_w["observation"], obs_p["observation"])
    assert wrapped.spec.additional_wrappers[-1].kwargs["checkpoint"] == str(path)
