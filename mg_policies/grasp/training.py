"""Training SE(3)-DiF (thesis Alg. 7): denoising score matching on SE(3) (Eq. 5.5) on the
successful grasps of each training object, jointly with the objects' signed distances.

Per iteration: `grasps` successful grasps H drawn over the training objects, a noise level σ
each, log-uniform over the sampler's schedule (`noise_levels`) with its phase k = σ⁻¹(σ)
(`AnnealedSchedule.phase`), Ĥ = H Exp(ε) (Eq. 5.4) in diffusion coordinates
(`mg_policies.grasp.dsm.to_diffusion`, as the sampler's); the DSM loss is the σ²-weighted
squared error between the model's score −DE_θ(Ĥ)/DĤ and the Gaussian's
(`mg_policies.grasp.dsm.gaussian_score`), the σ² weight making every noise level count alike
(the score's size grows as 1/σ). The SDF loss is the squared error of the predicted distance at
`sdf_points` points per object drawn from a bank around its surface (the analytic SDF, clipped
to ±`SDF_CLIP`). Adam on the sum.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from mg_envs.grasp_mug.mug import MugShape
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.codes import SDF_CLIP, sdf_bank
from mg_policies.grasp.dsm import gaussian_score, left_gradient, perturb, to_diffusion, to_metres
from mg_policies.grasp.model import GraspDiF


@dataclass
class TrainLog:
    dsm: list[float] = field(default_factory=list)
    sdf: list[float] = field(default_factory=list)
    seconds: float = 0.0


def noise_levels(count: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(phases, σ) of `count` training samples: σ log-uniform between the schedule's finest level
    σ(eps) and σ(1) (the noise levels of NCSN), so that the fine levels on which the sampler ends
    are trained as often as the coarse ones (phases drawn uniformly put 1 % of them below σ = 0.1)."""
    schedule = AnnealedSchedule()
    low, high = math.log(schedule.sigma(schedule.eps)), math.log(schedule.sigma(1.0))
    sigma = torch.exp(low + (high - low) * torch.rand(count, generator=generator, dtype=torch.float64))
    return schedule.phase(sigma), sigma


