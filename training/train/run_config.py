"""What an `mg train ENV_ID` run is rebuilt from (`run.json`), its hyperparameters, and the env
its agent acts in.

Hyperparameters start from the task's declaration (`mg_envs.task.Task.hyperparameters`: the
thesis's Tables A.3-A.5 on `mg/PuckHit-v0`), else the trainer's defaults (SB3's own; SB3's PPO
defaults for torchrl-ppo); `--hyperparameters JSON` overrides either.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from mg_envs.errors import UsageError
from mg_envs.task import ALGORITHMS, task_of
from training.output_paths import write_atomically
from training.train.hyperparameters import check_hyperparameters

# how --envs N envs step: each in a process of its own (one env in the trainer's process),
# together in the trainer's process, their structured policies solved in one call per inner step,
# or in such batched groups, one worker process per core
VECTORIZATIONS = ("subprocess", "batched", "batched-subprocess")
HER_ALGOS = ("sac", "td3", "ddpg")  # SB3's off-policy algorithms, which take HerReplayBuffer
ALGOS = ALGORITHMS  # what --algo takes: the SB3 algorithms (ppo, sac, td3, ddpg) and torchrl-ppo
TORCHRL_DEFAULTS = {  # SB3's PPO defaults, 128-128 networks
    "learning_rate": 3e-4,
    "n_steps": 2048,
    "batch_size": 64,
    "gamma": 0.99,
    "clip_range": 0.2,
    "n_epochs": 10,
    "net_arch": [128, 128],
}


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
    vectorization: str = "subprocess"  # VECTORIZATIONS; runs written before it existed are "subprocess"
    her: bool = False  # hindsight experience replay on a GoalEnv's goals; runs written before it: False

    def write(self, out: Path) -> None:
        text = json.dumps(asdict(self), indent=2) + "\n"
        write_atomically(Path(out) / "run.json", lambda temporary: temporary.write_text(text))

    @classmethod
    def read(cls, out: Path) -> RunConfig:
        """The run of the folder `out`, its `run.json` checked field by field (`UsageError`)."""
        path = Path(out) / "run.json"
        if not path.is_file():
            raise UsageError(f"{out} holds no run.json: it is not the folder of an `mg train` run")
        document = read_json_object(path)
        unknown = sorted(set(document) - set(cls.__dataclass_fields__))
        missing = sorted({"env_id", "algo"} - set(document))
        if unknown or missing:
            raise UsageError(f"{path}: unknown keys {unknown}, missing keys {missing}")
        config = cls(**document)
        config._check(path)
        return config

    def _check(self, path: Path) -> None:
        """UsageError naming the first field of `run.json` (at `path`) with a wrong type or value."""
        for name, kind in (("env_id", str), ("algo", str), ("wrapper", str), ("vectorization", str)):
            if not isinstance(getattr(self, name), kind):
                raise UsageError(f"{path}: {name} must be a string, got {getattr(self, name)!r}")
        for name in ("env_kwargs", "wrapper_kwargs", "hyperparameters"):
            if not isinstance(getattr(self, name), dict):
                raise UsageError(f"{path}: {name} must be a JSON object, got {getattr(self, name)!r}")
        if not isinstance(self.her, bool):
            raise UsageError(f"{path}: her must be true or false, got {self.her!r}")
        for name in ("timesteps", "envs", "epoch_steps", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "seed" else 1):
                raise UsageError(f"{path}: {name} must be an integer >= {0 if name == 'seed' else 1}, got {value!r}")
        if self.algo not in ALGOS:
            raise UsageError(f"{path}: unknown algo {self.algo!r}; mg trains {list(ALGOS)}")
        try:
            check_hyperparameters(self.algo, self.hyperparameters)
        except UsageError as error:
            raise UsageError(f"{path}: {error}") from None
        if self.vectorization not in VECTORIZATIONS:
            raise UsageError(
                f"{path}: unknown vectorization {self.vectorization!r}; choose from {list(VECTORIZATIONS)}"
            )
        if self.her and self.algo not in HER_ALGOS:
            raise UsageError(f"{path}: her needs an off-policy algorithm {list(HER_ALGOS)}, not {self.algo!r}")


def read_json_object(path: Path, prefix: str = "") -> dict[str, Any]:
    """The JSON object of a run folder's file (`run.json`, `state.json`); `UsageError`, its
    message led by `prefix`, for a file that is not JSON or holds something else."""
    try:
        document = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UsageError(f"{prefix}{path} is not JSON: {error}") from None
    if not isinstance(document, dict):
        raise UsageError(f"{prefix}{path} holds a {type(document).__name__}, not the JSON object `mg train` writes")
    return document


def default_hyperparameters(algo: str, env_id: str) -> dict[str, Any]:
    """The task's own for `algo` where its declaration has them, else the trainer's defaults."""
    task = task_of(env_id)
    if task is not None and algo in task.hyperparameters:
        return json.loads(json.dumps(task.hyperparameters[algo]))
    return dict(TORCHRL_DEFAULTS) if algo == "torchrl-ppo" else {}


def make_env(config: RunConfig, render_mode: str | None = None, flatten: bool = True) -> gym.Env:
    """The env the agent acts in: made, wrapped by the structured policy, a Dict observation
    flattened (kept as it is with `her`, whose replay buffer relabels its goals, or when not
    `flatten`, for a controller that reads the Dict)."""
    from mg_policies.wrappers import structured_wrapper
    from training.arguments import make_env as make_registered

    kwargs = {**config.env_kwargs, **({"render_mode": render_mode} if render_mode else {})}
    env = make_registered(config.env_id, **kwargs)
    try:
        env = structured_wrapper(config.wrapper, env, **config.wrapper_kwargs)
    except (TypeError, ValueError, FileNotFoundError) as error:  # CheckpointError is a ValueError
        wrapper = f"{config.wrapper!r} {config.wrapper_kwargs}"
        raise UsageError(f"cannot wrap {config.env_id} with {wrapper}: {error}") from None
    if config.her:
        require_goal_env(env, config.env_id)
    elif flatten and isinstance(env.observation_space, gym.spaces.Dict):
        env = gym.wrappers.FlattenObservation(env)
    return env


def agent_steps_per_episode(env: gym.Env) -> int | None:
    """The most agent steps an episode of `env` lasts: its time limit (gymnasium's `TimeLimit`)
    in env steps, over each structured-policy wrapper's inner steps; None without a limit."""
    limit, inner_steps, layer = None, 1, env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, gym.wrappers.TimeLimit):
            limit = layer._max_episode_steps
        inner_steps *= getattr(layer, "inner_steps", 1)
        layer = layer.env
    return None if limit is None else math.ceil(limit / inner_steps)


def require_goal_env(env: gym.Env, env_id: str) -> None:
    """UsageError unless `env` is goal-conditioned as HER needs: a Dict observation of
    `observation`, `achieved_goal` and `desired_goal`, and a `compute_reward`."""
    keys = set(env.observation_space.spaces) if isinstance(env.observation_space, gym.spaces.Dict) else set()
    if not {"observation", "achieved_goal", "desired_goal"} <= keys or not callable(
        getattr(env.unwrapped, "compute_reward", None)
    ):
        raise UsageError(f"--her relabels the goals of a GoalEnv; {env_id} (as wrapped) is not one")
