"""Preparing real demonstrations: outliers, rest, noise and the ends' spread, each step by itself."""

import math

import numpy as np
import pytest
import torch

from mg_envs.lie import s2, se2, se3
from mg_policies.iflow.preprocess import (
    NO_PREPARATION,
    Preparation,
    from_goal_coordinates,
    goal_coordinates,
    karcher_mean,
    prepare,
)

DT = 0.01


def se3_goal() -> np.ndarray:
    return se3.exp(torch.tensor([0.4, -0.1, 0.9, 0.2, -0.3, 0.5], dtype=torch.float64)).numpy()


def se3_path(xi: np.ndarray, goal: np.ndarray) -> np.ndarray:
    return from_goal_coordinates(xi, goal, "se3")


def cubic_paths(count: int = 4, samples: int = 60) -> list[np.ndarray]:
    """Goal coordinates cubic in time from spread starts to 0 (every coordinate a cubic)."""
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return [rng.uniform(-0.5, 0.5, 6) * (1 - t) ** 2 * (1 + 0.5 * t) for _ in range(count)]


@pytest.mark.parametrize("manifold", ["s2", "se2", "se3"])
def test_goal_coordinates_invert(manifold):
    generator = torch.Generator().manual_seed(0)
    if manifold == "s2":
        goal = s2.random((), generator).numpy()
        points = s2.exp(torch.as_tensor(goal).expand(20, 3), s2.project_tangent(torch.as_tensor(goal).expand(20, 3),
                        torch.randn(20, 3, generator=generator, dtype=torch.float64))).numpy()  # fmt: skip
    else:
        group = {"se2": se2, "se3": se3}[manifold]
        goal, points = group.random((), generator).numpy(), group.random((20,), generator).numpy()
    xi = goal_coordinates(points, goal, manifold)
    np.testing.assert_allclose(from_goal_coordinates(xi, goal, manifold), points, atol=1e-10)


def test_no_preparation_returns_the_demonstrations_themselves():
    goal = se3_goal()
    demos = [se3_path(xi, goal) for xi in cubic_paths()]
    prepared = prepare(demos, "se3", NO_PREPARATION, DT)
    assert all(a is b for a, b in zip(prepared.demos, demos))
    assert prepared.left_out == [] and prepared.trimmed == [0] * 4
    np.testing.assert_array_equal(prepared.goal, karcher_mean(np.stack([d[-1] for d in demos]), "se3"))


def test_an_outlier_end_is_left_out_and_the_goal_comes_from_the_rest():
    goal = se3_goal()
    rng = np.random.default_rng(0)
    ends = [np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.02, 3)]) for _ in range(8)]
    ends.append(np.array([0.15, 0.0, 0.0, 0.0, 0.0, 0.0]))  # 15 cm off: the outlier
    t = np.linspace(0.0, 1.0, 30)[:, None]
    demos = [se3_path(end + (1 - t) * np.array([0.3, 0.2, -0.1, 0.4, 0.0, 0.2]), goal) for end in ends]
    prepared = prepare(demos, "se3", Preparation(outlier_mads=3.0), DT)
    assert prepared.left_out == [8] and prepared.kept == list(range(8))
    np.testing.assert_allclose(prepared.goal, karcher_mean(np.stack([d[-1] for d in demos[:8]]), "se3"), atol=1e-12)
    assert prepare(demos, "se3", Preparation(outlier_mads=0.0), DT).left_out == []


def test_rest_at_both_ends_is_trimmed():
    goal = se3_goal()
    xi = cubic_paths(1, 50)[0]
    rested = np.concatenate([np.repeat(xi[:1], 20, axis=0), xi, np.repeat(xi[-1:], 30, axis=0)])
    prepared = prepare([se3_path(rested, goal)] * 3, "se3", Preparation(trim_rest=0.05), DT, goal=goal)
    # the cubic starts and ends slowly too: a few of its own samples go with the rest
    assert all(50 <= trimmed <= 50 + 12 for trimmed in prepared.trimmed)
    kept = goal_coordinates(prepared.demos[0], goal, "se3")
    assert np.abs(np.diff(kept, axis=0)).sum(axis=1).min() > 0  # no resting sample left


