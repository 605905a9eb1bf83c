"""`mg record`: one episode of a policy in a registered env, rendered to a GIF and a PNG strip.

A policy is a factory `factory(env, seed, **kwargs) -> policy(obs) -> action`, named by one of
the env's short names (`training.policies`: `cep`, `rmp`, `apf` for CageReach, `field` for
S2VectorField, `random` and `hold` for every env) or a `module:function` path, as in `mg eval`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
from tqdm import tqdm

from mg_envs.errors import UsageError
from training.arguments import make_env
from training.output_paths import check_file, write_atomically
from training.policies import policy_path


@dataclass
class Recording:
    """Frames of one episode (the reset state, every `frame_every` steps, the last step),
    its length, its last `info` and the time spent in the policy."""

    frames: list[np.ndarray] = field(default_factory=list)
    steps: int = 0
    info: dict[str, Any] = field(default_factory=dict)
    policy_seconds: float = 0.0


def record_episode(
    env: gym.Env, policy, obs, max_steps: int, frame_every: int, stop_on_success: bool = True, desc: str = "record"
) -> Recording:
    """Run `policy` from the reset observation `obs` until the episode ends, it succeeds (with
    `stop_on_success`) or `max_steps`, rendering every `frame_every` steps."""
    recording = Recording(frames=[env.render()])
    for step in tqdm(range(1, max_steps + 1), desc=desc, unit="step"):
        start = time.perf_counter()
        action = policy(obs)
        recording.policy_seconds += time.perf_counter() - start
        obs, _, terminated, truncated, recording.info = env.step(action)
        recording.steps = step
        within = getattr(env.unwrapped, "step_frames", None)
        if within:  # an env whose one step is a whole motion keeps its own frames (mg/PickClutter-v0)
            recording.frames.extend(within)
        elif step % frame_every == 0:
            recording.frames.append(env.render())
        if terminated or truncated or (stop_on_success and recording.info.get("success")):
            break
    if recording.steps % frame_every:  # the last step's frame, unless it was just taken
        recording.frames.append(env.render())
    return recording


def write_gif(frames: list[np.ndarray], path: Path, seconds_per_frame: float) -> None:
    gif = np.stack(frames)
    write_atomically(path, lambda temporary: iio.imwrite(temporary, gif, duration=1000 * seconds_per_frame, loop=0))


def write_strip(frames: list[np.ndarray], path: Path, count: int = 4) -> None:
    """`count` frames evenly spread over the episode, side by side."""
    picks = np.linspace(0, len(frames) - 1, count).round().astype(int)
    strip = np.concatenate([frames[i] for i in picks], axis=1)
    write_atomically(path, lambda temporary: iio.imwrite(temporary, strip))


def record(
    env_id: str,
    policy: str,
    out: Path,
    seed: int = 0,
    env_kwargs: dict | None = None,
    policy_kwargs: dict | None = None,
    max_steps: int = 1000,
    frame_every: int = 10,
    size: int = 400,
) -> dict[str, Any]:
    """Record one episode to `out` (a .gif) and a four-frame strip beside it (.png); returns a
    summary. Every argument is checked before the episode runs (`UsageError`)."""
    from training.runner import control_dt_of, resolve_policy

    if out.suffix.lower() != ".gif":
        raise UsageError(f"--out must name a .gif file (the PNG strip goes beside it), got {str(out)!r}")
    check_file(out, "--out")
    check_file(out.with_suffix(".png"), "--out's PNG strip")
    clash = sorted({"render_mode", "width", "height"} & set(env_kwargs or {}))
    if clash:
        raise UsageError(f"--env-kwargs sets {clash}, which mg record sets itself (rgb_array, --size)")
    factory = resolve_policy(policy_path(env_id, policy))
    env = make_env(env_id, render_mode="rgb_array", width=size, height=size, **(env_kwargs or {}))
    try:
        try:
            controller = factory(env, seed, **(policy_kwargs or {}))
        except (TypeError, ValueError, FileNotFoundError) as error:  # arguments the factory rejects
            raise UsageError(f"policy {policy!r} with {policy_kwargs or {}}: {error}") from None
        obs, _ = env.reset(seed=seed)
        recording = record_episode(env, controller, obs, max_steps, frame_every)
        dt = getattr(env.unwrapped, "step_seconds", None) or control_dt_of(env)
        seconds_per_frame = getattr(env.unwrapped, "step_frame_seconds", None) or frame_every * dt
    finally:
        env.close()
    write_gif(recording.frames, out, seconds_per_frame)
    write_strip(recording.frames, out.with_suffix(".png"))
    return {
        "env": env_id,
        "policy": policy,
        "seed": seed,
        "steps": recording.steps,
        "time_s": recording.steps * dt,
        "success": bool(recording.info.get("success")),
        "frames": len(recording.frames),
    }
