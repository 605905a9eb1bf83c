"""MuJoCo's warnings as log records instead of a `MUJOCO_LOG.TXT` in the working directory.

MuJoCo's default warning handler prints the message and appends it to `MUJOCO_LOG.TXT` in
whatever folder the process runs in. `route_mujoco_warnings()` (called by `import mg_envs`)
installs a handler that logs it on the `mg_envs.mujoco` logger at WARNING level instead,
unless a handler is installed already (yours is kept). The envs flag divergence themselves
(`info["diverged"]`); the record only tells why.
"""

from __future__ import annotations

import logging

import mujoco

LOGGER = logging.getLogger("mg_envs.mujoco")


def _log(message: str) -> None:
    LOGGER.warning("MuJoCo: %s", message)


def route_mujoco_warnings() -> None:
    """Install the logging handler unless MuJoCo already has a user warning handler."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log)
