"""An SB3 run's model and replay buffer on disk, read without unpickling anything.

SB3's own `Algorithm.load` reads `model.zip`'s `data` entry with cloudpickle (its spaces, its
schedules, its `policy_class`), and `save_replay_buffer` writes a plain pickle: a crafted run
folder would run code on `mg eval policy` or `mg train --resume`. Here instead:

- `load_model` rebuilds the model from the run's `run.json` (with `training.train.sb3.new_model`:
  the same algorithm, env spaces and hyperparameters) and reads from `model.zip` only its
  weights and optimiser states (the `.pth` entries, `torch.load(weights_only=True)` through
  SB3's `load_from_zip_file(load_data=False)`) and, from the JSON of `data`, the plain counters
  `COUNTERS`; the serialised entries are never decoded. `trust=True` (`--trust-run-folder`)
  calls SB3's `load` as it is, for folders one wrote oneself with other code. An *acting* model
  (`write_acting_model`: a shipped agent's, `training.agents`) holds only the policy weights that
  choose actions (`acting_keys`) and the counters: `load_model(acting_only=True)` reads it.
- `save_replay_buffer` / `load_replay_buffer` keep the off-policy replay buffer as
  `replay_buffer.npz`: each of the buffer's arrays up to its used size (a buffer of 200k
  transitions holding 1,000 writes 1,000), its position and whether it wrapped; for HER's
  buffer also where each env's episode in progress started and, with its `copy_info_dict`, the
  transitions' infos as JSON text (`her.*` entries). An old run's `replay_buffer.pkl` is read
  only with `trust=True`.

Errors (missing, truncated, foreign or mismatched files) are `UsageError`s naming the file.
"""

from __future__ import annotations

import json
import os
import pickle
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mg_envs.errors import UsageError

# the plain integers of SB3's `data` that a resumed model carries on with
COUNTERS = ("num_timesteps", "_n_updates", "_episode_num")
BUFFER = "replay_buffer.npz"
LEGACY_BUFFER = "replay_buffer.pkl"
_BUFFER_STATE = ("pos", "full")


def _model_zip(out: Path) -> Path:
    path = out / "model.zip"
    if not path.is_file():
        raise UsageError(f"{out} holds no model.zip (the run's SB3 model) as a file")
    if not zipfile.is_zipfile(path):
        raise UsageError(f"{path} is not the zip archive SB3 writes (truncated or another file?)")
    return path


def _counters(path: Path) -> dict[str, int]:
    """`COUNTERS` from the JSON of `model.zip`'s `data` entry (json only, nothing unpickled)."""
    try:
        with zipfile.ZipFile(path) as archive:
            document = json.loads(archive.read("data").decode())
    except (KeyError, UnicodeDecodeError, json.JSONDecodeError, zipfile.BadZipFile) as error:
        raise UsageError(f"{path} has no readable `data` entry (not an SB3 model?): {error}") from None
    counters = {name: document.get(name) for name in COUNTERS} if isinstance(document, dict) else {}
    bad = {name: value for name, value in counters.items() if isinstance(value, bool) or not isinstance(value, int)}
    if bad or not counters:
        raise UsageError(f"{path}: SB3's counters {list(COUNTERS)} must be integers, got {bad or document!r}")
    return counters


def sb3_class(algo: str):
    """The Stable-Baselines3 algorithm class of `algo` (ppo, sac, td3, ddpg)."""
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3, "ddpg": sb3.DDPG}[algo]


def acting_keys(algo: str, keys) -> list[str]:
    """The entries of an SB3 policy's state dict that choose its actions: the actor's of SAC,
    TD3 and DDPG, all but the value function's of PPO (no critic, no target network)."""
    if algo == "ppo":
        return [key for key in keys if not key.startswith(("value_net.", "mlp_extractor.value_net."))]
    return [key for key in keys if key.startswith("actor.")]


