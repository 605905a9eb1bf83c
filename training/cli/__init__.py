"""The `mg` command line (`training.cli.main`), one module per command group."""

from training.cli.main import main

__all__ = ["main"]
