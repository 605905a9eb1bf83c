"""`IFlowGoal`: the agent's action moves the attractor of a stable vector field on S².

The agent outputs a normalised Box in [-1, 1]^2: a goal offset u = action · `max_offset`
(rad) in the tangent coordinates of the env's goal g (frame `mg_envs.lie.s2.tangent_basis`).
For each agent step the wrapper recentres the field at the offset goal g' = Exp_g(E(g)·u)
(`s2.exp_coords`) and runs it as the controller (`FieldPolicy`) for `inner_steps` env steps
(`mg_policies.common.macro_step`). The field stays stable whatever the agent asks: it converges
to g', and g' is within `max_offset` of g. The action 0 gives g' = g exactly, so it reproduces
the plain field policy. Rewards stay the env's (towards its true goal g).
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import torch

from mg_envs.lie import s2
from mg_policies.common.macro_step import MacroStepWrapper
from mg_policies.iflow.policy import field_policy

OBS_KEYS = ("observation", "achieved_goal", "desired_goal")


def _check_inner_spaces(env: gym.Env) -> None:
    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Dict) or any(
        not isinstance(obs.spaces.get(k), gym.spaces.Box) or obs.spaces[k].shape != (3,) for k in OBS_KEYS
    ):
        raise TypeError(f"IFlowGoal needs a Dict observation of 3-vectors {OBS_KEYS} (a point on S²), got {obs}")
    if not isinstance(act, gym.spaces.Box) or act.shape != (3,):
        raise TypeError(f"IFlowGoal needs a Box(3,) action space of tangent velocities, got {act}")
    if not hasattr(env.unwrapped, "max_speed"):
        raise TypeError(f"IFlowGoal needs an S2VectorField env (with max_speed), got {type(env.unwrapped).__name__}")


class IFlowGoal(MacroStepWrapper):
    """An iFlow goal offset as the action of a `mg/S2VectorField-v0` env.

    Args:
        env: an S2VectorField env (wrapped or not).
        checkpoint: the stable field, a `mg_policies.iflow.save_checkpoint` file (evaluated in
            the dtype it was saved in); None for the exact latent field (Φ = identity,
            `mg_policies.iflow.policy.latent_field`).
        inner_steps: env steps per agent step.
        max_offset: rad of goal offset for a unit action component.
    """

    def __init__(
        self, env: gym.Env, checkpoint: str | None = None, inner_steps: int = 10, max_offset: float = 0.5
    ):
        if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
            raise TypeError(
                f"checkpoint must be the path of a save_checkpoint file or None, got {type(checkpoint).__name__} "
                "(the wrapper's arguments are JSON data, so that env.spec rebuilds it)"
            )
        checkpoint = None if checkpoint is None else str(checkpoint)
        action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(env, action_space, inner_steps, {"checkpoint": checkpoint, "max_offset": max_offset})
        _check_inner_spaces(env)
        if not 0 < max_offset < np.pi:
            raise ValueError(f"need 0 < max_offset < pi, got {max_offset}")
        self.max_offset = float(max_offset)
        self.policy = field_policy(env, 0, checkpoint)
        self.offset_goal: np.ndarray | None = None

    def on_reset(self, seed: int | None) -> None:
        self.offset_goal = None

    def goal_for(self, action: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """g' = Exp_g(E(g)·(action · max_offset)) for a normalised action (clipped to [-1, 1])."""
        u = np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self.max_offset
        offset = s2.exp_coords(torch.from_numpy(np.asarray(goal, dtype=float)), torch.from_numpy(u)).numpy()
        return offset / np.linalg.norm(offset)

    def condition(self, action: np.ndarray) -> None:
        self.offset_goal = self.goal_for(action, self._obs["desired_goal"])

    def inner_action(self, obs) -> np.ndarray:
        return self.policy(obs, self.offset_goal)

    def step_info(self, info: dict) -> dict:
        return {**info, "offset_goal": self.offset_goal.copy()}
