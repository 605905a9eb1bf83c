"""Shipped agents (`training.agents`): each acts as its run did on its table's held-out starts,
its acting model holds no critic, and `mg eval policy --agent` is a usage error unless it names one."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import training.agents
from training.agents import agent_folder, shipped_agents
from training.agents.export import best_seeds, export_table
from training.cli import main
from training.experiments.policy import eval_policy
from training.train.run_config import RunConfig, make_env
from training.train.sb3 import new_model
from training.train.sb3_files import load_model, write_acting_model

SHIPPED = shipped_agents()
SAC_RUN = ["train", "mg/PuckHit-v0", "--algo", "sac", "--epoch-steps", "60", "--timesteps", "60",
           "--hyperparameters", '{"learning_starts": 30, "buffer_size": 500, "batch_size": 16}']  # fmt: skip


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_agent_reproduces_its_first_held_out_episode(name):
    record = SHIPPED[name]
    expected = record["check_episodes"][0]
    config, rows = eval_policy(agent_folder(name), 1, expected["seed"], progress=False, acting_only=True)
    assert (config.env_id, config.wrapper, config.algo) == (record["env_id"], record["wrapper"], record["algo"])
    assert rows[0]["success"] == expected["success"]
    assert rows[0]["return"] == pytest.approx(expected["return"], rel=1e-6)


def test_every_learned_row_of_the_cage_table_ships_its_best_seed():
    table = json.loads((Path(__file__).parents[2] / "docs" / "rl_cage.json").read_text())
    for row, best in best_seeds(table["rows"]).items():
        record = SHIPPED[f"cage-{row}"]
        assert (record["seed"], record["success"]) == (best["seed"], best["success"])
        assert record["success"] == max(r["success"] for r in table["rows"] if r["row"] == row)


@pytest.fixture(scope="module")
def sac_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sac") / "run"
    main([*SAC_RUN, "--out", str(out)])
    return out


def test_an_acting_model_acts_as_the_whole_model_and_holds_no_critic(sac_run, tmp_path):
    import zipfile

    import torch

    acting = tmp_path / "acting"
    acting.mkdir()
    shutil.copyfile(sac_run / "run.json", acting / "run.json")
    write_acting_model(sac_run, acting / "model.zip", "sac")
    with zipfile.ZipFile(acting / "model.zip") as archive:
        names = sorted(archive.namelist())
        assert names == ["_stable_baselines3_version", "data", "policy.pth", "pytorch_variables.pth"]
        with archive.open("policy.pth") as handle:
            keys = torch.load(handle, weights_only=True)
    assert keys and all(key.startswith("actor.") for key in keys)
    assert (acting / "model.zip").stat().st_size < (sac_run / "model.zip").stat().st_size / 3
    config = RunConfig.read(sac_run)
    env = make_env(config)
    whole = load_model(config, sac_run, env, new_model)
    shipped = load_model(config, acting, env, new_model, acting_only=True)
    observations = np.random.default_rng(0).uniform(-1, 1, (20, *env.observation_space.shape))
    np.testing.assert_array_equal(whole.predict(observations, deterministic=True)[0],
                                  shipped.predict(observations, deterministic=True)[0])  # fmt: skip
    from mg_envs.errors import UsageError

    with pytest.raises(UsageError, match="does not hold this run's sac weights"):
        load_model(config, acting, env, new_model)  # a run's folder must hold the whole model


def test_export_ships_the_best_seed_and_mg_eval_policy_runs_it(sac_run, tmp_path, monkeypatch, capsys):
    runs = tmp_path / "runs"
    for seed in (0, 1):
        shutil.copytree(sac_run, runs / f"sac-s{seed}")
    base = {"task": "puck", "row": "sac", "wrapper": "none", "algo": "sac", "her": False, "timesteps": 60,
            "eval_episodes": 2, "eval_seed": 7}  # fmt: skip
    table = tmp_path / "table.json"
    table.write_text(json.dumps({"rows": [{**base, "seed": 0, "success": 0.0}, {**base, "seed": 1, "success": 0.5}],
                                 "meta": {"git": "abc", "host": "here", "out": "elsewhere"}}))  # fmt: skip
    into = tmp_path / "agents"
    assert export_table(table, runs, check_episodes=1, into=into) == ["puck-sac"]
    record = json.loads((into / "shipped.json").read_text())["puck-sac"]
    assert (record["seed"], record["success"], record["table"]["git"]) == (1, 0.5, "abc")
    assert [episode["seed"] for episode in record["check_episodes"]] == [7]
    monkeypatch.setattr(training.agents, "AGENTS", into)
    document = tmp_path / "eval.json"
    main(["eval", "policy", "--agent", "puck-sac", "--episodes", "1", "--seed", "7", "--json", str(document)])
    assert json.loads(document.read_text())["rows"][0]["return"] == pytest.approx(record["check_episodes"][0]["return"])


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--agent", "no-such-agent"], "no shipped agent 'no-such-agent'; mg ships: "),
        ([], "takes a run's folder DIR or --agent NAME"),
        (["runs/x", "--agent", "cage-cep-sac-her"], "takes a run's folder DIR or --agent NAME"),
        (["--agent", "cage-cep-sac-her", "--trust-run-folder"], "--trust-run-folder is for run folders"),
    ],
)
def test_mg_eval_policy_names_a_folder_or_a_shipped_agent(arguments, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["eval", "policy", *arguments])
    assert exit_.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.slow  # 50 episodes of 10 s per agent, minutes: .ci/run's second pass
@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_shipped_agent_reproduces_its_rows_held_out_success(name):
    record = SHIPPED[name]
    _, rows = eval_policy(agent_folder(name), record["eval_episodes"], record["eval_seed"], progress=False,
                          acting_only=True)  # fmt: skip
    assert np.mean([row["success"] for row in rows]) == record["success"]
