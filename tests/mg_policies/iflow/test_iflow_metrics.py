"""Imitation and stability metrics against hand-computable cases."""

import math

import numpy as np
import pytest
import torch

from mg_envs.lie import s2
from mg_policies.iflow import metrics

NORTH = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)


def line(t, offset=0.0):
    return np.stack([t, np.full_like(t, offset)], axis=-1)


def test_mse_of_a_constant_offset_is_its_square():
    t = np.linspace(0, 1, 11)
    assert metrics.mse(line(t, 0.3), line(t)) == pytest.approx(0.09)


def test_swept_area_between_parallel_lines_is_the_rectangle():
    t = np.linspace(0, 2, 21)
    assert metrics.swept_area(line(t, 0.5), line(t)) == pytest.approx(1.0)
    assert metrics.swept_area(line(t), line(t)) == 0.0


def test_swept_area_of_crossing_curves_counts_both_lobes():
    t = np.linspace(0, 2 * math.pi, 401)
    wave = np.stack([t, np.sin(t)], axis=-1)
    assert metrics.swept_area(wave, line(t)) == pytest.approx(4.0, rel=1e-3)  # ∫|sin| over a period


def test_dtw_aligns_a_time_shifted_copy():
    t = np.linspace(0, 1, 50)
    curve = np.stack([np.cos(3 * t), np.sin(3 * t)], axis=-1)
    delayed = np.concatenate([curve[:1].repeat(5, axis=0), curve[:-5]])
    assert metrics.dtw(curve, curve) == 0.0
    lockstep = np.linalg.norm(curve - delayed, axis=-1).sum()
    assert metrics.dtw(delayed, curve) < 0.1 * lockstep


def test_dtw_of_two_points_by_hand():
    a = np.array([[0.0], [1.0]])
    b = np.array([[0.0], [0.0], [1.0]])
    assert metrics.dtw(a, b) == 0.0
    assert metrics.dtw(a, np.array([[2.0]])) == 3.0  # |0-2| + |1-2|


def test_seds_error_is_zero_for_equal_and_two_for_opposite_unit_velocities():
    v = np.array([[1.0, 0.0], [0.0, 1.0]])
    assert metrics.seds_velocity_error(v, v) == pytest.approx(0.0, abs=1e-6)
    assert metrics.seds_velocity_error(-v, v) == pytest.approx(2.0, rel=1e-5)  # sqrt(0.6·4 + 0.4·4)


def test_metrics_reject_mismatched_shapes():
    with pytest.raises(ValueError, match="one shape"):
        metrics.mse(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="2-D curves"):
        metrics.swept_area(np.zeros((3, 3)), np.zeros((3, 3)))


def test_rollout_stays_on_the_sphere_and_converges():
    # log(x, goal) points from x to the goal: the field of Eq. 3.22 seen from x
    starts = s2.random(20, generator=torch.Generator().manual_seed(0))
    path = metrics.rollout_s2(lambda x, g: s2.log(x, g), starts, NORTH, dt=0.02, steps=500)
    assert path.shape == (20, 501, 3)
    torch.testing.assert_close(path.norm(dim=-1), torch.ones(20, 501, dtype=torch.float64), atol=1e-12, rtol=0)
    assert (s2.distance(path[:, -1], NORTH.expand(20, 3)) < 1e-3).all()


def test_instability_separates_a_stable_from_a_frozen_and_a_repelling_field():
    stable = metrics.instability_pct(lambda x, g: s2.log(x, g), NORTH, starts=100, horizon_s=15.0)
    frozen = metrics.instability_pct(lambda x, g: torch.zeros_like(x), NORTH, starts=100, horizon_s=15.0)
    repelling = metrics.instability_pct(lambda x, g: -s2.log(x, g), NORTH, starts=100, horizon_s=15.0)
    assert stable == 0.0
    assert frozen > 95.0
    assert repelling == 100.0


def test_uniform_starts_avoid_the_antipode():
    starts = metrics.uniform_starts(1000, NORTH, torch.Generator().manual_seed(1), min_antipode_distance=0.3)
    assert (s2.distance(starts, -NORTH.expand(1000, 3)) >= 0.3).all()


def _frechet_by_recursion(a, b):
    """The textbook recursion (Eiter & Mannila 1994), memoised."""
    from functools import cache

    @cache
    def coupling(i, j):
        d = float(np.linalg.norm(a[i] - b[j]))
        if i == 0 and j == 0:
            return d
        if i == 0:
            return max(coupling(0, j - 1), d)
        if j == 0:
            return max(coupling(i - 1, 0), d)
        return max(min(coupling(i - 1, j), coupling(i - 1, j - 1), coupling(i, j - 1)), d)

    return coupling(len(a) - 1, len(b) - 1)


def test_frechet_agrees_with_the_recursion_on_random_curves():
    rng = np.random.default_rng(0)
    for n, m in [(1, 1), (1, 5), (7, 3), (12, 17)]:
        a, b = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        assert metrics.frechet(a, b) == pytest.approx(_frechet_by_recursion(a, b), abs=1e-12)


def test_frechet_of_parallel_lines_is_their_gap():
    t = np.linspace(0.0, 1.0, 30)[:, None]
    a, b = np.hstack([t, 0 * t]), np.hstack([t, 0.2 + 0 * t])
    assert metrics.frechet(a, b) == pytest.approx(0.2, abs=1e-12)
    assert metrics.frechet(a, b[::-1]) == pytest.approx(np.hypot(1.0, 0.2), abs=1e-12)  # the ends must meet


def test_shape_error_ignores_timing_but_not_the_path():
    s = np.linspace(0.0, 1.0, 200)
    fast, slow = np.stack([s, s**2], 1), np.stack([s**3, s**6], 1)  # one parabola, another timing
    assert metrics.shape_error(fast, slow) < 1e-3
    assert metrics.shape_error(fast, np.stack([s, s], 1)) > 0.05  # the chord is another path
    np.testing.assert_array_equal(metrics.arc_length_resample(np.zeros((5, 2)), 4), np.zeros((4, 2)))


def test_instability_counts_a_rollout_that_leaves_the_numbers_as_failed():
    def overflowing(x, g):  # a diverged fit: its velocities are not numbers
        return torch.full_like(x, float("nan"))

    assert metrics.instability_pct(overflowing, NORTH, starts=20, horizon_s=1.0) == 100.0
