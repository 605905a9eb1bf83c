"""The package list, found rather than listed: every package under mg_envs/, mg_policies/ and
training/, and `mg_envs.assets`, the top-level assets/ folder (pyproject.toml's package-dir), which
`find_packages` cannot see from its own folder. Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["mg_envs*", "mg_policies*", "training*"]), "mg_envs.assets"])
