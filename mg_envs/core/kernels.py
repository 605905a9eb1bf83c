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
