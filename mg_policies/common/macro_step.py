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

    @classmethod
    def inner_actions(cls, wrappers: list[MacroStepWrapper], observations: list[Any]) -> list[np.ndarray]:
        """`inner_action` of each of `wrappers` (all of this class) at its observation, in one
        call: a subclass whose policy solves many envs at once overrides it, with the same
        results as `inner_action` one by one (`mg_policies.vector` steps N envs this way)."""
        return [wrapper.inner_action(obs) for wrapper, obs in zip(wrappers, observations)]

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
        return agent_steps([self], [action])[0]

    def compute_reward(self, achieved_goal, desired_goal, info):
        """The wrapped goal-conditioned env's `compute_reward` (an agent step's reward is its last
        inner step's)."""
        return self.env.unwrapped.compute_reward(achieved_goal, desired_goal, info)


def agent_steps(wrappers: list[MacroStepWrapper], actions: list) -> list[tuple]:
    """One agent step of each of `wrappers` (of one class, with equal `inner_steps`) for its
    action: the (obs, reward, terminated, truncated, info) of each, as its own `step` gives
    them. The inner steps go in lockstep, each one's structured-policy actions of all the
    wrappers still running from one `inner_actions` call; a wrapper whose inner env ends its
    episode stops there."""
    kind, inner_steps = type(wrappers[0]), wrappers[0].inner_steps
    if any(type(wrapper) is not kind or wrapper.inner_steps != inner_steps for wrapper in wrappers):
        raise ValueError("agent_steps steps wrappers of one class with equal inner_steps")
    for wrapper, action in zip(wrappers, actions):
        if wrapper._obs is None:
            raise RuntimeError("call reset() before step()")
        action = validated_action(action, wrapper.action_space.shape)
        wrapper.condition(np.clip(action, wrapper.action_space.low, wrapper.action_space.high))
    results: list[tuple] = [()] * len(wrappers)
    running = list(range(len(wrappers)))
    for _ in range(inner_steps):
        inner = kind.inner_actions([wrappers[i] for i in running], [wrappers[i]._obs for i in running])
        still_running = []
        for i, inner_action in zip(running, inner):
            wrapper = wrappers[i]
            wrapper._obs, reward, terminated, truncated, info = wrapper.env.step(inner_action)
            results[i] = (reward, terminated, truncated, info)
            if not (terminated or truncated):
                still_running.append(i)
        running = still_running
        if not running:
            break
    return [
        (_handed_out(wrapper._obs), float(reward), terminated, truncated, wrapper.step_info(info))
        for wrapper, (reward, terminated, truncated, info) in zip(wrappers, results)
    ]
