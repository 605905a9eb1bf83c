"""The grasp baselines, the EMD, shape codes fitted to a new object's SDF."""

import itertools

import numpy as np
import pytest
import torch

from mg_envs.grasp_mug.mug import MugShape
from mg_envs.lie import se3
from mg_policies.grasp.baselines import BaselineSettings, pose_vector, train_classifier, train_vae, vector_pose
from mg_policies.grasp.codes import fit_code, sdf_bank
from mg_policies.grasp.metrics import grasp_emd, pair_costs
from mg_policies.grasp.model import GraspDiF


def test_the_emd_is_the_best_one_to_one_matching():
    generator = torch.Generator().manual_seed(0)
    first = se3.random((5,), generator=generator).numpy()
    second = se3.random((5,), generator=generator).numpy()
    costs = pair_costs(first, second)
    best = min(np.mean([costs[i, j] for i, j in enumerate(order)]) for order in itertools.permutations(range(5)))
    assert np.isclose(grasp_emd(first, second), best)
    assert np.isclose(grasp_emd(first, first[::-1]), 0.0, atol=1e-9)
    # a half turn about the same axis costs 2 (cos = -1); a shift costs its length
    turned, shifted = first[:1].copy(), first[:1].copy()
    turned[0, :3, :3] = first[0, :3, :3] @ np.diag([1.0, -1.0, -1.0])
    shifted[0, :3, 3] += [0.03, 0.0, 0.04]
    assert np.isclose(grasp_emd(first[:1], turned), 2.0) and np.isclose(grasp_emd(first[:1], shifted), 0.05)
    # with sets of unequal size every grasp of the smaller one is matched: here to itself
    assert np.isclose(grasp_emd(first[:2], first), 0.0, atol=1e-9)


def test_the_vaes_pose_vector_round_trips_and_decodes_any_vector_to_a_pose():
    H = se3.random((20,), generator=torch.Generator().manual_seed(1))
    np.testing.assert_allclose(vector_pose(pose_vector(H)), H, atol=1e-12)
    decoded = vector_pose(torch.randn((20, 9), generator=torch.Generator().manual_seed(2), dtype=torch.float64))
    rotations = decoded[:, :3, :3]
    np.testing.assert_allclose(rotations.transpose(1, 2) @ rotations, torch.eye(3).expand(20, 3, 3), atol=1e-12)
    np.testing.assert_allclose(torch.linalg.det(rotations), 1.0)


def _rim_grasps(count: int, seed: int) -> np.ndarray:
    rim = se3.identity((1,))
    rim[0, :3, :3] = torch.tensor([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]], dtype=torch.float64)
    rim[0, :3, 3] = torch.tensor([-0.035, 0.0, 0.18], dtype=torch.float64)
    noise = 0.02 * torch.randn((count, 6), generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return (rim @ se3.exp(noise)).numpy()


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_the_vae_learns_where_the_grasps_are(one_torch_thread):
    codes = torch.zeros((1, 16))
    grasps = [_rim_grasps(200, 0)]
    vae, losses = train_vae(codes, grasps, BaselineSettings(iterations=2000, batch=64), progress=False)
    assert np.mean(losses[-30:]) < 0.3 * np.mean(losses[:30])
    sampled = vae.sample(codes[0], 100, torch.Generator().manual_seed(0)).numpy()
    # the samples sit around the rim grasp, not around the prior's mean
    assert np.linalg.norm(np.median(sampled[:, :3, 3], axis=0) - [-0.035, 0.0, 0.18]) < 0.02


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_the_classifier_tells_the_datas_successes_from_random_poses(one_torch_thread):
    codes = torch.zeros((1, 16))
    good = _rim_grasps(150, 0)
    settings = BaselineSettings(iterations=300, batch=64)
    classifier, losses = train_classifier(codes, [good], [np.ones(150)], settings, progress=False)
    assert np.mean(losses[-30:]) < 0.5 * np.mean(losses[:30])
    with torch.no_grad():
        held = classifier.logit(torch.as_tensor(_rim_grasps(50, 9), dtype=torch.float32), codes[0])
    assert (held > 0).float().mean() > 0.9  # new poses near the grasps pass


def test_a_fitted_code_reproduces_a_new_mugs_sdf_better_than_the_mean_code(one_torch_thread):
    model = GraspDiF(objects=4, hidden=64)
    shape = MugShape(radius=0.036, height=0.09)
    points, distances = (torch.as_tensor(a, dtype=torch.float32) for a in sdf_bank(shape, np.random.default_rng(5)))
    mean_code = model.codes.weight.detach().mean(0)
    code = fit_code(model, shape, iterations=200)
    with torch.no_grad():
        before = ((model.sdf(points, mean_code) - distances) ** 2).mean()
        after = ((model.sdf(points, code) - distances) ** 2).mean()
    assert after < 0.5 * before
    assert all(p.grad is None for p in model.parameters())  # the network stays as it was


def test_collision_negatives_are_successes_moved_into_the_mug():
    from mg_envs.grasp_mug.grasp_check import GraspChecker
    from mg_policies.grasp.baselines import collision_negatives

    shape = MugShape()
    rim = np.eye(4)
    rim[:3, :3] = [[0.0, 1, 0], [1, 0, 0], [0, 0, -1]]  # approach down, the pads either side of the wall
    rim[:3, 3] = [-(shape.radius - shape.wall_thickness / 2), 0.0, shape.height - 0.015 + 0.10]
    checker = GraspChecker(shape)
    assert not checker.in_collision(rim)
    negatives = collision_negatives(shape, np.repeat(rim[None], 100, axis=0), np.random.default_rng(0))
    assert 10 < len(negatives) < 100
    assert all(checker.in_collision(pose) for pose in negatives)
    assert np.all(np.linalg.norm(negatives[:, :3, 3] - rim[:3, 3], axis=1) < 0.06)  # near the success
