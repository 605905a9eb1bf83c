"""`mg eval demos --lieflows DIR --lieflows-python PY`: the authors' LieFlows model on the same split.

LieFlows (robotgradient/LieFlows, MIT) pins its own torch and builds robot models at import, so
it runs in a venv of its own: `training/experiments/lieflows_worker.py` (self-contained, its
docstring says what of LieFlows it runs) is started there with the checkout on PYTHONPATH. mg
hands it the training demonstrations (raw: LieFlows' own pipeline smooths them) and the held-out
starts in an .npz, and reads back the fitted model's reproductions, its goal, its fit time and
its loss, none of it pickled. `LieFlowsPeer(...)` checks the Python and the checkout (a
UsageError) before any work.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mg_envs.errors import PeerError, UsageError

WORKER = Path(__file__).with_name("lieflows_worker.py")
PACKAGE_FILES = ("liesvf/__init__.py", "liesvf/dataset/pouring_dataset.py", "liesvf/trainers/train_plan.py")


@dataclass(frozen=True)
class PeerFit:
    """What the worker sends back (its docstring): paths (K, steps + 1, 4, 4) and the rest."""

    paths: np.ndarray
    goal: np.ndarray
    diverged: list[bool]
    fit_s: float
    loss_epochs: list[int]
    loss: list[float]
    versions: dict
    far_final: np.ndarray | None = None


class LieFlowsPeer:
    """A LieFlows checkout `source` run by the Python `python`, both checked here."""

    def __init__(self, python: str, source: str, epochs: int):
        executable = shutil.which(python)
        if executable is None:
            raise UsageError(f"--lieflows-python {python}: no such executable")
        missing = [name for name in PACKAGE_FILES if not (Path(source) / name).is_file()]
        if missing:
            raise UsageError(f"--lieflows {source}: not a LieFlows checkout (no {missing[0]})")
        self.python, self.source, self.epochs = executable, str(Path(source).resolve()), epochs

    def fit_and_reproduce(
        self, train: list[np.ndarray], starts: np.ndarray, dt: float, steps: int, seed: int,
        chart: str = "se3", rollout_dt: float | None = None, far: tuple[np.ndarray, int, float] | None = None,
    ) -> PeerFit:  # fmt: skip
        """Fit LieFlows' model of `chart` on `train` (SE(3): (T, 4, 4) poses; S²: (T, 2) tangent
        coordinates at the goal) sampled every `dt`, and roll it out `steps` Euler steps of
        `rollout_dt` (default `dt`) from each of `starts` (K, 4, 4) or (K, 2), on as many torch
        threads as this process uses (the worker's docstring). `far` (S²): (starts (M, 2), steps, dt)
        of a second rollout, of which only the end points come back (`PeerFit.far_final`)."""
        settings = {
            "chart": chart, "dt": dt, "epochs": self.epochs, "steps": steps, "rollout_dt": rollout_dt or dt,
            "seed": seed, "threads": torch.get_num_threads(),
        }  # fmt: skip
        arrays = {f"train_{i}": demo for i, demo in enumerate(train)} | {"starts": starts}
        if far is not None:
            arrays["far_starts"], settings["far_steps"], settings["far_dt"] = far
        environment = dict(os.environ, PYTHONPATH=self.source)
        with tempfile.TemporaryDirectory(prefix="mg-lieflows-") as folder:
            request, out = Path(folder) / "request.npz", Path(folder) / "out.npz"
            np.savez(request, **arrays)
            with tempfile.TemporaryFile(mode="w+") as stderr:
                command = [self.python, str(WORKER), str(request), str(out), json.dumps(settings)]
                pipes = {"stdout": subprocess.PIPE, "stderr": stderr, "text": True, "env": environment}
                with (
                    subprocess.Popen(command, **pipes) as process,
                    tqdm(total=self.epochs, desc="LieFlows fit", unit="epoch") as progress,
                ):
                    for line in process.stdout:
                        if line.startswith("epoch "):
                            progress.update(int(line.split()[1]) - progress.n)
                status = process.returncode
                if status != 0 or not out.is_file():
                    stderr.seek(0)
                    tail = stderr.read()[-800:]
                    raise PeerError(f"the LieFlows worker exited with status {status}; its stderr ends: {tail}")
            with np.load(out, allow_pickle=False) as reply:
                return PeerFit(
                    paths=reply["paths"], goal=reply["goal"], diverged=reply["diverged"].tolist(),
                    fit_s=float(reply["fit_s"]), loss_epochs=reply["loss_epochs"].tolist(),
                    loss=reply["loss"].tolist(), versions=json.loads(str(reply["versions"])),
                    far_final=reply["far_final"] if "far_final" in reply.files else None,
                )  # fmt: skip
