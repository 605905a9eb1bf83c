"""`GraspCost`: the agent sets the cost of the joint grasp-and-motion planner of
`mg/PickClutter-v0` (thesis Sec. 5.4); the wrapper plans the pick and executes it.

## Action Space
`Box(-1, 1, (6,), float32)`:
- a[0], a[1], a[2] scale the weights of the grasp energy, of the clearance costs (obstacles,
  table, mug) and of the motion costs (smoothness, speed, approach) of `CostWeights` by
  10^(a_i · `DECADES`);
- a[3:6] the grasp-region preference: its direction d = a[3:6] / ‖a[3:6]‖ is the preferred
  approach of the palm in the mug's frame (e.g. (0, 0, −1): from above), weighted by
  `PREFERENCE_WEIGHT` · ‖a[3:6]‖ / √3 (no preference at 0).

Each step plans with `joint-dif` (`mg_policies.pick.policy.PickPlanner`, `particles`
trajectories, its noise drawn from the env's `np_random`, so seeded by `reset(seed=...)`) and
runs the planned trajectory in the env: one pick per step, the env's reward, termination and
`info` (with the `weights` used; the plan's seconds are the wrapper's `plan_seconds`, out of
`info` so that a seeded step's info stays the same). Observations are the env's.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from mg_envs.core.validation import integer, validated_action
from mg_envs.pick_clutter.env import waypoints_to_action
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint
from mg_policies.pick.costs import CostWeights
from mg_policies.pick.policy import PickPlanner

DECADES = 1.0
PREFERENCE_WEIGHT = 10.0
CLEARANCE_COSTS = ("collision", "table", "mug")
MOTION_COSTS = ("smoothness", "speed", "approach")


def action_weights(action: np.ndarray, base: CostWeights | None = None) -> tuple[CostWeights, np.ndarray | None]:
    """(the cost weights, the preferred approach or None) of a normalised action (module
    docstring), scaling `base` (default `CostWeights()`)."""
    base = base or CostWeights()
    action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    grasp, clearance, motion = 10.0 ** (DECADES * action[:3])
    scaled = {"grasp": base.grasp * grasp}
    scaled |= {name: getattr(base, name) * clearance for name in CLEARANCE_COSTS}
    scaled |= {name: getattr(base, name) * motion for name in MOTION_COSTS}
    preference = float(np.linalg.norm(action[3:6]))
    if preference < 1e-9:
        return replace(base, **scaled), None
    weights = replace(base, **scaled, preference=PREFERENCE_WEIGHT * preference / math.sqrt(3.0))
    return weights, action[3:6] / preference


class GraspCost(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The planner's cost as the action of a `mg/PickClutter-v0` env (module docstring).

    Args:
        env: a `mg/PickClutter-v0` env.
        particles: the planner's trajectories.
        seed: the shape codes' fits for mugs the model was not trained on.
        checkpoint: an SE(3)-DiF checkpoint (default the shipped one).
    """

    def __init__(self, env: gym.Env, particles: int = 25, seed: int = 0, checkpoint: str | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, particles=particles, seed=seed, checkpoint=checkpoint)
        gym.Wrapper.__init__(self, env)
        inner = env.unwrapped
        if not (hasattr(inner, "layout") and hasattr(inner, "joint_low")):
            raise TypeError(f"GraspCost needs a mg/PickClutter-v0 env, got {type(inner).__name__}")
        particles, seed = integer("particles", particles, 1), integer("seed", seed)
        if checkpoint is not None and not Path(checkpoint).is_file():
            raise FileNotFoundError(
                f"checkpoint {checkpoint!r}: no such file (an SE(3)-DiF checkpoint, mg train grasp-dif)"
            )
        model, info, _ = load_grasp_dif(checkpoint or shipped_checkpoint())
        self.planner = PickPlanner("joint-dif", particles, model, info["training_mugs"], seed=seed)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

    @property
    def plan_seconds(self) -> float:
        """The last plan's seconds (out of `info`, so that a seeded step's info stays the same)."""
        return self.planner.plan_seconds

    def step(self, action):
        action = validated_action(action, self.action_space.shape)
        weights, preferred = action_weights(action)
        inner = self.env.unwrapped
        generator = torch.Generator().manual_seed(int(inner.np_random.integers(2**62)))
        waypoints = self.planner.plan(inner, generator, weights, preferred)
        obs, reward, terminated, truncated, info = self.env.step(
            waypoints_to_action(waypoints, inner.joint_low, inner.joint_high)
        )
        return obs, reward, terminated, truncated, {**info, "weights": asdict(weights)}
