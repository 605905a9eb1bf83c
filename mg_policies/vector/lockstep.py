"""`Lockstep`, the layer that lets a vector env step its structured-policy envs together.

A vector env steps its envs one by one (`env.step(action)`, through whatever wrappers it or
its user put on top, e.g. SB3's `Monitor`). Put on top of a structured-policy env (a
`MacroStepWrapper`, with at most observation wrappers such as `FlattenObservation` above
it), `Lockstep` lets the vector env first compute the agent steps of all its envs at once
(`lockstep_steps`: `macro_step.agent_steps`, whose inner steps solve every env's structured
policy in one call) and then hands each env's result up when that env is stepped.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from mg_policies.common.macro_step import MacroStepWrapper, agent_steps


class Lockstep(gym.Wrapper):
    """A structured-policy env whose next step result is computed with the other envs'."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.above: list[gym.ObservationWrapper] = []  # from the macro wrapper up to `env`
        layer = env
        while not isinstance(layer, MacroStepWrapper):
            if not isinstance(layer, gym.ObservationWrapper):
                raise TypeError(
                    "Lockstep needs a structured-policy wrapper with at most observation wrappers on top, "
                    f"found {type(layer).__name__}"
                )
            self.above.insert(0, layer)
            layer = layer.env
        self.macro: MacroStepWrapper = layer
        self._result: tuple | None = None

    def step(self, action):
        if self._result is None:
            raise RuntimeError("a Lockstep env steps inside its vector env's step (lockstep_steps first)")
        result, self._result = self._result, None
        return result

    def take(self, result: tuple) -> None:
        """The result of this env's next `step`, computed by `lockstep_steps`."""
        obs, *rest = result
        for wrapper in self.above:
            obs = wrapper.observation(obs)
        self._result = (obs, *rest)


def lockstep_steps(envs: list[Lockstep], actions: list[Any]) -> None:
    """Compute the next agent step of each env for its action, all together (grouped by
    structured-policy class and inner step count), for each env's next `step` to return."""
    groups: dict[tuple, list[int]] = {}
    for i, env in enumerate(envs):
        groups.setdefault((type(env.macro), env.macro.inner_steps), []).append(i)
    for members in groups.values():
        results = agent_steps([envs[i].macro for i in members], [actions[i] for i in members])
        for i, result in zip(members, results):
            envs[i].take(result)
