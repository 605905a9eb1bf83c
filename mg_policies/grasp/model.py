"""SE(3)-DiF, the grasp energy model (thesis Sec. 5.3.2, Fig. 5.3).

For a palm pose H (the arm's flange frame of `assets/gripper.xml`, in the object's frame), an
object's shape code z and a noise phase k ∈ (0, 1]:

I.  the gripper as N = 30 points x_g fixed in its frame (`GRIPPER_POINTS`: the open pads, the
    fingers' backs, the palm's face and the closing region between the pads), moved to the
    object's frame, x_o = H x_g (the object's pose is the world's in mg's dataset);
II. the feature encoder F_θ(x_o, z, k), one MLP shared by the points, conditioned on the
    object's shape code z (learnt with the model for the training objects) and on Fourier
    features of k, outputs each point's signed
    distance to the object and `features` more numbers: N × (1 + features);
III. the decoder D_θ maps the flattened N × (1 + features) to the energy e = E_θ(H, z, k),
    divided by the noise level σ(k) (`energy`).

Lengths are in metres at the interface; the encoder reads positions and writes distances in
units of `LENGTH_UNIT` (1/8 m) so that its inputs and outputs are of order one.

The score is s_θ(H, z, k) = −DE_θ/DH (`mg_policies.grasp.dsm.left_gradient`). `sdf(x, z)` is
the encoder's distance head alone, trained on the objects' SDF (Alg. 7's joint SDF loss).
Activations are SiLU: smooth, so that the score and its training gradients are. The default
width is 64 (the measurements behind it: docs/results/design_choices.md).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.dsm import LENGTH_UNIT


def _gripper_points() -> np.ndarray:
    """(30, 3) points on the open gripper, palm frame (metres; assets/gripper.xml's geometry)."""
    pads = [(x, side * 0.04, z) for side in (-1, 1) for x in (-0.01, 0.01) for z in (0.08, 0.10, 0.12)]
    backs = [(0.0, side * 0.052, z) for side in (-1, 1) for z in (0.085, 0.115)]
    palm_face = [(x, y, 0.07) for x in (-0.02, 0.02) for y in (-0.04, 0.0, 0.04)]
    palm_body = [(0.0, y, 0.045) for y in (-0.05, 0.0, 0.05)] + [(0.0, y, 0.02) for y in (-0.03, 0.03)]
    between = [(0.0, 0.0, z) for z in (0.08, 0.10, 0.12)]
    return np.array(pads + backs + palm_face + palm_body + between)


GRIPPER_POINTS = _gripper_points()
GRIPPER_BODY_POINTS = GRIPPER_POINTS[:-3]  # on the gripper itself (not the closing region between the pads)
PHASE_FREQUENCIES = (1.0, 2.0, 4.0, 8.0)


def _mlp(sizes: list[int], generator: torch.Generator) -> nn.Sequential:
    layers: list[nn.Module] = []
    for index, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        linear = nn.Linear(n_in, n_out)
        with torch.no_grad():
            bound = math.sqrt(6.0 / n_in) / 2
            linear.weight.uniform_(-bound, bound, generator=generator)
            linear.bias.zero_()
        layers.append(linear)
        if index < len(sizes) - 2:
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


class GraspDiF(nn.Module):
    """E_θ(H, z, k) and the SDF head (module docstring); z is a shape code, a training object's
    (`code`) or one fitted to a new object's SDF (`mg_policies.grasp.codes`).

    Args:
        objects: how many objects (shape codes) the model knows.
        code_dim: the shape code's size; hidden: the encoder's and the decoder's widths;
        features: ψ, the per-point features besides the distance; seed: the initial weights.
    """

    def __init__(self, objects: int, code_dim: int = 16, hidden: int = 64, features: int = 7, seed: int = 0):
        super().__init__()
        generator = torch.Generator().manual_seed(seed)
        self.config = {"objects": objects, "code_dim": code_dim, "hidden": hidden, "features": features, "seed": seed}
        self.codes = nn.Embedding(objects, code_dim)
        with torch.no_grad():
            self.codes.weight.normal_(0.0, 0.01, generator=generator)
        self.register_buffer("points", torch.as_tensor(GRIPPER_POINTS, dtype=torch.float32))
        self.register_buffer("frequencies", torch.as_tensor(PHASE_FREQUENCIES, dtype=torch.float32) * math.pi)
        phase_dim = 2 * len(PHASE_FREQUENCIES)
        self.encoder = _mlp([3 + code_dim + phase_dim, hidden, hidden, hidden, 1 + features], generator)
        self.decoder = _mlp([len(GRIPPER_POINTS) * (1 + features), hidden, hidden, 1], generator)

    def _phase_features(self, phase: torch.Tensor) -> torch.Tensor:
        angles = phase[..., None] * self.frequencies
        return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)

    def code(self, index: int) -> torch.Tensor:
        """The learnt shape code (code_dim,) of training object `index`."""
        return self.codes.weight[index]

    def point_features(self, x: torch.Tensor, code: torch.Tensor, phase: torch.Tensor) -> torch.Tensor:
        """F_θ: (..., 3) points (m), shape codes (..., code_dim), phases (...) -> (..., 1 +
        features), the first the signed distance in units of LENGTH_UNIT."""
        condition = torch.cat([code, self._phase_features(phase)], dim=-1)
        return self.encoder(torch.cat([x / LENGTH_UNIT, condition], dim=-1))

    def sdf(self, x: torch.Tensor, code: torch.Tensor, phase: torch.Tensor | float = 0.0) -> torch.Tensor:
        """The predicted signed distance (m) of points (..., 3) to the objects of codes
        (..., code_dim) or one code (code_dim,)."""
        phase = torch.as_tensor(phase, dtype=x.dtype, device=x.device).expand(x.shape[:-1])
        code = code.expand(*x.shape[:-1], code.shape[-1])
        return self.point_features(x, code, phase)[..., 0] * LENGTH_UNIT

    def potential(self, H: torch.Tensor, code: torch.Tensor, phase: torch.Tensor | float) -> torch.Tensor:
        """D_θ's output for palm poses H (B, 4, 4, metres) on objects of codes (B, code_dim) or
        one code (code_dim,), at phases (B,) or one phase -> (B,)."""
        batch = H.shape[0]
        points = self.points.to(H.dtype)
        x = (H[:, None, :3, :3] @ points[None, :, :, None])[..., 0] + H[:, None, :3, 3]
        count = points.shape[0]
        phase = torch.as_tensor(phase, dtype=H.dtype, device=H.device).expand(batch)
        tiled_phase = phase[:, None].expand(batch, count)
        code = code.expand(batch, code.shape[-1])[:, None, :].expand(batch, count, code.shape[-1])
        features = self.point_features(x, code, tiled_phase)
        return self.decoder(features.reshape(batch, -1))[:, 0]

    def energy(self, H: torch.Tensor, code: torch.Tensor, phase: torch.Tensor | float) -> torch.Tensor:
        """E_θ(H, z, k) = potential / σ(k) (arguments as `potential`): the score of a noise level σ
        is of size 1/σ (that of the Lie-group Gaussian, Eq. 5.5), so the network's own output
        stays of one size at every level (the preconditioning of Song & Ermon 2020)."""
        sigma = AnnealedSchedule.sigma(torch.as_tensor(phase, dtype=H.dtype, device=H.device))
        return self.potential(H, code, phase) / sigma
