"""Composable Energy Policies: each leaf against its closed form, the composition, the
optimiser on a product of Gaussians, and CEP reaching in MuJoCo."""

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest
import torch

import mg_envs  # noqa: F401
from mg_envs.robots import load_robot
from mg_policies.arm.task_maps import arm_state, orientation_error
from mg_policies.cep import leaves
from mg_policies.cep.composition import ComposedEnergy
from mg_policies.cep.reach import cep_policy
from mg_policies.common.sampling import OptimiserConfig, optimise

DT = 0.05
RNG = np.random.default_rng(0)


@pytest.fixture(autouse=True)
def _fresh_rng():
    """Every test draws from its own RNG(0), whichever tests ran before it in its process
    (with the module's one generator, a test's data depended on how xdist shared the tests out)."""
    global RNG
    RNG = np.random.default_rng(0)


def energy_of(leaf, particles):
    """The leaf's energy for particles (N, n), through the composition."""
    quadratic, bounds = ([leaf], []) if isinstance(leaf, leaves.QuadraticLeaf) else ([], [leaf])
    return ComposedEnergy(quadratic, bounds, dtype=torch.float64).energy(torch.as_tensor(particles))


def euler_step(x, xdot, acc, dt):
    """Eq. A.28."""
    return x + dt * xdot + dt**2 / 2 * acc, xdot + dt * acc


def test_truncated_target_stays_within_the_alpha_ball():
    x = np.array([0.1, 0.2, 0.3])
    near, far = x + [0.01, 0.0, 0.0], x + [0.0, 3.0, 4.0]
    np.testing.assert_allclose(leaves.truncated_target(x, near, 0.05), near)
    np.testing.assert_allclose(leaves.truncated_target(x, far, 0.05), x + [0.0, 0.03, 0.04])


def test_target_position_maximiser_is_the_one_step_acceleration_of_eq_a32():
    x, xdot, goal = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3) * 0.01
    goal = x + goal  # inside the alpha-ball: the truncation leaves it alone
    leaf = leaves.target_position(x, xdot, np.eye(3), goal, metric=1.0, dt=DT, alpha=1.0)
    np.testing.assert_allclose(euler_step(x, xdot, leaf.goal, DT)[0], goal, atol=1e-12)
    particles = leaf.goal + np.vstack([np.zeros(3), RNG.normal(size=(20, 3))])
    energy = energy_of(leaf, particles).numpy()
    assert energy[0] == 0.0 and np.all(energy[1:] < 0)
    # the energy is minus the squared miss of the next position (Lambda = I)
    next_positions = euler_step(x, xdot, particles, DT)[0]
    np.testing.assert_allclose(energy, -((next_positions - goal) ** 2).sum(1), rtol=1e-9, atol=1e-15)


def test_joint_velocity_maximiser_stops_the_joints():
    qdot = RNG.normal(size=7)
    leaf = leaves.joint_velocity(qdot, metric=0.5, dt=DT)
    np.testing.assert_allclose(euler_step(np.zeros(7), qdot, leaf.goal, DT)[1], 0.0, atol=1e-12)
    particles = RNG.normal(size=(10, 7))
    next_velocity = qdot + DT * particles
    np.testing.assert_allclose(energy_of(leaf, particles).numpy(), -0.5 * (next_velocity**2).sum(1), rtol=1e-9)


def test_obstacle_leaf_forbids_exactly_the_actions_that_enter_the_alpha_distance():
    distance, rate, alpha = np.array([0.30]), np.array([-0.8]), np.array([0.25])
    direction_row = RNG.normal(size=(1, 7))
    leaf = leaves.obstacle_avoidance(distance, rate, alpha, direction_row, DT)
    particles = RNG.normal(size=(400, 7)) * 60
    projected = particles @ direction_row[0]
    next_distance = distance + DT * rate + DT**2 / 2 * projected
    energy = energy_of(leaf, particles).numpy()
    assert np.any(next_distance < alpha) and np.any(next_distance > alpha)
    assert np.all(energy[next_distance < alpha - 1e-12] == -np.inf)
    assert np.all(energy[next_distance > alpha + 1e-12] == 0.0)


