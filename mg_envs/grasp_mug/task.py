"""The declaration of `mg/GraspMug-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/GraspMug-v0",
    entry_point="mg_envs.grasp_mug.env:GraspMugEnv",
    max_episode_steps=None,  # one grasp per episode: it terminates itself
    summary="the floating gripper grasps, lifts and shakes a mug",
    policies={"dif": "mg_policies.grasp.policy:dif_grasp_policy"},
    experiments=("grasp",),
)
