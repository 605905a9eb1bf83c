"""The `mg` command's argparse classes: `mg: error: ...` for every usage error, and `mg train`'s
targets (a trainer's name, or an env id for the agent trainer)."""

from __future__ import annotations

import argparse
import sys


class CommandParser(argparse.ArgumentParser):
    """Every usage error reads `mg: error: ...` (exit 2), the subcommand named in the message."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        command = self.prog.partition(" ")[2]
        self.exit(2, f"mg: error: {command + ': ' if command else ''}{message}\n")

    def _check_value(self, action, value):
        if not isinstance(action, TrainTargets):  # after `mg train` any first word passes: an env id
            super()._check_value(action, value)


class TrainTargets(argparse._SubParsersAction):
    """`mg train iflow ...` or `mg train ENV_ID ...`: a first word that names no trainer is an
    env id, for the `agent` trainer."""

    def __call__(self, parser, namespace, values, option_string=None):
        if values and values[0] not in self._name_parser_map:
            values = ["agent", *values]
        super().__call__(parser, namespace, values, option_string)