def test_joint_limit_leaf_forbids_leaving_the_limits_next_step():
    robot = load_robot("iiwa14")
    q = robot.q_upper - 0.01
    qdot = np.full(7, 0.1)
    leaf = leaves.joint_limits(q, qdot, robot.q_lower, robot.q_upper, DT)
    particles = RNG.normal(size=(300, 7)) * 20
    next_q = euler_step(q, qdot, particles, DT)[0]
    inside = np.all((next_q >= robot.q_lower) & (next_q <= robot.q_upper), axis=1)
    assert inside.any() and (~inside).any()
    energy = energy_of(leaf, particles).numpy()
    np.testing.assert_array_equal(energy == 0.0, inside)


def test_orientation_error_rate_and_acceleration_map_match_finite_differences():
    robot = load_robot("iiwa14")
    q, qdot = np.array([0.3, 0.5, -0.2, -1.4, 0.6, 1.0, 0.4]), RNG.normal(size=7) * 0.5
    target = pin.exp3(np.array([2.5, -0.4, 0.3]))
    theta, theta_dot, to_theta = orientation_error(arm_state(robot, q, qdot), target)
    np.testing.assert_allclose(theta, pin.log3(target.T @ robot.fk(q)[:3, :3]), atol=1e-12)
    h = 1e-6
    ahead = pin.log3(target.T @ robot.fk(q + h * qdot)[:3, :3])
    behind = pin.log3(target.T @ robot.fk(q - h * qdot)[:3, :3])
    np.testing.assert_allclose(theta_dot, (ahead - behind) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(to_theta @ robot.frame_jacobian(q)[3:] @ qdot, theta_dot, atol=1e-12)


def test_composed_energy_is_the_sum_of_the_leaves():
    rows = [RNG.normal(size=(3, 7)), RNG.normal(size=(7, 7))]
    quadratic = [leaves.QuadraticLeaf(r, RNG.normal(size=len(r)), w) for r, w in zip(rows, (2.0, 0.3))]
    bound = leaves.BoundLeaf(RNG.normal(size=(5, 7)), np.full(5, -3.0), np.full(5, 3.0))
    particles = RNG.normal(size=(64, 7))
    expected = sum(-leaf.weight * ((particles @ leaf.rows.T - leaf.goal) ** 2).sum(1) for leaf in quadratic)
    inside = np.all(np.abs(particles @ bound.rows.T) <= 3.0, axis=1)
    expected = np.where(inside, expected, -np.inf)
    composed = ComposedEnergy(quadratic, [bound], dtype=torch.float64).energy(torch.as_tensor(particles)).numpy()
    np.testing.assert_allclose(composed, expected, rtol=1e-12)


def random_energy(backend):
    """A composed energy of two quadratic leaves and a tight two-sided bound, in numpy or torch."""
    rng = np.random.default_rng(7)
    quadratic = [leaves.QuadraticLeaf(rng.normal(size=(3, 7)), rng.normal(size=3), 0.5) for _ in range(2)]
    bound = leaves.BoundLeaf(rng.normal(size=(9, 7)), np.full(9, -4.0), np.full(9, 4.0))
    return ComposedEnergy(quadratic, [bound], device=None if backend == "numpy" else "cpu", dtype=torch.float64)


def test_numpy_and_torch_compositions_score_alike():
    particles = RNG.normal(scale=3.0, size=(256, 7))
    in_numpy = random_energy("numpy").score(particles)
    in_torch = random_energy("torch").score(torch.as_tensor(particles))
    for a, b in zip(in_numpy, in_torch):
        np.testing.assert_allclose(a, b.numpy(), rtol=1e-12, atol=1e-12)
    assert 0 < (in_numpy[1] > 0).sum() < len(particles)  # both feasible and infeasible particles


@pytest.mark.parametrize("fast_noise", [False, True])
@pytest.mark.parametrize("method", ["cem", "rwr"])
def test_numpy_and_torch_optimisers_draw_the_same_particles(method, fast_noise):
    config = OptimiserConfig(particles=40, steps=4, method=method, fast_noise=fast_noise)
    box = np.full(7, 6.0)
    best_numpy, feasible_numpy = optimise(
        random_energy("numpy").score, -box, box, config, torch.Generator().manual_seed(3)
    )
    best_torch, feasible_torch = optimise(
        random_energy("torch").score,
        -torch.as_tensor(box),
        torch.as_tensor(box),
        config,
        torch.Generator().manual_seed(3),
    )
    assert isinstance(best_numpy, np.ndarray) and bool(feasible_numpy) == bool(feasible_torch)
    np.testing.assert_allclose(best_numpy, best_torch.numpy(), rtol=1e-9, atol=1e-9)


def gaussian_product_mean(quadratic):
    precision = sum(leaf.weight * leaf.rows.T @ leaf.rows for leaf in quadratic)
    return np.linalg.solve(precision, sum(leaf.weight * leaf.rows.T @ leaf.goal for leaf in quadratic))


@pytest.mark.parametrize("method", ["cem", "rwr"])
def test_optimiser_finds_the_optimum_of_a_product_of_gaussians(method):
    quadratic = [leaves.QuadraticLeaf(RNG.normal(size=(7, 7)), RNG.normal(size=7), w) for w in (1.0, 0.5)]
    optimum = gaussian_product_mean(quadratic)
    energy = ComposedEnergy(quadratic, [], dtype=torch.float64)
    config = OptimiserConfig(particles=400, steps=30, method=method, elite_fraction=0.1, temperature=5.0, smoothing=0.2)
    box = torch.full((7,), 20.0, dtype=torch.float64)
    best, feasible = optimise(energy.score, -box, box, config, torch.Generator().manual_seed(0))
    assert bool(feasible)
    np.testing.assert_allclose(best.numpy(), optimum, atol=0.05)


def test_fast_noise_draws_other_particles_of_the_same_distribution():
    box, drawn = np.full(7, 6.0), []

    def recording_score(particles):
        drawn.append(particles)
        return np.zeros(len(particles)), np.zeros(len(particles))

    for fast in (False, True):
        config = OptimiserConfig(particles=20000, initial_std=0.5, fast_noise=fast)
        optimise(recording_score, -box, box, config, torch.Generator().manual_seed(0))
    assert not np.array_equal(*drawn)
    for particles in drawn:  # std = initial_std x half-width = 3: clipped at 2 std
        assert abs(particles.mean()) < 0.05 and particles.std() == pytest.approx(2.877, abs=0.02)


def test_optimiser_returns_the_least_violating_particle_when_none_is_feasible():
    unreachable = leaves.BoundLeaf(np.eye(2), np.array([50.0, -np.inf]), np.array([np.inf, np.inf]))
    energy = ComposedEnergy([leaves.QuadraticLeaf(np.eye(2), np.zeros(2), 1.0)], [unreachable], dtype=torch.float64)
    box = torch.tensor([10.0, 10.0], dtype=torch.float64)
    best, feasible = optimise(energy.score, -box, box, OptimiserConfig(particles=200), torch.Generator().manual_seed(1))
    assert not bool(feasible)
    assert best[0] > 9.0  # as close to the bound a >= 50 as the box allows


def test_optimiser_rejects_bad_configs():
    with pytest.raises(ValueError, match="method"):
        OptimiserConfig(method="adam")
    with pytest.raises(ValueError, match="particles"):
        OptimiserConfig(particles=0)


def test_cep_is_deterministic_under_a_seed_and_collision_free_in_cage_1():
    env = gym.make("mg/CageReach-v0", scene="cage_1")
    actions = []
    for _ in range(2):
        obs, _ = env.reset(seed=4)
        policy = cep_policy(env, seed=4)
        actions.append([])
        for _ in range(500):  # 2 s
            action = policy(obs)
            actions[-1].append(action)
            obs, _, terminated, _, info = env.step(action)
            assert not info["collision"]
            assert not terminated
    np.testing.assert_array_equal(actions[0], actions[1])


@pytest.mark.parametrize("fast_noise", [False, True])
def test_cep_reaches_past_one_obstacle(fast_noise):
    env = gym.make("mg/CageReach-v0", scene="one_obstacle")
    obs, info = env.reset(seed=1)
    policy = cep_policy(env, seed=1, fast_noise=fast_noise)
    for _ in range(7500):
        obs, _, terminated, _, info = env.step(policy(obs))
        if terminated or info["success"]:
            break
    assert info["success"] and not info["collision"]
