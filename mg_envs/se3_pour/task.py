"""The declaration of `mg/SE3Pour-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/SE3Pour-v0",
    entry_point="mg_envs.se3_pour.env:SE3PourEnv",
    max_episode_steps=1500,  # 15 s at 100 Hz
    summary="7-DoF arm pours 4 balls from a cup into a pot",
    policies={"field": "mg_policies.iflow.arm_policy:arm_field_policy"},
    wrappers={"iflow-goal": "mg_policies.wrappers.iflow_goal:IFlowGoal"},
    experiments=("pour",),
)
