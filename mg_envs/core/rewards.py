"""Rewards shared by the reaching-like tasks."""

from __future__ import annotations

import numpy as np

REWARD_LENGTH_SCALE = 0.1  # m


def reach_reward(distance: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """exp(-d / 0.1 - theta) for a distance d (m) and angle theta (rad) to a target: 1 there,
    positive everywhere (so ending an episode early loses reward)."""
    return np.exp(-distance / REWARD_LENGTH_SCALE - angle)
