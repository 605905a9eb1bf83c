"""The compiled CEP step (`mg_policies.cep.compiled`) takes the numpy reference's action on
states along real rollouts: the same particle (bitwise) under CEM, to rounding under RWR."""

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest

import mg_envs  # noqa: F401
from mg_policies.arm.reach import reach_problem
from mg_policies.cep.compiled import _jlog3, _log3
from mg_policies.cep.puck import PuckCEPController
from mg_policies.cep.reach import CEPReachController, cep_policy
from mg_policies.common.sampling import OptimiserConfig

OPTIMISERS = [
    {},
    {"method": "rwr", "steps": 3},
    {"steps": 2, "particles": 120, "elite_fraction": 0.2},
    {"particles": 500, "fast_noise": True},
]


def reach_states(scene: str, goal: str, count: int = 40):
    env = gym.make("mg/CageReach-v0", scene=scene, goal=goal)
    obs, _ = env.reset(seed=1)
    policy, states = cep_policy(env, seed=1), []
    while len(states) < count:
        states.append((env.unwrapped.q, env.unwrapped.qdot))
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            obs, _ = env.reset()
    return env, states


@pytest.mark.parametrize("optimiser", OPTIMISERS)
@pytest.mark.parametrize("scene, goal", [("cage_2", "position"), ("cross", "pose")])
def test_the_compiled_reaching_step_takes_the_reference_action(scene, goal, optimiser):
    env, states = reach_states(scene, goal)
    problem = reach_problem(env)
    config = OptimiserConfig(**optimiser)
    compiled = CEPReachController(problem, optimiser=config, seed=5)
    reference = CEPReachController(problem, optimiser=config, seed=5, reference=True)
    tolerance = 0.0 if config.method == "cem" else 1e-9
    for q, qdot in states:
        np.testing.assert_allclose(compiled.joint_acceleration(q, qdot), reference.joint_acceleration(q, qdot),
                                   rtol=0, atol=tolerance)  # fmt: skip


@pytest.mark.parametrize("optimiser", OPTIMISERS)
def test_the_compiled_puck_step_takes_the_reference_action(optimiser):
    env = gym.make("mg/PuckHit-v0")
    env.reset(seed=2)
    inner, rng = env.unwrapped, np.random.default_rng(2)
    config = OptimiserConfig(**optimiser)
    compiled, reference = (
        PuckCEPController(inner.robot, inner.tip_offset, inner.max_joint_acceleration, inner.control_dt,
                          optimiser=config, seed=5, reference=flag)
        for flag in (False, True)
    )  # fmt: skip
    tolerance = 0.0 if config.method == "cem" else 1e-9
    for _ in range(40):  # states from random joint accelerations, ψ at random
        env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        state = (inner.q, inner.qdot, inner.puck_position(), rng.uniform(-1, 1, 3))
        np.testing.assert_allclose(compiled.joint_acceleration(*state), reference.joint_acceleration(*state),
                                   rtol=0, atol=tolerance)  # fmt: skip


def test_the_rotation_log_and_its_jacobian_are_pinocchios_near_zero_and_pi():
    rng = np.random.default_rng(3)
    theta, jlog = np.empty(3), np.empty((3, 3))
    for angle in [0.0, 1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-6, np.pi]:
        for _ in range(20):
            axis = rng.normal(size=3)
            rotation = pin.exp3(axis / np.linalg.norm(axis) * angle)
            magnitude = _log3(rotation, theta)
            expected = pin.log3(rotation)
            if angle > np.pi - 1e-5:  # ±θ name the same rotation at π
                assert np.allclose(theta, expected, atol=1e-6) or np.allclose(theta, -expected, atol=1e-6)
                continue
            np.testing.assert_allclose(theta, expected, atol=1e-9)
            assert magnitude == pytest.approx(np.linalg.norm(expected), abs=1e-9)
            _jlog3(magnitude, theta, jlog)
            np.testing.assert_allclose(jlog, pin.Jlog3(rotation), atol=1e-6)


@pytest.mark.parametrize("optimiser", [{}, {"steps": 1}, {"method": "rwr"}])
def test_the_compiled_guiding_velocity_is_the_references(optimiser):
    """Residual control's guide (`GuidingVelocityCEP`), near the table and away from it."""
    from mg_policies.cep.puck import GuidingVelocityCEP

    config = OptimiserConfig(**{"steps": 3, **optimiser})
    compiled, reference = (GuidingVelocityCEP(1.0, optimiser=config, seed=4, reference=flag) for flag in (False, True))
    rng = np.random.default_rng(6)
    tolerance = 0.0 if config.method == "cem" else 1e-9
    for _ in range(200):
        tip = rng.uniform([0.4, -0.4, 0.14], [1.1, 0.4, 0.35])  # the table's top is 0.15 m high
        puck = rng.uniform([0.6, -0.3, 0.17], [0.9, 0.3, 0.17])
        np.testing.assert_allclose(compiled.velocity(tip, puck), reference.velocity(tip, puck), rtol=0, atol=tolerance)
