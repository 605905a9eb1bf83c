"""The hyperparameter `critic_warmup` of an off-policy SB3 run (SAC, TD3, DDPG): for the
model's first N gradient steps the critics learn and the actor is held where it started (its
optimiser's learning rate 0; a resumed run counts on from the model's own updates).

With `prior_start` the untrained agent acts as the structured policy; its first actor updates
then follow a critic fitted to nothing yet, which on the peg took every agent off the prior and
into the wall within an epoch (docs/results/rl.md). Warmed up, the critic has first learned the
prior's own outcomes, exploration included, and the actor moves from the prior along it.
"""

from __future__ import annotations

from mg_envs.errors import UsageError


def check_critic_warmup(algo: str, warmup) -> None:
    """A `UsageError` for a warm-up of an on-policy algorithm (PPO has no separate critic loss
    to run alone)."""
    if warmup and algo not in ("sac", "td3", "ddpg"):
        raise UsageError(f"critic_warmup holds an off-policy actor (sac, td3, ddpg), not {algo}'s")


def hold_actor(model, gradient_steps: int) -> None:
    """Keep `model`'s actor fixed (learning rate 0) while it has made fewer than
    `gradient_steps` gradient steps; SB3 sets each train call's learning rates first
    (`_update_learning_rate`), after which this zeroes the actor's."""
    if not gradient_steps:
        return
    update = model._update_learning_rate

    def update_then_hold(optimizers) -> None:
        update(optimizers)
        if model._n_updates < gradient_steps:
            for group in model.actor.optimizer.param_groups:
                group["lr"] = 0.0

    model._update_learning_rate = update_then_hold
