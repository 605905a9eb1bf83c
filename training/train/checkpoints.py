"""The checkpoints of an `mg train` run's folder: the model (and replay buffer) and `state.json`."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from mg_envs.errors import UsageError
from training.train.epoch_log import EpochLog, LogState
from training.train.run_config import read_json_object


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

    def state(self) -> LogState:
        """Where the run's last checkpoint stands (`state.json`), checked (`UsageError`)."""
        path = self.out / "state.json"
        if not path.is_file():
            raise UsageError(f"--resume: {self.out} has no checkpoint (state.json) to resume from")
        document = read_json_object(path, "--resume: ")
        state = {key: value for key, value in document.items() if key in LogState.__dataclass_fields__}
        for key, value in state.items():
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not number or not 0 <= value < math.inf or (key != "wall_s" and not isinstance(value, int)):
                raise UsageError(f"--resume: {path}: {key} must be a count >= 0, got {value!r}")
        return LogState(**state)
