"""`mg eval rl`: the table of agents trained through structured policies, end to end on a few
hundred steps (the pipeline, not the success figure), and its usage errors."""

import json

import pytest

from training.cli import main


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
    assert run["wrapper_kwargs"] == {"offset_range": 0.3, "offset_fade": 0.1} and run["envs"] == 8
    assert (out / "rl_cage.png").stat().st_size > 10_000
    progress_before = (out / "cep-sac-her-s0" / "progress.csv").read_text()
    main([*command, "--timesteps", "300"])  # the run is there: reused, not retrained
    assert (out / "cep-sac-her-s0" / "progress.csv").read_text() == progress_before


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
