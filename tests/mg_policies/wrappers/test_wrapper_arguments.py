"""Every structured-policy wrapper checks its arguments at construction, naming the argument:
counts that are not integers, infinite speeds and gains, NaN energy parameters, checkpoints
that are missing or hold a field on another chart. Through `mg train`, the same are
`mg: error: ...` before the run's folder exists."""

import math

import gymnasium as gym
import pytest

from mg_policies.iflow import BoundedFlow, S2Chart, SE2Chart, SE3Chart, StableVectorField, save_checkpoint
from mg_policies.wrappers import structured_wrapper
from training.cli import main


def field_checkpoint(path, chart, space="task") -> str:
    field = StableVectorField(chart, BoundedFlow(chart, steps=2, hidden=8))
    save_checkpoint(path, field, {"space": space})
    return str(path)


@pytest.mark.parametrize(
    ("env_id", "wrapper", "kwargs", "message"),
    [
        ("mg/PuckHit-v0", "cep", {"max_speed": math.inf}, "max_speed must be a finite number > 0, got inf"),
        ("mg/PuckHit-v0", "direct-osc", {"max_speed": math.inf}, "max_speed must be a finite number > 0"),
        ("mg/PuckHit-v0", "residual-osc", {"tracking_gain": math.inf}, "tracking_gain must be a finite number > 0"),
        ("mg/PuckHit-v0", "direct-osc", {"tracking_gain": "50"}, "tracking_gain must be a finite number > 0, got '50'"),
        ("mg/PuckHit-v0", "cep", {"seed": 1.5}, "seed must be an integer >= 0, got 1.5"),
        ("mg/PuckHit-v0", "residual-osc", {"seed": True}, "seed must be an integer >= 0, got True"),
        ("mg/PuckHit-v0", "cep", {"particles": 2.5}, "particles must be an integer >= 1, got 2.5"),
        ("mg/PuckHit-v0", "cep", {"particles": "10"}, "particles must be an integer >= 1, got '10'"),
        ("mg/PuckHit-v0", "cep", {"steps": 0}, "steps must be an integer >= 1, got 0"),
        ("mg/PuckHit-v0", "cep", {"energies": {"horizon": math.nan}}, "horizon must be a finite number > 0, got nan"),
        ("mg/PuckHit-v0", "cep", {"energies": {"table_margin": -1.0}}, "table_margin must be a finite number >= 0"),
        ("mg/CageReach-v0", "cep", {"offset_range": math.inf}, "offset_range must be a finite number > 0"),
        ("mg/CageReach-v0", "cep", {"max_metric_scale": 0.5}, "max_metric_scale must be a finite number >= 1"),
        ("mg/CageReach-v0", "cep", {"offset_fade": 0.0}, "offset_fade must be a finite number > 0, got 0.0"),
        ("mg/CageReach-v0", "cep", {"seed": -1}, "seed must be an integer >= 0, got -1"),
        ("mg/PickClutter-v0", "grasp-cost", {"checkpoint": "/nowhere/dif.pt"}, "no such file"),
        ("mg/PickClutter-v0", "grasp-cost", {"particles": 2.0}, "particles must be an integer >= 1, got 2.0"),
        ("mg/S2VectorField-v0", "iflow-goal", {"checkpoint": "/nowhere/field.pt"}, "no checkpoint file at"),
        ("mg/SE2Peg-v0", "iflow-goal", {"checkpoint": "/nowhere/field.pt"}, "no checkpoint file at"),
    ],
)
def test_bad_wrapper_arguments_are_refused_at_construction(env_id, wrapper, kwargs, message):
    with pytest.raises((ValueError, FileNotFoundError)) as error:
        structured_wrapper(wrapper, gym.make(env_id), **kwargs)
    assert message in str(error.value)


@pytest.mark.parametrize(
    ("env_id", "chart", "message"),
    [
        ("mg/S2VectorField-v0", SE2Chart(radius=1.0), "holds a field on a SE2Chart; the S² env needs one on S2Chart"),
        ("mg/SE2Peg-v0", SE3Chart(radius=1.0), "the field is on a SE3Chart; this env's task space needs a SE2Chart"),
        ("mg/SE3Pour-v0", SE2Chart(radius=1.0), "the field is on a SE2Chart; this env's task space needs a SE3Chart"),
        ("mg/SE3Pour-v0", S2Chart(), "the field is on a S2Chart; this env's task space needs a SE3Chart"),
    ],
)
def test_a_field_on_another_chart_is_refused(tmp_path, env_id, chart, message):
    checkpoint = field_checkpoint(tmp_path / "field.pt", chart)
    with pytest.raises(ValueError, match=message):
        structured_wrapper("iflow-goal", gym.make(env_id), checkpoint=checkpoint)


def test_through_the_cli_a_bad_argument_is_a_usage_error_and_leaves_no_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "mg/PuckHit-v0", "--algo", "ppo", "--wrapper", "cep", "--wrapper-kwargs", '{"max_speed": 1e999}']
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--timesteps", "10", "--out", str(out)])
    assert exit_info.value.code == 2 and "max_speed must be a finite number > 0, got inf" in capsys.readouterr().err
    assert not out.exists()
    checkpoint = field_checkpoint(tmp_path / "se2.pt", SE2Chart(radius=1.0))
    with pytest.raises(SystemExit) as exit_info:
        main(["record", "mg/SE3Pour-v0", "--policy", "field", "--policy-kwargs", f'{{"checkpoint": "{checkpoint}"}}',
              "--out", str(tmp_path / "pour.gif")])  # fmt: skip
    assert exit_info.value.code == 2 and "needs a SE3Chart" in capsys.readouterr().err
    assert not (tmp_path / "pour.gif").exists()
