"""`mg demo`: the main job on embedded defaults, outputs under `--out` (default runs/demo).

Composable Energy Policies (50 particles, one optimisation step) drive the 7-DoF arm in
`mg/CageReach-v0` into the cage of scene `cage_1`. It writes `demo.gif` (the episode at
25 fps), `demo.png` (four frames of it) and `summary.json`, and returns the outcome.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym

import mg_envs  # noqa: F401
from mg_policies.cep.reach import cep_policy
from training.record import record_episode, write_gif, write_strip

SCENE = "cage_1"
FRAME_EVERY = 10  # env steps between GIF frames (25 fps at 250 Hz)


def run_demo(out: str = "runs/demo", seed: int = 0, max_steps: int = 7500) -> dict:
    out_dir = Path(out)
    env = gym.make("mg/CageReach-v0", scene=SCENE, render_mode="rgb_array", width=400, height=400)
    obs, _ = env.reset(seed=seed)
    policy = cep_policy(env, seed=seed, particles=50, steps=1)
    recording = record_episode(env, policy, obs, max_steps, FRAME_EVERY, desc="demo")
    control_dt = env.unwrapped.control_dt
    env.close()
    write_gif(recording.frames, out_dir / "demo.gif", FRAME_EVERY * control_dt)
    write_strip(recording.frames, out_dir / "demo.png")
    info, step = recording.info, recording.steps
    summary = {
        "env": "mg/CageReach-v0",
        "scene": SCENE,
        "controller": "CEP (50 particles, 1 optimisation step)",
        "seed": seed,
        "steps": step,
        "time_s": step * control_dt,
        "success": info["success"],
        "collision": info["collision"],
        "final_distance_m": info.get("distance"),
        "mean_control_step_ms": 1e3 * recording.policy_seconds / max(step, 1),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary
