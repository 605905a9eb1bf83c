"""The grasp dataset: antipodal candidates, verified in MuJoCo, deterministic per seed, cached."""

import numpy as np
import pytest

from mg_envs.grasp_mug.candidates import OPENING, antipodal_pairs, grasp_candidates
from mg_envs.grasp_mug.dataset import grasp_dataset
from mg_envs.grasp_mug.family import mug_family
from mg_envs.grasp_mug.grasp_check import TCP_OFFSET, GraspChecker
from mg_envs.grasp_mug.mug import MugShape


def test_antipodal_pairs_straddle_the_material_and_fit_the_opening():
    mug = MugShape()
    midpoints, axes = antipodal_pairs(mug, 300, np.random.default_rng(0))
    assert len(midpoints) > 100
    assert np.all(mug.sdf(midpoints) < 0)  # the closing line's middle lies in the material
    assert np.allclose(np.linalg.norm(axes, axis=1), 1.0)
    # the material around the midpoint ends on both sides within the open pads
    for midpoint, axis in zip(midpoints[:50], axes[:50]):
        line = midpoint + np.linspace(-OPENING / 2, OPENING / 2, 801)[:, None] * axis
        inside = mug.sdf(line) < 0
        assert inside[400] and not inside[:400].all() and not inside[401:].all()


def test_candidate_poses_are_rigid_and_put_the_tool_centre_on_the_pair():
    mug = MugShape()
    poses = grasp_candidates(mug, 200, np.random.default_rng(1))
    rotations = poses[:, :3, :3]
    assert np.allclose(rotations.transpose(0, 2, 1) @ rotations, np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(rotations), 1.0)
    tcp = poses[:, :3, 3] + TCP_OFFSET * poses[:, :3, 2]
    assert np.all(mug.sdf(tcp) < 0.016)  # within DEPTH of the pair's midpoint, in the material


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_the_dataset_is_deterministic_per_seed_and_its_outcomes_replay(tmp_path, monkeypatch):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "a"))
    first = grasp_dataset(2, 12, seed=3, progress=False)
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "b"))  # generated again, not read back
    again = grasp_dataset(2, 12, seed=3, progress=False)
    np.testing.assert_array_equal(first.poses, again.poses)
    np.testing.assert_array_equal(first.success, again.success)
    assert first.poses.shape == (2, 12, 4, 4) and first.success.dtype == bool
    assert 0 < first.success.sum() < first.success.size  # successes and failures both kept
    assert first.mugs == mug_family(2, seed=3)
    checker = GraspChecker(first.mugs[1])
    for pose, success in zip(first.poses[1][:4], first.success[1][:4]):
        outcome = checker.check(pose)
        assert not outcome.collision and outcome.success == success
    other = grasp_dataset(2, 12, seed=4, progress=False)
    assert not np.array_equal(other.poses, first.poses)


def test_bad_sizes_are_rejected():
    with pytest.raises(ValueError, match="must be >= 1"):
        grasp_dataset(0, 10)
