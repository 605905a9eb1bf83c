"""The grasp-sampling baselines of thesis Fig. 5.4, conditioned on SE(3)-DiF's shape codes
(the training mugs' learnt codes, a held-out mug's fitted one, `mg_policies.grasp.codes`) and
trained on the same dataset:

- `GraspVAE`: a conditional VAE over grasp poses (position in diffusion units and the
  rotation's first two columns, decoded through Gram-Schmidt), sampled by decoding z ~ N(0, I);
- `GraspClassifier`: the success probability p(success | H, z) = sigmoid(−D(H, z)) with D the
  SE(3)-DiF network at a fixed phase, trained by cross-entropy on the dataset's successes
  against its failures, against random poses around the mug (failures all but surely) and
  against successes moved into the mug (`collision_negatives`: the dataset holds no grasp in
  collision, so without them the classifier never sees the boundary it must keep off);
- `classifier_grasps`: Langevin on SE(3) on −log p(success) from random poses (the schedule of
  `mg_policies.grasp.sampling`), the "classifier" baseline;
- `refine_grasps`: the noise-free steps of that chain from the VAE's samples, "VAE + Refine"
  (the refinement of 6-DOF GraspNet, Mousavian et al. 2019).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm import tqdm

from mg_envs.grasp_mug.grasp_check import GraspChecker
from mg_envs.grasp_mug.mug import MugShape
from mg_envs.lie import se3
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.dsm import to_diffusion, to_metres
from mg_policies.grasp.model import GraspDiF, _mlp
from mg_policies.grasp.sampling import langevin_in_metres, random_poses
from mg_policies.grasp.training import object_indices

LATENT = 4
KL_WEIGHT = 0.1  # of 0.01, 0.03, 0.1, 1 on held-out mugs (150 samples each): 9, 10, 10, 4 held
NEGATIVE_SPREAD = (0.01, 0.1)  # m, rad: the perturbation of successes searched for collisions


def pose_vector(H: torch.Tensor) -> torch.Tensor:
    """(..., 4, 4) poses (metres) -> (..., 9): position / LENGTH_UNIT, then R's first two columns."""
    scaled = to_diffusion(H)
    return torch.cat([scaled[..., :3, 3], scaled[..., :3, 0], scaled[..., :3, 1]], dim=-1)


def vector_pose(v: torch.Tensor) -> torch.Tensor:
    """The inverse of `pose_vector` for any (..., 9): Gram-Schmidt makes the rotation."""
    first = F.normalize(v[..., 3:6], dim=-1)
    second = F.normalize(v[..., 6:9] - (first * v[..., 6:9]).sum(-1, keepdim=True) * first, dim=-1)
    H = torch.zeros((*v.shape[:-1], 4, 4), dtype=v.dtype, device=v.device)
    H[..., :3, 0], H[..., :3, 1], H[..., :3, 2] = first, second, torch.linalg.cross(first, second)
    H[..., :3, 3], H[..., 3, 3] = v[..., :3], 1.0
    return to_metres(H)


class GraspVAE(nn.Module):
    """q(w | H, z) and p(H | w, z) over grasp poses H of the object of shape code z."""

    def __init__(self, code_dim: int = 16, hidden: int = 256, seed: int = 0):
        super().__init__()
        generator = torch.Generator().manual_seed(seed)
        self.config = {"code_dim": code_dim, "hidden": hidden, "seed": seed}
        self.encoder = _mlp([9 + code_dim, hidden, hidden, 2 * LATENT], generator)
        self.decoder = _mlp([LATENT + code_dim, hidden, hidden, 9], generator)

    def loss(self, H: torch.Tensor, code: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """The negative ELBO: squared reconstruction error of the pose vector + KL_WEIGHT · KL."""
        target = pose_vector(H)
        mean, log_var = self.encoder(torch.cat([target, code], -1)).chunk(2, -1)
        w = mean + torch.exp(0.5 * log_var) * torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
        decoded = self.decoder(torch.cat([w, code], -1))
        kl = 0.5 * (mean**2 + log_var.exp() - 1.0 - log_var).sum(-1)
        return (((decoded - target) ** 2).sum(-1) + KL_WEIGHT * kl).mean()

    @torch.no_grad()
    def sample(self, code: torch.Tensor, count: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """`count` poses (count, 4, 4), float64 metres, for the object of shape code `code`."""
        dtype = next(self.parameters()).dtype
        w = torch.randn((count, LATENT), generator=generator, dtype=dtype)
        decoded = self.decoder(torch.cat([w, code.to(dtype).expand(count, -1)], -1))
        return vector_pose(decoded.double())


class GraspClassifier(nn.Module):
    """logit p(success | H, z) = −D_θ(H, z) of an SE(3)-DiF network at phase 1 (its `potential`;
    module docstring)."""

    def __init__(self, code_dim: int = 16, hidden: int = 128, seed: int = 0):
        super().__init__()
        self.config = {"code_dim": code_dim, "hidden": hidden, "seed": seed}
        self.network = GraspDiF(objects=1, code_dim=code_dim, hidden=hidden, seed=seed)

    def logit(self, H: torch.Tensor, code: torch.Tensor) -> torch.Tensor:
        return -self.network.potential(H, code, 1.0)

    def loss(self, H: torch.Tensor, code: torch.Tensor, success: torch.Tensor) -> torch.Tensor:
        return F.binary_cross_entropy_with_logits(self.logit(H, code), success)


@dataclass(frozen=True)
class BaselineSettings:
    iterations: int = 10000
    batch: int = 256
    learning_rate: float = 1e-3
    seed: int = 0


def _fit(model: nn.Module, loss_of_batch, settings: BaselineSettings, desc: str, progress: bool) -> list[float]:
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.learning_rate)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, settings.iterations)
    losses = []
    for _ in tqdm(range(settings.iterations), desc=desc, unit="it", disable=not progress):
        loss = loss_of_batch()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        scheduler.step()
        losses.append(float(loss.detach()))
    return losses


