"""`normalize_observations`: SB3's VecNormalize around a run's envs, its statistics kept as plain
arrays beside the model, continued on resume and applied, fixed, when the agent acts again."""

import json

import numpy as np
import pytest

from training.cli import main
from training.train.observation_norm import FILE, observation_normaliser
from training.train.run_config import RunConfig, make_env

HER_RUN = ["train", "mg/PuckHit-v0", "--algo", "sac", "--her", "--epoch-steps", "100",
           "--env-kwargs", '{"max_episode_steps": 40}',
           "--hyperparameters",
           '{"learning_starts": 90, "buffer_size": 1000, "normalize_observations": true}']  # fmt: skip


def counts(out) -> dict:
    with np.load(out / FILE) as saved:
        return {name: float(saved[name]) for name in saved.files if name.startswith("count.")}


@pytest.fixture(scope="module")
def her_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("norm") / "run"
    main([*HER_RUN, "--timesteps", "200", "--out", str(out)])
    return out


def test_each_goal_key_is_normalised_and_resuming_continues_the_statistics(her_run, tmp_path):
    import shutil

    out = shutil.copytree(her_run, tmp_path / "run")
    before = counts(out)
    assert set(before) == {"count.observation", "count.achieved_goal", "count.desired_goal"}
    assert all(200 <= count <= 210 for count in before.values())  # every step's observation, and the resets'
    main([*HER_RUN, "--timesteps", "260", "--resume", "--out", str(out)])
    assert all(count - before[name] == pytest.approx(60, abs=3) for name, count in counts(out).items())


def test_the_agent_acts_on_observations_normalised_as_sb3s_vecnormalize_does(her_run):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    config = RunConfig.read(her_run)
    env = make_env(config)
    normalise = observation_normaliser(her_run, env.observation_space, config.hyperparameters)
    reference = VecNormalize(DummyVecEnv([lambda: make_env(config)]), norm_reward=False)
    with np.load(her_run / FILE) as saved:
        for key, rms in reference.obs_rms.items():
            rms.mean, rms.var, rms.count = saved[f"mean.{key}"], saved[f"var.{key}"], float(saved[f"count.{key}"])
    observation, _ = env.reset(seed=5)
    observation["observation"][0] += 1e6  # clipped at 10 standard deviations
    ours, sb3 = normalise(observation), reference.normalize_obs(observation)
    assert set(ours) == set(sb3) and ours["observation"][0] == 10.0
    for key in sb3:
        np.testing.assert_array_equal(ours[key], sb3[key])
        assert ours[key].dtype == np.float32
    reference.close()
    env.close()


def test_a_normalised_run_without_its_statistics_is_a_usage_error(her_run, tmp_path, capsys):
    import shutil

    out = shutil.copytree(her_run, tmp_path / "run")
    main(["eval", "policy", str(out), "--episodes", "1", "--json", str(tmp_path / "eval.json")])
    assert len(json.loads((tmp_path / "eval.json").read_text())["rows"]) == 1
    (out / FILE).unlink()
    with pytest.raises(SystemExit) as exit_:
        main(["eval", "policy", str(out), "--episodes", "1"])
    assert exit_.value.code == 2 and f"holds no {FILE}" in capsys.readouterr().err


def test_normalize_observations_is_a_boolean(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "mg/PuckHit-v0", "--algo", "sac", "--hyperparameters", '{"normalize_observations": 1}',
              "--timesteps", "10", "--out", str(tmp_path / "run")])  # fmt: skip
    assert exit_.value.code == 2 and "normalize_observations must be true or false, got 1" in capsys.readouterr().err
