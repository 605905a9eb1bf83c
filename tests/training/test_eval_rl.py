"""`mg eval rl`: the table of agents trained through structured policies, end to end on a few
hundred steps (the pipeline, not the success figure), and its usage errors."""

import json

import numpy as np
import pytest

from training.cli import main
from training.experiments import rl


def latent_peg_field(path):
    """A stable SE(2) field with Φ = identity, as the peg experiment's prepared field."""
    from mg_policies.iflow import CouplingFlow, SE2Chart, StableVectorField, save_checkpoint

    flow = CouplingFlow(3)
    for parameter in flow.parameters():
        parameter.data.zero_()
    field = StableVectorField(SE2Chart(half_extents=(1.5, 1.5)), flow, gain=3.0, learn_gain=False, speed_hidden=0)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(path, field.double(), {"space": "task"})


@pytest.mark.slow  # end to end, about a minute: .ci/run's second pass
def test_eval_rl_cage_trains_evaluates_and_reuses_its_runs(tmp_path, capsys):
    out, document = tmp_path / "rl", tmp_path / "rl.json"
    command = ["eval", "rl", "--task", "cage", "--rows", "cep-untrained,cep-sac-her", "--seeds", "1",
               "--eval-episodes", "1", "--out", str(out), "--json", str(document)]  # fmt: skip
    main([*command, "--timesteps", "300"])
    rows = {row["row"]: row for row in json.loads(document.read_text())["rows"]}
    assert set(rows) == {"cep-untrained", "cep-sac-her"}
    assert rows["cep-untrained"]["timesteps"] == 0 and rows["cep-untrained"]["safety_violations_in_training"] is None
    learned = rows["cep-sac-her"]
    assert (learned["algo"], learned["her"], learned["seed"], learned["timesteps"]) == ("sac", True, 0, 304)
    assert learned["safety_violations_in_training"] == 0 and learned["eval_episodes"] == 1
    assert learned["eval_seed"] == 20000  # past the starts the wrappers were tuned on
    run = json.loads((out / "cep-sac-her-s0" / "run.json").read_text())
    assert run["wrapper_kwargs"] == rl.CAGE_CEP and run["envs"] == 8
    assert run["hyperparameters"]["learning_rate"] == 1e-4
    assert (out / "rl_cage.png").stat().st_size > 10_000
    progress_before = (out / "cep-sac-her-s0" / "progress.csv").read_text()
    main([*command, "--timesteps", "300"])  # the run is there: reused, not retrained
    assert (out / "cep-sac-her-s0" / "progress.csv").read_text() == progress_before


@pytest.mark.slow  # end to end, about a minute: .ci/run's second pass
def test_eval_rl_peg_moves_the_wall_and_runs_its_rows_through_the_prepared_field(tmp_path):
    out, document = tmp_path / "rl", tmp_path / "rl.json"
    latent_peg_field(out / "peg_field.pt")  # prepared already: reused, not fitted
    main(["eval", "rl", "--task", "peg", "--rows", "iflow-untrained,field-at-hole,iflow-sac", "--seeds", "1",
          "--eval-episodes", "1", "--timesteps", "200", "--out", str(out), "--json", str(document)])  # fmt: skip
    rows = {row["row"]: row for row in json.loads(document.read_text())["rows"]}
    assert set(rows) == {"iflow-untrained", "field-at-hole", "iflow-sac"}
    assert rows["iflow-sac"]["timesteps"] == 200 and rows["iflow-sac"]["wrapper"] == "iflow-goal"
    run = json.loads((out / "iflow-sac-s0" / "run.json").read_text())
    assert run["env_kwargs"] == rl.PEG_LAYOUT
    assert run["wrapper_kwargs"]["checkpoint"] == str(out / "peg_field.pt")


@pytest.mark.slow  # end to end, about a minute: .ci/run's second pass
def test_eval_rl_pick_trains_the_planners_cost_in_one_process_per_run(tmp_path):
    out, document = tmp_path / "rl", tmp_path / "rl.json"
    main(["eval", "rl", "--task", "pick", "--rows", "grasp-cost-untrained,grasp-cost-sac", "--seeds", "1",
          "--eval-episodes", "1", "--timesteps", "4", "--out", str(out), "--json", str(document)])  # fmt: skip
    rows = {row["row"]: row for row in json.loads(document.read_text())["rows"]}
    assert rows["grasp-cost-sac"]["timesteps"] == 4 and rows["grasp-cost-sac"]["wrapper"] == "grasp-cost"
    run = json.loads((out / "grasp-cost-sac-s0" / "run.json").read_text())
    assert (run["env_kwargs"], run["envs"], run["vectorization"]) == ({"level": "hard"}, 1, "subprocess")
    assert run["wrapper_kwargs"] == rl.PICK_COST


@pytest.mark.parametrize(
    "info, collided",
    [
        ({"table_contacts": 0, "obstacle_contacts": 0}, False),
        ({"table_contacts": 0, "obstacle_contacts": 3}, True),  # the pick's obstacles
        ({"table_contacts": 1}, True),
        ({"collision": True}, True),
        ({"success": True}, False),
    ],
)
def test_an_episode_collides_when_the_robot_touched_what_it_must_not(info, collided):
    from training.train.epoch_log import collided as episode_collided

    assert episode_collided(info) is collided


def test_the_peg_field_is_fitted_once_into_the_folder(tmp_path, monkeypatch):
    from mg_envs.se2_peg.scene import insertion_pose
    from mg_policies.iflow import load_checkpoint

    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(rl, "PEG_FIELD_DEMOS", 2)
    monkeypatch.setattr(rl, "PEG_FIELD_ITERATIONS", 5)
    rl.prepare_task("peg", tmp_path / "rl", ["direct-sac"])  # no row of these needs the field
    path = tmp_path / "rl" / "peg_field.pt"
    assert not path.exists()
    rl.prepare_task("peg", tmp_path / "rl", ["field-at-hole", "direct-sac"])
    field, config = load_checkpoint(path)
    assert (config["model"], config["demos"], config["space"]) == ("se2-bounded", 2, "task")
    np.testing.assert_array_equal(config["goal"], insertion_pose())  # the unmoved wall's, the demonstrations' goal
    stamp = path.stat().st_mtime_ns
    rl.prepare_task("peg", tmp_path / "rl", ["iflow-sac"])  # there: kept
    assert path.stat().st_mtime_ns == stamp
    assert rl.in_folder({"checkpoint": rl.PEG_FIELD, "inner_steps": 10}, "runs/x") == {
        "checkpoint": "runs/x/peg_field.pt",
        "inner_steps": 10,
    }


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--task", "cage", "--rows", "cep,ppo"], "unknown rows ['ppo']; choose from"),
        (["--task", "puck"], None),  # argparse's own choice error
        (["--task", "cage", "--seeds", "0"], None),
    ],
)
def test_eval_rl_bad_arguments_are_usage_errors_before_any_work(tmp_path, extra, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "rl", *extra, "--out", str(tmp_path / "rl")])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert "mg: error:" in error or "error:" in error
    if message:
        assert error.splitlines()[-1].startswith(f"mg: error: {message}")
    assert not (tmp_path / "rl").exists()
