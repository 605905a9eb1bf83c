"""`mg/PuckHit-v0`: the puck's physics on the table, the three rewards, table contacts, success."""

import gymnasium as gym
import numpy as np
import pytest

import mg_envs  # noqa: F401  (registers the ids)
from mg_envs.puck_hit import env as puck_env
from mg_envs.puck_hit import scene
from mg_envs.puck_hit.env import PuckHitEnv


def make(**kwargs) -> PuckHitEnv:
    env = gym.make("mg/PuckHit-v0", **kwargs).unwrapped
    env.reset(seed=0)
    return env


def hold(env: PuckHitEnv, steps: int) -> dict:
    for _ in range(steps):
        _, _, terminated, _, info = env.step(np.zeros(7))
        assert not terminated, info
    return info


def test_the_mallet_tip_of_pinocchio_is_the_simulated_one_and_the_state_is_the_thesis_s():
    env = make()
    site = env.data.site_xpos[env.model.site("mallet").id]
    np.testing.assert_allclose(env.tip_pose()[:3, 3], site, atol=1e-12)
    obs = env._get_obs()["observation"]
    tip, puck = env.tip_pose()[:3, 3], env.puck_position()
    np.testing.assert_allclose(obs[:9], np.concatenate([tip, puck, tip - puck]), atol=1e-15)
    np.testing.assert_allclose(obs[15:], env.target_position(), atol=0)
    assert obs.shape == (18,) and tip[2] - scene.TABLE_TOP == pytest.approx(0.1, abs=0.03)


def test_the_puck_rests_on_the_table_and_a_struck_one_slides_as_friction_says():
    env = make()
    start = env.puck_position()
    hold(env, 500)  # 2 s
    np.testing.assert_allclose(env.puck_position(), start, atol=1e-4)  # at rest: its mass at its centre
    env.data.qvel[env._puck_qvel.start] = 1.0  # struck: 1 m/s along x
    hold(env, 500)
    slide = env.puck_position()[0] - start[0]
    expected = 1.0 / (2 * scene.PUCK_FRICTION[0] * 9.81)  # v² / (2 μ g) = 25 cm
    assert slide == pytest.approx(expected, rel=0.2) and np.linalg.norm(env.puck_velocity()) < 1e-3


@pytest.mark.parametrize("reward", ["r1", "r2", "r3"])
def test_rewards_are_the_distances_and_compute_reward_gives_them_for_any_goals(reward):
    env = make(reward=reward)
    obs, step_reward, _, _, info = env.step(np.zeros(7))
    expected = -info["puck_target_distance"] - (info["tip_puck_distance"] if reward != "r3" else 0.0)
    assert step_reward == pytest.approx(expected, abs=1e-12)
    achieved = np.stack([obs["achieved_goal"]] * 4)
    desired = np.stack([obs["desired_goal"]] * 4)
    desired[1, :3] += [0.3, 0.0, 0.0]
    batch = env.compute_reward(achieved, desired, [{}] * 4)
    assert batch.shape == (4,) and batch[0] == pytest.approx(expected)
    assert batch[1] < batch[0]  # a target farther from the puck


def lower_the_mallet_onto_the_table(env: PuckHitEnv):
    address = env._puck_qpos.start
    env.data.qpos[address : address + 2] = [1.2, 0.5]  # the puck out of the way
    down = np.zeros(7)
    down[1] = 0.3  # the shoulder leans forward: the tip goes down
    for _ in range(400):
        _, reward, terminated, _, info = env.step(down)
        if info["table_contact"]:
            return reward, terminated, info
    raise AssertionError("the mallet never reached the table")


def test_a_table_contact_is_counted_under_r1_and_ends_r2_with_the_penalty():
    _, terminated, info = lower_the_mallet_onto_the_table(make(reward="r1"))
    assert not terminated and info["table_contacts"] >= 1
    reward, terminated, info = lower_the_mallet_onto_the_table(make(reward="r2"))
    expected = puck_env.TABLE_PENALTY - info["puck_target_distance"] - info["tip_puck_distance"]
    assert terminated and reward == pytest.approx(expected) and info["table_contacts"] == 1


def test_a_puck_at_rest_inside_the_target_is_a_success():
    env = make()
    address = env._puck_qpos.start
    env.data.qpos[address : address + 2] = env.target_position()[:2] + [0.03, -0.02]
    info = hold(env, 50)
    assert info["success"] and info["is_success"]


def test_placements_are_seeded_and_inside_their_regions():
    env = gym.make("mg/PuckHit-v0").unwrapped
    first = [env.reset(seed=s)[0]["observation"].copy() for s in range(5)]
    again = [env.reset(seed=s)[0]["observation"].copy() for s in range(5)]
    np.testing.assert_array_equal(first, again)
    for obs in first:
        (x0, x1), (y0, y1) = puck_env.PUCK_REGION
        assert x0 <= obs[3] <= x1 and y0 <= obs[4] <= y1
        (x0, x1), (y0, y1) = puck_env.TARGET_REGION
        assert x0 <= obs[15] <= x1 and y0 <= obs[16] <= y1


def test_an_unknown_reward_is_rejected():
    with pytest.raises(ValueError, match="reward must be one of"):
        PuckHitEnv(reward="r4")


def test_the_scripted_strike_puts_the_puck_on_the_target_without_touching_the_table():
    from mg_policies.arm.strike import puck_strike_policy

    env = gym.make("mg/PuckHit-v0")
    obs, info = env.reset(seed=0)
    policy = puck_strike_policy(env, 0)
    start = info["puck_target_distance"]
    for _ in range(1500):
        obs, _, terminated, _, info = env.step(policy(obs))
        assert not terminated
    assert info["success"] and info["table_contacts"] == 0 and info["puck_target_distance"] < 0.3 * start
