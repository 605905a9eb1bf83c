"""The structured-policy wrappers by the names `mg train --wrapper` takes.

Which wrapper a name means on an env is the env's task declaration's (`mg_envs.task.Task.wrappers`):
`cep` is `CEPAction` on `mg/CageReach-v0` and `CEPVelocity` on `mg/PuckHit-v0`.
"""

from __future__ import annotations

import gymnasium as gym

from mg_envs.task import declared_tasks, resolve, task_of

WRAPPER_NAMES = ("none", *dict.fromkeys(name for task in declared_tasks().values() for name in task.wrappers))


def structured_wrapper(name: str, env: gym.Env, **kwargs) -> gym.Env:
    """`env` (a registered `mg/` env) wrapped by the structured policy `name` that its task
    declares, with the wrapper's keyword arguments; `none` leaves the env as it is (the agent
    acts on its native action space). ValueError for a name that the env's task does not list.
    """
    if name not in WRAPPER_NAMES:
        raise ValueError(f"unknown wrapper {name!r}; choose from {WRAPPER_NAMES}")
    if name == "none":
        if kwargs:
            raise ValueError(f"the wrapper 'none' takes no arguments, got {sorted(kwargs)}")
        return env
    env_id = env.spec.id if env.spec is not None else None
    task = task_of(env_id)
    if task is None:
        raise ValueError(f"the wrapper {name!r} needs an env made by gymnasium.make of a mg/ id, got {env_id!r}")
    if name not in task.wrappers:
        fitting = ", ".join(task.wrappers) or "none"
        raise ValueError(f"the wrapper {name!r} does not fit {env_id}; its wrappers: {fitting}")
    return resolve(task.wrappers[name])(env, **kwargs)