def write_acting_model(run: Path, path: Path, algo: str) -> None:
    """`path`, an SB3 zip of the model of the run folder `run` with only what acting needs: the policy's
    `acting_keys`, its torch variables and `COUNTERS` as the JSON `data` (module docstring)."""
    import stable_baselines3
    import torch
    from stable_baselines3.common.save_util import load_from_zip_file

    from training.output_paths import write_atomically

    run_zip = _model_zip(run)
    counters = _counters(run_zip)
    _, params, variables = load_from_zip_file(run_zip, load_data=False, device="cpu")
    policy = params["policy"]
    acting = {key: policy[key] for key in acting_keys(algo, policy)}

    def write(temporary: Path) -> None:
        with zipfile.ZipFile(temporary, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("data", json.dumps(counters))
            with archive.open("policy.pth", "w") as handle:
                torch.save(acting, handle)
            with archive.open("pytorch_variables.pth", "w") as handle:
                torch.save(variables, handle)
            archive.writestr("_stable_baselines3_version", stable_baselines3.__version__)

    write_atomically(path, write)


def _load_acting_weights(model, algo: str, params: dict) -> None:
    """The policy's acting weights from an acting model's `params`; the rest stays as built."""
    state = params.get("policy", {})
    expected = acting_keys(algo, model.policy.state_dict())
    if set(params) != {"policy"} or sorted(state) != sorted(expected):
        raise ValueError(f"an acting model holds the policy's {sorted(expected)}, this one {sorted(state)} "
                         f"and the entries {sorted(params)}")  # fmt: skip
    model.policy.load_state_dict(state, strict=False)


def load_model(config, out: Path, env, new_model: Callable, trust: bool = False, acting_only: bool = False):
    """The SB3 model of the run `config` in the folder `out`, acting in (the vector env) `env`;
    `new_model(config, env)` builds the fresh model its weights go into (module docstring);
    `acting_only`: the folder's model is an acting one (`write_acting_model`)."""
    from stable_baselines3.common.save_util import load_from_zip_file, recursive_setattr

    path = _model_zip(out)
    if trust:
        try:
            return sb3_class(config.algo).load(path, env=env, device="cpu")
        except (ValueError, KeyError, RuntimeError, pickle.UnpicklingError, zipfile.BadZipFile) as error:
            raise UsageError(f"{path} is not an SB3 {config.algo} model for this run: {error}") from None
    counters = _counters(path)
    model = new_model(config, env)
    try:
        _, params, variables = load_from_zip_file(path, load_data=False, device="cpu")
        if acting_only:
            _load_acting_weights(model, config.algo, params)
        else:
            model.set_parameters(params, exact_match=True, device="cpu")
        expected = model._get_torch_save_params()[1]
        if sorted(variables or {}) != sorted(expected):
            raise ValueError(f"its torch variables are {sorted(variables or {})}, {config.algo} has {sorted(expected)}")
        for name in expected:
            recursive_setattr(model, f"{name}.data", variables[name].data)
    except (ValueError, KeyError, RuntimeError, AttributeError, pickle.UnpicklingError, zipfile.BadZipFile) as error:
        first_line = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise UsageError(f"{path} does not hold this run's {config.algo} weights: {first_line}") from None
    for name, value in counters.items():
        setattr(model, name, value)
    return model


def save_replay_buffer(model, out: Path) -> None:
    """The model's replay buffer as `out/replay_buffer.npz`, up to its used size (module docstring)."""
    buffer = model.replay_buffer
    used = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: value[:used] for name, value in _buffer_arrays(buffer).items()}
    arrays.update(_her_state(buffer, used))
    temporary = out / (BUFFER + ".tmp")
    with temporary.open("wb") as handle:
        np.savez(handle, **arrays, pos=np.int64(buffer.pos), full=np.bool_(buffer.full))
    os.replace(temporary, out / BUFFER)


def _her_state(buffer, used: int) -> dict[str, np.ndarray]:
    """A HerReplayBuffer's own state beyond its arrays: where each env's episode in progress
    started, and (with `copy_info_dict`) each transition's info as JSON text, its plain
    scalars only (what an env's `compute_reward` reads; not SB3's terminal observation)."""
    if not hasattr(buffer, "_current_ep_start"):
        return {}
    state = {"her.current_ep_start": np.asarray(buffer._current_ep_start, dtype=np.int64)}
    if buffer.copy_info_dict:
        rows = [[_plain_scalars(info) for info in row] for row in buffer.infos[:used]]
        state["her.infos"] = np.array(json.dumps(rows))
    return state


