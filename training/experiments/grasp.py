"""`mg eval grasp`: grasps sampled on held-out mugs by SE(3)-DiF and the baselines, tested in
MuJoCo (thesis Fig. 5.4).

The DiF model is a checkpoint of `mg train grasp-dif` (the shipped one by default); its dataset
(`mg_envs.grasp_mug.dataset`) gives the mugs, their split and the reference grasps. Every model
is conditioned on DiF's shape codes: the training mugs' learnt codes, and for each evaluated
mug a code fitted to its SDF (`mg_policies.grasp.codes.fit_code`). The baselines
(`mg_policies.grasp.baselines`) are trained here on the same training mugs' data and saved in
OUT/baselines.pt. For each model and mug, `grasps` poses are sampled (seeded by the mug's index
and `seed`) and each goes through the grasp test (`GraspChecker.check`: collision, close, lift,
shake); the EMD is to the dataset's successful grasps of that mug (`mg_policies.grasp.metrics`).

Rows `{"model", "objects", "grasps", "success_rate", "emd"}` (means over the mugs; the per-mug
values, those of the box plots in `grasp_results.png`, are in the document's meta);
`grasp_samples.png` shows DiF's grasps on one held-out mug, green where the test succeeded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mg_envs.grasp_mug.dataset import GraspDataset, grasp_dataset
from mg_envs.grasp_mug.grasp_check import GraspChecker
from mg_envs.grasp_mug.mug import MugShape
from mg_policies.grasp import baselines
from mg_policies.grasp.codes import code_for
from mg_policies.grasp.metrics import grasp_emd
from mg_policies.grasp.model import GraspDiF
from mg_policies.grasp.sampling import MATMUL_DTYPES, sample_grasps

MODELS = ("dif", "vae", "vae-refine", "classifier")


@dataclass(frozen=True)
class GraspTestJob:
    """The grasp tests of one model's samples on one mug."""

    model: str
    mug: int
    shape: MugShape
    poses: np.ndarray
    reference: np.ndarray


def test_grasps(job: GraspTestJob) -> dict:
    """{"model", "mug", "success" (per pose), "emd"} of one job."""
    checker = GraspChecker(job.shape)
    success = [bool(checker.check(pose).success) for pose in job.poses]
    return {"model": job.model, "mug": job.mug, "success": success, "emd": grasp_emd(job.poses, job.reference)}


def train_dataset_classifier(
    dif: GraspDiF, data: GraspDataset, training: list[int], settings: baselines.BaselineSettings, progress: bool
) -> baselines.GraspClassifier:
    """The grasp classifier on DiF's codes of the training mugs: their tested grasps, random
    poses and successes moved into collision (`mg_policies.grasp.baselines.train_classifier`)."""
    codes = dif.codes.weight.detach()
    successes = [data.poses[i][data.success[i]] for i in training]
    tested = [data.poses[i] for i in training]
    outcomes = [data.success[i].astype(float) for i in training]
    rng = np.random.default_rng(settings.seed)
    collisions = [baselines.collision_negatives(data.mugs[i], s, rng) for i, s in zip(training, successes)]
    classifier, _ = baselines.train_classifier(codes, tested, outcomes, settings, collisions, progress)
    return classifier


class Samplers:
    """The samplers of `models` (some of `MODELS`) on a mug's shape code; the baselines they
    need are trained on the training mugs and saved in OUT/baselines.pt."""

    def __init__(
        self,
        models: list[str],
        dif: GraspDiF,
        data: GraspDataset,
        training: list[int],
        out: Path,
        settings: baselines.BaselineSettings,
        progress: bool,
        dif_dtype: str = "float32",
    ):
        self.dif, self.dif_autocast = dif, MATMUL_DTYPES[dif_dtype]
        codes = dif.codes.weight.detach()
        successes = [data.poses[i][data.success[i]] for i in training]
        trained = {}
        if {"vae", "vae-refine"} & set(models):
            self.vae, _ = baselines.train_vae(codes, successes, settings, progress)
            trained["vae"] = self.vae.state_dict()
        if {"classifier", "vae-refine"} & set(models):
            self.classifier = train_dataset_classifier(dif, data, training, settings, progress)
            trained["classifier"] = self.classifier.state_dict()
        if trained:
            out.mkdir(parents=True, exist_ok=True)
            torch.save(trained, out / "baselines.pt")

    def sample(self, model: str, code: torch.Tensor, count: int, seed: int) -> np.ndarray:
        generator = torch.Generator().manual_seed(seed)
        if model == "dif":
            poses = sample_grasps(self.dif, code, count, generator=generator, autocast=self.dif_autocast)
        elif model == "classifier":
            poses = baselines.classifier_grasps(self.classifier, code, count, generator)
        else:
            poses = self.vae.sample(code, count, generator)
            if model == "vae-refine":
                poses = baselines.refine_grasps(self.classifier, code, poses)
        return poses.detach().numpy()


