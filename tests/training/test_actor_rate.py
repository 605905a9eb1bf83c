"""The actor's own learning rate (`training.train.actor_rate`): the critics learn alone for the
`critic_warmup` gradient steps, the actor held where it started, then at `actor_learning_rate`;
either on PPO is a usage error."""

import json

import gymnasium as gym
import pytest
import torch

from training.cli import main
from training.train.actor_rate import set_actor_rate
from training.train.sb3_files import sb3_class


def weights(model, part: str) -> list[torch.Tensor]:
    return [p.detach().clone() for p in getattr(model, part).parameters()]


def changed(before: list[torch.Tensor], after: list[torch.Tensor]) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, after))


def pendulum_model(algo: str):
    every_step = {"policy_delay": 1} if algo == "td3" else {}  # TD3's actor learns at every gradient step
    return sb3_class(algo)("MlpPolicy", gym.make("Pendulum-v1"), learning_starts=50, seed=0, device="cpu",
                           policy_kwargs={"net_arch": [16]}, **every_step)  # fmt: skip


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_actor_is_held_for_the_warm_up_and_learns_after_it(algo):
    model = pendulum_model(algo)
    set_actor_rate(model, critic_warmup=40)
    actor, critic = weights(model, "actor"), weights(model, "critic")
    model.learn(80)  # 30 gradient steps, all within the warm-up
    assert model._n_updates >= 29 and not changed(actor, weights(model, "actor"))
    assert changed(critic, weights(model, "critic"))
    model.learn(40, reset_num_timesteps=False)  # past the warm-up: the actor learns
    assert changed(actor, weights(model, "actor"))


def test_the_actor_learns_at_its_own_rate_and_the_critic_at_the_runs():
    model = pendulum_model("sac")
    set_actor_rate(model, critic_warmup=10, actor_learning_rate=1e-5)
    model.learn(80)
    assert model.actor.optimizer.param_groups[0]["lr"] == 1e-5
    assert model.critic.optimizer.param_groups[0]["lr"] == pytest.approx(3e-4)  # SB3's default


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


@pytest.mark.parametrize("hyperparameters", ['{"critic_warmup": 100}', '{"actor_learning_rate": 1e-5}'])
def test_an_actor_rate_of_ppo_is_a_usage_error(tmp_path, capsys, hyperparameters):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "10", "--hyperparameters", hyperparameters,
              "--out", str(tmp_path / "run")])  # fmt: skip
    assert exit_info.value.code == 2
    assert "sets an off-policy actor's learning" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
