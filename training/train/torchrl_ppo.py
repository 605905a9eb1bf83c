"""`mg train ENV_ID --algo torchrl-ppo`: PPO built from torchrl's parts, for users whose
training stack is torchrl: the env through `GymWrapper` (several through `ParallelEnv` with
`--envs N`), a `Collector`, `GAE` advantages and `ClipPPOLoss`, with a tanh-squashed Gaussian
policy and a value network (`net_arch` hidden layers, Tanh).

Hyperparameters (`run.json`): learning_rate, n_steps (frames per batch over all envs),
batch_size (minibatch), n_epochs (passes over each batch), gamma, gae_lambda (0.95),
clip_range, ent_coef (0), vf_coef (0.5), max_grad_norm (0.5), net_arch.
The checkpoint `model.pt` holds the networks, the optimiser and the frame count.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from mg_envs.errors import CheckpointError, UsageError
from training.train.epoch_log import EpochLog
from training.train.run_config import RunConfig, make_env

INFO_KEYS = ("success", "table_contacts", "collision")  # what the epoch log reads from an episode's last info


def _mlp(inputs: int, outputs: int, hidden: list[int]) -> nn.Sequential:
    layers, width = [], inputs
    for size in hidden:
        layers += [nn.Linear(width, size), nn.Tanh()]
        width = size
    return nn.Sequential(*layers, nn.Linear(width, outputs))


def networks(observation_dim: int, action_dim: int, hidden: list[int]):
    """(actor, value): a ProbabilisticActor with a TanhNormal on [-1, 1] and a ValueOperator."""
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator

    body = nn.Sequential(_mlp(observation_dim, 2 * action_dim, hidden), NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(body, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
    )
    value = ValueOperator(_mlp(observation_dim, 1, hidden), in_keys=["observation"])
    return actor, value


def _torchrl_env(config: RunConfig):
    from torchrl.envs import DoubleToFloat, GymWrapper, ParallelEnv, TransformedEnv
    from torchrl.envs.gym_like import default_info_dict_reader

    class InfoReader(default_info_dict_reader):
        """torchrl's reader, given numpy values (it reads `.dtype`; the envs' infos hold Python bools)."""

        def __call__(self, info_dict, tensordict):
            return super().__call__(
                {key: np.asarray(info_dict[key]) for key in self.keys if key in info_dict}, tensordict
            )

    def make_one():
        env = make_env(config)
        _, info = env.reset(seed=config.seed)
        wrapped = GymWrapper(env)
        keys = [key for key in INFO_KEYS if key in info]
        if keys:
            wrapped.set_info_dict_reader(InfoReader(keys))
        return TransformedEnv(wrapped, DoubleToFloat())

    env = ParallelEnv(config.envs, make_one) if config.envs > 1 else make_one()
    env.set_seed(config.seed)
    return env


def _infos(batch, index: tuple) -> dict[str, Any]:
    step = batch["next"][index]
    return {key: step[key].item() for key in INFO_KEYS if key in step.keys()}


def train_torchrl_ppo(config: RunConfig, out: Path, log: EpochLog, checkpoints, resume: bool, progress: bool) -> None:
    from torchrl.collectors import Collector
    from torchrl.data import LazyTensorStorage, ReplayBuffer
    from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    from torchrl.objectives import ClipPPOLoss
    from torchrl.objectives.value import GAE
    from tqdm import tqdm

    logging.getLogger("torchrl").setLevel(logging.WARNING)  # not its INFO line per storage it allocates
    hyper = config.hyperparameters
    torch.manual_seed(config.seed)
    env = _torchrl_env(config)
    observation_dim = env.observation_spec["observation"].shape[-1]
    action_dim = env.action_spec.shape[-1]
    actor, value = networks(observation_dim, action_dim, list(hyper.get("net_arch", [64, 64])))
    saved = saved_state(out) if resume else None
    if saved is not None:  # before the loss is built: it shares the networks' parameters
        _load_states(out, {"actor": actor, "value": value}, saved)
    advantage = GAE(gamma=hyper["gamma"], lmbda=hyper.get("gae_lambda", 0.95), value_network=value, average_gae=True)
    loss = ClipPPOLoss(
        actor, value, clip_epsilon=hyper["clip_range"], entropy_coeff=hyper.get("ent_coef", 0.0),
        critic_coeff=hyper.get("vf_coef", 0.5), loss_critic_type="l2",
    )  # fmt: skip
    optimiser = torch.optim.Adam(loss.parameters(), lr=hyper["learning_rate"])
    if saved is not None:
        _load_states(out, {"optimiser": optimiser}, saved)
    frames = int(hyper["n_steps"])
    remaining = config.timesteps - log.state.timesteps
    # the policy is a plain MLP: it needs none of the transforms (InitTracker) torchrl would add
    collector = Collector(env, actor, frames_per_batch=frames, total_frames=-(-remaining // frames) * frames,
                          auto_register_policy_transforms=False)  # fmt: skip
    buffer = ReplayBuffer(storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(),
                          batch_size=int(hyper["batch_size"]))  # fmt: skip

    def save(folder: Path) -> None:
        state = {"actor": actor.state_dict(), "value": value.state_dict(), "optimiser": optimiser.state_dict()}
        torch.save(state, folder / "model.pt.tmp")
        os.replace(folder / "model.pt.tmp", folder / "model.pt")

    bar = tqdm(
        total=config.timesteps, initial=log.state.timesteps, desc="train torchrl-ppo", unit="step", disable=not progress
    )
    try:
        for batch in collector:
            batch = batch.reshape(-1, batch.shape[-1]) if batch.ndim > 1 else batch.unsqueeze(0)  # (envs, time)
            for t in range(batch.shape[1]):
                done = batch["next", "done"][:, t].reshape(-1)
                infos = [_infos(batch, (i, t)) if done[i] else {} for i in range(batch.shape[0])]
                log.record(batch["next", "reward"][:, t].reshape(-1).numpy(), done.numpy(), infos)
            bar.update(batch.numel())
            with torch.no_grad():
                advantage(batch)
            buffer.extend(batch.reshape(-1))
            for _ in range(int(hyper.get("n_epochs", 10))):
                for _ in range(max(1, frames // int(hyper["batch_size"]))):
                    terms = loss(buffer.sample())
                    total = terms["loss_objective"] + terms["loss_critic"] + terms.get("loss_entropy", 0.0)
                    optimiser.zero_grad()
                    total.backward()
                    nn.utils.clip_grad_norm_(loss.parameters(), hyper.get("max_grad_norm", 0.5))
                    optimiser.step()
            collector.update_policy_weights_()
            checkpoints.save(save, log)
    except KeyboardInterrupt:
        log.finish()  # the interrupted epoch's steps as a row of their own
        checkpoints.save(save, log)
        raise
    finally:
        bar.close()
        collector.shutdown()
    log.finish()
    checkpoints.save(save, log)


def load_actor(config: RunConfig, out: Path, observation_dim: int, action_dim: int):
    """The trained actor of a torchrl-ppo run, for `mg eval policy`."""
    actor, _ = networks(observation_dim, action_dim, list(config.hyperparameters.get("net_arch", [64, 64])))
    _load_states(Path(out), {"actor": actor}, saved_state(Path(out)))
    return actor


def saved_state(out: Path) -> dict:
    """The run's `model.pt`, read with weights_only (`UsageError` for a missing, foreign or
    pickled file)."""
    from mg_policies.common.checkpoints import read_torch_file

    try:
        saved = read_torch_file(out / "model.pt")
    except CheckpointError as error:
        raise UsageError(f"the torchrl-ppo run's model: {error}") from None
    keys = {"actor", "value", "optimiser"}
    if not isinstance(saved, dict) or not keys <= set(saved):
        found = sorted(saved) if isinstance(saved, dict) else type(saved).__name__
        raise UsageError(f"{out / 'model.pt'} is not a torchrl-ppo run's model: it holds {found}, not {sorted(keys)}")
    return saved


def _load_states(out: Path, modules: dict, saved: dict) -> None:
    """Each of `modules` (networks, the optimiser) from its entry of `saved` (`UsageError` if
    the shapes or keys are another network's)."""
    for name, module in modules.items():
        try:
            module.load_state_dict(saved[name])
        except (RuntimeError, ValueError, KeyError, TypeError) as error:
            message = str(error).splitlines()[0]
            raise UsageError(f"{out / 'model.pt'}: its {name} does not fit this run's: {message}") from None
