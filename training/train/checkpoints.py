"""The checkpoints of an `mg train` run's folder: the model (and replay buffer) and `state.json`."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from mg_envs.errors import UsageError
from training.train.epoch_log import EpochLog


class Checkpoints:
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