def dsm_loss(model: GraspDiF, H: torch.Tensor, objects: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """The σ²-weighted DSM loss (Eq. 5.5) of float64 grasps H (B, 4, 4, metres) of `objects` (B,)."""
    phase, sigma = noise_levels(len(H), generator)
    H = to_diffusion(H)
    H_hat, _ = perturb(H, sigma, generator)
    target = gaussian_score(H_hat, H, sigma).float()
    dtype = next(model.parameters()).dtype
    energy = lambda X: model.energy(to_metres(X).to(dtype), model.codes(objects), phase.to(dtype))  # noqa: E731
    score = -left_gradient(energy, H_hat.to(dtype), True)
    return ((sigma.to(dtype)[:, None] * (score - target)) ** 2).sum(-1).mean()


def object_indices(arrays: list) -> np.ndarray:
    """m for every row of `arrays[m]`, concatenated: the object each row belongs to."""
    return np.concatenate([np.full(len(a), m) for m, a in enumerate(arrays)])


@dataclass(frozen=True)
class TrainSettings:
    """Alg. 7's loop: `iterations` Adam steps at `learning_rate`, cosine-annealed to 0, each on
    `batch_grasps` grasps and `sdf_points` SDF samples; `seed` draws them."""

    iterations: int = 20000
    batch_grasps: int = 128
    sdf_points: int = 512
    learning_rate: float = 1e-3
    seed: int = 0

    def __post_init__(self):
        if min(self.iterations, self.batch_grasps, self.sdf_points) < 1 or not self.learning_rate > 0:
            raise ValueError(f"iterations, batch sizes and the learning rate must be positive: {self}")


class GraspDiFTrainer:
    """Fits `model` (object m = shapes[m]) to the successful grasps `grasps[m]` ((G_m, 4, 4) palm
    poses, metres) and the shapes' SDFs (module docstring); resumable through `state_dict`."""

    def __init__(self, model: GraspDiF, shapes: list[MugShape], grasps: list[np.ndarray], settings: TrainSettings):
        if len(shapes) != len(grasps) or len(shapes) > model.codes.num_embeddings:
            raise ValueError(f"need one grasp array per shape, at most {model.codes.num_embeddings}; got {len(grasps)}")
        if sum(len(g) for g in grasps) == 0:
            raise ValueError("no successful grasps to train on")
        self.model, self.settings = model, settings
        rng = np.random.default_rng(settings.seed)
        banks = [sdf_bank(shape, rng) for shape in shapes]
        self._bank_points = torch.as_tensor(np.stack([b[0] for b in banks]), dtype=torch.float32)
        self._bank_sdf = torch.as_tensor(np.stack([b[1] for b in banks]), dtype=torch.float32)
        self._grasps = torch.as_tensor(np.concatenate(grasps), dtype=torch.float64)
        self._owners = torch.as_tensor(object_indices(grasps), dtype=torch.long)
        self._generator = torch.Generator().manual_seed(settings.seed)
        self._optimiser = torch.optim.Adam(model.parameters(), lr=settings.learning_rate)
        self._scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(self._optimiser, settings.iterations)
        self.iteration = 0
        self.log = TrainLog()

    def step(self) -> None:
        """One Adam step on the DSM loss plus the SDF loss (weighted 1/SDF_CLIP²)."""
        generator, settings = self._generator, self.settings
        pick = torch.randint(len(self._grasps), (settings.batch_grasps,), generator=generator)
        loss_dsm = dsm_loss(self.model, self._grasps[pick], self._owners[pick], generator)
        objects = torch.randint(self._bank_points.shape[0], (settings.sdf_points,), generator=generator)
        rows = torch.randint(self._bank_points.shape[1], (settings.sdf_points,), generator=generator)
        predicted = self.model.sdf(self._bank_points[objects, rows], self.model.codes(objects))
        loss_sdf = ((predicted - self._bank_sdf[objects, rows]) ** 2).mean()
        self._optimiser.zero_grad()
        (loss_dsm + loss_sdf / SDF_CLIP**2).backward()
        self._optimiser.step()
        self._scheduler.step()
        self.iteration += 1
        self.log.dsm.append(float(loss_dsm.detach()))
        self.log.sdf.append(float(loss_sdf.detach()))

    def run(self, progress: bool = True, every: int = 0, on_checkpoint=None) -> TrainLog:
        """Step until `settings.iterations`, calling `on_checkpoint(self)` every `every` steps."""
        bar = tqdm(total=self.settings.iterations, initial=self.iteration, desc="train grasp-dif", unit="it",
                   disable=not progress)  # fmt: skip
        with bar:
            while self.iteration < self.settings.iterations:
                start = time.perf_counter()
                self.step()
                self.log.seconds += time.perf_counter() - start
                bar.update()
                if every and on_checkpoint and self.iteration % every == 0:
                    on_checkpoint(self)
        return self.log

    def state_dict(self) -> dict:
        """Everything a resumed run needs to continue as if never stopped."""
        return {
            "iteration": self.iteration, "optimiser": self._optimiser.state_dict(),
            "scheduler": self._scheduler.state_dict(), "generator": self._generator.get_state(),
            "log": {"dsm": self.log.dsm, "sdf": self.log.sdf, "seconds": self.log.seconds},
        }  # fmt: skip

    def load_state_dict(self, state: dict) -> None:
        self.iteration = int(state["iteration"])
        self._optimiser.load_state_dict(state["optimiser"])
        self._scheduler.load_state_dict(state["scheduler"])
        self._generator.set_state(state["generator"])
        self.log = TrainLog(list(state["log"]["dsm"]), list(state["log"]["sdf"]), float(state["log"]["seconds"]))


def train_grasp_dif(
    model: GraspDiF, shapes: list[MugShape], grasps: list[np.ndarray], settings: TrainSettings, progress: bool = True
) -> TrainLog:
    """Fit `model` in one go (`GraspDiFTrainer`)."""
    return GraspDiFTrainer(model, shapes, grasps, settings).run(progress)
