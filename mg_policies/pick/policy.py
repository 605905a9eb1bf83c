"""Pick planners for `mg/PickClutter-v0` (thesis Fig. 5.5) and their policies.

- `joint-dif`: joint grasp-and-motion optimisation on SE(3)-DiF's grasp energy
  (`mg_policies.pick.optimise`), `particles` trajectories;
- `joint-classifier`: the same on 1 − p(success) of the grasp classifier
  (`mg_policies.grasp.baselines.GraspClassifier`), the thesis's baseline: flat far from grasps;
- `joint-classifier-logp`: the same on −log p(success), whose slope does not vanish there;
- `decoupled`: `particles` grasps sampled from SE(3)-DiF, inverse kinematics, then CHOMP to the
  best reachable ones (`mg_policies.pick.decoupled`).

The mug's shape code is the model's own for a training mug and one fitted to its SDF for any
other (`mg_policies.grasp.codes`); both models use DiF's codes.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch

from mg_envs.pick_clutter.env import WAYPOINTS, waypoints_to_action
from mg_envs.pick_clutter.scene import TCP_IN_PALM
from mg_policies.arm.batched_kinematics import BatchedKinematics
from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.grasp.codes import code_for
from mg_policies.grasp.sampling import sample_grasps
from mg_policies.pick.costs import PALM_FRAME, CostWeights, PickCosts, classifier_grasp_energy, dif_grasp_energy
from mg_policies.pick.decoupled import ChompSettings, chomp, reachable_grasps
from mg_policies.pick.optimise import PlanSettings, optimise_trajectories

METHODS = ("joint-dif", "decoupled", "joint-classifier", "joint-classifier-logp")
CLASSIFIER_METHODS = {"joint-classifier": "probability", "joint-classifier-logp": "log"}  # -> its cost's form


def scene_costs(env, grasp_energy, weights: CostWeights | None = None, preferred_approach=None) -> PickCosts:
    """The costs of the env's current layout (an unwrapped `PickClutterEnv`) with `grasp_energy`
    (and `weights`, a preferred approach direction in the mug's frame: `PickCosts`)."""
    layout, mug = env.layout, env.mug
    mug_pose = torch.as_tensor(layout.mug_pose())
    middle = mug_pose @ torch.tensor([0.0, 0.0, mug.height / 2, 1.0], dtype=torch.float64)
    kinematics = BatchedKinematics(env.robot, (PALM_FRAME,))
    start, low, high = (torch.as_tensor(np.asarray(x)) for x in (layout.start, env.joint_low, env.joint_high))
    return PickCosts(
        kinematics, start, mug_pose, middle[:3], mug.bounding_radius(), layout.obstacles, low, high, grasp_energy,
        weights, preferred_approach,
    )  # fmt: skip


class PickPlanner:
    """plan(env, generator) -> waypoints (T, 7) for the env's current layout by `method`
    (module docstring) with `particles` trajectories (or grasps, for `decoupled`).

    Args:
        model: SE(3)-DiF; training_mugs: the family indices of its codes; classifier: the
        grasp classifier (`CLASSIFIER_METHODS` only); seed: the codes' fits.
    """

    def __init__(self, method: str, particles: int, model, training_mugs: list[int], classifier=None, seed: int = 0):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if method in CLASSIFIER_METHODS and classifier is None:
            raise ValueError(f"{method} needs a grasp classifier")
        self.method, self.particles, self.model, self.classifier = method, particles, model, classifier
        self.training, self.seed, self._codes = list(training_mugs), seed, {}
        self.plan_seconds = float("nan")

    def code(self, env) -> torch.Tensor:
        mug = env.layout.mug_index
        if mug not in self._codes:
            self._codes[mug] = code_for(self.model, self.training, mug, env.family[mug], self.seed)
        return self._codes[mug]

    def plan(
        self, env, generator: torch.Generator, weights: CostWeights | None = None, preferred_approach=None
    ) -> np.ndarray:
        """The waypoints (T, 7) of the plan; `weights` and `preferred_approach` reshape the
        joint methods' cost (`PickCosts`). Its seconds, without fitting a new mug's code, are
        in `plan_seconds`."""
        code = self.code(env)  # fitted once per held-out mug, not timed
        start = time.perf_counter()
        if self.method == "decoupled":
            waypoints = self._decoupled(env, code, generator)
        else:
            waypoints = self._joint(env, code, generator, weights, preferred_approach)
        self.plan_seconds = time.perf_counter() - start
        return waypoints

    def _joint(self, env, code: torch.Tensor, generator: torch.Generator, weights, preferred_approach) -> np.ndarray:
        energy = (
            dif_grasp_energy(self.model, code)
            if self.method == "joint-dif"
            else classifier_grasp_energy(self.classifier, code, CLASSIFIER_METHODS[self.method])
        )
        costs = scene_costs(env, energy, weights, preferred_approach)
        settings = PlanSettings(particles=self.particles)
        trajectories, final = optimise_trajectories(costs, WAYPOINTS, settings, generator)
        return trajectories[int(torch.argmin(final))].detach().numpy()

    def _decoupled(self, env, code: torch.Tensor, generator: torch.Generator) -> np.ndarray:
        palms = sample_grasps(self.model, code, self.particles, generator=generator)
        with torch.no_grad():
            energies = self.model.energy(palms.float(), code, AnnealedSchedule().eps).double().numpy()
        layout = env.layout
        configurations, kept = reachable_grasps(
            env.robot, layout.mug_pose(), palms.numpy(), np.asarray(layout.start), layout.obstacles
        )
        settings = ChompSettings()
        if not kept:  # nothing reachable: towards the lowest-energy grasp's nearest configuration
            best = palms.numpy()[int(np.argmin(energies))]
            q, _ = env.robot.inverse_kinematics(layout.mug_pose() @ best @ TCP_IN_PALM, np.r_[layout.start, 0.04, 0.04])
            configurations, kept = q[None, :7], [int(np.argmin(energies))]
        order = np.argsort(energies[kept])[: settings.candidates]
        goals = torch.as_tensor(configurations[order])
        trajectories, costs = chomp(scene_costs(env, dif_grasp_energy(self.model, code)), goals, WAYPOINTS, settings)
        return trajectories[int(torch.argmin(costs))].numpy()


class PickPolicy:
    """policy(obs) -> the planned trajectory's action; the last plan's seconds in `plan_seconds`."""

    def __init__(self, env: gym.Env, planner: PickPlanner, seed: int):
        self.env, self.planner, self.seed, self._calls = env.unwrapped, planner, seed, 0

    @property
    def plan_seconds(self) -> float:
        return self.planner.plan_seconds

    def __call__(self, obs) -> np.ndarray:
        generator = torch.Generator().manual_seed(self.seed * 100003 + self._calls)
        self._calls += 1
        waypoints = self.planner.plan(self.env, generator)
        return waypoints_to_action(waypoints, self.env.joint_low, self.env.joint_high)


def _dif_planner(method: str, particles: int, checkpoint: str | None, seed: int) -> PickPlanner:
    model, info, _ = load_grasp_dif(checkpoint or shipped_checkpoint())
    return PickPlanner(method, particles, model, info["training_mugs"], seed=seed)


def joint_dif_policy(env: gym.Env, seed: int, particles: int = 25, checkpoint: str | None = None) -> PickPolicy:
    return PickPolicy(env, _dif_planner("joint-dif", particles, checkpoint, seed), seed)


def decoupled_policy(env: gym.Env, seed: int, particles: int = 100, checkpoint: str | None = None) -> PickPolicy:
    return PickPolicy(env, _dif_planner("decoupled", particles, checkpoint, seed), seed)
