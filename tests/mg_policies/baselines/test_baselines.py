"""RMP and APF baselines: the RMP resolve is the mean of the product of Gaussian experts, both
controllers reach a free target, RMP avoids an obstacle, and the collision leaf brakes."""

import numpy as np
import pytest
import torch
from scipy.optimize import lsq_linear, minimize

from mg_envs.cage_reach.env import HOME
from mg_envs.robots import load_robot
from mg_policies.arm.experts import BoundLeaf, QuadraticLeaf
from mg_policies.arm.reach import ReachProblem
from mg_policies.baselines import APFReachController, RMPReachController, gaussian_expert, resolve
from mg_policies.baselines.rmp import box_qp
from mg_policies.cep.composition import ComposedEnergy
from training.runner import EpisodeJob, run_episode

CAGE = "mg/CageReach-v0"
# no obstacles; the orientation of the bundled scenes' targets (reachable away from joint limits)
FREE_SCENE = {"obstacles": [], "target": {"position": [0.55, -0.3, 0.45], "orientation_rpy": [np.pi, 0.0, -np.pi / 2]}}


def random_experts(rng, dims, n=7):
    return [QuadraticLeaf(rng.normal(size=(d, n)), rng.normal(size=d), float(rng.uniform(0.1, 3.0))) for d in dims]


def product_of_gaussians_mean(experts):
    """Each expert as a Gaussian with precision w R^T R around any point of its affine set of
    optima (pinv(R) g); the product's mean is the precision-weighted mean (Eq. 4.29)."""
    precisions = [e.weight * e.rows.T @ e.rows for e in experts]
    means = [np.linalg.pinv(e.rows) @ e.goal for e in experts]
    return np.linalg.pinv(sum(precisions)) @ sum(p @ m for p, m in zip(precisions, means))


def composed_energy(experts):
    free = BoundLeaf(np.zeros((1, 7)), np.array([-np.inf]), np.array([np.inf]))  # ComposedEnergy wants a bound
    return ComposedEnergy(experts, [free], dtype=torch.float64)


def energy_gradient(energy, a):
    particle = torch.tensor(a[None], dtype=torch.float64, requires_grad=True)
    energy.energy(particle).sum().backward()
    return particle.grad[0].numpy()


def test_resolve_is_the_mean_of_the_product_of_gaussian_experts():
    experts = random_experts(np.random.default_rng(0), (3, 3, 2))
    a = resolve(experts)
    np.testing.assert_allclose(a, product_of_gaussians_mean(experts), rtol=1e-9, atol=1e-12)

    # and the maximiser of the composed CEP energy (Eq. 4.30): zero gradient, and a generic optimiser agrees
    energy = composed_energy(experts)
    assert np.abs(energy_gradient(energy, a)).max() < 1e-9

    def negative(x):
        return -float(energy.energy(torch.tensor(x[None], dtype=torch.float64))[0])

    found = minimize(negative, np.zeros(7), method="BFGS", options={"gtol": 1e-10})
    np.testing.assert_allclose(found.x, a, atol=1e-5)
    assert negative(a) <= found.fun + 1e-12


def test_resolve_with_free_directions_is_the_least_norm_maximiser():
    experts = random_experts(np.random.default_rng(1), (2, 2))  # rank 4 of 7
    a = resolve(experts)
    assert np.abs(energy_gradient(composed_energy(experts), a)).max() < 1e-9
    rows = np.concatenate([e.rows for e in experts])
    null = np.linalg.svd(rows)[2][4:]
    assert np.abs(null @ a).max() < 1e-9  # nothing along the directions no expert cares about


def test_gaussian_expert_pulls_the_metric_back():
    rng = np.random.default_rng(2)
    jacobian, acceleration = rng.normal(size=(3, 7)), rng.normal(size=3)
    root = rng.normal(size=(3, 3))
    for metric in (2.5, np.array([0.5, 2.0, 0.0]), root @ root.T):
        leaf = gaussian_expert(jacobian, acceleration, metric)
        full = metric * np.eye(3) if np.ndim(metric) == 0 else np.diag(metric) if np.ndim(metric) == 1 else metric
        np.testing.assert_allclose(leaf.weight * leaf.rows.T @ leaf.rows, jacobian.T @ full @ jacobian, atol=1e-10)
        np.testing.assert_allclose(leaf.weight * leaf.rows.T @ leaf.goal, jacobian.T @ full @ acceleration, atol=1e-10)


