"""A task's one declaration: what gymnasium registers and what every `mg` command reads of it.

Each task folder `mg_envs/<task>/` holds a `task.py` with one `TASK = Task(...)`, and
`mg_envs.TASK_MODULES` names that module (the one line that adds a task). From the declaration:

* `import mg_envs` registers the id (`register_tasks`), with the constructor's own defaults
  (they are not repeated here: `Task.defaults` reads them off the signature);
* `mg record --policy NAME` and `mg eval` look up the task's `policies`;
* `mg train --wrapper NAME` (`mg_policies.wrappers.structured_wrapper`) looks up its `wrappers`;
* `mg train --algo A` starts from its `hyperparameters[A]`, where it has them.

Everything is named by import path (`"module:attribute"`), so that declaring a task imports
nothing heavy and the env layer names the policy layer without importing it.
`Task.check()` imports every path and says what is missing or wrong.
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from gymnasium.envs.registration import register

ID_PATTERN = re.compile(r"^mg/[A-Z][A-Za-z0-9]*-v\d+$")
PATH_PATTERN = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")
NAME_PATTERN = re.compile(r"^[a-z][a-z0-9-]*$")
ALGORITHMS = ("ppo", "sac", "td3", "ddpg", "torchrl-ppo")  # what `mg train --algo` takes
DOCSTRING_SECTIONS = ("## Action Space", "## Observation Space", "## Rewards", "## Starting State",
                      "## Episode End", "## Arguments")  # fmt: skip

_DECLARED: dict[str, Task] = {}


def resolve(path: str) -> Any:
    """The attribute a `"module:attribute"` path names (ImportError / AttributeError if none)."""
    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class Task:
    """One registered env and what fits it.

    Args:
        id: the gymnasium id, `mg/Name-v<version>`.
        entry_point: `"module:EnvClass"`; its class docstring documents the env (the docs'
            page is generated from it) and its constructor's defaults are the registered ones.
        max_episode_steps: gymnasium's `TimeLimit`; None for an env that ends its own episodes.
        summary: one line: what the task is (the README's and the docs' tables).
        policies: short name -> `"module:factory"` of each structured or expert policy that
            runs the env alone (`factory(env, seed, **kwargs) -> policy(obs) -> action`).
        wrappers: short name -> `"module:WrapperClass"` of each structured-policy wrapper that
            fits it (the agent's action becomes the policy's parameters).
        hyperparameters: algorithm -> the hyperparameters `mg train` starts from on this task
            (JSON-like; the trainer's own defaults for an algorithm not named).
        experiments: the `mg eval` experiments run on this task.
    """

    id: str
    entry_point: str
    max_episode_steps: int | None
    summary: str
    policies: Mapping[str, str] = field(default_factory=dict)
    wrappers: Mapping[str, str] = field(default_factory=dict)
    hyperparameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    experiments: tuple[str, ...] = ()

    def __post_init__(self):
        problems = self.problems(importing=False)
        if problems:
            raise ValueError(f"task {self.id!r}: " + "; ".join(problems))

    def problems(self, importing: bool = True) -> list[str]:
        """What is wrong with the declaration; with `importing`, also every path that does not
        import or names the wrong kind of thing (`check` raises on them)."""
        found = []
        if not ID_PATTERN.match(str(self.id)):
            found.append(f"id must look like mg/Name-v0, got {self.id!r}")
        if not (self.max_episode_steps is None or (type(self.max_episode_steps) is int and self.max_episode_steps > 0)):
            found.append(f"max_episode_steps must be a positive int or None, got {self.max_episode_steps!r}")
        if not (isinstance(self.summary, str) and self.summary.strip()):
            found.append("summary must be a non-empty line")
        paths = {"entry_point": self.entry_point}
        for kind in ("policies", "wrappers"):
            for name, path in getattr(self, kind).items():
                if not NAME_PATTERN.match(str(name)):
                    found.append(f"{kind} name {name!r} must be lower-case words joined by '-'")
                paths[f"{kind}[{name!r}]"] = path
        found += [f"{where} must be a 'module:attribute' path, got {path!r}"
                  for where, path in paths.items() if not PATH_PATTERN.match(str(path))]  # fmt: skip
        unknown = sorted(set(self.hyperparameters) - set(ALGORITHMS))
        if unknown:
            found.append(f"hyperparameters for unknown algorithms {unknown}; known: {list(ALGORITHMS)}")
        if not all(isinstance(value, Mapping) for value in self.hyperparameters.values()):
            found.append("hyperparameters must map each algorithm to a dict")
        if not all(isinstance(name, str) and NAME_PATTERN.match(name) for name in self.experiments):
            found.append(f"experiments must be `mg eval` names, got {self.experiments!r}")
        if importing and not found:
            found += self._import_problems()
        return found

    def _import_problems(self) -> list[str]:
        import gymnasium as gym

        found = []
        expected = {"entry_point": (self.entry_point, gym.Env)}
        expected |= {f"policies[{name!r}]": (path, None) for name, path in self.policies.items()}
        expected |= {f"wrappers[{name!r}]": (path, gym.Wrapper) for name, path in self.wrappers.items()}
        for where, (path, base) in expected.items():
            try:
                target = resolve(path)
            except (ImportError, AttributeError) as error:
                found.append(f"{where} {path!r} does not import: {error}")
                continue
            if base is not None and not (inspect.isclass(target) and issubclass(target, base)):
                found.append(f"{where} {path!r} is not a {base.__module__}.{base.__qualname__} class")
            elif base is None and not callable(target):
                found.append(f"{where} {path!r} is not callable")
        if not found:
            doc = inspect.getdoc(self.env_class()) or ""
            missing = [section for section in DOCSTRING_SECTIONS if section not in doc]
            if missing:
                found.append(f"the env class's docstring lacks the sections {missing}")
        return found

    def check(self) -> None:
        """ValueError naming every problem of the declaration, paths imported."""
        problems = self.problems()
        if problems:
            raise ValueError(f"task {self.id}: " + "; ".join(problems))

    def env_class(self) -> type:
        return resolve(self.entry_point)

    def defaults(self) -> dict[str, Any]:
        """The constructor's keyword arguments and their defaults: the registered configuration."""
        signature = inspect.signature(self.env_class())
        return {name: p.default for name, p in signature.parameters.items() if p.default is not inspect.Parameter.empty}

    def register(self) -> None:
        """Registers the id with gymnasium (kwargs: none, the constructor's defaults apply)."""
        register(id=self.id, entry_point=self.entry_point, max_episode_steps=self.max_episode_steps)
        _DECLARED[self.id] = self


def register_tasks(modules: Iterable[str]) -> None:
    """Imports each declaration module (its `TASK`) and registers the task."""
    for module in modules:
        task = importlib.import_module(module).TASK
        if not isinstance(task, Task):
            raise TypeError(f"{module}.TASK must be a mg_envs.task.Task, got {type(task).__name__}")
        task.register()


def declared_tasks() -> dict[str, Task]:
    """Every declared task by id, in the order of their registration."""
    return dict(_DECLARED)


def task_of(env_id: str) -> Task | None:
    """The declaration of `env_id`, None for an id that mg did not declare."""
    return _DECLARED.get(env_id)
