"""GraspCost: the action's cost weights and approach preference, the env checkers, a seeded pick,
and its refusal of other envs."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mg_envs  # noqa: F401
from mg_policies.pick.costs import CostWeights
from mg_policies.wrappers import GraspCost, structured_wrapper
from mg_policies.wrappers.grasp_cost import PREFERENCE_WEIGHT, action_weights


def test_the_action_scales_the_weights_by_decades_and_sets_the_preference():
    base = CostWeights()
    weights, preferred = action_weights(np.array([1.0, -1.0, 0.0, 0.0, 0.0, 0.0]))
    assert preferred is None and weights.preference == 0.0
    assert weights.grasp == pytest.approx(10 * base.grasp)
    assert weights.collision == pytest.approx(base.collision / 10) and weights.mug == pytest.approx(base.mug / 10)
    assert weights.smoothness == base.smoothness and weights.limits == base.limits  # limits are kept
    weights, preferred = action_weights(np.array([0.0, 0.0, 0.0, 0.0, 0.0, -1.0]))
    np.testing.assert_allclose(preferred, [0.0, 0.0, -1.0])
    assert weights.preference == pytest.approx(PREFERENCE_WEIGHT / np.sqrt(3.0))


def test_a_preference_from_above_turns_the_planned_approach_down(one_torch_thread):
    env = GraspCost(gym.make("mg/PickClutter-v0"), particles=5)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.array([0, 0, 0, 0, 0, -1], dtype=np.float32))
    assert terminated and info["weights"]["preference"] > 0 and env.plan_seconds > 0
    approach = info["grasp_pose"][:3, 2]  # the palm's z in the mug's frame when the move ended
    assert approach[2] < -0.7, approach


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_graspcost_passes_the_env_checkers_and_is_seeded(one_torch_thread):
    env = structured_wrapper("grasp-cost", gym.make("mg/PickClutter-v0"), particles=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        gymnasium_check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)
    outcomes = []
    for _ in range(2):
        env.reset(seed=4)
        outcomes.append(env.step(np.full(6, 0.3, dtype=np.float32))[4]["grasp_pose"])
    np.testing.assert_array_equal(outcomes[0], outcomes[1])


def test_graspcost_refuses_other_envs_and_bad_actions():
    with pytest.raises(TypeError, match="mg/PickClutter-v0"):
        GraspCost(gym.make("mg/GraspMug-v0"))
    env = GraspCost(gym.make("mg/PickClutter-v0"), particles=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"indices \[2\]"):
        env.step(np.array([0, 0, np.nan, 0, 0, 0], dtype=np.float32))
