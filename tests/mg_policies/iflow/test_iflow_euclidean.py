"""The Euclidean ImitationFlow: stable latent dynamics, its likelihoods, sampling and training."""

import numpy as np
import pytest
import scipy.linalg
import torch
from torch.distributions import MultivariateNormal, Normal

from mg_policies.iflow import metrics
from mg_policies.iflow.euclidean import EuclideanIFlow, fit_euclidean, stationary_covariance


@pytest.fixture(autouse=True)
def float64_default():
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(torch.float32)


def randomised(model: EuclideanIFlow, seed: int, scale: float = 1.0) -> EuclideanIFlow:
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in model.parameters():
            parameter.add_(scale * torch.randn(parameter.shape, generator=generator, dtype=parameter.dtype))
    return model


@pytest.mark.parametrize("seed", range(5))
def test_drift_matrix_is_hurwitz_for_any_parameters(seed):
    model = randomised(EuclideanIFlow(3, seed=seed), seed, scale=3.0)
    eigenvalues = torch.linalg.eigvals(model.drift_matrix())
    assert (eigenvalues.real < -1e-4).all()


def test_stationary_covariance_solves_the_lyapunov_equation():
    model = randomised(EuclideanIFlow(3, seed=1), 1)
    A, q = model.drift_matrix().detach(), model.noise_variance().detach()
    sigma = stationary_covariance(A, q)
    expected = scipy.linalg.solve_continuous_lyapunov(A.numpy(), -np.diag(q.numpy()))
    np.testing.assert_allclose(sigma.numpy(), expected, atol=1e-10)


def test_likelihoods_with_the_initial_identity_flow_are_the_linear_gaussian_ones():
    model = EuclideanIFlow(2, seed=0)  # zero-initialised coupling outputs: f = identity, J = I
    with torch.no_grad():
        model.rotation.copy_(torch.tensor([[0.0, 0.4], [0.0, 0.0]]))
        model.initial_mean.copy_(torch.tensor([0.3, -0.2]))
    x = torch.randn(4, 6, 2, generator=torch.Generator().manual_seed(0))
    dt = 0.05
    A, q = model.drift_matrix().detach(), model.noise_variance().detach()
    with torch.no_grad():
        initial = Normal(model.initial_mean, model.initial_log_std.exp()).log_prob(x[:, 0]).sum()
        mean = x[:, :-1] + dt * x[:, :-1] @ A.T
        transitions = Normal(mean, (dt * q).sqrt()).log_prob(x[:, 1:]).sum()
        expected_density = -(initial + transitions) / (4 * 5)
        torch.testing.assert_close(model.density_matching_loss(x, dt), expected_density)

        v = torch.randn(4, 6, 2, generator=torch.Generator().manual_seed(1))
        velocity_terms = Normal(x @ A.T, q.sqrt()).log_prob(v).sum()
        end = MultivariateNormal(torch.zeros(2), stationary_covariance(A, q)).log_prob(x[:, -1]).sum()
        expected_velocity = -(velocity_terms + end) / (4 * 6)
        torch.testing.assert_close(model.velocity_matching_loss(x, v), expected_velocity)


@pytest.mark.parametrize("seed", range(3))
def test_noise_free_samples_converge_to_the_origin_for_any_weights(seed):
    model = randomised(EuclideanIFlow(2, seed=seed), seed, scale=0.5)
    starts = 2 * torch.randn(16, 2, generator=torch.Generator().manual_seed(seed))
    paths = model.sample(starts, steps=4000, dt=0.05)
    torch.testing.assert_close(paths[:, 0], starts, atol=1e-8, rtol=0)  # f⁻¹(f(x0)) = x0
    assert paths[:, -1].norm(dim=-1).max() < 1e-3


def test_vector_field_vanishes_at_the_attractor():
    model = randomised(EuclideanIFlow(2, seed=4), 4, scale=0.5)
    with torch.no_grad():
        assert model.vector_field(torch.zeros(1, 2)).abs().max() < 1e-12


def spiral_demonstrations(steps: int = 120, dt: float = 0.05):
    """Trajectories of the linear stable spiral ẋ = A x from four starts (exact discretisation)."""
    A = np.array([[-0.6, -1.5], [1.5, -0.6]])
    transition = scipy.linalg.expm(A * dt)
    starts = np.array([[1.0, 0.0], [0.0, 1.0], [-0.8, 0.3], [0.4, -0.9]])
    paths = [starts]
    for _ in range(steps - 1):
        paths.append(paths[-1] @ transition.T)
    positions = np.stack(paths, axis=1)
    return torch.as_tensor(positions), torch.as_tensor(positions @ A.T)


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
@pytest.mark.parametrize("training", ["velocity", "density"])
def test_training_learns_a_spiral(training):
    positions, velocities = spiral_demonstrations()
    model = EuclideanIFlow(2, layers=2, hidden=16, seed=0)
    before = metrics.seds_velocity_error(
        model.vector_field(positions.reshape(-1, 2)).detach().numpy(), velocities.reshape(-1, 2).numpy()
    )
    losses = fit_euclidean(
        model, positions, velocities, 0.05, training=training, iterations=300, lr=1e-2, progress=False
    )
    with torch.no_grad():
        after = metrics.seds_velocity_error(
            model.vector_field(positions.reshape(-1, 2)).numpy(), velocities.reshape(-1, 2).numpy()
        )
    assert losses[-1] < losses[0]
    assert after < 0.25 * before and after < 0.1


def test_fit_rejects_bad_input():
    model = EuclideanIFlow(2, seed=0)
    with pytest.raises(ValueError, match="training must be"):
        fit_euclidean(model, torch.zeros(1, 3, 2), torch.zeros(1, 3, 2), 0.1, training="magic")
    with pytest.raises(ValueError, match=r"\(B, T, 2\)"):
        fit_euclidean(model, torch.zeros(3, 2), torch.zeros(3, 2), 0.1)
