"""Grasp sampling from SE(3)-DiF by annealed Langevin on SE(3) (thesis Eq. 5.6, Alg. 7's
sampler; the authors' schedule: 70 annealed steps, then 50 noise-free ones,
`mg_policies.common.langevin.AnnealedSchedule`).

The poses are kept in float64 while the model runs in its own dtype: each step multiplies the
pose by Exp(δ), and in float32 the rotations drifted 7e-6 from orthonormal over the 120 steps;
in float64 they stay within 1e-12.
"""

from __future__ import annotations

import torch

from mg_envs.lie import se3, so3
from mg_policies.common.langevin import AnnealedSchedule, annealed_langevin
from mg_policies.grasp.model import GraspDiF

START_SPREAD = 0.15  # m: the start poses' positions, N(0, spread² I) around the object's frame


def random_poses(
    count: int, generator: torch.Generator | None = None, center=(0.0, 0.0, 0.05), device=None
) -> torch.Tensor:
    """(count, 4, 4) float64 poses on `device`: uniform rotations, positions around `center`."""
    poses = se3.identity((count,), device=device)
    poses[:, :3, :3] = so3.random((count,), generator=generator, device=device)
    noise = torch.randn((count, 3), generator=generator, dtype=torch.float64, device=device)
    poses[:, :3, 3] = torch.as_tensor(center, dtype=torch.float64, device=device) + START_SPREAD * noise
    return poses


def sample_grasps(
    model: GraspDiF,
    object_index: int,
    count: int = 200,
    schedule: AnnealedSchedule | None = None,
    generator: torch.Generator | None = None,
    start: torch.Tensor | None = None,
) -> torch.Tensor:
    """`count` palm poses (count, 4, 4), float64, sampled for object `object_index` on the model's
    device (`generator` must live there too)."""
    parameter = next(model.parameters())
    dtype, device = parameter.dtype, parameter.device
    objects = torch.full((count,), object_index, dtype=torch.long, device=device)
    start = random_poses(count, generator, device=device) if start is None else start.to(device, torch.float64)

    def energy(H: torch.Tensor, phase: float) -> torch.Tensor:
        return model.energy(H.to(dtype), objects, phase).to(torch.float64)

    return annealed_langevin(energy, start, schedule or AnnealedSchedule(), generator, se3)
