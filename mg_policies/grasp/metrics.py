"""The earth mover's distance between two sets of grasps (thesis Fig. 5.4; the authors' code):
an optimal one-to-one matching (Hungarian, `scipy.optimize.linear_sum_assignment`) under the
cost ‖p − p'‖ (metres) + (1 − cos ∠(R, R')), with cos ∠ = (tr(RᵀR') − 1) / 2 the cosine of the
rotation angle between the two; the mean cost of the matched pairs. With sets of unequal size,
every grasp of the smaller set is matched."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def pair_costs(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(n, m) costs between poses first (n, 4, 4) and second (m, 4, 4)."""
    distance = np.linalg.norm(first[:, None, :3, 3] - second[None, :, :3, 3], axis=-1)
    cosine = (np.einsum("nij,mij->nm", first[:, :3, :3], second[:, :3, :3]) - 1.0) / 2.0
    return distance + 1.0 - np.clip(cosine, -1.0, 1.0)


def grasp_emd(first: np.ndarray, second: np.ndarray) -> float:
    """The EMD between two non-empty sets of grasp poses (module docstring)."""
    if len(first) == 0 or len(second) == 0:
        raise ValueError("the EMD needs two non-empty sets of grasps")
    costs = pair_costs(np.asarray(first, dtype=float), np.asarray(second, dtype=float))
    rows, columns = linear_sum_assignment(costs)
    return float(costs[rows, columns].mean())
