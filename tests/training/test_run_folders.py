"""Run folders handed to `mg eval policy` and `mg train --resume` are read without unpickling:
a crafted folder runs no code, a malformed one is `mg: error: ...` (exit 2), and the weights-only
reading acts and resumes exactly as SB3's own loader."""

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from training.cli import main

PPO_RUN = ["train", "mg/PuckHit-v0", "--algo", "ppo", "--hyperparameters", '{"n_steps": 60}', "--timesteps", "60"]
SAC_RUN = ["train", "mg/PuckHit-v0", "--algo", "sac", "--epoch-steps", "60",
           "--hyperparameters", '{"learning_starts": 30, "buffer_size": 500, "batch_size": 16}']  # fmt: skip


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ppo") / "run"
    main([*PPO_RUN, "--out", str(out)])
    return out


def copy_of(run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run, tmp_path / "copy"))


def eval_rows(folder: Path, tmp_path: Path, *extra: str) -> list[dict]:
    path = tmp_path / "eval.json"
    main(["eval", "policy", str(folder), "--episodes", "1", "--seed", "3", "--json", str(path), *extra])
    return json.loads(path.read_text())["rows"]


class _TouchOnUnpickling:
    """A pickle payload that creates a file when it is unpickled."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return Path.touch, (self.marker,)


def with_payload(model_zip: Path, marker: Path) -> None:
    """Replace the model's serialised learning-rate schedule by a payload that touches `marker`."""
    with zipfile.ZipFile(model_zip) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(entries["data"])
    data["lr_schedule"] = {":serialized:": base64.b64encode(pickle.dumps(_TouchOnUnpickling(marker))).decode()}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model_zip, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)


def test_a_pickle_payload_in_model_zip_runs_only_when_the_folder_is_trusted(ppo_run, tmp_path):
    folder, marker = copy_of(ppo_run, tmp_path), tmp_path / "payload_ran"
    with_payload(folder / "model.zip", marker)
    safe = eval_rows(folder, tmp_path)
    assert not marker.exists()
    trusted = eval_rows(folder, tmp_path, "--trust-run-folder")
    assert marker.exists()  # the payload is real: SB3's own loader ran it
    assert safe == trusted  # and the weights-only reading acts as SB3's loader does


def test_no_empty_sb3_folder_is_left_in_the_temporary_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    main([*PPO_RUN, "--out", str(tmp_path / "run")])
    assert list((tmp_path / "tmp").iterdir()) == []


def _corrupt(folder: Path, case: str) -> None:
    run_json, model = folder / "run.json", folder / "model.zip"
    config = json.loads(run_json.read_text())
    if case == "run.json not JSON":
        run_json.write_text("{not json")
    elif case == "run.json a list":
        run_json.write_text("[]")
    elif case == "run.json extra key":
        run_json.write_text(json.dumps({**config, "colour": "red"}))
    elif case == "unknown algo":
        run_json.write_text(json.dumps({**config, "algo": "a2c"}))
    elif case == "timesteps a string":
        run_json.write_text(json.dumps({**config, "timesteps": "many"}))
    elif case == "model.zip missing":
        model.unlink()
    elif case == "model.zip truncated":
        model.write_bytes(model.read_bytes()[:300])
    elif case == "model.zip text":
        model.write_text("hello")
    elif case == "model.zip a folder":
        model.unlink()
        model.mkdir()
    elif case == "model.zip of another network":
        run_json.write_text(
            json.dumps({**config, "hyperparameters": {**config["hyperparameters"], "policy_kwargs": {"net_arch": [8]}}})
        )
    elif case == "model.zip without data":
        with zipfile.ZipFile(model) as archive:
            entries = {name: archive.read(name) for name in archive.namelist() if name != "data"}
        with zipfile.ZipFile(model, "w") as archive:
            for name, content in entries.items():
                archive.writestr(name, content)


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("run.json not JSON", "run.json is not JSON"),
        ("run.json a list", "run.json holds a list, not the JSON object"),
        ("run.json extra key", "run.json: unknown keys ['colour']"),
        ("unknown algo", "run.json: unknown algo 'a2c'"),
        ("timesteps a string", "run.json: timesteps must be an integer >= 1, got 'many'"),
        ("model.zip missing", "holds no model.zip"),
        ("model.zip truncated", "model.zip is not the zip archive SB3 writes"),
        ("model.zip text", "model.zip is not the zip archive SB3 writes"),
        ("model.zip a folder", "holds no model.zip (the run's SB3 model) as a file"),
        ("model.zip of another network", "model.zip does not hold this run's ppo weights"),
        ("model.zip without data", "model.zip has no readable `data` entry"),
    ],
)
def test_a_malformed_run_folder_is_a_usage_error(ppo_run, tmp_path, capsys, case, message):
    folder = copy_of(ppo_run, tmp_path)
    _corrupt(folder, case)
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "policy", str(folder), "--episodes", "1"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.splitlines()[-1].startswith("mg: error: ") and message in err


