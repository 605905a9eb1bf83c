"""The hyperparameter `curriculum` of an SB3 run: `{"from": {ARG: value, ...}, "steps": N}`.

Over the run's first N agent steps each env argument ARG moves linearly, in 100 even steps, from
its `from` value to the run's `env_kwargs` value (the one `mg eval policy` evaluates at), set in
every env through its `set_curriculum(**values)`, which an env that takes a curriculum defines
(`mg/SE2Peg-v0`: the wall's range, from 0, where the demonstrations' field inserts, to the
table's). An env takes the values from its next reset on; a resumed run carries on from its
timesteps.
"""

from __future__ import annotations

import math
from typing import Any

from mg_envs.errors import UsageError

INCREMENTS = 100  # the values change 100 times over the curriculum's steps


def check_curriculum(curriculum: Any, env_kwargs: dict, env) -> None:
    """A `UsageError` for a malformed curriculum, an argument the run does not set or an env
    without `set_curriculum`."""
    if curriculum is None:
        return
    if not isinstance(curriculum, dict) or set(curriculum) != {"from", "steps"}:
        raise UsageError(f'curriculum must be {{"from": {{ARG: value}}, "steps": N}}, got {curriculum!r}')
    start, steps = curriculum["from"], curriculum["steps"]
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise UsageError(f"curriculum steps must be an integer >= 1, got {steps!r}")
    if not isinstance(start, dict) or not start:
        raise UsageError(f"curriculum from must name env arguments and their first values, got {start!r}")
    for name, value in start.items():
        if name not in env_kwargs:
            raise UsageError(f"curriculum from {name!r}: the run's --env-kwargs set no {name!r} to move it towards")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                   for v in (value, env_kwargs[name])):  # fmt: skip
            raise UsageError(f"curriculum {name!r} moves between numbers, got {value!r} and {env_kwargs[name]!r}")
    if not hasattr(env.unwrapped, "set_curriculum"):
        raise UsageError(f"curriculum: {type(env.unwrapped).__name__} takes none (it has no set_curriculum)")
    try:
        env.unwrapped.set_curriculum(**curriculum_values(curriculum, env_kwargs, 0))  # its own range checks
    except (TypeError, ValueError) as error:
        raise UsageError(f"curriculum: {error}") from None


def curriculum_values(curriculum: dict, env_kwargs: dict, timesteps: int) -> dict[str, float]:
    """The curriculum's env arguments after `timesteps` agent steps (module docstring)."""
    fraction = math.floor(INCREMENTS * min(1.0, timesteps / curriculum["steps"])) / INCREMENTS
    values = {}
    for name, first in curriculum["from"].items():
        last = float(env_kwargs[name])
        value = last if fraction >= 1.0 else first + (last - first) * fraction
        values[name] = min(max(value, min(first, last)), max(first, last))
    return values


class Curriculum:
    """Sets a run's curriculum in its vector env as the agent steps go by."""

    def __init__(self, curriculum: dict | None, env_kwargs: dict):
        self.curriculum, self.env_kwargs, self.values = curriculum, env_kwargs, None

    def update(self, vec_env, timesteps: int) -> None:
        if self.curriculum is None:
            return
        values = curriculum_values(self.curriculum, self.env_kwargs, timesteps)
        if values != self.values:
            vec_env.env_method("set_curriculum", **values)
            self.values = values
