"""Roll-pitch-yaw angles: R = Rz(yaw)·Ry(pitch)·Rx(roll) and back to the principal values."""

import numpy as np

from mg_envs.lie.euler import matrix_to_rpy, rpy_to_matrix


def elementary(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    rotation = np.eye(3)
    rotation[i, i], rotation[i, j], rotation[j, i], rotation[j, j] = c, -s, s, c
    if axis == 1:  # Ry: the sign of the sines is the other way round in (z, x) order
        rotation[i, j], rotation[j, i] = s, -s
    return rotation


def test_the_matrix_is_the_product_of_the_three_elementary_rotations():
    rng = np.random.default_rng(0)
    for roll, pitch, yaw in rng.uniform(-4, 4, (50, 3)):
        expected = elementary(2, yaw) @ elementary(1, pitch) @ elementary(0, roll)
        np.testing.assert_allclose(rpy_to_matrix(np.array([roll, pitch, yaw])), expected, atol=1e-15)


def test_angles_come_back_as_principal_values_away_from_gimbal_lock():
    rng = np.random.default_rng(1)
    rpy = np.column_stack([rng.uniform(-3.1, 3.1, 500), rng.uniform(-1.55, 1.55, 500), rng.uniform(-3.1, 3.1, 500)])
    np.testing.assert_allclose(matrix_to_rpy(rpy_to_matrix(rpy)), rpy, atol=1e-12)
    np.testing.assert_allclose(matrix_to_rpy(rpy_to_matrix(rpy + [2 * np.pi, 0, -2 * np.pi])), rpy, atol=1e-12)


def test_at_gimbal_lock_the_angles_still_give_back_the_rotation():
    rotation = rpy_to_matrix(np.array([0.3, np.pi / 2, -0.2]))
    np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(rotation)), rotation, atol=1e-7)
