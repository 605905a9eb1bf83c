"""`mg train ENV_ID --algo ...`: an RL agent acting through a structured policy (thesis Sec.
4.4-4.5.3, Fig. 4.12), with Stable-Baselines3 (ppo, sac, td3, ddpg) or torchrl (torchrl-ppo).

The agent sees the env's observation flattened (a `GoalEnv`'s observation, achieved and
desired goals, one vector), or with `--her` (SAC, TD3, DDPG on a `GoalEnv`) as its Dict, whose
goals SB3's `HerReplayBuffer` relabels (`training.train.sb3.her_hyperparameters`), and acts on
the wrapper's normalised action space
(`mg_policies.wrappers.structured_wrapper`). A run's folder holds:

- `run.json`: the configuration (env, wrapper, algorithm, hyperparameters, seed, budget) that
  `mg eval policy` and `--resume` rebuild the run from;
- `progress.csv` and `tensorboard/`: one row per epoch (`training.train.epoch_log`);
- `model.zip` (SB3) or `model.pt` (torchrl) and `state.json` (timesteps done), written at
  every epoch's end and on Ctrl-C, so that `--resume` continues an interrupted run; the envs
  start new episodes on resuming. The off-policy algorithms' `replay_buffer.npz` (up to its
  used size) is written on Ctrl-C and at the end only (the thesis's 200k transitions take 100 MB);
  with `normalize_observations`, `observation_norm.npz` beside the model
  (`training.train.observation_norm`).

`--resume` and `mg eval policy` read an SB3 model's weights only, never unpickling what a run
folder holds (`training.train.sb3_files`); `--trust-run-folder` uses SB3's own loader.

Hyperparameters: `training.train.run_config`. The trainers: `training.train.sb3` and
`training.train.torchrl_ppo`.
"""

from __future__ import annotations

import importlib.util
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from mg_envs.errors import UsageError
from training.train.actor_rate import check_actor_rate
from training.train.checkpoints import Checkpoints
from training.train.curriculum import check_curriculum
from training.train.epoch_log import EpochLog, read_progress
from training.train.hyperparameters import check_hyperparameters
from training.train.run_config import (
    ALGOS,
    HER_ALGOS,
    VECTORIZATIONS,
    RunConfig,
    agent_steps_per_episode,
    default_hyperparameters,
    make_env,
)


def train_agent(
    config: RunConfig, out: str | Path, resume: bool = False, progress: bool = True, trust_run_folder: bool = False
) -> dict[str, Any]:
    """Train (or, with `resume`, continue) the run `config` in the folder `out`, with a progress
    bar unless `progress` is False; returns the last epoch's row and where the run stands.
    A resumed SB3 model is read without unpickling unless `trust_run_folder`
    (`training.train.sb3_files`)."""
    import torch

    out = Path(out)
    if config.algo not in ALGOS:
        raise UsageError(f"unknown --algo {config.algo!r}; choose from {list(ALGOS)}")
    if config.vectorization not in VECTORIZATIONS:
        raise UsageError(f"unknown --vectorization {config.vectorization!r}; choose from {list(VECTORIZATIONS)}")
    if config.vectorization.startswith("batched") and (config.wrapper == "none" or config.algo == "torchrl-ppo"):
        raise UsageError("--vectorization batched steps the envs of a structured policy (--wrapper), for SB3's algos")
    if config.her and config.algo not in HER_ALGOS:
        raise UsageError(f"--her needs an off-policy algorithm {list(HER_ALGOS)}, not --algo {config.algo}")
    if config.algo == "torchrl-ppo" and importlib.util.find_spec("torchrl") is None:
        raise UsageError("--algo torchrl-ppo needs torchrl: pip install 'mg[torchrl]' (pip install -e '.[torchrl]')")
    checkpoints = Checkpoints(out)
    if resume:
        if not (out / "run.json").is_file():
            raise UsageError(f"--resume: {out} holds no `mg train` run (run.json) to resume")
        saved = RunConfig.read(out)
        if (saved.env_id, saved.algo, saved.wrapper) != (config.env_id, config.algo, config.wrapper):
            raise UsageError(
                f"--resume: {out} holds a run of {saved.algo} on {saved.env_id} with {saved.wrapper!r}, "
                f"not {config.algo} on {config.env_id} with {config.wrapper!r}"
            )
        config = RunConfig(**{**asdict(saved), "timesteps": config.timesteps})
        state = checkpoints.state()
        if state.timesteps >= config.timesteps:
            raise UsageError(f"--resume: the run has done {state.timesteps} timesteps already; ask for more")
        config.write(out)  # run.json holds the budget the run now trains to
    else:
        if out.exists() and any(out.iterdir()):
            raise UsageError(f"{out} is not empty: give a new --out folder, or --resume to continue the run there")
        config.hyperparameters = {**default_hyperparameters(config.algo, config.env_id), **config.hyperparameters}
        check_hyperparameters(config.algo, config.hyperparameters)
        env = make_env(config)  # a bad env, wrapper or argument fails here, before any file is written
        try:
            check_curriculum(config.hyperparameters.get("curriculum"), config.env_kwargs, env)
            check_actor_rate(config.algo, config.hyperparameters)
            if config.her:
                config.hyperparameters = her_learning_starts(config, env)
            if config.algo != "torchrl-ppo":
                from training.train.sb3 import check_model

                check_model(config, env)
        finally:
            env.close()
        out.mkdir(parents=True, exist_ok=True)
        config.write(out)
        state = None
    torch.set_num_threads(1)  # small networks: a second thread only competes with the envs
    gamma = float(config.hyperparameters.get("gamma", 0.99))
    log = EpochLog(out, config.envs, gamma, config.epoch_steps, state)
    try:
        if config.algo == "torchrl-ppo":
            from training.train.torchrl_ppo import train_torchrl_ppo

            train_torchrl_ppo(config, out, log, checkpoints, resume, progress)
        else:
            from training.train.sb3 import train_sb3

            train_sb3(config, out, log, checkpoints, resume, progress, trust=trust_run_folder)
    finally:
        log.close()
    return {"timesteps": log.state.timesteps, "epochs": log.state.epochs, "last_epoch": log.last_row}


def her_learning_starts(config: RunConfig, env) -> dict[str, Any]:
    """The run's hyperparameters with a `learning_starts` that lets HER's first sample find
    finished episodes (SB3's HerReplayBuffer samples only those, and fails before): by default
    one whole episode of every env; a smaller one given is a usage error."""
    longest = agent_steps_per_episode(env)
    if longest is None:
        raise UsageError(f"--her needs episodes of bounded length; {config.env_id} has no time limit")
    first = config.envs * longest + 1
    given = config.hyperparameters.get("learning_starts")
    if given is not None and given < first:
        raise UsageError(
            f"--her samples finished episodes only: learning_starts must be at least {first} "
            f"({config.envs} envs x {longest} agent steps per episode, + 1), got {given}"
        )
    return {**config.hyperparameters, "learning_starts": first if given is None else given}


def train_or_continue(config: RunConfig, out: str | Path) -> dict[str, Any]:
    """The run `config` in `out` brought to `config.timesteps`: trained when the folder holds
    none, continued (`--resume`) when it did fewer, left as it is otherwise (the experiments'
    runs, reused when an experiment runs again). Returns its last epoch's progress row."""
    state = Path(out) / "state.json"
    done = json.loads(state.read_text())["timesteps"] if state.is_file() else 0
    if done < config.timesteps:
        train_agent(config, out, resume=done > 0, progress=False)
    return read_progress(Path(out) / "progress.csv")[-1]