def checkpoint_dataset(info: dict, workers: int = 1, progress: bool = True) -> tuple[GraspDataset, list, list]:
    """(dataset, training mugs, held-out mugs) of a DiF checkpoint's `info`, the dataset generated
    by `workers` processes where it is not cached."""
    dataset = info["dataset"]
    data = grasp_dataset(
        dataset["count"], dataset["grasps_per_mug"], dataset["seed"], workers=workers, progress=progress
    )
    training, held_out = data.split()
    if training != list(info["training_mugs"]):
        raise ValueError(f"the checkpoint's training mugs {info['training_mugs']} are not its dataset's {training}")
    return data, training, held_out


def grasp_jobs(
    dif: GraspDiF,
    info: dict,
    models: list[str],
    objects: str,
    grasps: int,
    seed: int,
    out: Path,
    baseline_iterations: int = baselines.BaselineSettings.iterations,
    workers: int = 1,
    progress: bool = True,
    dif_dtype: str = "float32",
) -> tuple[list[GraspTestJob], GraspDataset]:
    """Sample every model's grasps on every mug of `objects` (module docstring); `workers`
    processes generate the dataset if it is not cached; `dif_dtype` names DiF's matrix products'
    dtype (`MATMUL_DTYPES`)."""
    data, training, held_out = checkpoint_dataset(info, workers, progress)
    settings = baselines.BaselineSettings(iterations=baseline_iterations, seed=seed)
    samplers = Samplers(models, dif, data, training, out, settings, progress, dif_dtype)
    mugs = held_out if objects == "held-out" else training
    jobs = []
    for mug in tqdm(mugs, desc="sample grasps", unit="mug", disable=not progress):
        code = code_for(dif, training, mug, data.mugs[mug], seed)
        reference = data.poses[mug][data.success[mug]]
        for model in models:
            poses = samplers.sample(model, code, grasps, seed * 1000 + mug)
            jobs.append(GraspTestJob(model, mug, data.mugs[mug], poses, reference))
    return jobs, data


def per_mug(tested: list[dict], models: list[str]) -> dict[str, dict[str, list]]:
    """{model: {"mugs", "success_rate", "emd"}}: the per-mug values of the box plots."""
    values = {}
    for model in models:
        mine = [row for row in tested if row["model"] == model]
        values[model] = {
            "mugs": [row["mug"] for row in mine],
            "success_rate": [float(np.mean(row["success"])) for row in mine],
            "emd": [row["emd"] for row in mine],
        }
    return values


def summarise(values: dict[str, dict[str, list]], objects: str, grasps: int) -> list[dict]:
    """One row per model: the means over the mugs of `per_mug`'s values."""
    return [
        {"model": model, "objects": objects, "grasps": grasps * len(v["mugs"]),
         "success_rate": float(np.mean(v["success_rate"])), "emd": float(np.mean(v["emd"]))}
        for model, v in values.items()
    ]  # fmt: skip


def plot_grasp_results(values: dict[str, dict[str, list]], objects: str, path: Path) -> None:
    """Box plots of the per-mug success rate and EMD per model (thesis Fig. 5.4)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for axis, key, title in zip(axes, ("success_rate", "emd"), ("success rate", "EMD to the data")):
        axis.boxplot([v[key] for v in values.values()], tick_labels=list(values))
        axis.set_title(f"{title} ({objects} mugs)")
        axis.grid(alpha=0.3)
    axes[0].set_ylim(-0.02, 1.02)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


GRIPPER_LINES = [  # the gripper's outline in its palm frame (m), from assets/gripper.xml
    [(0, 0, 0), (0, 0, 0.07)],
    [(0, -0.04, 0.07), (0, 0.04, 0.07)],
    [(0, -0.04, 0.07), (0, -0.04, 0.12)],
    [(0, 0.04, 0.07), (0, 0.04, 0.12)],
]


def plot_grasp_samples(shape: MugShape, poses: np.ndarray, success: list[bool], path: Path, shown: int = 20) -> None:
    """The mug's surface and `shown` sampled grasps as gripper outlines (green: the test held)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mg_envs.grasp_mug.candidates import surface_points

    surface, _ = surface_points(shape, 3000, np.random.default_rng(0))
    figure = plt.figure(figsize=(5.5, 5.5))
    axis = figure.add_subplot(projection="3d")
    axis.scatter(*surface.T, s=2, color="0.45", alpha=0.5)
    for pose, held in list(zip(poses, success))[:shown]:
        for line in GRIPPER_LINES:
            ends = np.array(line) @ pose[:3, :3].T + pose[:3, 3]
            axis.plot(*ends.T, color="tab:green" if held else "tab:red", linewidth=1.5)
    reach = shape.bounding_radius() + 0.08
    axis.set_xlim(-reach, reach)
    axis.set_ylim(-reach, reach)
    axis.set_zlim(shape.height / 2 - reach, shape.height / 2 + reach)
    axis.set_box_aspect((1, 1, 1))
    axis.view_init(elev=20, azim=-60)
    axis.set_title(f"SE(3)-DiF grasps on a held-out mug ({sum(success[:shown])}/{min(shown, len(poses))} held)")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
