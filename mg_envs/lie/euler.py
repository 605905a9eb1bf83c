"""Roll-pitch-yaw angles of rotations, in numpy: R = Rz(yaw)·Ry(pitch)·Rx(roll).

The user-facing format of `mg train iflow --format xyzrpy` and the coordinates of the pouring
task's Euler-angle baseline (thesis Sec. 3.4.3), whose singularity at pitch = ±90 degrees and
2π-periodicity are why no field on them is stable on all of SO(3).
"""

from __future__ import annotations

import numpy as np


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """(..., 3) roll, pitch, yaw (rad) -> (..., 3, 3) rotations Rz(yaw)·Ry(pitch)·Rx(roll)."""
    rpy = np.asarray(rpy, dtype=float)
    roll, pitch, yaw = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rotation = np.zeros((*rpy.shape[:-1], 3, 3))
    rotation[..., 0, :] = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    rotation[..., 1, :] = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    rotation[..., 2, :] = np.stack([-sp, cp * sr, cp * cr], -1)
    return rotation


def matrix_to_rpy(rotation: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) roll, pitch, yaw, the principal values: roll and yaw in
    [-π, π], pitch in [-π/2, π/2]. At pitch ±π/2 (gimbal lock) only roll ∓ yaw is defined, and
    the split follows the rounding of the vanishing entries."""
    rotation = np.asarray(rotation, dtype=float)
    pitch = np.arcsin(np.clip(-rotation[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(rotation[..., 2, 1], rotation[..., 2, 2])
    yaw = np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)
