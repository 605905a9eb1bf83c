"""Langevin samplers: the stationary law of the Euclidean chain, the left-perturbation score on
SE(3) against finite differences, and annealed runs that reach the mode on R² and on SE(3)."""

import pytest
import torch

from mg_envs.lie import se2, se3, so2, so3
from mg_policies.common.langevin import TANGENT_DIM, AnnealedSchedule, annealed_langevin, group_score, langevin_step

PRECISION = torch.tensor([[4.0, 1.0], [1.0, 2.0]], dtype=torch.float64)
MEAN = torch.tensor([0.5, -1.0], dtype=torch.float64)


def gaussian_energy(x, phase):
    d = x - MEAN
    return 0.5 * torch.einsum("...i,ij,...j->...", d, PRECISION, d)


def test_constant_step_langevin_samples_the_gaussian_exp_minus_energy():
    generator = torch.Generator().manual_seed(0)
    x = torch.zeros(4000, 2, dtype=torch.float64)
    for _ in range(1500):
        score = -(x - MEAN) @ PRECISION
        x = x + langevin_step(score, 0.01, 1.0, generator)
    torch.testing.assert_close(x.mean(0), MEAN, atol=0.03, rtol=0)
    torch.testing.assert_close(torch.cov(x.T), torch.linalg.inv(PRECISION), atol=0.03, rtol=0.1)


def test_the_group_score_is_minus_the_left_perturbation_gradient():
    generator = torch.Generator().manual_seed(1)
    H = se3.exp(torch.randn(5, 6, generator=generator, dtype=torch.float64))
    target = se3.exp(torch.randn(6, generator=generator, dtype=torch.float64))

    def energy(pose, phase):
        return (se3.log(se3.compose(se3.inverse(target), pose)) ** 2).sum(-1) * phase

    score = group_score(energy, H, 0.7, se3)
    step = 1e-6
    for i in range(6):
        e = torch.zeros(6, dtype=torch.float64)
        e[i] = step
        numeric = (energy(se3.exp(e) @ H, 0.7) - energy(se3.exp(-e) @ H, 0.7)) / (2 * step)
        torch.testing.assert_close(score[:, i], -numeric, atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("group", [so2, se2, so3, se3], ids=lambda g: g.__name__.split(".")[-1])
def test_the_group_score_of_every_group_matches_finite_differences(group):
    """The score from ∂E/∂H and the generators equals central differences along Exp(±h e_i) H."""
    generator = torch.Generator().manual_seed(2)
    dim = TANGENT_DIM[group.identity().shape[-1]]
    H = group.exp(torch.randn(4, dim, generator=generator, dtype=torch.float64))
    target = group.exp(torch.randn(dim, generator=generator, dtype=torch.float64))

    def energy(pose, phase):
        return ((pose - target) ** 2).sum(dim=(-2, -1)) * phase + (pose[..., 0, :] ** 3).sum(-1)

    score = group_score(energy, H, 0.4, group)
    step = 1e-6
    for i in range(dim):
        e = torch.zeros(dim, dtype=torch.float64)
        e[i] = step
        numeric = (energy(group.exp(e) @ H, 0.4) - energy(group.exp(-e) @ H, 0.4)) / (2 * step)
        torch.testing.assert_close(score[:, i], -numeric, atol=1e-7, rtol=1e-6)


def test_the_authors_schedule_anneals_then_fits():
    schedule = AnnealedSchedule()
    steps = list(schedule.steps())
    assert len(steps) == 120
    phases, sizes, noise = zip(*steps)
    assert phases[0] == pytest.approx(1.001) and phases[69] == pytest.approx(1 / 70 + 1e-3)
    assert all(a > b for a, b in zip(sizes[:70], sizes[1:70]))  # large steps at high noise first
    sigma = AnnealedSchedule.sigma
    assert sizes[69] == pytest.approx(1e-3 * (sigma(1 / 70 + 1e-3) / sigma(1e-3)) ** 2)
    assert set(noise[70:]) == {0.0} and set(sizes[70:]) == {3e-3}
    with pytest.raises(ValueError, match="need >= 1 step"):
        AnnealedSchedule(annealed_steps=0, noise_free_steps=0)


def test_annealed_langevin_reaches_the_mode_on_the_plane():
    generator = torch.Generator().manual_seed(2)
    start = 3 * torch.randn(64, 2, generator=generator, dtype=torch.float64)
    schedule = AnnealedSchedule(noise_free_steps=400, fit_step=0.2)  # the authors' annealing
    end = annealed_langevin(gaussian_energy, start, schedule, generator)
    torch.testing.assert_close(end, MEAN.expand(64, 2), atol=1e-4, rtol=0)


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_annealed_langevin_on_se3_stays_on_the_group_and_reaches_the_target():
    generator = torch.Generator().manual_seed(3)
    target = se3.exp(torch.tensor([0.3, -0.2, 0.5, 0.4, -0.8, 0.2], dtype=torch.float64))
    start = se3.exp(torch.randn(32, 6, generator=generator, dtype=torch.float64) * 0.8) @ target

    def energy(pose, phase):
        return (se3.log(se3.compose(se3.inverse(target), pose)) ** 2).sum(-1)

    schedule = AnnealedSchedule(noise_free_steps=400, fit_step=0.1)
    end = annealed_langevin(energy, start, schedule, generator, group=se3)
    rotation = end[..., :3, :3]
    identity = torch.eye(3, dtype=torch.float64).expand(32, 3, 3)
    torch.testing.assert_close(rotation @ rotation.transpose(-1, -2), identity)  # still rotations
    distance, angle = se3.split_distance(end, target)
    assert distance.max() < 1e-4 and angle.max() < 1e-4
