"""The declaration of `mg/S2VectorField-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/S2VectorField-v0",
    entry_point="mg_envs.s2_field.env:S2VectorFieldEnv",
    max_episode_steps=1000,  # 10 s at dt 0.01: four times the 2.5 s of the LASA demonstrations
    summary="a point on S² follows LASA-shaped motions to an attractor",
    policies={"field": "mg_policies.iflow.policy:field_policy"},
    wrappers={"iflow-goal": "mg_policies.wrappers.iflow_goal:IFlowGoal"},
    experiments=("lasa-s2", "lasa-2d"),
)
