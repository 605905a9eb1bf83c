"""`mg/S2VectorField-v0`: geodesic integration, rewards, starts, demonstrations, and the
latent stable field -Log as a controller (`FieldPolicy`)."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import mg_envs  # noqa: F401  (registers the ids)
from mg_envs.lie import s2
from mg_envs.lie.numpy_fast import s2_distance
from mg_envs.s2_field.env import S2VectorFieldEnv
from mg_policies.iflow.policy import FieldPolicy, latent_field

ENV_ID = "mg/S2VectorField-v0"


def random_points(n, seed):
    return s2.random((n,), generator=torch.Generator().manual_seed(seed)).numpy()


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_the_env_stays_on_the_sphere_for_1e5_random_steps():
    env = S2VectorFieldEnv(start="uniform")
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(100_000):
        obs, reward, *_ = env.step(env.action_space.sample())
    x = obs["observation"]
    assert abs(np.linalg.norm(x) - 1.0) < 1e-9 and abs(np.linalg.norm(env.x) - 1.0) < 1e-9
    assert reward == pytest.approx(-s2_distance(x, [0.0, 0.0, 1.0]), abs=1e-15)


def test_a_unit_action_moves_max_speed_dt_along_the_tangent():
    env = S2VectorFieldEnv(dt=0.02, max_speed=3.0)
    env.reset(seed=0, options={"state": [1.0, 0.0, 0.0]})
    obs, *_ = env.step(np.array([0.5, 0.0, 1.0], dtype=np.float32))  # the x part is normal: ignored
    np.testing.assert_allclose(obs["observation"], [np.cos(0.06), 0.0, np.sin(0.06)], atol=1e-15)
    obs, *_ = env.step(np.array([0.0, 7.0, 0.0], dtype=np.float32))  # clipped to 1
    assert s2_distance(obs["observation"], [np.cos(0.06), 0.0, np.sin(0.06)]) == pytest.approx(0.06)


def test_reward_and_success_are_the_geodesic_distance_to_the_goal():
    env = S2VectorFieldEnv(goal=[0.0, 2.0, 0.0], success_tolerance=0.02)
    obs, info = env.reset(seed=0, options={"state": [np.sin(0.015), np.cos(0.015), 0.0]})
    np.testing.assert_array_equal(obs["desired_goal"], [0.0, 1.0, 0.0])
    assert info["distance"] == pytest.approx(0.015) and info["is_success"] and info["success"]
    away = np.array([np.cos(0.015), -np.sin(0.015), 0.0], dtype=np.float32)  # tangent, away from the goal
    obs, reward, terminated, truncated, info = env.step(away)
    assert reward == pytest.approx(-(0.015 + 0.06), abs=1e-7) and not info["is_success"]
    assert not terminated and not truncated
    achieved = random_points(40, 3).reshape(4, 10, 3)
    batch = env.compute_reward(achieved, np.broadcast_to(obs["desired_goal"], achieved.shape), {})
    assert batch.shape == (4, 10)
    for idx in [(0, 0), (2, 7), (3, 9)]:
        assert batch[idx] == -s2_distance(achieved[idx], obs["desired_goal"])
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward


def test_demo_starts_are_near_demonstration_starts_and_uniform_starts_cover_the_sphere():
    env = S2VectorFieldEnv(start="demo", start_noise=0.05)
    starts = env.demonstrations.positions[:, 0]
    firsts = [env.reset(seed=s)[0]["observation"] for s in range(30)]
    gaps = [s2_distance(starts, x).min() for x in firsts]
    assert 0.0 < max(gaps) < 0.05 * 5 and np.mean(gaps) > 0.01
    env = S2VectorFieldEnv(start="uniform")
    points = np.array([env.reset(seed=s)[0]["observation"] for s in range(400)])
    assert np.abs(points.mean(axis=0)).max() < 0.12  # uniform: the mean is near the centre
    assert (points[:, 2] < -0.5).mean() > 0.15  # and the southern cap is visited (area 1/4)


def test_demonstrations_are_exposed_and_follow_the_goal():
    env = gym.make(ENV_ID, goal=[1.0, 0.0, 0.0], shape="Sshape")
    demos = env.unwrapped.demonstrations
    assert demos.positions.shape == (3, 250, 3) and demos.shape == "Sshape"
    np.testing.assert_allclose(demos.positions[:, -1], np.tile([1.0, 0.0, 0.0], (3, 1)), atol=1e-15)
    assert env.spec.max_episode_steps * env.unwrapped.dt >= 3 * demos.positions.shape[1] * demos.dt


def test_user_demonstrations_from_a_file_and_a_list(tmp_path):
    lasa = S2VectorFieldEnv(shape="Angle").demonstrations
    path = tmp_path / "demos.npy"
    np.save(path, lasa.positions[:2])
    env = S2VectorFieldEnv(shape=None, demonstrations=str(path))
    np.testing.assert_allclose(env.demonstrations.positions, lasa.positions[:2], atol=1e-15)
    env = S2VectorFieldEnv(shape=None, demonstrations=lasa.positions[:1].tolist())
    assert env.demonstrations.shape is None and env.demonstrations.positions.shape == (1, 250, 3)
    with pytest.raises(ValueError, match="shape=None"):
        S2VectorFieldEnv(demonstrations=str(path))
    with pytest.raises(ValueError, match="end at the goal"):
        S2VectorFieldEnv(shape=None, demonstrations=str(path), goal=[1.0, 0.0, 0.0])


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="start"):
        S2VectorFieldEnv(start="antipode")
    with pytest.raises(ValueError, match="render_mode"):
        S2VectorFieldEnv(render_mode="ansi")
    with pytest.raises(ValueError, match="valid shapes"):
        S2VectorFieldEnv(shape="Circle")
    with pytest.raises(ValueError, match="must be an integer >= 1, got 0"):
        S2VectorFieldEnv(render_mode="rgb_array", height=0)


@pytest.mark.parametrize("argument", ["max_speed", "start_noise", "dt", "success_tolerance"])
@pytest.mark.parametrize("value", [np.inf, np.nan])
def test_non_finite_numbers_are_rejected(argument, value):
    """inf used to pass the checks and give NaN observations at reset or at the first step."""
    with pytest.raises(ValueError, match=f"{argument}={value}"):
        S2VectorFieldEnv(**{argument: value})


def run_episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    start_distance, reached = info["distance"], False
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        reached |= info["is_success"]
        if terminated or truncated:
            return start_distance, reached, info["distance"]


@pytest.mark.parametrize("start", ["demo", "uniform"])
def test_the_latent_field_reaches_the_goal_within_the_episode(start):
    env = gym.make(ENV_ID, start=start)
    policy = FieldPolicy(latent_field, env)
    for seed in range(3):
        start_distance, reached, final = run_episode(env, policy, seed)
        assert start_distance < np.pi - 1e-3  # not the antipode, where -Log is undefined
        assert reached and final < 1e-3


def test_the_sign_matters_the_opposite_field_runs_away():
    env = gym.make(ENV_ID)
    start_distance, reached, final = run_episode(env, FieldPolicy(lambda x, g: -latent_field(x, g), env), 0)
    assert not reached and final > start_distance


def test_field_policy_keeps_the_direction_and_saturates_at_max_speed():
    env = S2VectorFieldEnv()
    obs, _ = env.reset(seed=0)
    policy = FieldPolicy(lambda x, g: 100.0 * latent_field(x, g), env)
    action = policy(obs)
    assert action.dtype == np.float32 and np.abs(action).max() == pytest.approx(1.0)
    v = latent_field(torch.from_numpy(obs["observation"]), torch.from_numpy(obs["desired_goal"])).numpy()
    cosine = action @ v / (np.linalg.norm(action) * np.linalg.norm(v))
    assert cosine == pytest.approx(1.0, abs=1e-6)
    slow = FieldPolicy(lambda x, g: 1e-3 * latent_field(x, g), env)(obs)
    np.testing.assert_allclose(slow * env.max_speed, 1e-3 * v, rtol=1e-6)
    batch = {k: np.tile(obs[k], (5, 1)) for k in obs}
    assert FieldPolicy(latent_field, env)(batch).shape == (5, 3)
    with pytest.raises(TypeError, match="FieldPolicy"):
        FieldPolicy(latent_field, gym.make("Pendulum-v1"))


def test_rgb_array_frames_show_the_point_moving():
    env = S2VectorFieldEnv(render_mode="rgb_array", width=96, height=96, start="uniform")
    env.reset(seed=1, options={"state": [1.0, -1.0, 0.3]})
    before = env.render()
    env.reset(seed=1, options={"state": [-1.0, 1.0, 0.3]})
    after = env.render()
    assert before.shape == (96, 96, 3) and before.std() > 0
    assert np.abs(before.astype(int) - after.astype(int)).sum() > 0
    env.close()