@pytest.mark.parametrize(
    ("state", "message"),
    [("{", "state.json is not JSON"), ("[1]", "holds a list"), ('{"timesteps": -5}', "timesteps must be a count >= 0")],
)
def test_a_bad_state_json_is_a_usage_error_on_resume(ppo_run, tmp_path, capsys, state, message):
    folder = copy_of(ppo_run, tmp_path)
    (folder / "state.json").write_text(state)
    with pytest.raises(SystemExit) as exit_info:
        main([*PPO_RUN[:-1], "120", "--out", str(folder), "--resume"])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_a_foreign_or_pickled_torchrl_model_is_a_usage_error(tmp_path, capsys):
    folder = tmp_path / "run"
    folder.mkdir()
    config = {"env_id": "mg/PuckHit-v0", "algo": "torchrl-ppo", "hyperparameters": {"net_arch": [8, 8]}}
    (folder / "run.json").write_text(json.dumps(config))
    for content, message in (
        ({"weights": torch.zeros(3)}, "is not a torchrl-ppo run's model: it holds ['weights']"),
        ({"actor": {"w": torch.zeros(2)}, "value": {}, "optimiser": {}}, "its actor does not fit this run's"),
        (_TouchOnUnpickling(tmp_path / "ran"), "holds objects other than tensors and plain data"),
    ):
        torch.save(content, folder / "model.pt")
        with pytest.raises(SystemExit) as exit_info:
            main(["eval", "policy", str(folder), "--episodes", "1"])
        assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "ran").exists()


def test_sac_resumed_weights_only_continues_as_sb3s_loader_would(tmp_path, capsys):
    """Two copies of a SAC run resumed, one through SB3's unpickling load: the same epochs, the
    same weights; the replay buffer is kept at its used size and read back."""
    first = tmp_path / "first"
    main([*SAC_RUN, "--timesteps", "60", "--out", str(first)])
    with np.load(first / "replay_buffer.npz") as saved:
        assert saved["observations"].shape[0] == 60 and int(saved["pos"]) == 60  # 60 of 500 slots
    second = Path(shutil.copytree(first, tmp_path / "second"))
    capsys.readouterr()
    main([*SAC_RUN, "--timesteps", "120", "--out", str(first), "--resume"])
    assert "continuing with the replay buffer" in capsys.readouterr().out
    main([*SAC_RUN, "--timesteps", "120", "--out", str(second), "--resume", "--trust-run-folder"])
    rows = [
        [line.rsplit(",", 1)[0] for line in (run / "progress.csv").read_text().splitlines()] for run in (first, second)
    ]
    assert len(rows[0]) == 3 and rows[0] == rows[1]  # the header and two epochs, all but their wall times
    from stable_baselines3 import SAC

    weights = [SAC.load(run / "model.zip").policy.state_dict() for run in (first, second)]
    assert all(torch.equal(weights[0][key], weights[1][key]) for key in weights[0])
