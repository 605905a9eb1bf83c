"""The policies each registered env supports, by short name: what `mg record ENV --policy NAME`
and `mg eval` run.

A policy is a factory `factory(env, seed, **kwargs) -> policy(obs) -> action` named by its import
path (the contract of `training.runner`). Every env has the scripted `random` and `hold`; the
structured policies are listed per env id. A `module:function` path is taken as it is, for
the user's own factories.
"""

from __future__ import annotations

from training.arguments import UsageError

SCRIPTED = {"random": "training.scripted:random_actions", "hold": "training.scripted:hold_still"}
ENV_POLICIES: dict[str, dict[str, str]] = {
    "mg/CageReach-v0": {
        "cep": "mg_policies.cep.reach:cep_policy",
        "rmp": "mg_policies.baselines.rmp:rmp_policy",
        "apf": "mg_policies.baselines.apf:apf_policy",
    },
    "mg/S2VectorField-v0": {"field": "mg_policies.iflow.policy:field_policy"},
    "mg/SE2Peg-v0": {"field": "mg_policies.iflow.arm_policy:arm_field_policy"},
    "mg/SE3Pour-v0": {"field": "mg_policies.iflow.arm_policy:arm_field_policy"},
    "mg/PuckHit-v0": {"strike": "mg_policies.arm.strike:puck_strike_policy"},
    "mg/GraspMug-v0": {"dif": "mg_policies.grasp.policy:dif_grasp_policy"},
    "mg/PickClutter-v0": {
        "joint-dif": "mg_policies.pick.policy:joint_dif_policy",
        "decoupled": "mg_policies.pick.policy:decoupled_policy",
    },
}


def policies_for(env_id: str) -> dict[str, str]:
    """Short name -> factory path of every policy that fits `env_id`."""
    return {**ENV_POLICIES.get(env_id, {}), **SCRIPTED}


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
