# `pre-commit install` once, then `ruff check` runs on the staged Python files before each
# commit: the same check as `make test` (the settings are pyproject.toml's [tool.ruff]).
# Only the check: no --fix, no ruff-format.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8  # the ruff of .venv (pip show ruff)
    hooks:
      - id: ruff
