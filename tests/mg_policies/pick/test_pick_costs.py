"""The smooth prior (Eq. 2.2), the trajectory costs' gradients against finite differences, the
costs' behaviour on constructed cases, and a planned pick that lifts the mug."""

import gymnasium as gym
import numpy as np
import pytest
import torch

import mg_envs  # noqa: F401
from mg_envs.pick_clutter.env import action_to_waypoints
from mg_envs.pick_clutter.scene import feasible_rim_grasps
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.pick.costs import classifier_grasp_energy, dif_grasp_energy
from mg_policies.pick.optimise import PlanSettings
from mg_policies.pick.policy import PickPlanner, joint_dif_policy, scene_costs
from mg_policies.pick.prior import acceleration_cost, acceleration_matrix, smooth_samples


def test_the_prior_is_the_gaussian_of_the_acceleration_matrix():
    A = acceleration_matrix(5)
    np.testing.assert_array_equal(A[3].numpy(), [0, 1, -2, 1, 0])  # q_{t-2} − 2 q_{t-1} + q_t
    np.testing.assert_array_equal(A[0].numpy(), [1, 0, 0, 0, 0])  # the start at rest before q_1
    start = torch.tensor([0.3, -0.2], dtype=torch.float64)
    samples = smooth_samples(start, 5, 40000, 0.1, torch.Generator().manual_seed(0))
    deviation = (samples - start)[..., 0]
    expected = 0.01 * torch.linalg.inv(A.T @ A)
    torch.testing.assert_close(torch.cov(deviation.T), expected, rtol=0.05, atol=2e-4)
    tau = samples[:3]
    by_matrix = 0.5 * ((A @ (tau - start)) ** 2).sum(dim=(-2, -1))
    torch.testing.assert_close(acceleration_cost(tau, start), by_matrix)


@pytest.fixture(scope="module")
def scene():
    env = gym.make("mg/PickClutter-v0", level="medium").unwrapped
    env.reset(seed=2)
    model, info, _ = load_grasp_dif(shipped_checkpoint())
    code = model.code(list(info["training_mugs"]).index(env.layout.mug_index))
    return env, scene_costs(env, dif_grasp_energy(model.double(), code))


def test_the_cost_gradient_agrees_with_finite_differences(scene):
    env, costs = scene
    generator = torch.Generator().manual_seed(1)
    grasp = torch.as_tensor(feasible_rim_grasps(env.robot, env.layout, env.mug)[0][:7])
    towards = torch.linspace(0, 1, 12, dtype=torch.float64)[:, None] * (grasp - costs.start)
    # from the start to a rim grasp and around it: the grasp, mug, obstacle and approach costs act
    trajectories = smooth_samples(costs.start, 12, 3, 0.05, generator) + towards
    active = {name for name, cost in costs.costs(trajectories, 0.3).items() if (cost > 0).any()}
    assert {"grasp", "approach", "smoothness", "collision", "mug", "speed"} <= active, active
    trajectories = trajectories.requires_grad_(True)
    total = costs.total(trajectories, 0.3).sum()
    (gradient,) = torch.autograd.grad(total, trajectories)
    direction = torch.randn(trajectories.shape, generator=generator, dtype=torch.float64)
    h = 1e-6
    with torch.no_grad():
        numeric = (
            costs.total(trajectories + h * direction, 0.3).sum() - costs.total(trajectories - h * direction, 0.3).sum()
        ) / (2 * h)
    torch.testing.assert_close((gradient * direction).sum(), numeric, rtol=1e-5, atol=1e-6)


