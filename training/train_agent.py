"""`mg train ENV_ID --algo ...`: an RL agent acting through a structured policy (thesis Sec.
4.4-4.5.3, Fig. 4.12), with Stable-Baselines3 (ppo, sac, td3, ddpg) or torchrl (torchrl-ppo).

The agent sees the env's observation flattened (a `GoalEnv`'s observation, achieved and
desired goals, one vector) and acts on the wrapper's normalised action space
(`mg_policies.wrappers.structured_wrapper`). A run's folder holds:

- `run.json`: the configuration (env, wrapper, algorithm, hyperparameters, seed, budget) that
  `mg eval policy` and `--resume` rebuild the run from;
- `progress.csv` and `tensorboard/`: one row per epoch (`training.epoch_log`);
- `model.zip` (SB3) or `model.pt` (torchrl) and `state.json` (timesteps done), written at
  every epoch's end and on Ctrl-C, so that `--resume` continues an interrupted run; the envs
  start new episodes on resuming. The off-policy algorithms' `replay_buffer.pkl` is written on
  Ctrl-C and at the end only (the thesis's 200k transitions take 100 MB).

Hyperparameters on `mg/PuckHit-v0` are the thesis's (Tables A.3-A.5); elsewhere SB3's
defaults; `--hyperparameters JSON` overrides either.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from training.arguments import UsageError
from training.epoch_log import EpochLog, LogState

SB3_ALGOS = ("ppo", "sac", "td3", "ddpg")
ALGOS = (*SB3_ALGOS, "torchrl-ppo")
PUCK_ENV = "mg/PuckHit-v0"
OFF_POLICY_THESIS = {  # Tables A.4 (SAC) and A.5 (DDPG, TD3): 128-128 networks, lr 3e-4, critic batch 256
    "learning_rate": 3e-4,
    "batch_size": 256,
    "gamma": 0.99,
    "learning_starts": 10000,  # warm-up transitions
    "buffer_size": 200000,
    "train_freq": 1,
    "policy_kwargs": {"net_arch": [128, 128]},
}
THESIS_HYPERPARAMETERS = {
    # Table A.3; batch 60 rather than 64 divides the 600-step rollout (SB3 warns otherwise)
    "ppo": {
        "learning_rate": 3e-4,
        "n_steps": 600,
        "batch_size": 60,
        "gamma": 0.99,
        "clip_range": 0.1,
        "policy_kwargs": {"net_arch": {"pi": [128, 128], "vf": [128, 128]}},
    },
    "sac": {**OFF_POLICY_THESIS, "target_entropy": -6.0},
    # the thesis gives no exploration noise for DDPG and TD3: Gaussian, 0.1 of the action range
    "td3": {**OFF_POLICY_THESIS, "action_noise_std": 0.1},
    "ddpg": {**OFF_POLICY_THESIS, "action_noise_std": 0.1},
    "torchrl-ppo": {
        "learning_rate": 3e-4,
        "n_steps": 600,
        "batch_size": 60,
        "gamma": 0.99,
        "clip_range": 0.1,
        "n_epochs": 10,
        "net_arch": [128, 128],
    },
}
TORCHRL_DEFAULTS = {**THESIS_HYPERPARAMETERS["torchrl-ppo"], "n_steps": 2048, "batch_size": 64, "clip_range": 0.2}


@dataclass
class RunConfig:
    """Everything a run is rebuilt from (`run.json`)."""

    env_id: str
    algo: str
    wrapper: str = "none"
    env_kwargs: dict = field(default_factory=dict)
    wrapper_kwargs: dict = field(default_factory=dict)
    hyperparameters: dict = field(default_factory=dict)
    timesteps: int = 10000
    seed: int = 0
    envs: int = 1
    epoch_steps: int = 3000

    def write(self, out: Path) -> None:
        (out / "run.json").write_text(json.dumps(asdict(self), indent=2) + "\n")

    @classmethod
    def read(cls, out: Path) -> RunConfig:
        path = Path(out) / "run.json"
        if not path.is_file():
            raise UsageError(f"{out} holds no run.json: it is not the folder of an `mg train` run")
        return cls(**json.loads(path.read_text()))


def default_hyperparameters(algo: str, env_id: str) -> dict[str, Any]:
    """The thesis's on `mg/PuckHit-v0`, SB3's defaults (torchrl: SB3's PPO defaults) elsewhere."""
    if env_id == PUCK_ENV:
        return json.loads(json.dumps(THESIS_HYPERPARAMETERS[algo]))
    return dict(TORCHRL_DEFAULTS) if algo == "torchrl-ppo" else {}


def make_env(config: RunConfig, render_mode: str | None = None) -> gym.Env:
    """The env the agent acts in: made, wrapped by the structured policy, observation flattened."""
    from mg_policies.wrappers import structured_wrapper
    from training.arguments import make_env as make_registered

    kwargs = {**config.env_kwargs, **({"render_mode": render_mode} if render_mode else {})}
    env = make_registered(config.env_id, **kwargs)
    try:
        env = structured_wrapper(config.wrapper, env, **config.wrapper_kwargs)
    except (TypeError, ValueError) as error:
        wrapper = f"{config.wrapper!r} {config.wrapper_kwargs}"
        raise UsageError(f"cannot wrap {config.env_id} with {wrapper}: {error}") from None
    if isinstance(env.observation_space, gym.spaces.Dict):
        env = gym.wrappers.FlattenObservation(env)
    return env


def _vector_env(config: RunConfig):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if config.envs > 1 else DummyVecEnv
    return make_vec_env(functools.partial(make_env, config), n_envs=config.envs, seed=config.seed, vec_env_cls=vec_cls)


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


class _Checkpoints:
    """Writes the model (and replay buffer), `state.json`, atomically enough: each file goes
    to a temporary name first and is renamed into place."""

    def __init__(self, out: Path):
        self.out = out

    def save(self, save_model, log: EpochLog, extra: dict | None = None) -> None:
        save_model(self.out)
        state = {**log.state_dict(), **(extra or {})}
        temporary = self.out / "state.json.tmp"
        temporary.write_text(json.dumps(state) + "\n")
        os.replace(temporary, self.out / "state.json")

    def state(self) -> dict[str, Any]:
        path = self.out / "state.json"
        if not path.is_file():
            raise UsageError(f"--resume: {self.out} has no checkpoint (state.json) to resume from")
        return json.loads(path.read_text())


def _sb3_saver(model, with_buffer: bool):
    def save(out: Path) -> None:
        model.save(out / "model.zip.tmp")  # SB3 appends nothing to a name with a suffix
        os.replace(out / "model.zip.tmp", out / "model.zip")
        if with_buffer:
            model.save_replay_buffer(out / "replay_buffer.pkl.tmp")
            os.replace(out / "replay_buffer.pkl.tmp", out / "replay_buffer.pkl")

    return save


def _train_sb3(
    config: RunConfig, out: Path, log: EpochLog, checkpoints: _Checkpoints, resume: bool, progress: bool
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


def train_agent(config: RunConfig, out: str | Path, resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train (or, with `resume`, continue) the run `config` in the folder `out`, with a progress
    bar unless `progress` is False; returns the last epoch's row and where the run stands."""
    import torch

    out = Path(out)
    if config.algo not in ALGOS:
        raise UsageError(f"unknown --algo {config.algo!r}; choose from {list(ALGOS)}")
    if config.algo == "torchrl-ppo" and importlib.util.find_spec("torchrl") is None:
        raise UsageError("--algo torchrl-ppo needs torchrl: pip install 'mg[torchrl]' (pip install -e '.[torchrl]')")
    checkpoints = _Checkpoints(out)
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
        state = LogState(**{k: v for k, v in checkpoints.state().items() if k in LogState.__dataclass_fields__})
        if state.timesteps >= config.timesteps:
            raise UsageError(f"--resume: the run has done {state.timesteps} timesteps already; ask for more")
    else:
        if out.exists() and any(out.iterdir()):
            raise UsageError(f"{out} is not empty: give a new --out folder, or --resume to continue the run there")
        config.hyperparameters = {**default_hyperparameters(config.algo, config.env_id), **config.hyperparameters}
        make_env(config).close()  # a bad env, wrapper or argument fails here, before any file is written
        out.mkdir(parents=True, exist_ok=True)
        config.write(out)
        state = None
    torch.set_num_threads(1)  # small networks: a second thread only competes with the envs
    gamma = float(config.hyperparameters.get("gamma", 0.99))
    log = EpochLog(out, config.envs, gamma, config.epoch_steps, state)
    try:
        if config.algo == "torchrl-ppo":
            from training.torchrl_ppo import train_torchrl_ppo

            train_torchrl_ppo(config, out, log, checkpoints, resume, progress)
        else:
            _train_sb3(config, out, log, checkpoints, resume, progress)
    finally:
        log.close()
    return {"timesteps": log.state.timesteps, "epochs": log.state.epochs, "last_epoch": log.last_row}
