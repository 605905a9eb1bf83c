"""`mg bench env`: env steps per second under random actions, next to raw `mj_step` per second
of the same MuJoCo model in the same run; and, for every structured-policy wrapper an env takes
(its task's declaration, `mg_envs.task.Task.wrappers`; `iflow-goal` on S² only, an arm's
field needs a checkpoint), agent steps per second under random actions and the low-level env steps per
second they make. `--peer`, timing against an env of another Python in turns, is
training.bench.peer."""

from __future__ import annotations

import copy
import time

import gymnasium as gym
from tqdm import tqdm

from mg_envs.task import task_of
from training.bench.peer_worker import timed_steps
from training.registry import mg_env_ids  # imports mg_envs, which sets MUJOCO_GL before mujoco loads

DEFAULT_STEPS = 2000  # env steps of an env with a time limit
ONE_STEP_EPISODES = 3  # steps of an env whose every step is a whole episode

# mujoco is imported in the functions, after mg_envs: imported first, it would pick GLFW
# rendering on a headless host for the whole process (seen as `mg record` failing after this).


def env_steps_per_second(env: gym.Env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return steps / timed_steps(env, steps)["seconds"]


def raw_mj_steps_per_second(env: gym.Env, steps: int, seed: int) -> float:
    """mj_step calls per second of the env's model on a copy of its data, from the env's
    seeded start state, with the arm's motors holding it against gravity (constant torques,
    as the env's computed torque would at rest): bare physics in the states the env sees."""
    import mujoco

    arm = env.unwrapped
    env.reset(seed=seed)
    model, data = arm.model, copy.copy(arm.data)
    mujoco.mj_forward(model, data)
    if hasattr(arm, "actuator_ids"):
        data.ctrl[arm.actuator_ids] = data.qfrc_bias[arm.arm_dof_ids]  # one motor per arm joint
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return steps / (time.perf_counter() - start)


class _CountSteps(gym.Wrapper):
    """Counts the env steps a structured policy makes below its wrapper."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.count = 0

    def step(self, action):
        self.count += 1
        return self.env.step(action)


def wrapper_rows(env_id: str, wrappers: list[str], steps: int, seed: int, mj_steps: float | None) -> list[dict]:
    """Agent and low-level steps per second of each of `wrappers` that `env_id`'s task declares
    and that runs without arguments (the others are named as skipped); `mj_steps`: the env's
    mj_step calls per env step."""
    from mg_policies.wrappers import structured_wrapper

    rows = []
    for name in (name for name in wrappers if name in task_of(env_id).wrappers):
        counter = _CountSteps(gym.make(env_id, disable_env_checker=True))
        try:
            env = structured_wrapper(name, counter)
        except (TypeError, ValueError) as error:  # a wrapper that needs arguments (an arm's IFlowGoal: a checkpoint)
            tqdm.write(f"bench env: skipped {name} on {env_id}: {error}")
            continue
        env.reset(seed=seed)
        env.action_space.seed(seed)
        counter.count = 0
        seconds = timed_steps(env, steps)["seconds"]
        rows.append(
            {
                "env": env_id,
                "wrapper": name,
                "agent_steps_per_s": steps / seconds,
                "env_steps_per_s": counter.count / seconds,
                "raw_mj_steps_per_s": None,
                "mj_steps_per_env_step": mj_steps,
            }
        )
        env.close()
    return rows


def one_step_physics(env: gym.Env, episodes: int, seed: int) -> float:
    """The mean mj_step calls of one step of an env whose step is a whole episode: the time its
    step simulates on the MuJoCo data it steps (a grasp test's own, or the env's), reset to 0
    by each episode's reset, over the timestep."""
    total = 0.0
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        env.step(env.action_space.sample())
        inner = env.unwrapped
        simulated = getattr(inner, "checker", inner)  # GraspMug simulates its grasp test's scene
        total += simulated.data.time / simulated.model.opt.timestep
    return total / episodes


def default_steps(env_id: str) -> int:
    """Env steps to time `env_id` for: `DEFAULT_STEPS`, or `ONE_STEP_EPISODES` for an env whose
    every step is a whole episode (its task declares no time limit: a grasp test, a pick)."""
    task = task_of(env_id)
    return ONE_STEP_EPISODES if task is not None and task.max_episode_steps is None else DEFAULT_STEPS


def bench_envs(
    steps: int | None = None, seed: int = 0, env_ids: list[str] | None = None, wrappers: list[str] | None = None
) -> list[dict]:
    """Rows per env (`wrapper` "none") and per wrapper of `wrappers` (default every one) it takes,
    each env timed for `steps` env steps (default `default_steps`), each wrapper for a tenth as
    many agent steps (at least one)."""
    import mujoco

    from mg_policies.wrappers import WRAPPER_NAMES

    wrappers = [name for name in (WRAPPER_NAMES if wrappers is None else wrappers) if name != "none"]
    rows = []
    for env_id in tqdm(env_ids or mg_env_ids(), desc="bench env", unit="env"):
        env_steps = steps or default_steps(env_id)
        env = gym.make(env_id, disable_env_checker=True)
        substeps = getattr(env.unwrapped, "substeps", None)
        has_mujoco = isinstance(getattr(env.unwrapped, "model", None), mujoco.MjModel)
        per_second = env_steps_per_second(env, env_steps, seed)
        raw = raw_mj_steps_per_second(env, env_steps * substeps, seed) if has_mujoco and substeps else None
        if task_of(env_id).max_episode_steps is None:  # a step is a whole episode: its real physics
            substeps = round(one_step_physics(env, ONE_STEP_EPISODES, seed), 1)
        rows.append(
            {
                "env": env_id,
                "wrapper": "none",
                "agent_steps_per_s": per_second,
                "env_steps_per_s": per_second,
                "raw_mj_steps_per_s": raw,
                "mj_steps_per_env_step": substeps,
            }
        )
        env.close()
        rows += wrapper_rows(env_id, wrappers, max(1, env_steps // 10), seed, substeps)  # agent step: ~10 env steps
    return rows
