"""`mg train ENV_ID --algo ...` and `mg eval policy`: runs, their files, resuming, errors."""

import csv
import functools
import json

import numpy as np
import pytest

from training.cli import main
from training.train.epoch_log import EpochLog, LogState, read_progress


def rows_of(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_ppo_through_cep_on_cage_reach_trains_and_mg_eval_policy_reloads_it(tmp_path, capsys):
    out = tmp_path / "run"
    main(["train", "mg/CageReach-v0", "--algo", "ppo", "--wrapper", "cep", "--timesteps", "2000", "--out", str(out)])
    assert {"run.json", "progress.csv", "model.zip", "state.json", "tensorboard"} <= {p.name for p in out.iterdir()}
    assert any((out / "tensorboard").iterdir())
    config = json.loads((out / "run.json").read_text())
    assert (config["env_id"], config["algo"], config["wrapper"]) == ("mg/CageReach-v0", "ppo", "cep")
    progress = read_progress(out / "progress.csv")
    assert progress[-1]["timesteps"] == 2048  # whole PPO rollouts of 2048 steps
    assert sum(row["episodes"] for row in progress) >= 2  # 750-step episodes
    capsys.readouterr()
    main(["eval", "policy", str(out), "--episodes", "2", "--seed", "4", "--json", str(tmp_path / "eval.json")])
    first = json.loads((tmp_path / "eval.json").read_text())
    assert first["meta"]["wrapper"] == "cep" and len(first["rows"]) == 2
    assert all(row["steps"] == 750 and not row["collision"] for row in first["rows"])
    main(["eval", "policy", str(out), "--episodes", "2", "--seed", "4", "--json", str(tmp_path / "again.json")])
    assert json.loads((tmp_path / "again.json").read_text())["rows"] == first["rows"]  # deterministic


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_sac_resumes_a_run_with_its_model_and_replay_buffer(tmp_path):
    out = tmp_path / "run"
    command = ["train", "mg/PuckHit-v0", "--algo", "sac", "--wrapper", "direct-osc", "--epoch-steps", "150",
               "--hyperparameters", '{"learning_starts": 50, "buffer_size": 2000}', "--out", str(out)]  # fmt: skip
    main([*command, "--timesteps", "300"])
    assert json.loads((out / "state.json").read_text())["timesteps"] == 300
    assert json.loads((out / "run.json").read_text())["hyperparameters"]["target_entropy"] == -6.0  # Table A.4
    main([*command, "--timesteps", "450", "--resume"])
    progress = rows_of(out / "progress.csv")
    assert [int(row["timesteps"]) for row in progress] == [150, 300, 450]
    assert int(progress[-1]["episodes"]) == 0 and int(rows_of(out / "progress.csv")[0]["episodes"]) == 0
    from stable_baselines3 import SAC

    assert SAC.load(out / "model.zip").num_timesteps == 450
    with np.load(out / "replay_buffer.npz") as buffer:
        assert int(buffer["pos"]) == 450 and buffer["actions"].shape[0] == 450


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_torchrl_ppo_with_two_envs_trains_and_reloads(tmp_path):
    out = tmp_path / "run"
    main(["train", "mg/PuckHit-v0", "--algo", "torchrl-ppo", "--wrapper", "cep", "--envs", "2", "--timesteps",
          "600", "--epoch-steps", "600", "--env-kwargs", '{"reward": "r3"}', "--out", str(out)])  # fmt: skip
    progress = read_progress(out / "progress.csv")
    assert progress[-1]["timesteps"] == 600 and progress[-1]["episodes"] == 2  # 2 envs x 300 agent steps
    assert progress[-1]["collisions_total"] == 0  # CEP keeps the arm off the table
    main(["eval", "policy", str(out), "--episodes", "1", "--json", str(tmp_path / "eval.json")])
    row = json.loads((tmp_path / "eval.json").read_text())["rows"][0]
    assert row["steps"] == 300 and not row["collision"]


def test_the_epoch_log_discounts_counts_and_closes_a_partial_epoch(tmp_path):
    log = EpochLog(tmp_path, n_envs=2, gamma=0.5, epoch_steps=4)
    done = {"success": True, "table_contacts": 3}
    assert log.record([1.0, 2.0], [False, False], [{}, {}]) is None
    row = log.record([1.0, 2.0], [True, False], [done, {}])  # env 0 ends: 1 + 1, discounted 1 + 0.5
    assert row["episodes"] == 1 and row["return_mean"] == 2.0 and row["discounted_return_mean"] == 1.5
    assert row["success_rate"] == 1.0 and row["collisions"] == 1
    log.record([4.0, 1.0], [False, True], [{}, {"collision": False}])  # env 1: 2 + 2 + 1, discounted 2 + 1 + 0.25
    log.finish()
    assert log.last_row["timesteps"] == 6 and log.last_row["discounted_return_mean"] == 3.25
    assert log.last_row["collisions"] == 0 and log.last_row["collisions_total"] == 1
    log.close()
    resumed = EpochLog(tmp_path, n_envs=1, gamma=0.5, epoch_steps=4, state=LogState(**log.state_dict()))
    resumed.record([1.0], [True], [{}])
    resumed.finish()
    resumed.close()
    assert [row["epoch"] for row in read_progress(tmp_path / "progress.csv")] == [1, 2, 3]
    assert np.isnan(read_progress(tmp_path / "progress.csv")[-1]["success_rate"]) is np.False_


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["mg/Nope-v0", "--algo", "ppo"], "unknown env ids ['mg/Nope-v0']"),
        (["mg/PuckHit-v0", "--algo", "a2c"], "train agent: argument --algo: invalid choice: 'a2c'"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--wrapper", "cep", "--wrapper-kwargs", '{"speed": 1}'],
         "cannot wrap mg/PuckHit-v0 with 'cep'"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--wrapper", "iflow-goal"], "cannot wrap mg/PuckHit-v0 with 'iflow-goal'"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--env-kwargs", '{"reward": "r9"}'], "cannot make mg/PuckHit-v0 with"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--hyperparameters", '{"n_stepz": 5}'], "bad --hyperparameters for ppo"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--hyperparameters", "[1]"], "--hyperparameters takes a JSON object"),
        (["mg/PuckHit-v0", "--algo", "ppo", "--resume"], "--resume: "),
    ],
)  # fmt: skip
def test_bad_training_arguments_are_usage_errors(tmp_path, extra, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", *extra, "--timesteps", "10", "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith(f"mg: error: {message}")


def test_a_used_folder_and_a_resume_of_another_run_are_usage_errors(tmp_path, capsys):
    out = tmp_path / "run"
    main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "60", "--hyperparameters",
          '{"n_steps": 60}', "--out", str(out)])  # fmt: skip
    for extra, message in (
        ([], f"{out} is not empty"),
        (["--resume"], "--resume: the run has done 60 timesteps already"),
    ):
        with pytest.raises(SystemExit):
            main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "60", "--out", str(out), *extra])
        assert capsys.readouterr().err.splitlines()[-1].startswith(f"mg: error: {message}")
    with pytest.raises(SystemExit):
        main(["train", "mg/PuckHit-v0", "--algo", "sac", "--timesteps", "90", "--out", str(out), "--resume"])
    assert "holds a run of ppo on mg/PuckHit-v0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["eval", "policy", str(tmp_path)])
    assert capsys.readouterr().err.strip().endswith("it is not the folder of an `mg train` run")


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_eval_puck_rl_rows_figure_and_a_longer_budget_continues_the_runs(tmp_path, capsys):
    path, out = tmp_path / "puck.json", tmp_path / "runs"
    command = ["eval", "puck-rl", "--policies", "direct,cep", "--rewards", "r2", "--algos", "ppo", "--seeds", "1",
               "--eval-episodes", "1", "--json", str(path), "--out", str(out)]  # fmt: skip
    main([*command, "--timesteps", "600"])
    rows = json.loads(path.read_text())["rows"]
    assert [(row["policy"], row["timesteps"]) for row in rows] == [("direct", 600), ("cep", 600)]
    assert set(rows[0]) == {"policy", "reward", "algo", "seed", "timesteps", "collisions_total", "final_success",
                            "final_return", "wall_s"}  # fmt: skip
    assert rows[1]["collisions_total"] == 0  # CEP: no table contact while exploring
    assert (out / "puck_rl.png").stat().st_size > 10_000
    main([*command, "--timesteps", "1200"])
    rows = json.loads(path.read_text())["rows"]
    assert [row["timesteps"] for row in rows] == [1200, 1200]
    assert len(read_progress(out / "cep-r2-ppo-s0" / "progress.csv")) == 2  # one epoch of 600 steps, then the next


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_sb3_with_two_envs_in_subprocesses_counts_both_envs_steps(tmp_path):
    out = tmp_path / "run"
    main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--wrapper", "direct-osc", "--envs", "2", "--timesteps", "600",
          "--epoch-steps", "600", "--out", str(out)])  # fmt: skip
    progress = read_progress(out / "progress.csv")
    assert progress[-1]["timesteps"] == 600 and progress[-1]["episodes"] == 2  # 300 agent steps in each env
    config = json.loads((out / "run.json").read_text())
    assert config["envs"] == 2 and config["hyperparameters"]["n_steps"] == 600  # the thesis's 600 over both envs


