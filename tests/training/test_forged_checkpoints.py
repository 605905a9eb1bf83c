"""A forged mg checkpoint (a valid header, no payload) handed to any command is `mg: error: ...`
(exit 2) naming the file, never a KeyError from inside the loader."""

import pytest
import torch

from training.cli import main


@pytest.fixture
def forged(tmp_path):
    for kind in ("grasp-dif", "iflow-field"):
        torch.save({"format": "mg", "version": 1, "kind": kind}, tmp_path / f"{kind}.pt")
    torch.save({"format": "mg", "version": 1, "kind": "iflow-field", "field": {"kind": "stable"}, "dtype": "float64",
                "state_dict": {}, "config": {}}, tmp_path / "bad-config.pt")  # fmt: skip
    (tmp_path / "scene.json").write_text('{"bad": 1}')
    return tmp_path


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["eval", "grasp", "--checkpoint", "{tmp}/grasp-dif.pt"], "grasp-dif.pt is an mg 'grasp-dif' checkpoint whose"),
        (["eval", "pick", "--checkpoint", "{tmp}/grasp-dif.pt"], "payload does not load: KeyError: 'config'"),
        (["bench", "grasp-sampling", "--checkpoint", "{tmp}/grasp-dif.pt"], "payload does not load"),
        (["record", "mg/SE3Pour-v0", "--policy", "field", "--policy-kwargs", '{{"checkpoint": "{tmp}/iflow-field.pt"}}',
          "--out", "{tmp}/pour.gif"], "iflow-field.pt is an mg 'iflow-field' checkpoint whose payload"),
        (["record", "mg/SE3Pour-v0", "--policy", "field", "--policy-kwargs", '{{"checkpoint": "{tmp}/bad-config.pt"}}',
          "--out", "{tmp}/pour.gif"], "bad-config.pt is an mg 'iflow-field' checkpoint whose payload does not load"),
        (["train", "mg/PickClutter-v0", "--algo", "ppo", "--wrapper", "grasp-cost", "--wrapper-kwargs",
          '{{"checkpoint": "{tmp}/grasp-dif.pt"}}', "--timesteps", "10", "--out", "{tmp}/run"],
         "payload does not load"),
        (["bench", "cep", "--scenes", "{tmp}/scene.json"], "scene.json: expected a dict with keys"),
    ],
)  # fmt: skip
def test_a_forged_checkpoint_or_scene_is_a_usage_error(forged, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_info:
        main([part.format(tmp=forged) for part in argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "Traceback" not in err and message in err.splitlines()[-1]
    assert not (forged / "run").exists() and not (forged / "pour.gif").exists()
