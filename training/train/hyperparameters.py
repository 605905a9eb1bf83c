"""The checks of `mg train --hyperparameters`, before the run's folder exists.

Each known hyperparameter has a kind and a range (`RULES`), checked by name with a message
that names it: SB3 would take `gamma: "x"` and fail mid-run, and assert on `n_steps: 0`.
Keys not listed go to SB3 as they are (it rejects unknown ones when the model is built, which
`training.train.sb3.new_model` turns into a usage error); torchrl-ppo reads only `TORCHRL_KEYS`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from mg_envs.errors import UsageError


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _int_at_least(lowest: int) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: _integer(v) and v >= lowest), f"an integer >= {lowest}"


POSITIVE = (lambda v: _number(v) and v > 0), "a finite number > 0"
NON_NEGATIVE = (lambda v: _number(v) and v >= 0), "a finite number >= 0"
UNIT = (lambda v: _number(v) and 0 <= v <= 1), "a number in [0, 1]"
DISCOUNT = (lambda v: _number(v) and 0 < v <= 1), "a number in (0, 1]"
RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "learning_rate": POSITIVE,
    "gamma": DISCOUNT,
    "gae_lambda": UNIT,
    "clip_range": POSITIVE,
    "vf_coef": NON_NEGATIVE,
    "max_grad_norm": POSITIVE,
    "tau": DISCOUNT,
    "action_noise_std": NON_NEGATIVE,
    "n_steps": _int_at_least(2),  # SB3's PPO needs two steps per rollout
    "batch_size": _int_at_least(1),
    "n_epochs": _int_at_least(1),
    "buffer_size": _int_at_least(1),
    "learning_starts": _int_at_least(0),
    "target_update_interval": _int_at_least(1),
    "policy_delay": _int_at_least(1),
    "gradient_steps": ((lambda v: _integer(v) and (v >= 1 or v == -1)), "an integer >= 1, or -1"),
    "train_freq": ((lambda v: _integer(v) and v >= 1), "an integer >= 1"),
    "ent_coef": (
        (lambda v: (_number(v) and v >= 0) or (isinstance(v, str) and v.startswith("auto"))),
        "a number >= 0 or 'auto'",
    ),
    "target_entropy": ((lambda v: _number(v) or v == "auto"), "a finite number or 'auto'"),
    "net_arch": (
        (lambda v: isinstance(v, list) and v and all(_integer(n) and n >= 1 for n in v)),
        "a list of layer widths >= 1",
    ),  # fmt: skip
    "policy_kwargs": ((lambda v: isinstance(v, dict)), "a JSON object"),
    "replay_buffer_kwargs": ((lambda v: isinstance(v, dict)), "a JSON object"),
    "prior_start": ((lambda v: isinstance(v, bool)), "true or false"),  # mg's: training.train.sb3.start_at_prior
    "normalize_observations": ((lambda v: isinstance(v, bool)), "true or false"),  # training.train.observation_norm
    "curriculum": ((lambda v: isinstance(v, dict)), "a JSON object"),  # training.train.curriculum
    "critic_warmup": _int_at_least(0),  # gradient steps of the critics alone: training.train.actor_rate
    "actor_learning_rate": POSITIVE,  # the actor's own rate: training.train.actor_rate
}
# mg's own hyperparameters that SB3's constructors do not take (`training.train.sb3.new_model`
# leaves them out): read by the envs' wrappers and by mg's trainer
MG_ONLY_KEYS = ("prior_start", "action_noise_std", "normalize_observations", "curriculum", "critic_warmup",
                "actor_learning_rate")  # fmt: skip
TORCHRL_KEYS = ("learning_rate", "n_steps", "batch_size", "gamma", "gae_lambda", "clip_range", "n_epochs",
                "ent_coef", "vf_coef", "max_grad_norm", "net_arch")  # fmt: skip


def check_hyperparameters(algo: str, hyperparameters: dict[str, Any]) -> None:
    """UsageError naming the first hyperparameter of a wrong kind or out of range."""
    if algo == "torchrl-ppo":
        unknown = sorted(set(hyperparameters) - set(TORCHRL_KEYS))
        if unknown:
            raise UsageError(f"bad --hyperparameters for torchrl-ppo: unknown {unknown}; it reads {list(TORCHRL_KEYS)}")
    for name, value in hyperparameters.items():
        if name in RULES and not RULES[name][0](value):
            raise UsageError(f"bad --hyperparameters for {algo}: {name} must be {RULES[name][1]}, got {value!r}")
