"""Shape codes from signed distances (auto-decoding, as DeepSDF): the SDF samples the grasp
models learn from, and the code of an object the model has not seen, fitted to its SDF with the
network frozen.

SE(3)-DiF learns one code per training object jointly with its SDF head (Alg. 7's SDF loss).
A held-out object's code is the z minimising the same SDF loss on the object's own samples,
from the mean of the training codes; every grasp model of `mg eval grasp` is conditioned on the
codes found this way, so they compare on equal terms.
"""

from __future__ import annotations

import numpy as np
import torch

from mg_envs.grasp_mug.candidates import surface_points
from mg_envs.grasp_mug.mug import MugShape

SDF_CLIP = 0.05  # m: distances are clipped to ±SDF_CLIP, the grasps' neighbourhood
SDF_BANK = 8000  # points per object: half near the surface (N(0, 1 cm²) off it), half in its box
FIT_ITERATIONS = 300
FIT_POINTS = 1024
FIT_LEARNING_RATE = 1e-2


def sdf_bank(shape: MugShape, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(points (SDF_BANK, 3), clipped signed distances) around one mug."""
    near, _ = surface_points(shape, SDF_BANK, rng)
    near = near[: SDF_BANK // 2] + rng.normal(0.0, 0.01, (min(len(near), SDF_BANK // 2), 3))
    reach = shape.bounding_radius() + 0.03
    box = np.array([0.0, 0.0, shape.height / 2]) + rng.uniform(-reach, reach, (SDF_BANK - len(near), 3))
    points = np.concatenate([near, box])
    return points, np.clip(shape.sdf(points), -SDF_CLIP, SDF_CLIP)


def code_for(model, training_mugs: list[int], mug: int, shape: MugShape, seed: int = 0) -> torch.Tensor:
    """The code of mug `mug` (of the model's dataset, shape `shape`): the model's own where it is
    one of its `training_mugs` (object m of the model is `training_mugs[m]`), else `fit_code`'s."""
    if mug in training_mugs:
        return model.code(training_mugs.index(mug)).detach()
    return fit_code(model, shape, seed)


def fit_code(model, shape: MugShape, seed: int = 0, iterations: int = FIT_ITERATIONS) -> torch.Tensor:
    """The shape code (code_dim,) of `shape` for `model` (a `GraspDiF`; module docstring)."""
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(seed)
    points, distances = (torch.as_tensor(a, dtype=torch.float32) for a in sdf_bank(shape, rng))
    code = model.codes.weight.detach().mean(0).clone().requires_grad_(True)
    optimiser = torch.optim.Adam([code], lr=FIT_LEARNING_RATE)
    for _ in range(iterations):
        rows = torch.randint(len(points), (FIT_POINTS,), generator=generator)
        loss = ((model.sdf(points[rows], code) - distances[rows]) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    model.zero_grad(set_to_none=True)
    return code.detach()