@pytest.mark.slow  # two trainings end to end: .ci/run's second pass
def test_batched_envs_train_the_agent_that_subprocess_envs_train(tmp_path):
    """The same run with --vectorization batched, subprocess and batched-subprocess: the same
    experience, so the same learning curve (returns to float32 against subprocess: SB3's
    in-process vec envs keep rewards in float32, its subprocess one in float64)."""
    common = ["train", "mg/PuckHit-v0", "--algo", "ppo", "--wrapper", "cep", "--envs", "2", "--timesteps", "600",
              "--epoch-steps", "300", "--env-kwargs", '{"max_episode_steps": 1500}']  # fmt: skip
    for mode in ("batched", "subprocess", "batched-subprocess"):
        main([*common, "--vectorization", mode, "--out", str(tmp_path / mode)])
    batched, subprocess, stacked = (read_progress(tmp_path / mode / "progress.csv")
                                    for mode in ("batched", "subprocess", "batched-subprocess"))  # fmt: skip
    for row in (*batched, *stacked):  # the batched groups in worker processes: the same run exactly
        row.pop("wall_s")
    assert stacked == batched
    assert len(batched) == len(subprocess) == 2
    for ours, theirs in zip(batched, subprocess):
        for column in ("return_mean", "discounted_return_mean"):
            assert ours.pop(column) == pytest.approx(theirs.pop(column), rel=1e-6)
        theirs.pop("wall_s")
        assert ours == theirs
    assert sum(row["episodes"] for row in batched) == 4  # 150 agent steps an episode, 300 in each env
    assert json.loads((tmp_path / "batched" / "run.json").read_text())["vectorization"] == "batched"


