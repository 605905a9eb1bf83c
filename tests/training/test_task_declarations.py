"""What the task declarations name on the training side: `mg eval` experiments and `mg train`'s
hyperparameters."""

import argparse

import pytest

from mg_envs.task import declared_tasks
from training.cli.main import build_parser
from training.train.run_config import TORCHRL_DEFAULTS, default_hyperparameters


def eval_experiments() -> set[str]:
    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    experiments = commands.choices["eval"]._subparsers._group_actions[0]
    return set(experiments.choices)


@pytest.mark.parametrize("task", declared_tasks().values(), ids=lambda task: task.id)
def test_every_declared_experiment_is_an_mg_eval_command(task):
    assert set(task.experiments) <= eval_experiments()


def test_mg_train_starts_from_the_declared_hyperparameters_and_else_the_trainers_defaults():
    puck = declared_tasks()["mg/PuckHit-v0"].hyperparameters
    assert default_hyperparameters("sac", "mg/PuckHit-v0") == puck["sac"]
    assert default_hyperparameters("sac", "mg/PuckHit-v0") is not puck["sac"]  # a copy the run may change
    assert default_hyperparameters("ppo", "mg/CageReach-v0") == {}
    assert default_hyperparameters("torchrl-ppo", "mg/CageReach-v0") == TORCHRL_DEFAULTS
