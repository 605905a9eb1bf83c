"""The SE(3)-DiF grasp policy of `mg/GraspMug-v0`: for the episode's mug, sample `candidates`
grasps (`mg_policies.grasp.sampling.sample_grasps`, the full schedule), keep those whose open
gripper stays out of the mug (`outside_the_mug`: the mug's exact SDF at the gripper's points,
the shape being known) and act with the kept one of lowest energy at the finest noise level,
through the env's pose → action mapping (`mg_envs.grasp_mug.env.pose_to_action`). The mug's
shape code is the model's own for its training mugs and one fitted to the mug's SDF for any
other (`mg_policies.grasp.codes`).

The filter matters: the energy's deepest minima often push a pad into a thin wall
(the measurements behind it: docs/results/design_choices.md)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from mg_envs.grasp_mug.env import pose_to_action
from mg_envs.grasp_mug.mug import MugShape
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.grasp.codes import code_for
from mg_policies.grasp.model import GRIPPER_BODY_POINTS
from mg_policies.grasp.sampling import sample_grasps


class DiFGraspPolicy:
    """policy(obs) -> action for the env's current mug (module docstring)."""

    def __init__(self, env: gym.Env, seed: int, checkpoint: str | None = None, candidates: int = 32):
        self.env = env.unwrapped
        self.model, info, _ = load_grasp_dif(checkpoint or shipped_checkpoint())
        family = info["dataset"]
        if (len(self.env.family), self.env.family_seed) != (family["count"], family["seed"]):
            raise ValueError(f"the checkpoint was trained on the mugs of {family}, not on the env's family")
        self.training = list(info["training_mugs"])
        self.candidates, self.seed, self._codes, self._calls = candidates, seed, {}, 0

    def _code(self, mug: int) -> torch.Tensor:
        if mug not in self._codes:
            self._codes[mug] = code_for(self.model, self.training, mug, self.env.family[mug], self.seed)
        return self._codes[mug]

    def __call__(self, obs) -> np.ndarray:
        mug = self.env.mug_index
        code = self._code(mug)
        generator = torch.Generator().manual_seed(self.seed * 100003 + self._calls)
        self._calls += 1
        poses = sample_grasps(self.model, code, self.candidates, generator=generator)
        with torch.no_grad():
            energy = self.model.energy(poses.float(), code, AnnealedSchedule().eps).numpy()
        outside = outside_the_mug(poses.numpy(), self.env.mug)
        if outside.any():
            energy[~outside] = np.inf
        return pose_to_action(poses[int(np.argmin(energy))].numpy(), self.env.mug)


def outside_the_mug(poses: np.ndarray, mug: MugShape) -> np.ndarray:
    """(P,) True where the open gripper at palm poses (P, 4, 4, the mug's frame) has all its
    points (`GRIPPER_BODY_POINTS`) outside the mug (its exact SDF > 0)."""
    points = poses[:, None, :3, :3] @ GRIPPER_BODY_POINTS[None, :, :, None]
    return mug.sdf(points[..., 0] + poses[:, None, :3, 3]).min(axis=1) > 0.0


def dif_grasp_policy(env: gym.Env, seed: int, checkpoint: str | None = None, candidates: int = 32) -> DiFGraspPolicy:
    return DiFGraspPolicy(env, seed, checkpoint, candidates)
