"""Training SE(3)-DiF (thesis Alg. 7): denoising score matching on SE(3) (Eq. 5.5) on the
successful grasps of each training object, jointly with the objects' signed distances.

Per iteration: `grasps` successful grasps H drawn over the training objects, a phase k ~ U(eps,
1) each, σ = σ(k) of the sampler's schedule (`AnnealedSchedule.sigma`), Ĥ = H Exp(ε) (Eq. 5.4);
the DSM loss is the σ²-weighted squared error between the model's score −DE_θ(Ĥ)/DĤ and the
Gaussian's (`mg_policies.grasp.dsm.gaussian_score`), the σ² weight making every noise level
count alike (the score's size grows as 1/σ). The SDF loss is the squared error of the predicted
distance at `sdf_points` points per object drawn from a bank around its surface (the analytic
SDF, clipped to ±`SDF_CLIP`). Adam on the sum.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from mg_envs.grasp_mug.candidates import surface_points
from mg_envs.grasp_mug.mug import MugShape
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.dsm import gaussian_score, left_gradient, perturb
from mg_policies.grasp.model import GraspDiF

SDF_CLIP = 0.05  # m
SDF_BANK = 8000  # points per object: half near the surface (N(0, 1 cm²) off it), half in its box


@dataclass
class TrainLog:
    dsm: list[float] = field(default_factory=list)
    sdf: list[float] = field(default_factory=list)
    seconds: float = 0.0


def sdf_bank(shape: MugShape, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(points (SDF_BANK, 3), clipped signed distances) around one mug."""
    near, _ = surface_points(shape, SDF_BANK, rng)
    near = near[: SDF_BANK // 2] + rng.normal(0.0, 0.01, (min(len(near), SDF_BANK // 2), 3))
    reach = shape.bounding_radius() + 0.03
    box = np.array([0.0, 0.0, shape.height / 2]) + rng.uniform(-reach, reach, (SDF_BANK - len(near), 3))
    points = np.concatenate([near, box])
    return points, np.clip(shape.sdf(points), -SDF_CLIP, SDF_CLIP)


def dsm_loss(model: GraspDiF, H: torch.Tensor, objects: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """The σ²-weighted DSM loss (Eq. 5.5) of float64 grasps H (B, 4, 4) of `objects` (B,)."""
    schedule = AnnealedSchedule()
    phase = schedule.eps + (1 - schedule.eps) * torch.rand(len(H), generator=generator, dtype=torch.float64)
    sigma = schedule.sigma(phase)
    H_hat, _ = perturb(H, sigma, generator)
    target = gaussian_score(H_hat, H, sigma).float()
    dtype = next(model.parameters()).dtype
    score = -left_gradient(lambda X: model.energy(X.to(dtype), objects, phase.to(dtype)), H_hat.to(dtype), True)
    return ((sigma.to(dtype)[:, None] * (score - target)) ** 2).sum(-1).mean()


def train_grasp_dif(
    model: GraspDiF,
    shapes: list[MugShape],
    grasps: list[np.ndarray],
    iterations: int = 3000,
    batch_grasps: int = 256,
    sdf_points: int = 512,
    learning_rate: float = 5e-4,
    seed: int = 0,
    progress: bool = True,
) -> TrainLog:
    """Fit `model` (object m = shapes[m]) to the successful grasps `grasps[m]` ((G_m, 4, 4) palm
    poses) and the shapes' SDFs (module docstring)."""
    if len(shapes) != len(grasps) or len(shapes) > model.codes.num_embeddings:
        raise ValueError(f"need one grasp array per shape, at most {model.codes.num_embeddings}; got {len(grasps)}")
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(seed)
    banks = [sdf_bank(shape, rng) for shape in shapes]
    bank_points = torch.as_tensor(np.stack([b[0] for b in banks]), dtype=torch.float32)
    bank_sdf = torch.as_tensor(np.stack([b[1] for b in banks]), dtype=torch.float32)
    all_grasps = torch.as_tensor(np.concatenate(grasps), dtype=torch.float64)
    owners = torch.as_tensor(np.concatenate([np.full(len(g), m) for m, g in enumerate(grasps)]), dtype=torch.long)
    if len(all_grasps) == 0:
        raise ValueError("no successful grasps to train on")
    optimiser = torch.optim.Adam(model.parameters(), lr=learning_rate)
    log, start = TrainLog(), time.perf_counter()
    for _ in tqdm(range(iterations), desc="train grasp-dif", unit="it", disable=not progress):
        pick = torch.randint(len(all_grasps), (batch_grasps,), generator=generator)
        loss_dsm = dsm_loss(model, all_grasps[pick], owners[pick], generator)
        objects = torch.randint(len(shapes), (sdf_points,), generator=generator)
        rows = torch.randint(bank_points.shape[1], (sdf_points,), generator=generator)
        predicted = model.sdf(bank_points[objects, rows], objects)
        loss_sdf = ((predicted - bank_sdf[objects, rows]) ** 2).mean()
        optimiser.zero_grad()
        (loss_dsm + loss_sdf / SDF_CLIP**2).backward()
        optimiser.step()
        log.dsm.append(float(loss_dsm.detach()))
        log.sdf.append(float(loss_sdf.detach()))
    log.seconds = time.perf_counter() - start
    return log
