"""`SubprocBatchedVecEnv`: batched structured-policy envs split over worker processes.

`BatchedDummyVecEnv` solves N envs' structured policies in one call per inner step, on one
core. This SB3 `VecEnv` splits the N env fns into `processes` contiguous groups, each group a
`BatchedDummyVecEnv` in a process of its own (SB3's `SubprocVecEnv` pattern, one process per
group instead of per env), so batching and both cores stack: a step sends each group its
actions and concatenates the groups' observations, rewards, dones and infos in env order.
Each env steps as in one `BatchedDummyVecEnv` of all N (the same seeds, autoresets and
`terminal_observation`s; `tests/mg_policies/test_vector.py`).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnv

from mg_policies.vector.vector_envs import BatchedDummyVecEnv


def _worker(remote, parent_remote, env_fns: CloudpickleWrapper) -> None:
    """A group's process: its `BatchedDummyVecEnv`, answering the parent's commands."""
    parent_remote.close()
    venv = BatchedDummyVecEnv(env_fns.var)
    try:
        while True:
            command, data = remote.recv()
            if command == "step":
                venv.step_async(data)
                remote.send((*venv.step_wait(), venv.reset_infos))
            elif command == "reset":
                venv._seeds, venv._options = list(data[0]), list(data[1])  # VecEnv keeps them there (SB3 2.x)
                remote.send((venv.reset(), venv.reset_infos))
            elif command == "call":  # a VecEnv method with the group's own indices
                name, args, kwargs = data
                remote.send(getattr(venv, name)(*args, **kwargs))
            elif command == "spaces":
                remote.send((venv.observation_space, venv.action_space))
            elif command == "close":
                venv.close()
                break
    except KeyboardInterrupt:  # the parent's Ctrl-C reaches the whole process group
        pass
    finally:
        remote.close()


def _concatenate(parts: Sequence[Any]) -> Any:
    """The groups' batched observations as one batch (a dict observation key by key)."""
    if isinstance(parts[0], dict):
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
    return np.concatenate(parts)


class SubprocBatchedVecEnv(VecEnv):
    """SB3 `VecEnv` of `processes` worker processes, each stepping its contiguous group of the
    envs as one `BatchedDummyVecEnv` (module docstring).

    Args:
        env_fns: functions that make each env, a `Lockstep` env (SB3's `make_vec_env` may wrap
            it in a `Monitor`), picklable with cloudpickle.
        processes: worker processes (at most one per env).
        start_method: multiprocessing's; default forkserver where available, else spawn (as SB3).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], processes: int = 2, start_method: str | None = None):
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
            raise ValueError(f"processes must be an integer >= 1, got {processes!r}")
        bounds = np.linspace(0, len(env_fns), min(processes, len(env_fns)) + 1).round().astype(int)
        self.groups = [range(start, stop) for start, stop in zip(bounds[:-1], bounds[1:])]
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        context = mp.get_context(start_method)
        self.remotes, self.processes, self.waiting, self.closed = [], [], False, False
        for group in self.groups:
            remote, work_remote = context.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = context.Process(target=_worker, args=(work_remote, remote, fns), daemon=True)
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.remotes[0].send(("spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(len(env_fns), observation_space, action_space)

    def step_async(self, actions: np.ndarray) -> None:
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("step", actions[group.start : group.stop]))
        self.waiting = True

    def step_wait(self):
        results = [remote.recv() for remote in self.remotes]
        self.waiting = False
        observations, rewards, dones, infos, reset_infos = zip(*results)
        self.reset_infos = [info for group in reset_infos for info in group]
        return (
            _concatenate(observations),
            np.concatenate(rewards),
            np.concatenate(dones),
            [info for group in infos for info in group],
        )

    def reset(self):
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("reset", (self._seeds[group.start : group.stop], self._options[group.start : group.stop])))
        results = [remote.recv() for remote in self.remotes]
        observations, reset_infos = zip(*results)
        self.reset_infos = [info for group in reset_infos for info in group]
        self._reset_seeds()
        self._reset_options()
        return _concatenate(observations)

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            for remote in self.remotes:
                remote.recv()
        for remote in self.remotes:
            remote.send(("close", None))
        for process in self.processes:
            process.join()
        for remote in self.remotes:
            remote.close()
        self.closed = True

    def _call(self, name: str, *args, indices=None, **kwargs) -> list:
        """`name(*args, indices=local, **kwargs)` on the groups holding `indices`; their answers
        in the order of `indices` (None for methods that answer nothing)."""
        wanted = list(self._get_indices(indices))
        asked = []
        for remote, group in zip(self.remotes, self.groups):
            mine = [i for i in wanted if i in group]
            if mine:
                remote.send(("call", (name, args, {**kwargs, "indices": [i - group.start for i in mine]})))
                asked.append((remote, mine))
        found = {}
        for remote, mine in asked:
            answer = remote.recv()
            found.update(zip(mine, answer if answer is not None else [None] * len(mine)))
        return [found[i] for i in wanted]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return self._call("get_attr", attr_name, indices=indices)

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self._call("set_attr", attr_name, value, indices=indices)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return self._call("env_method", method_name, *method_args, indices=indices, **method_kwargs)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return self._call("env_is_wrapped", wrapper_class, indices=indices)

    def has_attr(self, attr_name: str) -> bool:
        for remote in self.remotes:
            remote.send(("call", ("has_attr", (attr_name,), {})))
        return all([remote.recv() for remote in self.remotes])  # every answer read before all()
