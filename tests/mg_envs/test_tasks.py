"""The task declarations (`mg_envs.task`): complete, importable, and the only registry."""

import dataclasses

import gymnasium as gym
import pytest

import mg_envs
from mg_envs.task import Task, declared_tasks, task_of

TASKS = declared_tasks()


def test_every_mg_id_is_declared_once_and_every_declaration_registered():
    registered = sorted(env_id for env_id, spec in gym.registry.items() if spec.namespace == "mg")
    assert registered == sorted(TASKS)
    assert len(mg_envs.TASK_MODULES) == len(TASKS) == 7


@pytest.mark.parametrize("env_id", sorted(TASKS))
def test_every_declaration_imports_what_it_names(env_id):
    TASKS[env_id].check()  # entry point, policies and wrappers import; the env's docstring has its sections


@pytest.mark.parametrize("env_id", sorted(TASKS))
def test_registration_takes_the_constructors_defaults_and_the_declared_time_limit(env_id):
    task, spec = TASKS[env_id], gym.spec(env_id)
    assert spec.entry_point == task.entry_point and spec.max_episode_steps == task.max_episode_steps
    assert spec.kwargs == {}  # nothing repeated: gym.make passes no defaults of its own
    assert task.defaults()["render_mode"] is None


def test_a_declaration_that_names_nothing_importable_fails_its_check():
    task = dataclasses.replace(TASKS["mg/CageReach-v0"], policies={"cep": "mg_policies.cep.reach:no_such_policy"})
    with pytest.raises(ValueError, match="policies\\['cep'\\] 'mg_policies.cep.reach:no_such_policy' does not import"):
        task.check()
    wrong_kind = dataclasses.replace(TASKS["mg/CageReach-v0"], wrappers={"cep": "mg_policies.cep.reach:cep_policy"})
    with pytest.raises(ValueError, match="is not a gymnasium.core.Wrapper class"):
        wrong_kind.check()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"id": "CageReach"}, "id must look like mg/Name-v0"),
        ({"max_episode_steps": 0}, "max_episode_steps must be a positive int or None"),
        ({"summary": ""}, "summary must be a non-empty line"),
        ({"entry_point": "mg_envs.cage_reach.env.CageReachEnv"}, "entry_point must be a 'module:attribute' path"),
        ({"hyperparameters": {"a2c": {}}}, "hyperparameters for unknown algorithms \\['a2c'\\]"),
        ({"policies": {"CEP": "a:b"}}, "policies name 'CEP' must be lower-case"),
    ],
)
def test_an_incomplete_or_malformed_declaration_is_refused_at_once(change, message):
    fields = {**{f.name: getattr(TASKS["mg/CageReach-v0"], f.name) for f in dataclasses.fields(Task)}, **change}
    with pytest.raises(ValueError, match=message):
        Task(**fields)


def test_an_env_class_without_the_documented_sections_fails_its_check():
    task = dataclasses.replace(TASKS["mg/CageReach-v0"], entry_point="gymnasium.core:Env")  # no sections
    with pytest.raises(ValueError, match="docstring lacks the sections"):
        task.check()


def test_task_of_an_undeclared_id_is_none():
    assert task_of("CartPole-v1") is None
    assert task_of("mg/CageReach-v0") is TASKS["mg/CageReach-v0"]
