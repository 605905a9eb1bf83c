"""The decoupled baseline: inverse kinematics keeps reachable grasps only, and CHOMP ends at its
goal within the joint limits, clear of what the straight line hits."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import mg_envs  # noqa: F401
from mg_envs.grasp_mug.grasp_check import TCP_OFFSET
from mg_envs.pick_clutter.scene import feasible_rim_grasps, rim_grasps
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.pick.costs import dif_grasp_energy
from mg_policies.pick.decoupled import ChompSettings, chomp, reachable_grasps
from mg_policies.pick.policy import scene_costs


def test_inverse_kinematics_keeps_the_reachable_grasps_only():
    env = gym.make("mg/PickClutter-v0").unwrapped
    env.reset(seed=0)
    layout, mug = env.layout, env.mug
    palms = rim_grasps(mug)
    far = palms[0].copy()
    far[:3, 3] += [2.0, 0.0, 0.0]  # 2 m beyond the mug: out of the arm's reach
    configurations, kept = reachable_grasps(
        env.robot, layout.mug_pose(), np.stack([far, *palms]), np.asarray(layout.start), layout.obstacles
    )
    assert 0 not in kept and len(kept) >= 2
    for q, index in zip(configurations, kept):
        tcp = env.robot.fk(np.r_[q, 0.04, 0.04], "gripper_tcp")
        wanted = layout.mug_pose() @ np.stack([far, *palms])[index]
        np.testing.assert_allclose(tcp[:3, 3], (wanted @ [0, 0, TCP_OFFSET, 1])[:3], atol=2e-3)


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_chomp_ends_at_its_goal_inside_the_limits_and_lowers_the_cost():
    env = gym.make("mg/PickClutter-v0", level="medium").unwrapped
    env.reset(seed=1)
    model, info, _ = load_grasp_dif(shipped_checkpoint())
    costs = scene_costs(env, dif_grasp_energy(model, model.code(0)))
    goals = torch.as_tensor(np.stack([q[:7] for q in feasible_rim_grasps(env.robot, env.layout, env.mug)[:2]]))
    straight, straight_cost = chomp(costs, goals, 12, ChompSettings(iterations=0))
    planned, planned_cost = chomp(costs, goals, 12, ChompSettings(iterations=60))
    torch.testing.assert_close(planned[:, -1], goals)
    assert (planned_cost <= straight_cost + 1e-9).all()
    low, high = torch.as_tensor(env.joint_low), torch.as_tensor(env.joint_high)
    assert ((planned >= low) & (planned <= high)).all()
