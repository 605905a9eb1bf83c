"""`mg eval policy DIR`: reload a trained agent (`mg train`) and run it, deterministically,
for K episodes in the env it was trained in: rows {"episode", "return", "discounted_return",
"success", "collision", "steps"}."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from training.train.epoch_log import collided, succeeded
from training.train.observation_norm import observation_normaliser
from training.train.run_config import RunConfig, make_env
from training.train.sb3 import new_model
from training.train.sb3_files import load_model


def trained_policy(config: RunConfig, out: Path, env, trust: bool = False, acting_only: bool = False):
    """`policy(observation) -> action`, the run's agent acting deterministically; an SB3 model
    is read without unpickling unless `trust`, an acting model (a shipped agent's) with
    `acting_only` (`training.train.sb3_files`)."""
    if config.algo == "torchrl-ppo":
        import torch
        from tensordict import TensorDict
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        from training.train.torchrl_ppo import load_actor

        actor = load_actor(config, out, env.observation_space.shape[0], env.action_space.shape[0])

        def act(observation: np.ndarray) -> np.ndarray:
            data = TensorDict({"observation": torch.as_tensor(observation, dtype=torch.float32)}, [])
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                return actor(data)["action"].numpy()

        return act
    model = load_model(config, out, env, new_model, trust=trust, acting_only=acting_only)
    normalise = observation_normaliser(out, env.observation_space, config.hyperparameters)
    return lambda observation: model.predict(normalise(observation), deterministic=True)[0]


def eval_policy(
    out: str | Path, episodes: int, seed: int, progress: bool = True, trust: bool = False, acting_only: bool = False
) -> tuple[RunConfig, list[dict[str, Any]]]:
    import torch

    out = Path(out)
    config = RunConfig.read(out)
    torch.set_num_threads(1)
    env = make_env(config)
    policy = trained_policy(config, out, env, trust=trust, acting_only=acting_only)
    gamma = float(config.hyperparameters.get("gamma", 0.99))
    try:
        rows = policy_episodes(env, lambda _: policy, [seed + i for i in range(episodes)], gamma, progress)
    finally:
        env.close()
    return config, rows


def policy_episodes(
    env, policy_for: Callable[[int], Callable], seeds: list[int], gamma: float, progress: bool = True
) -> list[dict[str, Any]]:
    """One episode per seed of `policy_for(seed)` in `env`, from `env.reset(seed=seed)` to its
    end (the module docstring's rows; `success` and `collision` as the last step's info says)."""
    rows = []
    for episode, seed in enumerate(tqdm(seeds, desc="eval policy", unit="episode", disable=not progress)):
        observation, info = env.reset(seed=seed)
        policy = policy_for(seed)
        total = discounted = 0.0
        for step in range(10**7):
            observation, reward, terminated, truncated, info = env.step(policy(observation))
            total += reward
            discounted += gamma**step * reward
            if terminated or truncated:
                break
        rows.append(
            {
                "episode": episode,
                "return": total,
                "discounted_return": discounted,
                "success": succeeded(info),
                "collision": collided(info),
                "steps": step + 1,
            }
        )
    return rows