def test_batched_vectorization_needs_a_structured_policy(tmp_path, capsys):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "mg/PuckHit-v0", "--algo", "ppo", "--envs", "2", "--vectorization", "batched",
              "--timesteps", "600", "--out", str(out)])  # fmt: skip
    assert exit_info.value.code == 2 and "--vectorization batched" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("hyperparameters", "algo", "message"),
    [
        ('{"learning_rate": "x"}', "ppo", "learning_rate must be a finite number > 0, got 'x'"),
        ('{"n_steps": 0}', "ppo", "n_steps must be an integer >= 2, got 0"),
        ('{"gamma": "x"}', "sac", "gamma must be a number in (0, 1], got 'x'"),
        ('{"batch_size": 2.5}', "td3", "batch_size must be an integer >= 1, got 2.5"),
        ('{"ent_coef": -1}', "sac", "ent_coef must be a number >= 0 or 'auto'"),
        ('{"n_stepz": 5}', "ppo", "bad --hyperparameters for ppo: "),  # SB3's own check, on a dry build
        ('{"n_stepz": 5}', "torchrl-ppo", "unknown ['n_stepz']"),
    ],
)
def test_bad_hyperparameters_are_refused_before_the_run_folder_exists(tmp_path, capsys, hyperparameters, algo, message):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "mg/PuckHit-v0", "--algo", algo, "--hyperparameters", hyperparameters, "--timesteps", "10",
              "--out", str(out)])  # fmt: skip
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()


