"""A table of every `mg` subcommand's file and path arguments against bad values (a folder for
a file, a file for a folder, a device, a read-only mount, a link, a missing, empty or garbage
input): each is `mg: error: ...` with exit 2, no traceback, and writes nothing."""

import os

import pytest

from training.cli import main

# (the command with its other arguments valid, the path argument under test, "out" or "in")
COMMANDS = [
    (["demo"], "--out", "folder"),
    (["record", "mg/CageReach-v0"], "--out", "file"),
    (["bench", "env", "--envs", "mg/GraspMug-v0", "--steps", "1"], "--json", "file"),
    (["bench", "iflow", "--calls", "1", "--rounds", "1"], "--json", "file"),
    (["bench", "grasp-sampling"], "--json", "file"),
    (["bench", "grasp-sampling"], "--checkpoint", "input"),
    (["bench", "cep", "--states", "1"], "--json", "file"),
    (["bench", "cep", "--states", "1"], "--scenes", "input"),
    (["bench", "train", "mg/PuckHit-v0", "--wrapper", "cep", "--algo", "ppo", "--envs", "1", "--steps", "2"], "--json",
     "file"),
    (["train", "mg/PuckHit-v0", "--algo", "ppo", "--timesteps", "10"], "--out", "folder"),
    (["train", "iflow", "--demos", "{demos}"], "--out", "file"),
    (["train", "iflow", "--out", "{tmp}/field.pt"], "--demos", "input"),
    (["train", "iflow", "--demos", "{demos}", "--out", "{tmp}/field.pt"], "--goal", "input"),
    (["train", "grasp-dif"], "--out", "folder"),
    (["eval", "cage", "--episodes", "1"], "--json", "file"),
    (["eval", "cage", "--episodes", "1"], "--scenes", "input"),
    (["eval", "lasa-s2", "--iterations", "1"], "--json", "file"),
    (["eval", "lasa-s2", "--iterations", "1"], "--out", "folder"),
    (["eval", "lasa-2d", "--iterations", "1"], "--out", "folder"),
    (["eval", "peg", "--iterations", "1"], "--out", "folder"),
    (["eval", "pour", "--iterations", "1"], "--json", "file"),
    (["eval", "pour", "--iterations", "1"], "--out", "folder"),
    (["eval", "puck-rl", "--timesteps", "10"], "--out", "folder"),
    (["eval", "grasp"], "--out", "folder"),
    (["eval", "grasp"], "--checkpoint", "input"),
    (["eval", "pick", "--episodes", "1"], "--json", "file"),
    (["eval", "pick", "--episodes", "1"], "--checkpoint", "input"),
    (["eval", "policy", "{tmp}/empty_run"], "--json", "file"),
    (["eval", "policy"], None, "input"),  # its DIR
]  # fmt: skip
BAD_OUTPUTS = {
    "file": ["{tmp}/a_folder", "/dev/full", "{tmp}/a_file/inside.json", "/sys/mg-x.json", "{tmp}/a_link.gif"],
    "folder": ["{tmp}/a_file", "{tmp}/a_file/inside", "/sys/mg-x"],
}
BAD_INPUTS = ["{tmp}/missing", "{tmp}/a_folder", "{tmp}/empty", "{tmp}/garbage", "/dev/null"]


def cases():
    for command, flag, kind in COMMANDS:
        values = BAD_INPUTS if kind == "input" else BAD_OUTPUTS[kind]
        for value in values:
            yield pytest.param(command, flag, value, id=f"{' '.join(command[:2])} {flag or 'DIR'}={value}")


@pytest.fixture
def tmp(tmp_path):
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "empty").write_bytes(b"")
    (tmp_path / "garbage").write_bytes(os.urandom(64))
    (tmp_path / "outside.gif").write_bytes(b"keep")
    (tmp_path / "a_link.gif").symlink_to(tmp_path / "outside.gif")
    (tmp_path / "empty_run").mkdir()
    import numpy as np

    np.save(tmp_path / "demos.npy", np.tile(np.linspace(0, 1, 10)[None, :, None], (2, 1, 6)))
    return tmp_path


@pytest.mark.parametrize(("command", "flag", "value"), list(cases()))
def test_a_bad_path_is_a_usage_error_before_any_work(tmp, capsys, command, flag, value):
    before = sorted(str(p) for p in tmp.rglob("*"))
    argv = [part.format(tmp=tmp, demos=tmp / "demos.npy") for part in command]
    argv += [flag, value.format(tmp=tmp)] if flag else [value.format(tmp=tmp)]
    if command[:2] == ["train", "iflow"] and "--chart" not in argv:
        argv += ["--format", "xyzrpy", "--chart", "se3", "--iterations", "1"]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2, err
    assert "Traceback" not in err and err.splitlines()[-1].startswith("mg: error: ")
    assert sorted(str(p) for p in tmp.rglob("*")) == before
    assert (tmp / "outside.gif").read_bytes() == b"keep"
