"""`mg train ENV_ID --algo ppo|sac|td3|ddpg`: the Stable-Baselines3 trainer of `training.train.agent`."""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mg_envs.errors import UsageError
from training.train.actor_rate import set_actor_rate
from training.train.checkpoints import Checkpoints
from training.train.curriculum import Curriculum
from training.train.epoch_log import EpochLog
from training.train.hyperparameters import MG_ONLY_KEYS
from training.train.observation_norm import normalised_env, save_statistics
from training.train.run_config import RunConfig, make_env
from training.train.sb3_files import (
    BUFFER,
    LEGACY_BUFFER,
    load_model,
    load_replay_buffer,
    save_replay_buffer,
    sb3_class,
)


def _vector_env(config: RunConfig):
    """The run's `--envs` envs: `--vectorization subprocess` one per process (in this process
    when there is one), `batched` all here, stepped in lockstep (`mg_policies.vector`),
    `batched-subprocess` in lockstep groups, one worker process per core (at most one per env)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from mg_policies.vector import BatchedDummyVecEnv, Lockstep, SubprocBatchedVecEnv

    make_one, vec_kwargs = functools.partial(make_env, config), {}
    if config.vectorization == "batched-subprocess" and config.envs > 1:
        make_one, vec_cls = (lambda: Lockstep(_env_in_worker(config))), SubprocBatchedVecEnv
        vec_kwargs = {"processes": min(os.cpu_count() or 1, config.envs)}
    elif config.vectorization.startswith("batched"):
        make_one, vec_cls = (lambda: Lockstep(make_env(config))), BatchedDummyVecEnv
    elif config.envs > 1:
        make_one, vec_cls = functools.partial(_env_in_worker, config), SubprocVecEnv
    else:
        vec_cls = DummyVecEnv
    return make_vec_env(make_one, n_envs=config.envs, seed=config.seed, vec_env_cls=vec_cls, vec_env_kwargs=vec_kwargs)


def _env_in_worker(config: RunConfig):
    """`make_env` in an env worker process, with one torch thread, as the trainer's own: the
    workers share the cores (two `GraspCost` workers took 17-24 s per vector step of two picks
    with torch's default threads, 3.7-4.7 s with one thread each)."""
    import torch

    torch.set_num_threads(1)
    return make_env(config)


def new_model(config: RunConfig, vec_env):
    """A fresh SB3 model of the run: its algorithm and hyperparameters on the env's spaces."""
    from stable_baselines3.common.noise import NormalActionNoise

    # SB3 writes into policy_kwargs (use_sde): into a copy, not into run.json
    hyper = {key: copy.deepcopy(value) for key, value in config.hyperparameters.items() if key not in MG_ONLY_KEYS}
    prior_start, noise_std = config.hyperparameters.get("prior_start"), config.hyperparameters.get("action_noise_std")
    if noise_std is not None:
        dim = vec_env.action_space.shape[0]
        hyper["action_noise"] = NormalActionNoise(np.zeros(dim), np.full(dim, float(noise_std)))
    if config.algo == "ppo" and "n_steps" in hyper:  # the thesis's 600 steps per fit, over all envs
        hyper["n_steps"] = max(1, hyper["n_steps"] // config.envs)
    policy = "MlpPolicy"
    if config.her:
        policy, hyper = "MultiInputPolicy", her_hyperparameters(hyper)
    try:
        model = sb3_class(config.algo)(policy, vec_env, seed=config.seed, device="cpu", verbose=0, **hyper)
    except (TypeError, ValueError, AssertionError) as error:
        raise UsageError(f"bad --hyperparameters for {config.algo}: {error}") from None
    if prior_start:
        start_at_prior(model)
    return _quiet(model)


def start_at_prior(model) -> None:
    """Zero the output layer of the model's action mean (SAC's and TD3's actor, PPO's action
    net), so that the untrained agent's mean action is 0: through a structured-policy wrapper,
    the untrained structured policy itself (its zero action), which exploration then varies;
    the usual start of residual RL. Hyperparameter `prior_start`."""
    import torch

    policy = model.policy
    head = policy.action_net if hasattr(policy, "action_net") else policy.actor.mu
    last = [layer for layer in head.modules() if isinstance(layer, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    if hasattr(policy, "actor_target"):  # TD3 and DDPG: the target actor starts as the actor
        policy.actor_target.load_state_dict(policy.actor.state_dict())


def her_hyperparameters(hyper: dict) -> dict:
    """`hyper` with SB3's HerReplayBuffer: 4 relabelled goals per transition from the same
    episode's future (Andrychowicz et al. 2017, "future", k = 4), each transition's info kept
    for the env's `compute_reward` (the puck's table penalty reads it), unless
    `replay_buffer_kwargs` says otherwise."""
    from stable_baselines3 import HerReplayBuffer

    buffer = {"n_sampled_goal": 4, "goal_selection_strategy": "future", "copy_info_dict": True}
    return {
        **hyper,
        "replay_buffer_class": HerReplayBuffer,
        "replay_buffer_kwargs": {**buffer, **hyper.get("replay_buffer_kwargs", {})},
    }


def check_model(config: RunConfig, env) -> None:
    """Build the run's model on `env` alone and drop it: SB3's own checks of the
    hyperparameters, before the run's folder is made."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    new_model(dataclasses.replace(config, envs=1), DummyVecEnv([lambda: env]))


def _quiet(model):
    """The model with a logger that writes nothing: SB3's default makes an empty
    /tmp/SB3-<date> folder per run (the run's own log is `training.train.epoch_log`)."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _sb3_saver(model, with_buffer: bool):
    def save(out: Path) -> None:
        model.save(out / "model.zip.tmp")  # SB3 appends nothing to a name with a suffix
        os.replace(out / "model.zip.tmp", out / "model.zip")
        save_statistics(model.get_env(), out)
        if with_buffer:
            save_replay_buffer(model, out)

    return save


def _resumed_model(config: RunConfig, out: Path, vec_env, trust: bool):
    """The run's model from its folder (`training.train.sb3_files`), with its replay buffer when
    that is as recent as the model."""
    model = _quiet(load_model(config, out, vec_env, new_model, trust=trust))
    if config.algo != "ppo":
        saved = [out / name for name in (BUFFER, LEGACY_BUFFER) if (out / name).is_file()]
        if saved and saved[0].stat().st_mtime < (out / "model.zip").stat().st_mtime:
            print(f"--resume: the replay buffer in {out} is older than the model; continuing with an empty one")
        else:
            print(f"--resume: continuing with {load_replay_buffer(model, out, trust=trust)}")
        buffer = model.replay_buffer
        if config.her and buffer.pos == 0 and not buffer.full:
            # HER samples finished episodes only: with an empty buffer, learn again once the
            # run's own learning_starts (one episode of every env at least) has been collected
            model.learning_starts = model.num_timesteps + int(config.hyperparameters.get("learning_starts", 100))
    return model


def train_sb3(
    config: RunConfig, out: Path, log: EpochLog, checkpoints: Checkpoints, resume: bool, progress: bool,
    trust: bool = False,
) -> None:  # fmt: skip
    """Train the run (`resume`: from its folder, `trust`: through SB3's unpickling load)."""
    from stable_baselines3.common.callbacks import BaseCallback

    vec_env = normalised_env(_vector_env(config), config.hyperparameters, out if resume else None)
    curriculum = Curriculum(config.hyperparameters.get("curriculum"), config.env_kwargs)
    curriculum.update(vec_env, log.state.timesteps)  # before the first reset
    off_policy = config.algo != "ppo"
    model = _resumed_model(config, out, vec_env, trust) if resume else new_model(config, vec_env)
    hyper = config.hyperparameters
    set_actor_rate(model, hyper.get("critic_warmup", 0), hyper.get("actor_learning_rate"))
    # the replay buffer (100 MB for the thesis's 200k transitions) is written on Ctrl-C and at the
    # end, the model at every epoch: a killed run resumes with its model and an empty buffer
    save, save_all = _sb3_saver(model, False), _sb3_saver(model, off_policy)
    bar = tqdm(total=config.timesteps, initial=log.state.timesteps, desc=f"train {config.algo}", unit="step",
               disable=not progress)  # fmt: skip

    class Epochs(BaseCallback):
        def _on_step(self) -> bool:
            row = log.record(self.locals["rewards"], self.locals["dones"], self.locals["infos"])
            curriculum.update(vec_env, log.state.timesteps)
            bar.update(len(self.locals["rewards"]))
            if row is not None:
                checkpoints.save(save, log)
                bar.set_postfix(ret=f"{row['return_mean']:.1f}", succ=f"{row['success_rate']:.2f}",
                                coll=row["collisions_total"])  # fmt: skip
            return True

    try:
        model.learn(
            total_timesteps=config.timesteps - log.state.timesteps, callback=Epochs(), reset_num_timesteps=not resume
        )
    except KeyboardInterrupt:
        log.finish()  # the interrupted epoch's steps as a row of their own
        checkpoints.save(save_all, log)
        raise
    finally:
        bar.close()
        vec_env.close()
    log.finish()
    checkpoints.save(save_all, log)