def test_ctrl_c_keeps_the_partial_epoch_and_a_resume_records_its_budget(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    command = ["train", "mg/PuckHit-v0", "--algo", "ppo", "--hyperparameters", '{"n_steps": 30, "batch_size": 30}',
               "--epoch-steps", "1000", "--out", str(out)]  # fmt: skip
    record, calls = EpochLog.record, []

    def interrupted(self, *args):
        calls.append(1)
        if len(calls) == 50:
            raise KeyboardInterrupt
        return record(self, *args)

    monkeypatch.setattr(EpochLog, "record", interrupted)
    with pytest.raises(SystemExit, match="interrupted; the last checkpoint is in"):
        main([*command, "--timesteps", "90"])
    assert [int(row["timesteps"]) for row in rows_of(out / "progress.csv")] == [49]  # the partial epoch's row
    assert json.loads((out / "state.json").read_text())["timesteps"] == 49
    monkeypatch.setattr(EpochLog, "record", record)
    main([*command, "--timesteps", "120", "--resume"])
    assert [int(row["timesteps"]) for row in rows_of(out / "progress.csv")] == [49, 139]  # whole 30-step rollouts
    assert json.loads((out / "run.json").read_text())["timesteps"] == 120


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_sac_with_her_keeps_the_goals_resumes_its_episodes_and_reloads(tmp_path, capsys):
    out = tmp_path / "run"
    command = ["train", "mg/PuckHit-v0", "--algo", "sac", "--her", "--epoch-steps", "100",
               "--env-kwargs", '{"max_episode_steps": 40}',
               "--hyperparameters", '{"learning_starts": 90, "buffer_size": 1000}', "--out", str(out)]  # fmt: skip
    main([*command, "--timesteps", "200"])
    assert json.loads((out / "run.json").read_text())["her"] is True
    with np.load(out / "replay_buffer.npz") as saved:
        assert {"observations.desired_goal", "next_observations.achieved_goal", "ep_length"} <= set(saved.files)
        assert int(saved["her.current_ep_start"][0]) == 200  # 5 whole episodes of 40 steps
        infos = json.loads(str(saved["her.infos"]))
        assert len(infos) == 200 and {"table_contact", "diverged"} <= set(infos[0][0])  # what compute_reward reads
        assert list(saved["ep_length"][:, 0]) == [40] * 200
    main([*command, "--timesteps", "230", "--resume"])  # stops mid-episode: 30 of 40 steps
    assert "hindsight goals' episodes" in capsys.readouterr().out
    with np.load(out / "replay_buffer.npz") as saved:
        assert int(saved["pos"]) == 230 and int(saved["her.current_ep_start"][0]) == 200
    main([*command, "--timesteps", "260", "--resume"])  # the 30 steps in progress end as an episode of their own
    with np.load(out / "replay_buffer.npz") as saved:
        assert list(saved["ep_length"][200:230, 0]) == [30] * 30 and int(saved["her.current_ep_start"][0]) == 230
    main(["eval", "policy", str(out), "--episodes", "2", "--seed", "3", "--json", str(tmp_path / "eval.json")])
    rows = json.loads((tmp_path / "eval.json").read_text())["rows"]
    assert [row["steps"] for row in rows] == [40, 40]
    (out / "replay_buffer.npz").unlink()  # a run killed before it wrote its buffer: resumed with an empty one
    main([*command, "--timesteps", "330", "--resume"])  # learns again only once 90 more steps are in
    assert json.loads((out / "state.json").read_text())["timesteps"] == 330


@pytest.mark.parametrize(
    "extra, message",
    [
        (["mg/PuckHit-v0", "--algo", "ppo", "--her"], "--her needs an off-policy algorithm"),
        (["mg/GraspMug-v0", "--algo", "sac", "--her"], "--her relabels the goals of a GoalEnv; mg/GraspMug-v0"),
        (
            ["mg/PuckHit-v0", "--algo", "sac", "--her", "--envs", "2", "--hyperparameters", '{"learning_starts": 100}'],
            "--her samples finished episodes only: learning_starts must be at least 6001 (2 envs x 3000 agent steps",
        ),
    ],  # fmt: skip
)
def test_her_needs_an_off_policy_algorithm_and_a_goal_env(tmp_path, extra, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", *extra, "--timesteps", "10", "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith(f"mg: error: {message}")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_prior_start_makes_the_untrained_agents_mean_action_zero(algo):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.train.run_config import RunConfig, make_env
    from training.train.sb3 import new_model

    hyperparameters = {"policy_kwargs": {"net_arch": [16]}, **({"use_sde": True} if algo == "sac" else {})}
    actions = {}
    for prior_start in (False, True):
        config = RunConfig("mg/PuckHit-v0", algo, hyperparameters={**hyperparameters, "prior_start": prior_start})
        vec_env = DummyVecEnv([functools.partial(make_env, config)])
        model = new_model(config, vec_env)
        actions[prior_start] = model.predict(vec_env.reset(), deterministic=True)[0]
        assert config.hyperparameters == {**hyperparameters, "prior_start": prior_start}  # SB3 wrote into a copy
    assert np.abs(actions[False]).max() > 1e-3
    assert np.array_equal(actions[True], np.zeros_like(actions[True]))
