"""The declaration of `mg/CageReach-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/CageReach-v0",
    entry_point="mg_envs.cage_reach.env:CageReachEnv",
    max_episode_steps=7500,  # 30 s at 250 Hz
    summary="7-DoF arm reaches a target through obstacles (6 scenes, 3D or 6D goal)",
    policies={
        "cep": "mg_policies.cep.reach:cep_policy",
        "rmp": "mg_policies.baselines.rmp:rmp_policy",
        "apf": "mg_policies.baselines.apf:apf_policy",
    },
    wrappers={
        "cep": "mg_policies.wrappers.cep_action:CEPAction",
        "direct-osc": "mg_policies.wrappers.direct_osc:DirectOSC",
    },
    experiments=("cage", "rl"),
)
