"""Parsing the `mg` command's list and number arguments.

A bad value raises `UsageError`, which `mg` reports as a usage error (`mg: error: ...`,
exit status 2) rather than a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from mg_envs.errors import UsageError

TRUST_HELP = (
    "read the run's SB3 files with SB3's own loader, which unpickles code from model.zip and "
    "replay_buffer.pkl: only for a folder you wrote yourself (by default mg reads the weights only)"
)


def _number(text: str, kind: type, lowest: float, what: str):
    """`kind(text)` if it is >= `lowest`, else an argparse error saying what is expected."""
    try:
        value = kind(text)
    except ValueError:
        value = None
    if value is None or not value >= lowest:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _number(text, int, 1, "an integer >= 1")


def non_negative_int(text: str) -> int:
    """An argparse type: a count, an integer >= 0."""
    return _number(text, int, 0, "an integer >= 0")


def seed_int(text: str) -> int:
    """An argparse type: a seed, an integer >= 0 (numpy and gymnasium reject negative seeds)."""
    return _number(text, int, 0, "an integer >= 0")


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    value = _number(text, float, -math.inf, "a finite number > 0")
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    value = _number(text, float, 0.0, "a finite number >= 0")
    if value == math.inf:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def fraction(text: str) -> float:
    """An argparse type: a number strictly between 0 and 1."""
    value = _number(text, float, -math.inf, "a number between 0 and 1")
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"must be a number between 0 and 1 (exclusive), got {text}")
    return value


def torch_device(text: str) -> str:
    """An argparse type: a torch device that exists on this machine (cpu, cuda, cuda:1, mps)."""
    import torch

    try:
        device = torch.device(text)
    except RuntimeError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a torch device (e.g. cpu, cuda, cuda:0)") from None
    available = {"cpu": True, "cuda": torch.cuda.is_available(), "mps": torch.backends.mps.is_available()}
    if not available.get(device.type, False):
        raise argparse.ArgumentTypeError(f"{text!r}: no {device.type} device on this machine")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise argparse.ArgumentTypeError(f"{text!r}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    return text


def json_object(text: str, what: str) -> dict:
    """A JSON object given on the command line, e.g. `--env-kwargs '{"scene": "cage_2"}'`."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise UsageError(f"{what} takes a JSON object: {error}") from None
    if not isinstance(value, dict):
        raise UsageError(f"{what} takes a JSON object like '{{\"key\": 1}}', got {text!r}")
    return value


def registered_env_ids(env_ids: list[str]) -> list[str]:
    """`env_ids`, each a registered `mg/` id."""
    from training.registry import mg_env_ids

    known = mg_env_ids()
    unknown = [env_id for env_id in env_ids if env_id not in known]
    if unknown:
        raise UsageError(f"unknown env ids {unknown}; the registered ids: {known} (see mg list)")
    return env_ids


def make_env(env_id: str, **kwargs):
    """`gymnasium.make(env_id, **kwargs)`; an unknown id or arguments the env rejects are usage errors."""
    import gymnasium as gym

    registered_env_ids([env_id])
    if not isinstance(kwargs.get("render_mode", ""), str | None):  # gymnasium.make itself fails on it
        raise UsageError(f"cannot make {env_id} with {kwargs}: render_mode must be a string or None")
    try:
        return gym.make(env_id, **kwargs)
    except (TypeError, ValueError) as error:
        raise UsageError(f"cannot make {env_id} with {kwargs}: {error}") from None


def positive_int_list(text: str, what: str) -> list[int]:
    """A comma-separated list of integers >= 1, e.g. `10,50,500`."""
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise UsageError(f"{what} must be integers >= 1, got {text!r}")
    return values


def fraction_list(text: str, what: str) -> list[float]:
    """A comma-separated list of fractions in (0, 1], e.g. `0.01,0.1,1.0`."""
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated numbers in (0, 1], got {text!r}") from None
    if not values or not all(0 < value <= 1 for value in values):
        raise UsageError(f"{what} must be numbers in (0, 1], got {text!r}")
    return values


def parse_list(text: str, allowed: tuple[str, ...] | None, what: str) -> list[str]:
    """A comma-separated list; `all` means every allowed value."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    if allowed is not None:
        if items == ["all"]:
            return list(allowed)
        unknown = [item for item in items if item not in allowed]
        if unknown:
            raise UsageError(f"unknown {what} {unknown}; choose from {list(allowed)} or 'all'")
    return items


def parse_scenes(text: str) -> list[str]:
    """Bundled scene names, `all`, or paths of scene JSON files."""
    from mg_envs.cage_reach.scenes import BUNDLED_SCENES  # imported on use: `mg list` stays quick

    if text.strip() == "all":
        return list(BUNDLED_SCENES)
    scenes = [item.strip() for item in text.split(",") if item.strip()]
    bad = [s for s in scenes if s not in BUNDLED_SCENES and not (s.endswith(".json") and Path(s).is_file())]
    if bad:
        raise UsageError(f"unknown scenes {bad}: give names from {list(BUNDLED_SCENES)}, 'all' or .json files")
    return scenes
