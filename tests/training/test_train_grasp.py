"""`mg train grasp-dif` and `mg eval grasp` on a small dataset: checkpoints, an interrupted run
resumed to the same weights, refusals, and the evaluation's rows and figures."""

import json

import pytest
import torch

from mg_envs.errors import UsageError
from mg_policies.grasp.checkpoint import load_grasp_dif
from mg_policies.grasp.training import GraspDiFTrainer, TrainSettings
from training.cli import main
from training.train.grasp import train_grasp_dif_run

DATASET = {"count": 5, "grasps_per_mug": 12, "seed": 0}  # mugs 0-3 train, mug 4 held out
SETTINGS = TrainSettings(iterations=6, batch_grasps=16, sdf_points=64)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))


def _run(out, resume=False, settings=SETTINGS):
    return train_grasp_dif_run(out, DATASET, settings, hidden=32, resume=resume, checkpoint_every=2, progress=False)


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_an_interrupted_run_resumes_to_the_weights_of_an_uninterrupted_one(tmp_path, cache, monkeypatch):
    info = _run(tmp_path / "straight")
    assert info["iteration"] == 6 and info["training_mugs"] == [0, 1, 2, 3]
    step = GraspDiFTrainer.step

    def interrupted(trainer):
        if trainer.iteration == 3:
            raise KeyboardInterrupt
        step(trainer)

    monkeypatch.setattr(GraspDiFTrainer, "step", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path / "cut")
    monkeypatch.setattr(GraspDiFTrainer, "step", step)
    assert load_grasp_dif(tmp_path / "cut" / "grasp_dif.pt")[1]["iteration"] == 3  # saved on Ctrl-C
    with pytest.raises(UsageError, match="exists: add --resume"):
        _run(tmp_path / "cut")
    with pytest.raises(UsageError, match="trained with other settings"):
        _run(tmp_path / "cut", resume=True, settings=TrainSettings(iterations=6, batch_grasps=8, sdf_points=64))
    _run(tmp_path / "cut", resume=True)
    straight, _, _ = load_grasp_dif(tmp_path / "straight" / "grasp_dif.pt")
    resumed, info, _ = load_grasp_dif(tmp_path / "cut" / "grasp_dif.pt")
    assert info["iteration"] == 6
    for (name, a), b in zip(straight.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), name
    with pytest.raises(UsageError, match="does not exist"):
        _run(tmp_path / "empty", resume=True)


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_eval_grasp_writes_rows_per_model_and_its_figures(tmp_path, cache):
    _run(tmp_path / "run")
    checkpoint, out = str(tmp_path / "run" / "grasp_dif.pt"), str(tmp_path / "eval")
    options = ["--grasps-per-object", "3", "--baseline-iterations", "5", "--out", out]
    main(["eval", "grasp", "--checkpoint", checkpoint, *options, "--json", str(tmp_path / "grasp.json")])
    document = json.loads((tmp_path / "grasp.json").read_text())
    rows = document["rows"]
    assert [row["model"] for row in rows] == ["dif", "vae", "vae-refine", "classifier"]
    for row in rows:
        assert set(row) == {"model", "objects", "grasps", "success_rate", "emd"}
        assert row["objects"] == "held-out" and row["grasps"] == 3 and 0 <= row["success_rate"] <= 1 and row["emd"] > 0
    assert document["meta"]["per_mug"]["dif"]["mugs"] == [4]
    for name in ("grasp_results.png", "grasp_samples.png", "baselines.pt"):
        assert (tmp_path / "eval" / name).stat().st_size > 1000


def test_a_resume_without_a_checkpoint_is_refused_before_the_dataset_is_built(tmp_path, monkeypatch):
    import training.train.grasp as grasp_training

    def never(*args, **kwargs):
        raise AssertionError("the dataset was built before the folder was checked")

    monkeypatch.setattr(grasp_training, "grasp_dataset", never)
    with pytest.raises(UsageError, match="--resume: .* does not exist"):
        _run(tmp_path / "empty", resume=True)
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "grasp_dif.pt").write_bytes(b"")
    with pytest.raises(UsageError, match="exists: add --resume"):
        _run(tmp_path / "used")
