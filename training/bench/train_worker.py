"""The timing side of `mg bench train`: one tree's agent steps per second, in a process of its own.

Run as `python train_worker.py '{"env_id": ..., "wrapper": ..., "algo": ..., "envs": N,
"vectorization": ..., "steps": T, "seed": s}'` with the tree to time first on PYTHONPATH
(this tree, or the `--peer-tree` checkout), it builds the tree's own training setup
(`training.train.run_config.RunConfig`, `training.train.sb3`: the vector env and the SB3
model with the task's hyperparameters), then times, with time.perf_counter,

- `env_steps_per_s`: T agent steps of the vector env under random actions (the envs and their
  structured policy alone), after an untimed warm-up of a few steps (numba loads its cache);
- `train_steps_per_s`: the agent steps of `model.learn(T)` (PPO: whole rollouts) of a fresh
  model on a fresh vector env, per second: envs, structured policy and the learner's updates,
  everything a training step costs; off-policy learners update from the first step
  (`learning_starts` 0: the thesis's 10,000 warm-up steps cost what the env alone costs),

and prints one JSON line: {"ok": true, "env_steps_per_s", "train_steps_per_s", "revision"}, or
{"ok": false, "error"}. Only APIs that trees from before the batched vector envs have too are
used, so the tree before a change can be timed by the same worker.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
import traceback

WARMUP_STEPS = 3


def measure(request: dict) -> dict:
    import numpy as np
    import torch
    from stable_baselines3.common.logger import Logger

    from training.report import git_revision
    from training.train import sb3
    from training.train.run_config import RunConfig, default_hyperparameters

    torch.set_num_threads(1)  # as `mg train`
    fields = {field.name for field in dataclasses.fields(RunConfig)}
    if request["vectorization"] != "subprocess" and "vectorization" not in fields:
        raise ValueError(f"this tree has no --vectorization {request['vectorization']}")
    config = RunConfig(
        env_id=request["env_id"], algo=request["algo"], wrapper=request["wrapper"], seed=request["seed"],
        envs=request["envs"], timesteps=request["steps"],
        **({"vectorization": request["vectorization"]} if "vectorization" in fields else {}),
    )  # fmt: skip
    config.hyperparameters = default_hyperparameters(config.algo, config.env_id)
    steps = -(-request["steps"] // config.envs)  # vector steps: T agent steps over all envs

    vec_env = sb3._vector_env(config)
    vec_env.reset()
    rng = np.random.default_rng(config.seed)
    low, high = vec_env.action_space.low, vec_env.action_space.high
    actions = rng.uniform(low, high, (WARMUP_STEPS + steps, config.envs, *low.shape)).astype(np.float32)
    for action in actions[:WARMUP_STEPS]:
        vec_env.step(action)
    start = time.perf_counter()
    for action in actions[WARMUP_STEPS:]:
        vec_env.step(action)
    env_seconds = time.perf_counter() - start
    vec_env.close()

    if "learning_starts" in config.hyperparameters:
        config.hyperparameters["learning_starts"] = 0  # time the updates; the warm-up is the env-alone figure
    vec_env = sb3._vector_env(config)
    new_model = getattr(sb3, "new_model", None) or sb3._sb3_model  # its name in trees before 2141cb3
    model = new_model(config, vec_env)
    model.set_logger(Logger(folder=None, output_formats=[]))  # older trees' models log to a /tmp/SB3-<date> folder
    start = time.perf_counter()
    model.learn(total_timesteps=request["steps"])  # PPO: whole rollouts, maybe more steps than asked
    train_seconds = time.perf_counter() - start
    vec_env.close()
    return {
        "env_steps_per_s": steps * config.envs / env_seconds,
        "train_steps_per_s": model.num_timesteps / train_seconds,
        "revision": git_revision(),  # the timed tree's: its own training.report
    }


def main() -> None:
    try:
        reply = {"ok": True, **measure(json.loads(sys.argv[1]))}
    except Exception as error:  # reported to the caller, who prints it as a usage error or a row
        traceback.print_exc(file=sys.stderr)
        reply = {"ok": False, "error": f"{type(error).__name__}: {error}"}
    print(json.dumps(reply), flush=True)


if __name__ == "__main__":
    main()
