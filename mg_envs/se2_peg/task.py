"""The declaration of `mg/SE2Peg-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/SE2Peg-v0",
    entry_point="mg_envs.se2_peg.env:SE2PegEnv",
    max_episode_steps=1000,  # 10 s at 100 Hz
    summary="5-DoF planar arm puts a peg into a hole in a wall",
    policies={"field": "mg_policies.iflow.arm_policy:arm_field_policy"},
    wrappers={"iflow-goal": "mg_policies.wrappers.iflow_goal:IFlowGoal"},
    experiments=("peg", "rl"),
)
