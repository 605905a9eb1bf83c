"""The dif policy of mg/GraspMug-v0 keeps the open gripper out of the mug, and its grasps hold."""

import gymnasium as gym
import numpy as np
import pytest

import mg_envs  # noqa: F401
from mg_envs.grasp_mug.env import reference_pose
from mg_envs.grasp_mug.family import mug_family
from mg_envs.grasp_mug.grasp_check import GraspChecker
from mg_policies.grasp.policy import dif_grasp_policy, outside_the_mug


def test_outside_the_mug_tells_a_gripper_clear_of_the_mug_from_one_through_its_wall():
    mug = mug_family(40, seed=0)[0]
    clear = reference_pose(mug)  # the approach (z) down: the pads 8-12 cm below the palm
    clear[2, 3] = mug.height + 0.15  # the pads 3-7 cm over the rim
    through_wall = clear.copy()
    through_wall[1, 3] = mug.radius - 0.04 - mug.wall_thickness / 2  # a pad over the wall...
    through_wall[2, 3] = mug.height + 0.06  # ... and 2-6 cm down into it
    result = outside_the_mug(np.stack([clear, through_wall]), mug)
    assert result.tolist() == [True, False]
    checker = GraspChecker(mug)
    assert not checker.in_collision(clear) and checker.in_collision(through_wall)  # MuJoCo agrees


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_the_policy_acts_with_a_grasp_outside_the_mug_that_holds_mostly(one_torch_thread):
    env = gym.make("mg/GraspMug-v0")
    policy = dif_grasp_policy(env, seed=0, candidates=16)
    outcomes = []
    for episode in range(6):
        obs, _ = env.reset(seed=episode)
        _, _, _, _, info = env.step(policy(obs))
        assert outside_the_mug(info["pose"][None], env.unwrapped.mug)[0]
        outcomes.append(info["success"])
    assert sum(outcomes) >= 2
