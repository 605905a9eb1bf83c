"""The env step's compiled kernels and small-vector helpers give numpy's results bitwise."""

import numpy as np
import pytest

from mg_envs import kernels
from mg_envs.small_vectors import norm3

RNG = np.random.default_rng(0)


def test_norm3_and_the_lever_cross_are_numpys_bitwise():
    for _ in range(2000):
        vector, jacobian = RNG.normal(size=3) * RNG.uniform(0, 10), RNG.normal(size=(6, 7))
        assert norm3(vector) == float(np.linalg.norm(vector))
        expected = jacobian.copy()
        expected[:3] -= np.cross(vector, jacobian[3:], axis=0)
        kernels.subtract_lever_cross(jacobian, vector)
        assert np.array_equal(jacobian, expected)


def test_the_computed_torque_is_the_numpy_expressions_bitwise():
    for _ in range(500):
        torque, bias, passive = RNG.normal(size=(3, 9)) * 10
        dofs, motors = RNG.permutation(9)[:7], RNG.permutation(8)[:7]
        ctrl, expected = np.zeros(8), np.zeros(8)
        expected[motors] = (torque + (bias - passive))[dofs]
        kernels.computed_torque(torque, bias, passive, dofs, motors, ctrl)
        assert np.array_equal(ctrl, expected)


def test_contact_pairs_and_pair_queries_match_numpy():
    for _ in range(500):
        count = RNG.integers(0, 12)
        geoms, distances = RNG.integers(0, 20, (count, 2)).astype(np.int32), RNG.normal(size=count) * 1e-3
        pairs = kernels.touching_pairs(geoms, distances)
        assert np.array_equal(pairs, geoms[distances <= 0.0]) and pairs.dtype == geoms.dtype
        mask_a, mask_b = RNG.random(20) < 0.3, RNG.random(20) < 0.3
        a, b = mask_a[pairs], mask_b[pairs]
        expected = bool(np.any(a[:, 0] & b[:, 1] | a[:, 1] & b[:, 0])) if len(pairs) else False
        assert kernels.pairs_between(pairs, mask_a, mask_b) == expected


def _numpy_commanded_acceleration(action, velocity, max_acc, vmax, dt, q, qdot, upper, lower, braking):
    """The numpy expression the kernel replaced (ArmEnv before the kernels)."""
    limits, signs = np.stack([upper, lower]), np.array([[1.0], [-1.0]])
    acc = (action * vmax - qdot) / dt if velocity else action * max_acc
    room = np.maximum(signs * (limits - q), 0.0)
    speed = np.minimum(vmax, np.sqrt(braking * room))
    bounds = (signs * speed - qdot) / dt
    return np.minimum(np.maximum(acc, bounds[1]), bounds[0])


@pytest.mark.parametrize("velocity", [False, True])
def test_the_commanded_acceleration_is_the_numpy_expressions_bitwise(velocity):
    out = np.empty(7)
    for _ in range(2000):
        lower, upper = -RNG.uniform(1, 3, 7), RNG.uniform(1, 3, 7)
        q = RNG.uniform(lower - 0.2, upper + 0.2)  # beyond the limits too
        args = (RNG.uniform(-1, 1, 7), velocity, RNG.uniform(5, 20, 7), RNG.uniform(1, 2, 7), 0.004, q,
                RNG.normal(size=7), upper, lower, RNG.uniform(10, 40, 7))  # fmt: skip
        kernels.commanded_acceleration(*args, out)
        assert np.array_equal(out, _numpy_commanded_acceleration(*args))


def test_out_of_bounds_states_are_caught():
    qpos, qvel, ids = np.zeros(9), np.zeros(9), np.arange(7)
    low, high, runaway = -np.ones(7), np.ones(7), np.full(7, 5.0)

    def out(qpos=qpos, qvel=qvel):
        return kernels.state_out_of_bounds(qpos, qvel, ids, ids, low, high, runaway)

    assert not out()
    assert out(qpos=np.r_[np.zeros(8), np.nan])  # a NaN beyond the robot's joints (another body)
    assert out(qvel=np.r_[np.zeros(8), 1e160])  # a number whose square overflows
    assert out(qpos=np.r_[1.5, np.zeros(8)])
    assert out(qvel=np.r_[0.0, -6.0, np.zeros(7)])
    assert not out(qvel=np.r_[np.zeros(7), 100.0, 0.0])  # fast, but not a robot joint
