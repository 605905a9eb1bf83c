# `make test` and `make demo` create .venv if it is missing and install mg into it.
# torch is installed first and pinned: torch==2.13.0 is a CPU build on this workplace's disk,
# while an unpinned torch would pull a multi-GB CUDA build.
VENV := .venv
PYTHON := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: test test-slow demo docs lint clean

$(STAMP): pyproject.toml
	test -x $(PYTHON) || python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --upgrade pip
	$(PYTHON) -m pip install --quiet torch==2.13.0
	$(PYTHON) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The fast suite on both cores (pytest-xdist); the docs site is built by tests/test_docs.py.
test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports
	$(PYTHON) -m pytest -q -n 2 --dist worksteal --durations=10

# The end-to-end tests marked `slow` (.ci/run runs them after `make test`).
test-slow: $(STAMP)
	$(PYTHON) -m pytest -q -n 2 --dist worksteal --durations=10 -m slow

demo: $(STAMP)
	$(VENV)/bin/mg demo --out runs/demo

docs: $(STAMP)
	$(VENV)/bin/mkdocs build --strict

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) runs build .pytest_cache