@pytest.mark.parametrize(
    ("method", "goal", "seconds"),
    [("rmp", "position", 3.0), ("rmp", "pose", 3.0), ("apf", "position", 4.0), ("apf", "pose", 8.0)],
)
def test_reaches_a_free_target(method, goal, seconds):
    steps = round(seconds / 0.004)
    job = EpisodeJob(
        CAGE, {"scene": FREE_SCENE, "goal": goal}, f"mg_policies.baselines:{method}_policy", seed=0, max_steps=steps
    )
    row = run_episode(job)
    assert row["success"] and not row["collision"], row


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_rmp_avoids_one_obstacle(record_property):
    """10 s episodes from 3 starts: never a collision (reaching is recorded, not asserted)."""
    rows = [
        run_episode(
            EpisodeJob(
                CAGE,
                {"scene": "one_obstacle"},
                "mg_policies.baselines:rmp_policy",
                seed=seed,
                max_steps=2500,
                stop_on_success=False,
            )
        )
        for seed in (0, 1, 2)
    ]
    assert not any(row["collision"] or row["diverged"] for row in rows), rows
    assert all(row["steps"] == 2500 for row in rows), rows
    record_property("reached", {row["seed"]: row["time_to_goal_s"] for row in rows})


@pytest.mark.parametrize("controller", [RMPReachController, APFReachController])
def test_collision_leaf_brakes_a_sphere_approaching_an_obstacle(controller):
    """A flange sphere moves at 0.15 m/s towards an obstacle 2 cm (surface to surface) ahead,
    with the target behind the obstacle: without the obstacle the controller accelerates the
    sphere towards it; with it, the sphere's acceleration along the pair direction (from the
    obstacle to the sphere) is positive: it brakes."""
    robot = load_robot("iiwa14")
    centers, jacobians = robot.sphere_jacobians(HOME)
    flange = robot.fk(HOME)[:3, 3]
    heading = np.array([flange[0], flange[1], 0.0]) / np.linalg.norm(flange[:2])  # outwards, level
    sphere = int(np.argmax((centers - flange) @ heading))
    radius = 0.05
    obstacle = centers[sphere] + heading * (robot.spheres.radii[sphere] + radius + 0.02)
    gaps = np.linalg.norm(centers - obstacle, axis=1) - robot.spheres.radii - radius
    assert gaps.argmin() == sphere and gaps.min() == pytest.approx(0.02)
    qdot = np.linalg.pinv(jacobians[sphere]) @ (0.15 * heading)
    target = centers[sphere] + 0.5 * heading
    away = -heading  # the pair direction, from the obstacle to the sphere

    def sphere_acceleration_away(obstacle_centers, obstacle_radii):
        arm = controller(ReachProblem(robot, obstacle_centers, obstacle_radii, target, None, 10.0, 0.004))
        return away @ (jacobians[sphere] @ arm.joint_acceleration(HOME, qdot))

    assert sphere_acceleration_away(np.zeros((0, 3)), np.zeros(0)) < 0.0
    assert sphere_acceleration_away(obstacle[None], np.array([radius])) > 0.0


def test_box_qp_finds_the_box_constrained_mode():
    rng = np.random.default_rng(3)
    for _ in range(20):
        factor = rng.normal(size=(9, 7)) * np.exp(rng.normal(size=(9, 1)))
        precision, moment = factor.T @ factor + 1e-3 * np.eye(7), 10.0 * rng.normal(size=7)
        lower, upper = -rng.uniform(0.1, 2.0, 7), rng.uniform(0.1, 2.0, 7)
        lower[0] = 0.0  # a joint at its speed limit
        start = np.clip(np.linalg.solve(precision, moment), lower, upper)
        a = box_qp(precision, moment, lower, upper, start)
        root = np.linalg.cholesky(precision)
        reference = lsq_linear(root.T, np.linalg.solve(root, moment), bounds=(lower, upper), method="bvls").x
        assert np.all((lower <= a) & (a <= upper))
        np.testing.assert_allclose(a, reference, atol=1e-7)
