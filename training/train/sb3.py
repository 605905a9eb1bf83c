"""`mg train ENV_ID --algo ppo|sac|td3|ddpg`: the Stable-Baselines3 trainer of `training.train.agent`."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mg_envs.errors import UsageError
from training.train.checkpoints import Checkpoints
from training.train.epoch_log import EpochLog
from training.train.run_config import RunConfig, make_env


def _vector_env(config: RunConfig):
    """The run's `--envs` envs: `--vectorization subprocess` one per process (in this process
    when there is one), `batched` all here, stepped in lockstep (`mg_policies.vector`)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from mg_policies.vector import BatchedDummyVecEnv, Lockstep

    make_one = functools.partial(make_env, config)
    if config.vectorization == "batched":
        make_one, vec_cls = (lambda: Lockstep(make_env(config))), BatchedDummyVecEnv
    else:
        vec_cls = SubprocVecEnv if config.envs > 1 else DummyVecEnv
    return make_vec_env(make_one, n_envs=config.envs, seed=config.seed, vec_env_cls=vec_cls)


def sb3_class(algo: str):
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG}[algo]


def _sb3_model(config: RunConfig, vec_env):
    from stable_baselines3.common.noise import NormalActionNoise

    hyper = dict(config.hyperparameters)
    noise_std = hyper.pop("action_noise_std", None)
    if noise_std is not None:
        dim = vec_env.action_space.shape[0]
        hyper["action_noise"] = NormalActionNoise(np.zeros(dim), np.full(dim, float(noise_std)))
    if config.algo == "ppo" and "n_steps" in hyper:  # the thesis's 600 steps per fit, over all envs
        hyper["n_steps"] = max(1, hyper["n_steps"] // config.envs)
    try:
        return sb3_class(config.algo)("MlpPolicy", vec_env, seed=config.seed, device="cpu", verbose=0, **hyper)
    except (TypeError, ValueError) as error:
        raise UsageError(f"bad --hyperparameters for {config.algo}: {error}") from None


def _sb3_saver(model, with_buffer: bool):
    def save(out: Path) -> None:
        model.save(out / "model.zip.tmp")  # SB3 appends nothing to a name with a suffix
        os.replace(out / "model.zip.tmp", out / "model.zip")
        if with_buffer:
            model.save_replay_buffer(out / "replay_buffer.pkl.tmp")
            os.replace(out / "replay_buffer.pkl.tmp", out / "replay_buffer.pkl")

    return save


def train_sb3(
    config: RunConfig, out: Path, log: EpochLog, checkpoints: Checkpoints, resume: bool, progress: bool
) -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    vec_env = _vector_env(config)
    off_policy = config.algo != "ppo"
    if resume:
        model = sb3_class(config.algo).load(out / "model.zip", env=vec_env, device="cpu")
        buffer = out / "replay_buffer.pkl"
        if off_policy and buffer.is_file() and buffer.stat().st_mtime >= (out / "model.zip").stat().st_mtime:
            model.load_replay_buffer(buffer)
        elif off_policy:
            print(f"--resume: no replay buffer as recent as the model in {out}; continuing with an empty one")
    else:
        model = _sb3_model(config, vec_env)
    # the replay buffer (100 MB for the thesis's 200k transitions) is written on Ctrl-C and at the
    # end, the model at every epoch: a killed run resumes with its model and an empty buffer
    save, save_all = _sb3_saver(model, False), _sb3_saver(model, off_policy)
    bar = tqdm(total=config.timesteps, initial=log.state.timesteps, desc=f"train {config.algo}", unit="step",
               disable=not progress)  # fmt: skip

    class Epochs(BaseCallback):
        def _on_step(self) -> bool:
            row = log.record(self.locals["rewards"], self.locals["dones"], self.locals["infos"])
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
        checkpoints.save(save_all, log)
        raise
    finally:
        bar.close()
        vec_env.close()
    log.finish()
    checkpoints.save(save_all, log)
