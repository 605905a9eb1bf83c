"""The policies each registered env supports, by short name: what `mg record ENV --policy NAME`
and `mg eval` run.

A policy is a factory `factory(env, seed, **kwargs) -> policy(obs) -> action` named by its import
path (the contract of `training.runner`). Every env has the scripted `random` and `hold`; the
structured and expert policies are its task's declaration's (`mg_envs.task.Task.policies`). A
`module:function` path is taken as it is, for the user's own factories.
"""

from __future__ import annotations

from mg_envs.errors import UsageError
from mg_envs.task import task_of

SCRIPTED = {"random": "training.scripted:random_actions", "hold": "training.scripted:hold_still"}


def policies_for(env_id: str) -> dict[str, str]:
    """Short name -> factory path of every policy that fits `env_id`."""
    task = task_of(env_id)
    return {**(task.policies if task else {}), **SCRIPTED}


def policy_path(env_id: str, policy: str) -> str:
    """The factory path of `policy` (a short name of `env_id`'s or a `module:function` path);
    a `UsageError` listing the env's policies for a name that does not fit it."""
    if ":" in policy:
        return policy
    known = policies_for(env_id)
    if policy not in known:
        raise UsageError(
            f"policy {policy!r} does not fit {env_id}; its policies: {', '.join(known)} (or a module:function factory)"
        )
    return known[policy]
