"""`IFlowGoal`: the agent's action moves the attractor of a stable vector field on S².

The agent outputs a normalised Box in [-1, 1]^2: a goal offset u = action · `max_offset`
(rad) in the tangent coordinates of the env's goal g (frame `mg_envs.lie.s2.tangent_basis`).
For each agent step the wrapper recentres the field at the offset goal g' = Exp_g(E(g)·u)
(`s2.exp_coords`) and runs it as the controller (`FieldPolicy`) for `inner_steps` env steps.
The field stays stable whatever the agent asks: it converges to g', and g' is within
`max_offset` of g. The action 0 gives g' = g exactly, so it reproduces the plain field
policy. Rewards stay the env's (towards its true goal g) and are summed over the inner steps
(so the reward is no longer `compute_reward` of one step: use it for on-policy RL, not HER).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from mg_envs.core.validation import validated_action
from mg_envs.lie import s2
from mg_policies.iflow.policy import FieldPolicy, VelocityFn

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


class IFlowGoal(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """An iFlow goal offset as the action of a `mg/S2VectorField-v0` env.

    Args:
        env: an S2VectorField env (wrapped or not).
        velocity_fn: the stable field, `velocity_fn(x, goal) -> tangent velocity` on torch
            tensors (..., 3) (e.g. `StableVectorField.velocity`, or
            `mg_policies.iflow.policy.latent_field`).
        inner_steps: env steps per agent step.
        max_offset: rad of goal offset for a unit action component.
        dtype: torch dtype the field is evaluated in.
    """

    def __init__(
        self,
        env: gym.Env,
        velocity_fn: VelocityFn,
        inner_steps: int = 10,
        max_offset: float = 0.5,
        dtype: torch.dtype = torch.float64,
    ):
        gym.utils.RecordConstructorArgs.__init__(
            self, velocity_fn=velocity_fn, inner_steps=inner_steps, max_offset=max_offset, dtype=dtype
        )
        gym.Wrapper.__init__(self, env)
        _check_inner_spaces(env)
        if inner_steps < 1 or not 0 < max_offset < np.pi:
            raise ValueError(f"need inner_steps >= 1 and 0 < max_offset < pi, got {inner_steps} and {max_offset}")
        self.inner_steps, self.max_offset = int(inner_steps), float(max_offset)
        self.policy = FieldPolicy(velocity_fn, env, dtype=dtype)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.offset_goal: np.ndarray | None = None
        self._obs: dict[str, np.ndarray] | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._obs, info = self.env.reset(seed=seed, options=options)
        self.offset_goal = None
        return self._obs, info

    def goal_for(self, action: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """g' = Exp_g(E(g)·(action · max_offset)) for a normalised action (clipped to [-1, 1])."""
        u = np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self.max_offset
        offset = s2.exp_coords(torch.from_numpy(np.asarray(goal, dtype=float)), torch.from_numpy(u)).numpy()
        return offset / np.linalg.norm(offset)

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        action = validated_action(action, self.action_space.shape)
        self.offset_goal = self.goal_for(action, self._obs["desired_goal"])
        total, terminated, truncated, info = 0.0, False, False, {}
        for _ in range(self.inner_steps):
            self._obs, reward, terminated, truncated, info = self.env.step(self.policy(self._obs, self.offset_goal))
            total += float(reward)
            if terminated or truncated:
                break
        return self._obs, total, terminated, truncated, {**info, "offset_goal": self.offset_goal.copy()}
