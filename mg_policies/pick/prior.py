"""The smooth Gaussian over joint trajectories (thesis Eq. 2.1-2.2, STOMP's covariance).

A trajectory τ = (q_1, ..., q_T) of T waypoints after a known start q_0, the arm at rest there.
A is the finite-difference matrix of accelerations, τ̈ = A (τ − μ): with q_0 and the step
before it (at rest, the same) as the fixed boundary, row t is q_{t-2} − 2 q_{t-1} + q_t of the
deviations, so A is T × T lower triangular with 1, −2, 1 on its diagonals. Eq. 2.2 also has a
row for the acceleration after the last waypoint, pinning the end to the mean; it is dropped
here: the end is the grasp, where the optimisation has to take it. The prior is
ρ(τ) = N(μ, s² (AᵀA)⁻¹) per joint, with μ the start repeated: its samples are doubly
integrated white noise, smooth, spreading from the start (the end's std per joint is
s · sqrt(Σ_k k²)).
"""

from __future__ import annotations

import torch


def acceleration_matrix(waypoints: int, dtype=torch.float64, device=None) -> torch.Tensor:
    """A (T, T): rows of second differences of the deviations from the start (module docstring)."""
    matrix = torch.eye(waypoints, dtype=dtype, device=device)
    matrix -= 2 * torch.diag(torch.ones(waypoints - 1, dtype=dtype, device=device), -1)
    matrix += torch.diag(torch.ones(waypoints - 2, dtype=dtype, device=device), -2)
    return matrix


def smooth_samples(
    start: torch.Tensor, waypoints: int, count: int, scale: float, generator: torch.Generator | None = None
) -> torch.Tensor:
    """`count` trajectories (count, T, dof) from N(start, scale² (AᵀA)⁻¹) per joint: τ − μ =
    scale · A⁻¹ ε, ε ~ N(0, I)."""
    matrix = acceleration_matrix(waypoints, start.dtype, start.device)
    noise = torch.randn(
        (count, waypoints, start.shape[-1]), generator=generator, dtype=start.dtype, device=start.device
    )
    deviation = torch.linalg.solve_triangular(matrix, noise, upper=False)
    return start + scale * deviation


def acceleration_cost(trajectories: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """½ ‖A (τ − μ)‖² per trajectory (..., T, dof) -> (...): the prior's energy at scale 1, the
    sum of squared waypoint accelerations."""
    deviation = trajectories - start[..., None, :]
    previous = torch.cat([torch.zeros_like(deviation[..., :2, :]), deviation], dim=-2)
    acceleration = previous[..., 2:, :] - 2 * previous[..., 1:-1, :] + previous[..., :-2, :]
    return 0.5 * (acceleration**2).sum(dim=(-2, -1))