def test_each_cost_rises_where_it_should(scene):
    env, costs = scene
    start = costs.start
    resting = start.expand(1, 12, 7).clone()
    at_rest = costs.costs(resting, 1e-3)
    assert at_rest["smoothness"] == 0 and at_rest["limits"] == 0 and at_rest["speed"] == 0
    assert at_rest["collision"] == 0  # the layout keeps the obstacles off the start
    assert at_rest["reach"] > 0  # the hand is far from the mug
    beyond = resting.clone()
    beyond[0, -1, 0] = env.joint_high[0] + 0.01
    assert costs.costs(beyond, 1e-3)["limits"] > 0 and costs.costs(beyond, 1e-3)["speed"] > 0
    hand = costs.kinematics.frame_pose(torch.cat([start, costs.fingers_open]), "flange")[:3, 3]
    costs.obstacle_centers = torch.cat([costs.obstacle_centers, hand[None]])
    costs.obstacle_radii = torch.cat([costs.obstacle_radii, torch.tensor([0.05], dtype=torch.float64)])
    assert costs.costs(resting, 1e-3)["collision"] > 0


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_a_planned_pick_respects_the_limits_keeps_clear_and_lifts_the_mug(one_torch_thread):
    """The must-show of the issue on one easy layout: the plan within the joint limits, no
    contact with obstacles or the table in MuJoCo, the mug lifted ≥ 10 cm."""
    env = gym.make("mg/PickClutter-v0", level="easy")
    obs, _ = env.reset(seed=3)
    policy = joint_dif_policy(env, seed=0)
    action = policy(obs)
    assert policy.plan_seconds < 30
    unwrapped = env.unwrapped
    waypoints = action_to_waypoints(action, unwrapped.joint_low, unwrapped.joint_high)
    assert (waypoints > unwrapped.joint_low).all() and (waypoints < unwrapped.joint_high).all()
    _, reward, _, _, info = env.step(action)
    assert info["obstacle_contacts"] == 0 and info["table_contacts"] == 0
    assert info["success"] and info["mug_height"] >= 0.10


def test_plan_settings_reject_no_particles_and_a_ramp_outside_the_run():
    with pytest.raises(ValueError, match="1 particle"):
        PlanSettings(particles=0)
    with pytest.raises(ValueError, match="clearance_ramp"):
        PlanSettings(clearance_ramp=1.5)


def test_the_clearance_weights_rise_from_their_floor_to_full_over_the_ramp():
    settings = PlanSettings(annealed_steps=60, noise_free_steps=40, clearance_ramp=0.5, clearance_floor=0.1)
    shares = [clearance for *_, clearance in settings.steps()]
    assert shares[0] == pytest.approx(0.1) and shares[25] == pytest.approx(0.1 + 0.9 * 0.25)
    assert all(share == 1.0 for share in shares[50:]) and shares[49] < 1.0
    assert all(later >= earlier for earlier, later in zip(shares, shares[1:]))


class _LinearLogit:
    """A classifier whose logit is 40 · x of the palm's position: p(success) set along one axis."""

    def logit(self, H: torch.Tensor, code: torch.Tensor) -> torch.Tensor:
        return 40.0 * H[:, 0, 3]


def test_the_classifier_cost_is_flat_far_from_grasps_and_its_log_is_not():
    H = torch.eye(4, dtype=torch.float64).repeat(3, 1, 1)
    H[:, 0, 3] = torch.tensor([-0.2, 0.0, 0.2])  # logits -8, 0, 8: far from grasps, between, at one
    slopes = {}
    for form in ("probability", "log"):
        H_form = H.clone().requires_grad_(True)
        classifier_grasp_energy(_LinearLogit(), torch.zeros(4), form)(H_form, 0.0).sum().backward()
        slopes[form] = H_form.grad[:, 0, 3]
    p = torch.sigmoid(40.0 * H[:, 0, 3])
    # p(1 - p) against 1 - p, in the classifier's float32
    torch.testing.assert_close(slopes["probability"], p * slopes["log"], rtol=1e-4, atol=0)
    assert -slopes["probability"][0] < 2e-2 and -slopes["log"][0] > 39.0  # the plateau of 1 - p only
    assert float(slopes["probability"][2]) == pytest.approx(float(slopes["log"][2]), rel=1e-3)  # the same at a grasp
    with pytest.raises(ValueError, match="form must be one of"):
        classifier_grasp_energy(_LinearLogit(), torch.zeros(4), "logit")


def test_both_classifier_methods_need_a_classifier():
    for method in ("joint-classifier", "joint-classifier-logp"):
        with pytest.raises(ValueError, match=f"{method} needs a grasp classifier"):
            PickPlanner(method, 5, model=None, training_mugs=[])
