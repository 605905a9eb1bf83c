"""The actor's own learning rate in an off-policy SB3 run (SAC, TD3, DDPG): hyperparameters
`critic_warmup` (for the model's first N gradient steps the critics learn and the actor is held
where it started: its optimiser's learning rate 0; a resumed run counts on from the model's own
updates) and `actor_learning_rate` (the actor's rate after that, the run's `learning_rate` for
the critics; by default the same for both, as SB3 has it).

With `prior_start` the untrained agent acts as the structured policy; its first actor updates
then follow a critic fitted to nothing yet, which on the peg took every agent off the prior and
into the wall within an epoch (docs/results/rl.md). Warmed up, the critic has first learned the
prior's own outcomes; a smaller actor rate then moves the actor from the prior in smaller steps
(Adam moves each weight by about its learning rate per step, whatever the gradient's size).
"""

from __future__ import annotations

from mg_envs.errors import UsageError
from training.train.run_config import HER_ALGOS as OFF_POLICY  # SB3's off-policy algorithms


def check_actor_rate(algo: str, hyperparameters: dict) -> None:
    """A `UsageError` for either hyperparameter on an on-policy algorithm (PPO's actor and
    critic share one loss and one optimiser)."""
    for name in ("critic_warmup", "actor_learning_rate"):
        if hyperparameters.get(name) is not None and algo not in OFF_POLICY:
            raise UsageError(f"{name} sets an off-policy actor's learning ({', '.join(OFF_POLICY)}), not {algo}'s")


def set_actor_rate(model, critic_warmup: int = 0, actor_learning_rate: float | None = None) -> None:
    """The actor's learning rate of `model` at each train call: 0 while the model has made
    fewer than `critic_warmup` gradient steps, then `actor_learning_rate` (if given). SB3 sets
    each train call's learning rates first (`_update_learning_rate`); this runs after it."""
    if not critic_warmup and actor_learning_rate is None:
        return
    update = model._update_learning_rate

    def update_then_set_actor(optimizers) -> None:
        update(optimizers)
        rate = 0.0 if model._n_updates < critic_warmup else actor_learning_rate
        if rate is not None:
            for group in model.actor.optimizer.param_groups:
                group["lr"] = rate

    model._update_learning_rate = update_then_set_actor
