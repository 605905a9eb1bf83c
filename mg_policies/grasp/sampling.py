"""Grasp sampling from SE(3)-DiF by annealed Langevin on SE(3) (thesis Eq. 5.6, Alg. 7's
sampler; the authors' schedule: 70 annealed steps, then 50 noise-free ones,
`mg_policies.common.langevin.AnnealedSchedule`).

The chain runs in diffusion coordinates (`mg_policies.grasp.dsm.to_diffusion`, translations
in eighths of a metre), where the model was trained; the samples come back in metres. The
poses are kept in float64 while the model runs in its own dtype: each step multiplies the
pose by Exp(δ), and in float32 the rotations drifted 7e-6 from orthonormal over the 120 steps;
in float64 they stay within 1e-12.

`autocast=torch.bfloat16` runs the network's matrix products in bfloat16 (`torch.autocast`;
poses, scores and steps stay float64): on CPUs with AVX512-BF16 or AMX it takes 0.6-0.8 of the
float32 time for the same held-out success (`mg eval grasp --dtype`); without those
instructions it is slower.
"""

from __future__ import annotations

import torch

from mg_envs.lie import se3, so3
from mg_policies.common.langevin import AnnealedSchedule, annealed_langevin
from mg_policies.grasp.dsm import to_diffusion, to_metres
from mg_policies.grasp.model import GraspDiF

MATMUL_DTYPES = {"float32": None, "bfloat16": torch.bfloat16}  # by name: `sample_grasps`'s autocast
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
    code: torch.Tensor,
    count: int = 200,
    schedule: AnnealedSchedule | None = None,
    generator: torch.Generator | None = None,
    start: torch.Tensor | None = None,
    autocast: torch.dtype | None = None,
) -> torch.Tensor:
    """`count` palm poses (count, 4, 4) in metres, float64, sampled for the object of shape code
    `code` (`GraspDiF.code(i)` or `mg_policies.grasp.codes.fit_code`) on the model's device
    (`generator` must live there too); `start` in metres; `autocast` the dtype of the network's
    matrix products (module docstring; None: the model's own)."""
    parameter = next(model.parameters())
    dtype, device = parameter.dtype, parameter.device
    code = code.detach().to(device, dtype)
    start = random_poses(count, generator, device=device) if start is None else start.to(device, torch.float64)

    def energy(H: torch.Tensor, phase: float) -> torch.Tensor:
        with torch.autocast(device.type, dtype=autocast, enabled=autocast is not None):
            return model.energy(H.to(dtype), code, phase).to(torch.float64)

    return langevin_in_metres(energy, start, schedule or AnnealedSchedule(), generator)


def langevin_in_metres(
    energy, start: torch.Tensor, schedule: AnnealedSchedule, generator: torch.Generator | None = None
) -> torch.Tensor:
    """`annealed_langevin` on SE(3) run in diffusion coordinates for an energy of poses in
    metres, from float64 poses `start` in metres to poses in metres (module docstring)."""

    def energy_in_diffusion(H: torch.Tensor, phase: float) -> torch.Tensor:
        return energy(to_metres(H), phase)

    return to_metres(annealed_langevin(energy_in_diffusion, to_diffusion(start), schedule, generator, se3))
