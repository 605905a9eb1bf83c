"""The two vector envs of structured-policy envs stepped in lockstep (`lockstep`): gymnasium's
`SyncVectorEnv` and SB3's `DummyVecEnv`, each with its own autoreset and info conventions,
whose per-env steps return what `lockstep_steps` computed for all envs at once."""

from __future__ import annotations

import functools
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate
from stable_baselines3.common.vec_env import DummyVecEnv

from mg_policies.vector.lockstep import Lockstep, lockstep_steps


def _lockstep_layer(env: gym.Env) -> Lockstep:
    """The `Lockstep` in `env`'s wrapper chain (SB3's Monitor, say, may sit above it)."""
    layer = env
    while not isinstance(layer, Lockstep):
        if not isinstance(layer, gym.Wrapper):
            raise TypeError(f"a batched vector env needs Lockstep envs, got {type(env).__name__}")
        layer = layer.env
    return layer


class BatchedVectorEnv(SyncVectorEnv):
    """gymnasium's `SyncVectorEnv` over structured-policy envs, stepped in lockstep.

    Args:
        env_fns: functions that make each env: a structured-policy wrapper, at most with
            observation wrappers on top (each is put under a `Lockstep`).
        copy, autoreset_mode: as `SyncVectorEnv`'s.
    """

    def __init__(
        self,
        env_fns: list[Callable[[], gym.Env]],
        copy: bool = True,
        autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
    ):
        super().__init__([functools.partial(_in_lockstep, fn) for fn in env_fns], copy=copy,
                         autoreset_mode=autoreset_mode)  # fmt: skip
        self._lockstep = [_lockstep_layer(env) for env in self.envs]

    def step(self, actions):
        per_env = list(iterate(self.action_space, actions))
        # under NEXT_STEP autoreset the envs that ended at the last step are reset instead
        skip = self._autoreset_envs if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.zeros(self.num_envs, bool)
        stepping = [i for i in range(self.num_envs) if not skip[i]]
        if stepping:
            lockstep_steps([self._lockstep[i] for i in stepping], [per_env[i] for i in stepping])
        return super().step(actions)


class BatchedDummyVecEnv(DummyVecEnv):
    """Stable-Baselines3's `DummyVecEnv` over structured-policy envs stepped in lockstep: each
    env fn makes a `Lockstep` env (SB3's `make_vec_env` may wrap it in a `Monitor`)."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]]):
        super().__init__(env_fns)
        self._lockstep = [_lockstep_layer(env) for env in self.envs]

    def step_wait(self):
        lockstep_steps(self._lockstep, list(self.actions))
        return super().step_wait()


def _in_lockstep(env_fn: Callable[[], gym.Env]) -> Lockstep:
    return Lockstep(env_fn())


def make_batched(
    env_id: str,
    num_envs: int,
    wrapper: str,
    wrapper_kwargs: dict | None = None,
    autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
    **env_kwargs,
) -> BatchedVectorEnv:
    """`num_envs` copies of `gymnasium.make(env_id, **env_kwargs)` wrapped by the structured
    policy `wrapper` (`structured_wrapper`'s names) with `wrapper_kwargs`, as one
    `BatchedVectorEnv`: `gymnasium.make_vec` with the structured policies solved together.
    `reset(seed=s)` seeds env i with s + i, as gymnasium's vector envs do."""
    from mg_policies.wrappers import structured_wrapper

    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")

    def make_one() -> gym.Env:
        return structured_wrapper(wrapper, gym.make(env_id, **env_kwargs), **(wrapper_kwargs or {}))

    return BatchedVectorEnv([make_one] * num_envs, autoreset_mode=autoreset_mode)
