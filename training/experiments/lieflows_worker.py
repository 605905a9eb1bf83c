"""The peer side of `mg eval demos --lieflows`: LieFlows' own SE(3) model fitted and rolled out in its venv.

Self-contained on purpose: it runs as `LIEFLOWS_PYTHON lieflows_worker.py REQUEST OUT SETTINGS`
in a venv where mg is not installed (LieFlows pins its own torch and builds pinocchio models at
import), with a LieFlows checkout on its path, so it imports only the standard library, numpy,
torch and `liesvf`. What it runs is the authors' own pipeline of
`scripts/se3_svf/learn_pour_dynamics.py`, on the demonstrations it is given instead of the whole
`Pouring.npy`:
- the goal `POURING_SE3.compute_se3_center` of the demonstrations' last poses, each pose taken
  to `Log(goal⁻¹·H)` (`rot_traj_2_ax_angle_traj`), velocities by `VDataset` (its
  Savitzky-Golay smoothing and finite differences);
- `SE3DynamicFlows` with `ScaledLinearDynamics` in `MainManifoldModel`, Adamax (lr 1e-4, weight
  decay 1e-5), the loss `goto_train + fix_center`, batches of 100, gradients clipped at 0.1, all
  through LieFlows' `regression_trainer`, which keeps the epoch of lowest training loss; only the
  number of epochs is the caller's (the script asks 40,000, a GPU run);
- reproductions by the model's own rollout (`ManifoldSVF.generate_trj`): explicit Euler steps of
  `dt` in the goal's tangent coordinates from each start's `Log(goal⁻¹·H₀)`, mapped back by
  `goal·Exp(ξ)`; a rollout that leaves the finite numbers stays at its last finite pose and is
  flagged.

REQUEST (an .npz, read without pickle): `train_0`, `train_1`, ... (T, 4, 4) poses, `starts`
(K, 4, 4). SETTINGS (JSON): dt, epochs, steps (the rollout's Euler steps), seed, threads.
OUT (an .npz): `paths` (K, steps + 1, 4, 4), `goal` (4, 4), `diverged` (K,), `loss_epochs` and
`loss` (the trainer's improving epochs and their losses), `fit_s` (the trainer's wall time) and
`versions` (JSON). Progress goes to stdout as lines `epoch K N`; everything the imports or the
trainer print goes to stderr.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time


def protocol_stream():
    """The process's original stdout, with file descriptor 1 pointed at stderr from here on."""
    sys.stdout.flush()
    stream = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return stream


class LossLog:
    """The part of a tensorboard SummaryWriter that `regression_trainer` calls: keeps the losses."""

    def __init__(self):
        self.epochs, self.losses = [], []

    def add_scalar(self, tag, value, step):
        self.epochs.append(int(step))
        self.losses.append(float(value))

    def add_histogram(self, *args, **kwargs):
        pass


def main(request_path: str, out_path: str, settings_json: str) -> None:
    stream = protocol_stream()
    settings = json.loads(settings_json)
    import numpy as np
    import torch

    torch.set_num_threads(int(settings["threads"]))
    torch.manual_seed(int(settings["seed"]))
    np.random.seed(int(settings["seed"]))
    from liesvf import dynamic_systems, loading_models, riemannian_manifolds
    from liesvf.dataset.generic_dataset import VDataset
    from liesvf.dataset.pouring_dataset import POURING_SE3
    from liesvf.network_models.tangent_inn import SE3_models
    from liesvf.riemannian_manifolds.liegroups.numpy import SE3
    from liesvf.trainers import fix_center, goto_train, regression_trainer

    with np.load(request_path, allow_pickle=False) as request:
        demos = [request[f"train_{i}"] for i in range(sum(k.startswith("train_") for k in request.files))]
        starts = request["starts"]
    dt, epochs, steps = float(settings["dt"]), int(settings["epochs"]), int(settings["steps"])
    device = torch.device("cpu")
    goal = POURING_SE3.compute_se3_center(None, demos)
    goal_inverse = np.linalg.inv(goal)
    tangent = [POURING_SE3.rot_traj_2_ax_angle_traj(None, goal_inverse @ demo) for demo in demos]
    dataset = VDataset(trajs=tangent, dt=dt)
    model = loading_models.MainManifoldModel(
        device=device,
        bijective_map=SE3_models.SE3DynamicFlows(),
        dynamics=dynamic_systems.ScaledLinearDynamics(dim=6),
        manifold=riemannian_manifolds.SE3Map(),
        H_origin=torch.from_numpy(goal).float(),
    )
    field = model.get_msvf()
    optimizer = torch.optim.Adamax(list(field.parameters()), lr=1e-4, weight_decay=1e-5)

    def loss_fn(network, x, y):
        return goto_train(network, x, y) + fix_center(field, dim=6, device=device)

    epoch = [0]

    def report_epoch(_network):
        epoch[0] += 1
        stream.write(f"epoch {epoch[0]} {epochs}\n")

    log = LossLog()
    began = time.perf_counter()
    best, _ = regression_trainer(
        model=field, loss_fn=loss_fn, optimizer=optimizer, dataset=dataset, n_epochs=epochs, batch_size=100,
        device=device, vis_fn=report_epoch, vis_freq=1, logger=log, log_freq=1, model_save_file=None,
    )  # fmt: skip
    fit_s = time.perf_counter() - began

    xi = torch.from_numpy(np.stack([SE3.from_matrix(goal_inverse @ H, normalize=True).log() for H in starts])).float()
    rollout = [xi.detach().numpy().astype(float)]
    for _ in range(steps):
        x = xi.detach().requires_grad_(True)
        xi = x + best(x).reshape(x.shape) * dt
        rollout.append(xi.detach().numpy().astype(float))
    rollout = np.stack(rollout, axis=1)  # (K, steps + 1, 6)
    finite = np.isfinite(rollout).all(axis=2)
    diverged = ~finite.all(axis=1)
    for k in np.flatnonzero(diverged):
        last = int(np.argmin(finite[k])) - 1
        rollout[k, last + 1 :] = rollout[k, max(last, 0)]
    paths = np.stack([[goal @ SE3.exp(point).as_matrix() for point in path] for path in rollout])
    versions = {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__}
    np.savez(
        out_path, paths=paths, goal=goal, diverged=diverged, loss_epochs=np.array(log.epochs),
        loss=np.array(log.losses), fit_s=np.array(fit_s), versions=np.array(json.dumps(versions)),
    )  # fmt: skip
    stream.write("done\n")


if __name__ == "__main__":
    main(*sys.argv[1:4])
