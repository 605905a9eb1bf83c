"""The MuJoCo grasp test: a hand-placed rim grasp holds through the lift and the shake; a miss,
a grasp in collision and an empty close do not."""

import math

import numpy as np
import pytest

from mg_envs.grasp_mug.grasp_check import TCP_OFFSET, GraspChecker
from mg_envs.grasp_mug.mug import MugShape

MUG = MugShape(radius=0.035, handle_azimuth=0.0)


def palm_pose(tcp, closing, approach) -> np.ndarray:
    """The palm's pose for a tool centre point, closing axis (palm y) and approach (palm z)."""
    y, z = np.asarray(closing, float), np.asarray(approach, float)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([np.cross(y, z), y, z], axis=1)
    pose[:3, 3] = np.asarray(tcp, float) - TCP_OFFSET * z
    return pose


@pytest.fixture(scope="module")
def checker():
    return GraspChecker(MUG)


def test_a_rim_grasp_opposite_the_handle_holds(checker):
    rim = palm_pose([-(MUG.radius - MUG.wall_thickness / 2), 0.0, MUG.height - 0.01], [1, 0, 0], [0, 0, -1])
    outcome = checker.check(rim)
    assert not outcome.collision and outcome.success and outcome.slip < 0.01
    assert checker.check(rim) == outcome  # deterministic


def test_a_miss_stops_once_closed_and_a_pose_in_the_mug_is_a_collision(checker):
    miss = palm_pose([0.2, 0.0, 0.05], [1, 0, 0], [0, 0, -1])
    outcome = checker.check(miss)
    assert not outcome.collision and not outcome.success and math.isnan(outcome.slip)  # no pad on it: not lifted
    assert outcome.carried == (0.0, 0.0, 0.0)
    inside = palm_pose([0.0, 0.0, MUG.height / 2], [1, 0, 0], [0, 0, -1])  # a finger through the base
    assert checker.check(inside).collision and checker.in_collision(inside)
    too_wide = palm_pose([0.0, 0.0, MUG.height / 2], [0, 1, 0], [-1, 0, 0])  # the body is 7 cm + the handle
    assert checker.check(too_wide).collision
