"""mg's errors, one hierarchy for every layer: catch `MgError` to catch any of them.

Each also derives from the builtin it refines (a bad scene or checkpoint is a `ValueError`, a
dead peer worker a `RuntimeError`), so code written against the builtins keeps working. The
`mg` command reports a `UsageError` as `mg: error: ...` with exit status 2.
"""

from __future__ import annotations


class MgError(Exception):
    """The base of every error mg raises on purpose."""


class UsageError(MgError, ValueError):
    """A command-line value that the command cannot use."""


class SceneError(MgError, ValueError):
    """A scene that is not in the documented format."""


class CheckpointError(MgError, ValueError):
    """A file that is not a readable mg checkpoint of the kind asked for."""


class PeerError(MgError, RuntimeError):
    """A peer worker (`mg bench env --peer`, `mg eval demos --lieflows`) died or answered out of protocol."""
