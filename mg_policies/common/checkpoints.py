"""Checkpoint files: a tagged dict of tensors and plain data, loaded only with
`torch.load(weights_only=True)` (no code runs on load), with errors that say what is wrong with
a file that is missing, corrupt, not a torch file, holds pickled objects, or is another kind of
checkpoint.

A checkpoint is `{"format": "mg", "version": 1, "kind": KIND, **payload}`; each policy family
writes its own kind (e.g. `mg_policies.iflow.training` writes "iflow-field") and reads only it.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import torch

from mg_envs.errors import CheckpointError

FORMAT, VERSION = "mg", 1
Built = TypeVar("Built")


def plain_data(value: Any, what: str) -> None:
    """TypeError unless `value` is JSON-like data (configs are kept readable and portable)."""
    try:
        json.dumps(value)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{what} must be plain JSON-like data: {error}") from None


def save_payload(path: str | Path, kind: str, payload: dict[str, Any]) -> None:
    """Write `payload` (tensors, state dicts and plain data) as a checkpoint of `kind` at
    `path`, creating its folder."""
    clash = sorted({"format", "version", "kind"} & set(payload))
    if clash:
        raise ValueError(f"payload keys {clash} are reserved for the checkpoint header")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": FORMAT, "version": VERSION, "kind": kind, **payload}, path)


def read_torch_file(path: str | Path) -> Any:
    """What the torch file at `path` holds, read with `weights_only=True` (`CheckpointError`
    for a file that is missing, not a torch file, corrupt, or holds pickled objects)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint file at {path}")
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive
        raise CheckpointError(f"{path} is not a readable torch file (not the zip torch.save writes; truncated?)")
    try:
        return torch.load(path, weights_only=True)
    except pickle.UnpicklingError as error:  # weights_only refused what the file holds
        raise CheckpointError(
            f"{path} holds objects other than tensors and plain data, so it is not loaded "
            f"(mg loads checkpoints with weights_only=True): {str(error).splitlines()[0]}"
        ) from None
    except (RuntimeError, EOFError, zipfile.BadZipFile) as error:
        raise CheckpointError(f"{path} is not a readable torch file (corrupt or truncated?): {error}") from None


def load_payload(path: str | Path, kind: str) -> dict[str, Any]:
    """The payload of the checkpoint of `kind` at `path` (`CheckpointError` otherwise)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"no checkpoint file at {path}")
    document = read_torch_file(path)
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise CheckpointError(f"{path} is a torch file but not an mg checkpoint")
    if document.get("version") != VERSION:
        raise CheckpointError(f"{path}: checkpoint version {document.get('version')!r}, this mg reads {VERSION}")
    if document.get("kind") != kind:
        raise CheckpointError(f"{path} is an mg {document.get('kind')!r} checkpoint, not {kind!r}")
    return {key: value for key, value in document.items() if key not in ("format", "version", "kind")}


def build_from_payload(path: str | Path, kind: str, build: Callable[[dict[str, Any]], Built]) -> Built:
    """`build(payload)` of the checkpoint of `kind` at `path`: a payload with missing entries, a
    bad config or weights of another shape is a `CheckpointError` too (a forged or foreign
    file with a valid header), not a KeyError or a shape mismatch from deep inside torch."""
    payload = load_payload(path, kind)
    try:
        return build(payload)
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as error:
        first_line = (str(error).splitlines() or [""])[0]
        raise CheckpointError(f"{path} is an mg {kind!r} checkpoint whose payload does not load: "
                              f"{type(error).__name__}: {first_line}") from None  # fmt: skip
