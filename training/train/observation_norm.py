"""Observation normalisation of an SB3 run, hyperparameter `normalize_observations` (as HER's
paper normalises observations and goals, Andrychowicz et al. 2017): SB3's `VecNormalize` around
the run's envs (a running mean and variance of every observation entry, of each key of a Dict
observation; the normalised entries clipped to ±10; rewards left as they are), its statistics
written beside the model as `observation_norm.npz` (plain arrays, no pickle) and read back to
resume and to act (`mg eval policy`), where they stay fixed.

An entry whose values hardly vary (the peg hole's pose within a few cm, against its 0.85 m) then
reaches the networks at the scale of the others.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from mg_envs.errors import UsageError
from training.output_paths import write_atomically

FILE = "observation_norm.npz"
CLIP = 10.0  # VecNormalize's default clip_obs
EPSILON = 1e-8  # and its epsilon


def normalises(hyperparameters: dict) -> bool:
    return bool(hyperparameters.get("normalize_observations", False))


def normalised_env(vec_env, hyperparameters: dict, resume_from: Path | None = None):
    """`vec_env` in a `VecNormalize` when the run normalises, its statistics read from the
    folder `resume_from` when given; `vec_env` itself otherwise."""
    if not normalises(hyperparameters):
        return vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    gamma = float(hyperparameters.get("gamma", 0.99))
    normalised = VecNormalize(vec_env, norm_obs=True, norm_reward=False, clip_obs=CLIP, epsilon=EPSILON, gamma=gamma)
    if resume_from is not None:
        for key, (mean, var, count) in read_statistics(resume_from, normalised.obs_rms).items():
            target = normalised.obs_rms if key is None else normalised.obs_rms[key]
            target.mean, target.var, target.count = mean, var, count
    return normalised


def _statistics(obs_rms) -> dict:
    return {None: obs_rms} if not isinstance(obs_rms, dict) else dict(obs_rms)


def _name(key: str | None, part: str) -> str:
    return part if key is None else f"{part}.{key}"


def save_statistics(vec_env, out: Path) -> None:
    """The `VecNormalize` statistics of `vec_env` as `out/observation_norm.npz` (nothing for
    another env)."""
    from stable_baselines3.common.vec_env import unwrap_vec_normalize

    normalised = unwrap_vec_normalize(vec_env)
    if normalised is None:
        return
    arrays = {}
    for key, rms in _statistics(normalised.obs_rms).items():
        arrays[_name(key, "mean")], arrays[_name(key, "var")] = rms.mean, rms.var
        arrays[_name(key, "count")] = np.float64(rms.count)

    def write(temporary: Path) -> None:
        with temporary.open("wb") as handle:  # a handle: savez appends no suffix
            np.savez(handle, **arrays)

    write_atomically(out / FILE, write)


def read_statistics(out: Path, like) -> dict:
    """{key: (mean, var, count)} from `out/observation_norm.npz`, shaped as the running
    statistics `like` (a RunningMeanStd, or a dict of them per observation key)."""
    path = out / FILE
    if not path.is_file():
        raise UsageError(f"{out} is a run with normalize_observations but holds no {FILE} (its statistics)")
    statistics = {}
    try:
        with np.load(path, allow_pickle=False) as saved:
            for key, rms in _statistics(like).items():
                mean, var, count = (saved[_name(key, part)] for part in ("mean", "var", "count"))
                if mean.shape != rms.mean.shape or var.shape != rms.var.shape or not np.all(var >= 0):
                    raise ValueError(f"{_name(key, 'mean')} is {mean.shape}, the observation {rms.mean.shape}")
                statistics[key] = (mean.astype(np.float64), var.astype(np.float64), float(count))
    except (KeyError, ValueError, OSError, EOFError) as error:
        raise UsageError(f"{path} is not this run's observation statistics: {error}") from None
    return statistics


def observation_normaliser(out: Path, observation_space, hyperparameters: dict) -> Callable:
    """`normalise(observation)` as the run's agent saw it in training (identity for a run
    without normalisation), with the statistics of its folder `out`."""
    if not normalises(hyperparameters):
        return lambda observation: observation
    import gymnasium as gym
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    if isinstance(observation_space, gym.spaces.Dict):
        like = {key: RunningMeanStd(shape=space.shape) for key, space in observation_space.spaces.items()}
    else:
        like = RunningMeanStd(shape=observation_space.shape)
    statistics = read_statistics(out, like)

    def scale(value: np.ndarray, key: str | None) -> np.ndarray:
        mean, var, _ = statistics[key]
        return np.clip((value - mean) / np.sqrt(var + EPSILON), -CLIP, CLIP).astype(np.float32)

    if isinstance(like, dict):
        return lambda observation: {key: scale(value, key) for key, value in observation.items()}
    return lambda observation: scale(observation, None)
