"""mg environments: `import mg_envs` registers the `mg/` ids with gymnasium."""

import os

from gymnasium.envs.registration import register

# Headless offscreen rendering: MuJoCo reads MUJOCO_GL when it is first imported.
if "MUJOCO_GL" not in os.environ and "DISPLAY" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"

register(
    id="mg/CageReach-v0",
    entry_point="mg_envs.cage_reach:CageReachEnv",
    max_episode_steps=7500,  # 30 s at 250 Hz
    kwargs={"scene": "cage_1", "goal": "position"},
)

register(
    id="mg/S2VectorField-v0",
    entry_point="mg_envs.s2_field:S2VectorFieldEnv",
    max_episode_steps=1000,  # 10 s at dt 0.01: four times the 2.5 s of the LASA demonstrations
    kwargs={"shape": "NShape", "goal": [0.0, 0.0, 1.0], "start": "demo"},
)

register(
    id="mg/SE2Peg-v0",
    entry_point="mg_envs.se2_peg:SE2PegEnv",
    max_episode_steps=1000,  # 10 s at 100 Hz
)

register(
    id="mg/SE3Pour-v0",
    entry_point="mg_envs.se3_pour:SE3PourEnv",
    max_episode_steps=1500,  # 15 s at 100 Hz
    kwargs={"start": "random", "disturbance": False, "moving_target": False},
)

register(
    id="mg/PuckHit-v0",
    entry_point="mg_envs.puck_hit:PuckHitEnv",
    max_episode_steps=3000,  # 12 s at 250 Hz: 300 agent steps of 10 env steps (thesis Sec. 4.5.3)
    kwargs={"reward": "r1"},
)

register(
    id="mg/GraspMug-v0",
    entry_point="mg_envs.grasp_mug.env:GraspMugEnv",  # one grasp per episode: it terminates itself
    kwargs={"mugs": "train"},
)

register(
    id="mg/PickClutter-v0",
    entry_point="mg_envs.pick_clutter.env:PickClutterEnv",  # one pick per episode: it terminates itself
    kwargs={"level": "easy", "mugs": "train"},
)
