"""`mg eval demos --ceiling`: how close the training demonstrations themselves come to a held-out one.

For each held-out demonstration every training demonstration is moved to start where it starts
(`anchored`: its start offset, in the goal's log coordinates, spread along it by arc length and
gone at its end, as `--align-ends` spreads an end offset), held at its end (or cut) to the
reproduction's length, and measured like a reproduction (`demos.path_metrics`). The `ceiling` row of
each metric is the best training demonstration *for that metric*, chosen knowing the held-out
demonstration: what a model that reproduced the closest human demonstration from that start
would score. No model sees the held-out demonstration, so a learned field at or beyond these
numbers is as close as the data allows; a target beyond them asks more than any one human
demonstration of the set gives.
"""

from __future__ import annotations

import numpy as np

from mg_policies.iflow.metrics import arc_length_progress
from mg_policies.iflow.preprocess import from_goal_coordinates, goal_coordinates


def anchored(demo: np.ndarray, start: np.ndarray, goal: np.ndarray, chart: str) -> np.ndarray:
    """`demo` (T, ...) bent to begin at `start`: the offset ξ(start) − ξ(demo₀) added in full at its
    first point and not at all at its last, in proportion to the arc length still ahead."""
    xi = goal_coordinates(demo, goal, chart)
    offset = goal_coordinates(start[None], goal, chart)[0] - xi[0]
    ahead = 1 - arc_length_progress(xi)
    return from_goal_coordinates(xi + ahead[:, None] * offset, goal, chart)


def held_at_end(path: np.ndarray, length: int) -> np.ndarray:
    """`length` points: `path` cut there or extended by repeating its last point (a reproduction's length)."""
    missing = max(0, length - len(path))
    return np.concatenate([path, np.repeat(path[-1:], missing, axis=0)])[:length]


def candidates(demo: np.ndarray, train: list[np.ndarray], goal: np.ndarray, chart: str, length: int) -> list:
    """Every `train` demonstration anchored at `demo`'s start, `length` points long, to measure against it."""
    return [held_at_end(anchored(other, demo[0], goal, chart), length) for other in train]


def best_per_metric(rows: list[dict]) -> dict:
    """Per metric, the lowest value over the candidates' rows (None values passed over)."""
    best = {}
    for key in rows[0]:
        known = [row[key] for row in rows if row[key] is not None]
        best[key] = float(min(known)) if known else None
    return best
