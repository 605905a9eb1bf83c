"""mg environments: `import mg_envs` registers the `mg/` ids with gymnasium.

Each task declares itself once, in `mg_envs/<task>/task.py` (`mg_envs.task.Task`); the list
below names those declarations, so adding a task is its folder and one line here.
"""

import os

from mg_envs.task import register_tasks

# Headless offscreen rendering: MuJoCo reads MUJOCO_GL when it is first imported.
if "MUJOCO_GL" not in os.environ and "DISPLAY" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"

from mg_envs.core.mujoco_warnings import route_mujoco_warnings  # noqa: E402  (after MUJOCO_GL)

route_mujoco_warnings()

TASK_MODULES = (
    "mg_envs.cage_reach.task",
    "mg_envs.puck_hit.task",
    "mg_envs.s2_field.task",
    "mg_envs.se2_peg.task",
    "mg_envs.se3_pour.task",
    "mg_envs.grasp_mug.task",
    "mg_envs.pick_clutter.task",
)
register_tasks(TASK_MODULES)