def train_vae(
    codes: torch.Tensor, grasps: list[np.ndarray], settings: BaselineSettings, progress: bool = True
) -> tuple[GraspVAE, list[float]]:
    """A `GraspVAE` on the successful grasps `grasps[m]` of the objects of codes `codes[m]`."""
    generator = torch.Generator().manual_seed(settings.seed)
    poses = torch.as_tensor(np.concatenate(grasps), dtype=torch.float32)
    owners = torch.as_tensor(object_indices(grasps))
    model = GraspVAE(codes.shape[-1], seed=settings.seed)

    def batch_loss() -> torch.Tensor:
        pick = torch.randint(len(poses), (settings.batch,), generator=generator)
        return model.loss(poses[pick], codes[owners[pick]], generator)

    return model, _fit(model, batch_loss, settings, "train grasp vae", progress)


def collision_negatives(shape: MugShape, successes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The successes, each moved once by N(0, NEGATIVE_SPREAD²) in its own frame, that the open
    gripper would push into the mug (`GraspChecker.in_collision`)."""
    checker = GraspChecker(shape)
    scale = np.repeat(NEGATIVE_SPREAD, 3)
    tangents = torch.as_tensor(rng.normal(0.0, 1.0, (len(successes), 6)) * scale)
    moved = successes @ se3.exp(tangents).numpy()
    return moved[[checker.in_collision(pose) for pose in moved]].reshape(-1, 4, 4)


def train_classifier(
    codes: torch.Tensor,
    poses: list[np.ndarray],
    success: list[np.ndarray],
    settings: BaselineSettings,
    collisions: list[np.ndarray] | None = None,
    progress: bool = True,
) -> tuple[GraspClassifier, list[float]]:
    """A `GraspClassifier` on the tested poses `poses[m]` with outcomes `success[m]` of the objects
    of codes `codes[m]`, with as many random poses around each object as it has tests and the
    poses `collisions[m]` (`collision_negatives`), as failures."""
    generator = torch.Generator().manual_seed(settings.seed)
    random = [random_poses(len(p), generator).float().numpy() for p in poses]
    negatives = random + list(collisions or [])
    all_poses = torch.as_tensor(np.concatenate(poses + negatives), dtype=torch.float32)
    labels = torch.as_tensor(np.concatenate(success + [np.zeros(len(r)) for r in negatives]), dtype=torch.float32)
    groups = [poses, random, *([collisions] if collisions else [])]  # each: one array per object m
    owners = torch.as_tensor(np.concatenate([object_indices(group) for group in groups]))
    model = GraspClassifier(codes.shape[-1], seed=settings.seed)

    def batch_loss() -> torch.Tensor:
        pick = torch.randint(len(all_poses), (settings.batch,), generator=generator)
        return model.loss(all_poses[pick], codes[owners[pick]], labels[pick])

    return model, _fit(model, batch_loss, settings, "train grasp classifier", progress)


def _classifier_energy(classifier: GraspClassifier, code: torch.Tensor):
    code = code.detach().float()

    def energy(H: torch.Tensor, phase: float) -> torch.Tensor:
        return -F.logsigmoid(classifier.logit(H.float(), code)).double()

    return energy


def classifier_grasps(
    classifier: GraspClassifier, code: torch.Tensor, count: int, generator: torch.Generator | None = None
) -> torch.Tensor:
    """Langevin on −log p(success | H, z) from random poses (module docstring), float64 metres."""
    start = random_poses(count, generator)
    return langevin_in_metres(_classifier_energy(classifier, code), start, AnnealedSchedule(), generator)


def refine_grasps(classifier: GraspClassifier, code: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
    """The schedule's noise-free steps on −log p(success | H, z) from `poses` (float64 metres)."""
    return langevin_in_metres(_classifier_energy(classifier, code), poses, AnnealedSchedule(annealed_steps=0))
