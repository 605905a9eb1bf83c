"""Parsing the `mg` command's list and number arguments.

A bad value raises `UsageError`, which `mg` reports as a usage error (`mg: error: ...`,
exit status 2) rather than a traceback.
"""

from __future__ import annotations

import argparse
from pathlib import Path


class UsageError(ValueError):
    """A command-line value that the command cannot use."""


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def positive_int_list(text: str, what: str) -> list[int]:
    """A comma-separated list of integers >= 1, e.g. `10,50,500`."""
    try:
        values = [int(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise UsageError(f"{what} must be comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise UsageError(f"{what} must be integers >= 1, got {text!r}")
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
    from mg_envs.reach_scene import BUNDLED_SCENES  # imported on use: `mg list` stays quick

    if text.strip() == "all":
        return list(BUNDLED_SCENES)
    scenes = [item.strip() for item in text.split(",") if item.strip()]
    bad = [s for s in scenes if s not in BUNDLED_SCENES and not (s.endswith(".json") and Path(s).is_file())]
    if bad:
        raise UsageError(f"unknown scenes {bad}: give names from {list(BUNDLED_SCENES)}, 'all' or .json files")
    return scenes
