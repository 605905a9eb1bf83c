"""`MacroStepWrapper`: the base of every wrapper whose action is a structured policy's
parameters (thesis Sec. 4.4): one agent step conditions the policy once, then the policy drives
the env for `inner_steps` env steps.

A subclass gives its normalised action space and fills three hooks: `condition(action)` (take
the agent's action, clipped into the space, once per agent step), `inner_action(obs)` (the
structured policy's env action) and optionally `on_reset(seed)` and `step_info(info)`. The
agent step ends early when an inner step ends the episode. Its reward is the env's reward at
its last inner step: for a goal-conditioned env, `compute_reward` of the goals the agent step
ends at with that step's info, which the wrapper forwards as its own `compute_reward`, so the
wrapped env stays goal-conditioned (HER relabels its transitions; SB3's checker passes).
Summing the inner rewards, as an action repeat does, would make neither hold.

The wrapper's constructor keywords are its spec (gymnasium's `RecordConstructorArgs`): they must
be JSON data, with no callables, tensors or dtypes, so that `env.spec` serialises
(`env.spec.to_json()`) and `gymnasium.make(env.spec)` rebuilds the same wrapper.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mg_envs.core.validation import validated_action
from mg_policies.common.checkpoints import plain_data


def _handed_out(obs: Any) -> Any:
    """The observation for the caller: a Dict observation's own dict, so that a caller that
    rewrites its entries in place (torchrl's GymWrapper turns them into tensors) leaves the
    structured policy's copy as the env gave it."""
    return dict(obs) if isinstance(obs, dict) else obs


class MacroStepWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """`inner_steps` env steps of a structured policy per agent step (module docstring).

    Args:
        env: the env the structured policy drives.
        action_space: the agent's action space, a bounded Box.
        inner_steps: env steps per agent step.
        spec: every other constructor keyword of the subclass, as JSON data.
    """

    def __init__(self, env: gym.Env, action_space: gym.spaces.Box, inner_steps: int, spec: dict[str, Any]):
        plain_data(spec, f"{type(self).__name__}'s arguments")
        gym.utils.RecordConstructorArgs.__init__(self, inner_steps=inner_steps, **spec)
        gym.Wrapper.__init__(self, env)
        if isinstance(inner_steps, bool) or not isinstance(inner_steps, int) or inner_steps < 1:
            raise ValueError(f"inner_steps must be an integer >= 1, got {inner_steps!r}")
        self.inner_steps = inner_steps
        self.action_space = action_space
        self._obs: Any = None

    # --- hooks ---------------------------------------------------------------------------------
    def condition(self, action: np.ndarray) -> None:
        """Take the agent's action (validated and clipped into the action space)."""
        raise NotImplementedError

    def inner_action(self, obs: Any) -> np.ndarray:
        """The structured policy's action for the inner env at observation `obs`."""
        raise NotImplementedError

    def on_reset(self, seed: int | None) -> None:
        """Prepare the structured policy for a new episode (after the inner env's reset)."""

    def step_info(self, info: dict[str, Any]) -> dict[str, Any]:
        """The info of an agent step, from the last inner step's."""
        return info

    # --- the loop ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._obs, info = self.env.reset(seed=seed, options=options)
        self.on_reset(seed)
        return _handed_out(self._obs), info

    def step(self, action):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        action = validated_action(action, self.action_space.shape)
        self.condition(np.clip(action, self.action_space.low, self.action_space.high))
        for _ in range(self.inner_steps):
            self._obs, reward, terminated, truncated, info = self.env.step(self.inner_action(self._obs))
            if terminated or truncated:
                break
        return _handed_out(self._obs), float(reward), terminated, truncated, self.step_info(info)

    def compute_reward(self, achieved_goal, desired_goal, info):
        """The wrapped goal-conditioned env's `compute_reward` (an agent step's reward is its last
        inner step's)."""
        return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, info)
