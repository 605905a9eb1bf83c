"""SE(3)-DiF: the DSM target against autograd, the sampler on SE(3), the model's shapes and its
training."""

import numpy as np
import pytest
import torch

from mg_envs.grasp_mug.mug import MugShape
from mg_envs.lie import se3
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.dsm import gaussian_score, left_gradient, log_density, perturb
from mg_policies.grasp.model import GRIPPER_POINTS, GraspDiF
from mg_policies.grasp.sampling import sample_grasps
from mg_policies.grasp.training import TrainSettings, train_grasp_dif


def test_the_dsm_target_is_the_lie_gaussians_score_by_autograd():
    generator = torch.Generator().manual_seed(0)
    H = se3.random((64,), generator=generator)
    sigma = 0.05 + 0.7 * torch.rand(64, generator=generator, dtype=torch.float64)
    H_hat, epsilon = perturb(H, sigma, generator)
    np.testing.assert_allclose(se3.log(torch.linalg.inv(H) @ H_hat), epsilon, atol=1e-12)  # Eq. 5.4
    by_autograd = left_gradient(lambda X: log_density(X, H, sigma), H_hat)
    np.testing.assert_allclose(gaussian_score(H_hat, H, sigma), by_autograd, rtol=1e-9, atol=1e-9)
    # a small left step along the score raises the density
    step = 1e-4 * by_autograd / by_autograd.norm(dim=-1, keepdim=True)
    assert torch.all(log_density(se3.exp(step) @ H_hat, H, sigma) > log_density(H_hat, H, sigma))


def test_the_sampler_stays_on_se3_and_is_seeded(one_torch_thread):
    model = GraspDiF(objects=2)
    schedule = AnnealedSchedule(annealed_steps=20, noise_free_steps=10)
    first = sample_grasps(model, model.code(1), 50, schedule, torch.Generator().manual_seed(3))
    rotations = first[:, :3, :3]
    identity = torch.eye(3, dtype=torch.float64)
    assert (rotations.transpose(1, 2) @ rotations - identity).abs().max() < 1e-6
    assert torch.allclose(torch.linalg.det(rotations), torch.ones(50, dtype=torch.float64))
    assert torch.equal(first[:, 3], torch.tensor([0.0, 0, 0, 1], dtype=torch.float64).expand(50, 4))
    assert torch.equal(first, sample_grasps(model, model.code(1), 50, schedule, torch.Generator().manual_seed(3)))


def test_the_energy_reads_the_gripper_points_in_the_objects_frame():
    model = GraspDiF(objects=3)
    H = se3.random((5,), generator=torch.Generator().manual_seed(1), dtype=torch.float32)
    objects = torch.tensor([0, 1, 2, 0, 1])
    energy = model.energy(H, model.codes(objects), 0.5)
    assert energy.shape == (5,) and torch.isfinite(energy).all()
    # the same poses' points, given to the encoder directly, give the same features
    points = (H[:, None, :3, :3] @ torch.as_tensor(GRIPPER_POINTS, dtype=torch.float32)[None, :, :, None])[..., 0]
    points = points + H[:, None, :3, 3]
    count = len(GRIPPER_POINTS)
    codes = model.codes(objects)[:, None].expand(5, count, -1)
    features = model.point_features(points, codes, torch.full((5, count), 0.5))
    sigma = AnnealedSchedule.sigma(0.5)  # the energy is the decoder's output over the noise level
    assert torch.allclose(model.decoder(features.reshape(5, -1))[:, 0] / sigma, energy)
    assert not torch.allclose(model.energy(H, model.codes(objects), 0.1), energy)  # the noise level conditions it


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_training_lowers_the_denoising_and_sdf_losses(one_torch_thread):
    shapes = [MugShape(), MugShape(radius=0.033, handle_style="square")]
    generator = torch.Generator().manual_seed(0)
    grasps = []
    for _ in shapes:  # stand-in grasps: poses within 2 mm and 2 mrad of one rim grasp each, so that most
        # of the denoising error at every noise level (σ >= 4 mm) can be learnt
        rim = se3.identity((1,))
        rim[0, :3, :3] = torch.tensor([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]], dtype=torch.float64)
        rim[0, :3, 3] = torch.tensor([-0.035, 0.0, 0.18], dtype=torch.float64)
        grasps.append((rim @ se3.exp(0.002 * torch.randn((40, 6), generator=generator, dtype=torch.float64))).numpy())
    model = GraspDiF(objects=2, hidden=64)
    settings = TrainSettings(iterations=150, batch_grasps=64, sdf_points=256)
    log = train_grasp_dif(model, shapes, grasps, settings, progress=False)
    assert np.mean(log.dsm[-15:]) < 0.7 * np.mean(log.dsm[:15])
    assert np.mean(log.sdf[-15:]) < np.mean(log.sdf[:15])