def test_smoothing_keeps_cubics_and_removes_noise():
    goal = se3_goal()
    clean = cubic_paths(3, 80)
    kept = prepare([se3_path(xi, goal) for xi in clean], "se3", Preparation(smooth=15), DT, goal=goal)
    for xi, demo in zip(clean, kept.demos):
        np.testing.assert_allclose(goal_coordinates(demo, goal, "se3"), xi, atol=1e-9)
    rng = np.random.default_rng(2)
    noisy = [xi + rng.normal(0, 0.005, xi.shape) for xi in clean]
    smoothed = prepare([se3_path(xi, goal) for xi in noisy], "se3", Preparation(smooth=15), DT, goal=goal)
    for xi, x, demo in zip(clean, noisy, smoothed.demos):
        error_before = np.abs(x - xi).mean()
        assert np.abs(goal_coordinates(demo, goal, "se3") - xi).mean() < 0.5 * error_before


def test_aligned_ends_reach_the_goal_from_unchanged_starts():
    goal = se3_goal()
    t = np.linspace(0.0, 1.0, 40)[:, None]
    offsets = [np.array([0.03, -0.02, 0.01, 0.1, 0.0, -0.05]), np.array([-0.04, 0.0, 0.02, 0.0, 0.2, 0.0])]
    demos = [se3_path(end + (1 - t) ** 2 * np.array([0.3, 0.2, -0.1, 0.4, 0.0, 0.2]), goal) for end in offsets]
    prepared = prepare(demos, "se3", Preparation(align_ends=True), DT, goal=goal)
    for raw, demo in zip(demos, prepared.demos):
        np.testing.assert_allclose(demo[-1], goal, atol=1e-12)
        np.testing.assert_allclose(demo[0], raw[0], atol=1e-12)


def test_retiming_gives_every_demonstration_the_median_length_on_its_own_path():
    goal = se3_goal()
    demos = [se3_path(xi, goal) for xi in (cubic_paths(1, 30)[0], cubic_paths(1, 50)[0], cubic_paths(1, 90)[0])]
    prepared = prepare(demos, "se3", Preparation(retime=True), DT, goal=goal)
    assert [len(demo) for demo in prepared.demos] == [50, 50, 50]
    for raw, demo in zip(demos, prepared.demos):
        np.testing.assert_allclose(demo[[0, -1]], raw[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(prepared.demos[1], demos[1], atol=1e-12)  # the median one is unchanged


def test_s2_demonstrations_are_prepared_in_the_tangent_coordinates():
    goal = np.array([0.0, 0.0, 1.0])
    t = np.linspace(0.0, 1.0, 40)[:, None]
    demos = [from_goal_coordinates(end + (1 - t) * np.array([0.8, -0.5]), goal, "s2") for end in
             (np.array([0.05, 0.0]), np.array([-0.05, 0.02]))]  # fmt: skip
    prepared = prepare(demos, "s2", Preparation(align_ends=True, smooth=7), DT, goal=goal)
    for demo in prepared.demos:
        np.testing.assert_allclose(np.linalg.norm(demo, axis=1), 1.0, atol=1e-12)
        assert math.acos(min(1.0, float(demo[-1] @ goal))) < 1e-6


@pytest.mark.parametrize(
    "options, message",
    [
        ({"outlier_mads": -1.0}, "outlier_mads"),
        ({"trim_rest": 1.0}, "trim_rest"),
        ({"smooth": 4}, "odd window"),
        ({"smooth": 3}, "odd window"),
    ],
)
def test_bad_preparations_are_value_errors(options, message):
    with pytest.raises(ValueError, match=message):
        Preparation(**options)


def test_prepare_rejects_unknown_manifolds():
    with pytest.raises(ValueError, match="manifold"):
        prepare([np.eye(4)[None].repeat(3, 0)], "so3", NO_PREPARATION, DT)
