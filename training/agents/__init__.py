"""Trained agents shipped with mg: the best seed of each learned row of an `mg eval rl` table
(docs/results/rl.md), run by `mg eval policy --agent NAME`.

An agent is the folder `data/NAME/` (NAME is `<task>-<row>`): the run's `run.json`, as `mg train`
wrote it, and an acting `model.zip` (`training.train.sb3_files.write_acting_model`: the weights
that choose actions, no critics, no optimiser states), read as any run's model, nothing
unpickled. `data/shipped.json` records per agent its table row and seed, the row's held-out
success, the returns of its first held-out episodes (which the tests reproduce) and where it was
made (`training.agents.export`).
"""

from __future__ import annotations

import importlib.resources
import json
from pathlib import Path
from typing import Any

from mg_envs.errors import UsageError

AGENTS = Path(str(importlib.resources.files("training.agents"))) / "data"


def shipped_agents(folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """NAME -> the record of every agent in `folder` (default `AGENTS`; the module docstring's
    `shipped.json`)."""
    path = (folder or AGENTS) / "shipped.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def agent_folder(name: str) -> Path:
    """The folder of the shipped agent `name`; a `UsageError` listing them for another name."""
    agents = shipped_agents()
    if name not in agents:
        raise UsageError(f"no shipped agent {name!r}; mg ships: {', '.join(sorted(agents)) or 'none'}")
    return AGENTS / name
