"""Per-epoch learning curves of `mg train`: return, discounted return, success and robot
collisions, written to `progress.csv` and TensorBoard (`tensorboard/`) in the run's folder.

An epoch is `epoch_steps` agent steps, summed over the vectorised envs. An episode counts
towards the epoch in which it ends. An episode *collides* when the robot touched the table
(`info["table_contacts"] > 0` at its last step, `mg/PuckHit-v0`'s count for every reward), an
obstacle (`info["obstacle_contacts"] > 0`, `mg/PickClutter-v0`) or something it must not touch
(`info["collision"]`, the other arm tasks).
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

COLUMNS = (
    "epoch",
    "timesteps",
    "episodes",
    "return_mean",
    "discounted_return_mean",
    "success_rate",
    "collisions",
    "collisions_total",
    "wall_s",
)


def collided(info: dict[str, Any]) -> bool:
    """Whether the episode that ended with `info` had a robot collision (module docstring)."""
    contacts = info.get("table_contacts", 0) + info.get("obstacle_contacts", 0)
    return bool(contacts > 0 or info.get("collision", False))


def succeeded(info: dict[str, Any]) -> bool:
    return bool(info.get("success", info.get("is_success", False)))


@dataclass
class LogState:
    """What a resumed run carries on with."""

    epochs: int = 0
    timesteps: int = 0
    episodes: int = 0
    collisions_total: int = 0
    wall_s: float = 0.0


@dataclass
class _Episodes:
    """The episodes that ended in the current epoch."""

    returns: list[float] = field(default_factory=list)
    discounted: list[float] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    collisions: int = 0


class EpochLog:
    """Accumulates vectorised steps and writes one row per epoch (module docstring).

    Args:
        out: the run's folder.
        n_envs: how many envs step together.
        gamma: the discount of the discounted return.
        epoch_steps: agent steps (over all envs) per epoch.
        state: where a resumed run stands (None: a new run, which starts a new CSV).
    """

    def __init__(self, out: Path, n_envs: int, gamma: float, epoch_steps: int, state: LogState | None = None):
        from torch.utils.tensorboard import SummaryWriter

        self.out, self.gamma, self.epoch_steps = Path(out), float(gamma), int(epoch_steps)
        self.state = state or LogState()
        self._returns, self._discounted = np.zeros(n_envs), np.zeros(n_envs)
        self._discount = np.ones(n_envs)
        self._episodes = _Episodes()
        self._epoch_timesteps = 0
        self._started = time.perf_counter()
        self._wall_before = self.state.wall_s
        self.csv_path = self.out / "progress.csv"
        if state is None or not self.csv_path.exists():
            with self.csv_path.open("w", newline="") as handle:
                csv.writer(handle).writerow(COLUMNS)
        self.writer = SummaryWriter(str(self.out / "tensorboard"))
        self.last_row: dict[str, Any] | None = None

    def record(self, rewards, dones, infos) -> dict[str, Any] | None:
        """One vectorised agent step (rewards and dones per env, their infos); returns the
        epoch's row when this step completes an epoch."""
        rewards, dones = np.asarray(rewards, dtype=float), np.asarray(dones, dtype=bool)
        self._returns += rewards
        self._discounted += self._discount * rewards
        self._discount *= self.gamma
        for index in np.flatnonzero(dones):
            info = infos[index]
            self._episodes.returns.append(float(self._returns[index]))
            self._episodes.discounted.append(float(self._discounted[index]))
            self._episodes.successes.append(succeeded(info))
            self._episodes.collisions += int(collided(info))
            self._returns[index] = self._discounted[index] = 0.0
            self._discount[index] = 1.0
        self.state.timesteps += len(rewards)
        self._epoch_timesteps += len(rewards)
        return self.close_epoch() if self._epoch_timesteps >= self.epoch_steps else None

    def finish(self) -> None:
        """Close the last epoch if it is partial (the budget is not a multiple of an epoch)."""
        if self._epoch_timesteps:
            self.close_epoch()

    def close_epoch(self) -> dict[str, Any]:
        """Write the current epoch's row (CSV and TensorBoard) and start the next epoch."""
        episodes, state = self._episodes, self.state
        state.epochs += 1
        state.episodes += len(episodes.returns)
        state.collisions_total += episodes.collisions
        state.wall_s = self._wall_before + time.perf_counter() - self._started

        def mean(values) -> float:
            return float(np.mean(values)) if values else math.nan

        row = {
            "epoch": state.epochs,
            "timesteps": state.timesteps,
            "episodes": len(episodes.returns),
            "return_mean": mean(episodes.returns),
            "discounted_return_mean": mean(episodes.discounted),
            "success_rate": mean(episodes.successes),
            "collisions": episodes.collisions,
            "collisions_total": state.collisions_total,
            "wall_s": round(state.wall_s, 2),
        }
        with self.csv_path.open("a", newline="") as handle:
            csv.writer(handle).writerow([row[column] for column in COLUMNS])
        for key in ("return_mean", "discounted_return_mean", "success_rate", "collisions", "collisions_total"):
            if not math.isnan(row[key]):
                self.writer.add_scalar(f"epoch/{key}", row[key], state.timesteps)
        self.writer.flush()
        self._episodes, self._epoch_timesteps = _Episodes(), 0
        self.last_row = row
        return row

    def state_dict(self) -> dict[str, Any]:
        return asdict(self.state)

    def close(self) -> None:
        self.writer.close()


def read_progress(path: Path) -> list[dict[str, float]]:
    """The rows of a run's `progress.csv`, as numbers."""
    with Path(path).open(newline="") as handle:
        return [{key: float(value) for key, value in row.items()} for row in csv.DictReader(handle)]
