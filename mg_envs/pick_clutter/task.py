"""The declaration of `mg/PickClutter-v0` (`mg_envs.task`)."""

from mg_envs.task import Task

TASK = Task(
    id="mg/PickClutter-v0",
    entry_point="mg_envs.pick_clutter.env:PickClutterEnv",
    max_episode_steps=None,  # one pick per episode: it terminates itself
    summary="7-DoF arm with gripper picks a mug amidst floating clutter",
    policies={
        "joint-dif": "mg_policies.pick.policy:joint_dif_policy",
        "decoupled": "mg_policies.pick.policy:decoupled_policy",
    },
    wrappers={"grasp-cost": "mg_policies.wrappers.grasp_cost:GraspCost"},
    experiments=("pick",),
)