def _plain_scalars(info: dict) -> dict:
    return {key: value.item() if isinstance(value, np.generic) else value for key, value in info.items()
            if isinstance(value, (bool, int, float, str, np.bool_, np.integer, np.floating))}  # fmt: skip


def _buffer_arrays(buffer) -> dict[str, np.ndarray]:
    """The buffer's arrays of one row per slot: `observations`, `actions`, ... (a dict
    observation's parts as `observations.KEY`)."""
    arrays = {}
    for name, value in vars(buffer).items():
        parts = value.items() if isinstance(value, dict) else [(None, value)]
        for key, array in parts:
            if (
                isinstance(array, np.ndarray)
                and array.dtype != object  # HER's infos: `_her_state`
                and array.ndim >= 1
                and array.shape[0] == buffer.buffer_size
            ):
                arrays[name if key is None else f"{name}.{key}"] = array
    return arrays


def load_replay_buffer(model, out: Path, trust: bool = False) -> str:
    """Fill the model's replay buffer from the run folder's saved one; says what it read."""
    path = out / BUFFER
    if not path.is_file():
        if (out / LEGACY_BUFFER).is_file() and trust:
            model.load_replay_buffer(out / LEGACY_BUFFER)
            return f"the replay buffer {out / LEGACY_BUFFER} (trusted pickle)"
        if (out / LEGACY_BUFFER).is_file():
            return f"an empty replay buffer: {out / LEGACY_BUFFER} is a pickle, read only with --trust-run-folder"
        return "an empty replay buffer: the run saved none"
    buffer = model.replay_buffer
    targets = _buffer_arrays(buffer)
    try:
        with np.load(path, allow_pickle=False) as saved:
            names = {name for name in saved.files if not name.startswith("her.")} - set(_BUFFER_STATE)
            if names != set(targets) or not set(_BUFFER_STATE) <= set(saved.files):
                raise ValueError(
                    f"it holds {sorted(saved.files)}, the buffer has {sorted(targets)} and {_BUFFER_STATE}"
                )
            pos, full = int(saved["pos"]), bool(saved["full"])
            used = buffer.buffer_size if full else pos
            if not 0 <= pos <= buffer.buffer_size:
                raise ValueError(f"position {pos} outside the buffer's {buffer.buffer_size} slots")
            for name, target in targets.items():
                array = saved[name]
                expected = [used, *target.shape[1:]]
                if list(array.shape) != expected or array.dtype != target.dtype:
                    raise ValueError(f"{name} is {array.dtype}{list(array.shape)}, expected {target.dtype}{expected}")
                target[:used] = array
            her = _load_her_state(buffer, saved, used)
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as error:
        raise UsageError(f"--resume: {path} is not this run's replay buffer: {error}") from None
    buffer.pos, buffer.full = pos, full
    if her:
        _truncate_episodes_in_progress(buffer)
    return f"the replay buffer {path} ({used * buffer.n_envs} transitions{her})"  # used: rows of n_envs


def _load_her_state(buffer, saved, used: int) -> str:
    """Put `_her_state` back into a HerReplayBuffer; says what it restored ("" for another buffer)."""
    if not hasattr(buffer, "_current_ep_start"):
        return ""
    if "her.current_ep_start" not in saved.files or buffer.copy_info_dict != ("her.infos" in saved.files):
        raise ValueError("it is not the replay buffer of a run with --her and these replay_buffer_kwargs")
    starts = saved["her.current_ep_start"]
    if starts.shape != buffer._current_ep_start.shape:
        raise ValueError(f"episode starts for {starts.shape} envs, the run has {buffer._current_ep_start.shape}")
    buffer._current_ep_start[:] = starts
    if buffer.copy_info_dict:
        rows = json.loads(str(saved["her.infos"]))
        if len(rows) != used or any(len(row) != buffer.n_envs for row in rows):
            raise ValueError(f"infos for {len(rows)} transitions, the buffer holds {used}")
        for index, row in enumerate(rows):
            buffer.infos[index] = row
    return ", hindsight goals' episodes"


def _truncate_episodes_in_progress(buffer) -> None:
    """The envs start new episodes on resuming: the episodes in progress when the buffer was
    written end there (SB3's `truncate_last_trajectory`, which bootstraps their last step)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its warning says what this docstring does
        buffer.truncate_last_trajectory()
