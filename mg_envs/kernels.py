"""Compiled (numba) kernels of the env step's small array work, where numpy's per-call
overhead (~1-2 µs per operation on 7-vectors) outweighs the arithmetic by far.

Each kernel does, element by element, the same IEEE operations as the numpy expression it
replaced (quoted in its docstring), so results are bitwise the same;
`tests/mg_envs/test_kernels.py` checks them against those expressions.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def commanded_acceleration(
    action: np.ndarray,
    velocity_control: bool,
    max_acceleration: np.ndarray,
    velocity_limits: np.ndarray,
    control_dt: float,
    q: np.ndarray,
    qdot: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    braking: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write into `out` the joint accelerations of `ArmEnv._commanded_acceleration`:

    acc = action * max_acceleration, or (action * vmax - qdot) / dt in velocity control;
    speed = min(vmax, sqrt(braking * max(±(limit - q), 0)))  towards each limit;
    out = min(max(acc, (-speed_lower - qdot) / dt), (speed_upper - qdot) / dt).
    """
    for i in range(action.shape[0]):
        vmax = velocity_limits[i]
        if velocity_control:
            acc = (action[i] * vmax - qdot[i]) / control_dt
        else:
            acc = action[i] * max_acceleration[i]
        speed_up = min(vmax, math.sqrt(braking[i] * max(upper[i] - q[i], 0.0)))
        speed_down = min(vmax, math.sqrt(braking[i] * max(-(lower[i] - q[i]), 0.0)))
        out[i] = min(max(acc, (-speed_down - qdot[i]) / control_dt), (speed_up - qdot[i]) / control_dt)


@numba.njit(cache=True)
def state_out_of_bounds(
    qpos: np.ndarray,
    qvel: np.ndarray,
    qpos_ids: np.ndarray,
    dof_ids: np.ndarray,
    q_low: np.ndarray,
    q_high: np.ndarray,
    runaway_speed: np.ndarray,
) -> bool:
    """Whether the state is not finite (qpos·qpos + qvel·qvel, which overflows beyond ~1e154),
    a robot joint is faster than its runaway speed or beyond [q_low, q_high]."""
    total = 0.0
    for value in qpos:
        total += value * value
    for value in qvel:
        total += value * value
    if not math.isfinite(total):
        return True
    for i in range(qpos_ids.shape[0]):
        q = qpos[qpos_ids[i]]
        if abs(qvel[dof_ids[i]]) > runaway_speed[i] or q < q_low[i] or q > q_high[i]:
            return True
    return False


@numba.njit(cache=True)
def subtract_lever_cross(jacobian: np.ndarray, lever: np.ndarray) -> None:
    """`jacobian[:3] -= np.cross(lever, jacobian[3:], axis=0)` in place: the linear rows of a
    6 x n Jacobian moved from a frame's origin to a point at `lever` from it (J_v − [r]× J_ω)."""
    x, y, z = lever[0], lever[1], lever[2]
    for j in range(jacobian.shape[1]):
        wx, wy, wz = jacobian[3, j], jacobian[4, j], jacobian[5, j]
        jacobian[0, j] = jacobian[0, j] - (y * wz - z * wy)
        jacobian[1, j] = jacobian[1, j] - (z * wx - x * wz)
        jacobian[2, j] = jacobian[2, j] - (x * wy - y * wx)


@numba.njit(cache=True)
def computed_torque(
    mass_times_acceleration: np.ndarray,
    bias: np.ndarray,
    passive: np.ndarray,
    dofs: np.ndarray,
    motors: np.ndarray,
    ctrl: np.ndarray,
) -> None:
    """ctrl[motors] = (M a* + (qfrc_bias − qfrc_passive))[dofs], as `ArmEnv._apply_computed_torque`
    computed it in numpy (`torque += bias - passive`, then the arm's entries)."""
    for i in range(dofs.shape[0]):
        d = dofs[i]
        ctrl[motors[i]] = mass_times_acceleration[d] + (bias[d] - passive[d])


@numba.njit(cache=True)
def touching_pairs(geoms: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """`geoms[distances <= 0]`: the geom pairs (k, 2) of the contacts that touch or penetrate."""
    count = 0
    for distance in distances:
        count += distance <= 0.0
    pairs = np.empty((count, 2), dtype=geoms.dtype)
    k = 0
    for i in range(distances.shape[0]):
        if distances[i] <= 0.0:
            pairs[k, 0], pairs[k, 1] = geoms[i, 0], geoms[i, 1]
            k += 1
    return pairs


@numba.njit(cache=True)
def pairs_between(pairs: np.ndarray, mask_a: np.ndarray, mask_b: np.ndarray) -> bool:
    """Whether a pair joins a geom of mask_a and one of mask_b (either way round)."""
    for k in range(pairs.shape[0]):
        g1, g2 = pairs[k, 0], pairs[k, 1]
        if (mask_a[g1] and mask_b[g2]) or (mask_a[g2] and mask_b[g1]):
            return True
    return False
