"""SE(3)-DiF checkpoints (kind "grasp-dif", `mg_policies.common.checkpoints`): the model's
architecture and weights, the dataset it was trained on (mug count, grasps per mug, seed) and
the indices of its training mugs (object m of the model is mug `training_mugs[m]` of that
dataset), its training settings, and, while training, the trainer's state for `--resume`.

`shipped_checkpoint()` is the model trained by `mg train grasp-dif` that ships with mg, so that
the grasp energy needs no training (how it was made: `SHIPPED_COMMAND` in `shipped.json`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mg_policies.common.checkpoints import build_from_payload, save_payload
from mg_policies.grasp.model import GraspDiF

KIND = "grasp-dif"
SHIPPED = Path(__file__).with_name("data") / "grasp_dif.pt"


def save_grasp_dif(path: str | Path, model: GraspDiF, info: dict[str, Any], trainer_state: dict | None) -> None:
    """Write `model`, the plain-data `info` (dataset, training_mugs, settings, ...) and, unless
    None, the trainer's state."""
    payload = {"config": model.config, "state_dict": model.state_dict(), "info": info}
    save_payload(path, KIND, payload if trainer_state is None else {**payload, "trainer": trainer_state})


def load_grasp_dif(path: str | Path) -> tuple[GraspDiF, dict[str, Any], dict | None]:
    """(the model in eval mode, its info, the trainer's state or None) from a checkpoint."""

    def build(payload: dict[str, Any]) -> tuple[GraspDiF, dict[str, Any], dict | None]:
        model = GraspDiF(**payload["config"])
        model.load_state_dict(payload["state_dict"])
        return model.eval(), dict(payload["info"]), payload.get("trainer")

    return build_from_payload(path, KIND, build)


def shipped_checkpoint() -> Path:
    """The path of the checkpoint that ships with mg (module docstring)."""
    if not SHIPPED.is_file():
        raise FileNotFoundError(f"the shipped SE(3)-DiF checkpoint is missing from the install: {SHIPPED}")
    return SHIPPED


def shipped_provenance() -> dict[str, Any]:
    """The command and commit that made the shipped checkpoint."""
    return json.loads(SHIPPED.with_name("shipped.json").read_text())
