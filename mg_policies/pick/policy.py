"""The `joint-dif` policy of `mg/PickClutter-v0`: plan the whole pick by joint grasp-and-motion
optimisation on SE(3)-DiF's grasp energy (`mg_policies.pick.optimise`) and act with the plan's
waypoints. The mug's shape code is the model's own for a training mug and one fitted to its
SDF for any other (`mg_policies.grasp.codes`)."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch

from mg_envs.pick_clutter.env import WAYPOINTS, waypoints_to_action
from mg_policies.arm.batched_kinematics import BatchedKinematics
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.grasp.codes import code_for
from mg_policies.pick.costs import PALM_FRAME, CostWeights, PickCosts, dif_grasp_energy
from mg_policies.pick.optimise import PlanSettings, optimise_trajectories


def scene_costs(env, grasp_energy, weights: CostWeights | None = None) -> PickCosts:
    """The costs of the env's current layout (an unwrapped `PickClutterEnv`) with `grasp_energy`."""
    layout, mug = env.layout, env.mug
    mug_pose = torch.as_tensor(layout.mug_pose())
    middle = mug_pose @ torch.tensor([0.0, 0.0, mug.height / 2, 1.0], dtype=torch.float64)
    kinematics = BatchedKinematics(env.robot, (PALM_FRAME,))
    start, low, high = (torch.as_tensor(np.asarray(x)) for x in (layout.start, env.joint_low, env.joint_high))
    return PickCosts(
        kinematics, start, mug_pose, middle[:3], mug.bounding_radius(), layout.obstacles, low, high, grasp_energy,
        weights or CostWeights(),
    )  # fmt: skip


class JointDiFPolicy:
    """policy(obs) -> the planned trajectory's action for the env's current layout; the last
    plan's seconds are in `plan_seconds`."""

    def __init__(self, env: gym.Env, seed: int, particles: int = 25, checkpoint: str | None = None):
        self.env = env.unwrapped
        self.model, info, _ = load_grasp_dif(checkpoint or shipped_checkpoint())
        self.training = list(info["training_mugs"])
        self.settings = PlanSettings(particles=particles)
        self.seed, self._calls, self._codes = seed, 0, {}
        self.plan_seconds = float("nan")

    def _code(self, mug: int) -> torch.Tensor:
        if mug not in self._codes:
            self._codes[mug] = code_for(self.model, self.training, mug, self.env.family[mug], self.seed)
        return self._codes[mug]

    def __call__(self, obs) -> np.ndarray:
        code = self._code(self.env.layout.mug_index)  # fitted once per held-out mug, not timed
        start = time.perf_counter()
        costs = scene_costs(self.env, dif_grasp_energy(self.model, code))
        generator = torch.Generator().manual_seed(self.seed * 100003 + self._calls)
        self._calls += 1
        trajectories, final = optimise_trajectories(costs, WAYPOINTS, self.settings, generator)
        best = trajectories[int(torch.argmin(final))].detach().numpy()
        self.plan_seconds = time.perf_counter() - start
        return waypoints_to_action(best, self.env.joint_low, self.env.joint_high)


def joint_dif_policy(env: gym.Env, seed: int, particles: int = 25, checkpoint: str | None = None) -> JointDiFPolicy:
    return JointDiFPolicy(env, seed, particles, checkpoint)
