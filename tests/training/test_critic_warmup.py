"""The hyperparameter `critic_warmup`: the critics learn alone for the first gradient steps, the
actor held where it started, then both learn; a warm-up of PPO is a usage error."""

import json

import pytest
import torch

from training.cli import main
from training.train.sb3_files import sb3_class


def weights(model, part: str) -> list[torch.Tensor]:
    return [p.detach().clone() for p in getattr(model, part).parameters()]


def changed(before: list[torch.Tensor], after: list[torch.Tensor]) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, after))


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_actor_is_held_for_the_warm_up_and_learns_after_it(algo):
    import gymnasium as gym

    from training.train.critic_warmup import hold_actor

    every_step = {"policy_delay": 1} if algo == "td3" else {}  # TD3's actor learns at every gradient step
    model = sb3_class(algo)("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=50, seed=0, device="cpu",
                            policy_kwargs={"net_arch": [16]}, **every_step)  # fmt: skip
    hold_actor(model, 40)
    actor, critic = weights(model, "actor"), weights(model, "critic")
    model.learn(80)  # 30 gradient steps, all within the warm-up
    assert model._n_updates >= 30 - 1 and not changed(actor, weights(model, "actor"))
    assert changed(critic, weights(model, "critic"))
    model.learn(40, reset_num_timesteps=False)  # past the warm-up: the actor learns
    assert changed(actor, weights(model, "actor"))


def test_a_run_keeps_its_actor_through_the_warm_up(tmp_path):
    from stable_baselines3 import SAC

    out = tmp_path / "run"
    hyper = {"learning_starts": 50, "critic_warmup": 1000, "prior_start": True, "policy_kwargs": {"net_arch": [16]}}
    main(["train", "mg/PuckHit-v0", "--algo", "sac", "--wrapper", "direct-osc", "--timesteps", "120",
          "--epoch-steps", "60", "--hyperparameters", json.dumps(hyper), "--out", str(out)])  # fmt: skip
    model = SAC.load(out / "model.zip", device="cpu")
    assert model._n_updates == 70
    mean_head = model.actor.mu  # zeroed by prior_start and held since: the mean action is still 0
    assert not mean_head.weight.any() and not mean_head.bias.any()


def test_a_warm_up_of_ppo_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "10", "--hyperparameters",
              '{"critic_warmup": 100}', "--out", str(tmp_path / "run")])  # fmt: skip
    assert exit_info.value.code == 2
    assert "critic_warmup holds an off-policy actor" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
