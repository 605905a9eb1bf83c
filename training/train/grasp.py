"""`mg train grasp-dif`: SE(3)-DiF on the training mugs of the grasp dataset
(`mg_envs.grasp_mug.dataset`), with a progress bar, a checkpoint in OUT/grasp_dif.pt every
`checkpoint_every` iterations and on Ctrl-C, and `--resume` to continue an interrupted run
(same settings, the same losses and weights as an uninterrupted one).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from mg_envs.errors import UsageError
from mg_envs.grasp_mug.dataset import grasp_dataset
from mg_policies.grasp.checkpoint import load_grasp_dif, save_grasp_dif
from mg_policies.grasp.model import GraspDiF
from mg_policies.grasp.training import GraspDiFTrainer, TrainSettings

CHECKPOINT = "grasp_dif.pt"


def _resumable(path: Path, settings_info: dict):
    """(model, info, trainer state) of the checkpoint `--resume` continues, if it was trained
    with `settings_info` (dataset, settings, hidden) and holds a trainer state."""
    if not path.is_file():
        raise UsageError(f"--resume: {path} does not exist")
    saved_model, saved_info, state = load_grasp_dif(path)
    if {key: saved_info.get(key) for key in settings_info} != settings_info:
        raise UsageError(f"--resume: {path} was trained with other settings: {saved_info}")
    if state is None:
        raise UsageError(f"--resume: {path} holds no trainer state (a finished, exported model)")
    return saved_model, saved_info, state


def train_grasp_dif_run(
    out: str | Path,
    dataset: dict,
    settings: TrainSettings,
    hidden: int = 64,
    resume: bool = False,
    workers: int = 1,
    checkpoint_every: int = 500,
    progress: bool = True,
) -> dict:
    """Train (or continue) a run in `out`; `dataset` = {"count", "grasps_per_mug", "seed"}.
    Returns the checkpoint's info."""
    path = Path(out) / CHECKPOINT
    settings_info = {"dataset": dict(dataset), "settings": asdict(settings), "hidden": hidden}
    saved = _resumable(path, settings_info) if resume else None  # checked before minutes of data are made
    if not resume and path.exists():
        raise UsageError(f"{path} exists: add --resume to continue it, or choose another --out")
    data = grasp_dataset(dataset["count"], dataset["grasps_per_mug"], dataset["seed"], workers=workers,
                         progress=progress)  # fmt: skip
    training_mugs, _ = data.split()
    info = {**settings_info, "training_mugs": training_mugs}
    model = GraspDiF(objects=len(training_mugs), hidden=hidden, seed=settings.seed)
    shapes = [data.mugs[i] for i in training_mugs]
    trainer = GraspDiFTrainer(model, shapes, [data.poses[i][data.success[i]] for i in training_mugs], settings)
    if saved is not None:
        saved_model, saved_info, state = saved
        if saved_info.get("training_mugs") != training_mugs:
            raise UsageError(f"--resume: {path} was trained on other mugs: {saved_info.get('training_mugs')}")
        model.load_state_dict(saved_model.state_dict())
        trainer.load_state_dict(state)

    def checkpoint(at: GraspDiFTrainer) -> dict:
        log = at.log
        summary = {"iteration": at.iteration, "seconds": log.seconds, "dsm_last": log.dsm[-1], "sdf_last": log.sdf[-1]}
        save_grasp_dif(path, model, {**info, **summary}, at.state_dict())
        return {**info, **summary}

    try:
        trainer.run(progress, checkpoint_every, checkpoint)
    except KeyboardInterrupt:
        checkpoint(trainer)
        raise
    return checkpoint(trainer)


def export_grasp_dif(source: str | Path, target: str | Path, provenance: dict) -> None:
    """Write the model of a finished run without its trainer state (the shipped checkpoint)."""
    model, info, _ = load_grasp_dif(source)
    save_grasp_dif(target, model, {**info, "provenance": provenance}, None)
