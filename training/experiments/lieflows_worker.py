"""The peer side of `mg eval demos --lieflows` and `mg eval lasa-s2 --lieflows`: LieFlows' own
models fitted and rolled out in their venv.

Self-contained on purpose: it runs as `LIEFLOWS_PYTHON lieflows_worker.py REQUEST OUT SETTINGS`
in a venv where mg is not installed (LieFlows pins its own torch and builds pinocchio models at
import), with a LieFlows checkout on its path, so it imports only the standard library, numpy,
torch and `liesvf`. What it runs is the authors' own pipeline, on the demonstrations it is given
instead of their files:
- `chart` "se3", that of `scripts/se3_svf/learn_pour_dynamics.py`: the goal
  `POURING_SE3.compute_se3_center` of the demonstrations' last poses, each pose taken to
  `Log(goal⁻¹·H)` (`rot_traj_2_ax_angle_traj`), `SE3DynamicFlows` with
  `ScaledLinearDynamics`, Adamax (lr 1e-4, weight decay 1e-5), batches of 100;
- `chart` "s2", that of `scripts/s2_svf/learn_s2_dynamics.py`: the demonstrations arrive as the
  goal's 2-D tangent coordinates (as `V_S2LASA.train_data` are), `S2DynamicFlows` with
  `ScaledLinearDynamics`, Adamax (lr 1e-3, weight decay 1e-6), batches of 64;
- for both, velocities by `VDataset` (its Savitzky-Golay smoothing and finite differences), the
  loss `goto_train + fix_center`, gradients clipped at 0.1, all through LieFlows'
  `regression_trainer`, which keeps the epoch of lowest training loss; only the number of
  epochs is the caller's (the scripts ask 40,000, a GPU run);
- reproductions by the model's own rollout (`ManifoldSVF.generate_trj`): explicit Euler steps of
  `dt` in the goal's tangent coordinates from each start; on SE(3) the starts are poses, taken
  to `Log(goal⁻¹·H₀)` and mapped back by `goal·Exp(ξ)`, on S² they are tangent coordinates and
  stay so. A rollout that leaves the finite numbers stays at its last finite point and is flagged.

REQUEST (an .npz, read without pickle): `train_0`, `train_1`, ... (T, 4, 4) poses or (T, 2)
tangent coordinates, `starts` (K, 4, 4) or (K, 2), and on S² optionally `far_starts` (M, 2).
SETTINGS (JSON): chart, dt (of the data), epochs, steps and rollout_dt (the rollout's Euler
steps), far_steps and far_dt (those of `far_starts`), seed, threads. OUT (an .npz): `paths`
(K, steps + 1, 4, 4) or (K, steps + 1, 2), `goal` (4, 4; S²: the tangent origin, (2,)),
`diverged` (K,), `loss_epochs` and `loss` (the trainer's improving epochs and their losses),
`fit_s` (the trainer's wall time), `versions` (JSON) and, with `far_starts`, `far_final` (M, 2):
where their rollouts end. Progress goes to stdout as lines
`epoch K N`; everything the imports or the trainer print goes to stderr.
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


def tangent_rollout(field, starts, steps: int, dt: float):
    """(K, steps + 1, d) Euler steps of `field` in tangent coordinates from `starts` (K, d), as
    `ManifoldSVF.generate_trj` takes them (its Jacobian needs autograd: no torch.no_grad)."""
    import numpy as np
    import torch

    xi = torch.from_numpy(np.asarray(starts)).float()
    rollout = [xi.numpy().astype(float)]
    for _ in range(steps):
        x = xi.detach().requires_grad_(True)
        xi = x + field(x).reshape(x.shape) * dt
        rollout.append(xi.detach().numpy().astype(float))
    return np.stack(rollout, axis=1)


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
    from liesvf.network_models.tangent_inn import S2_models, SE3_models
    from liesvf.riemannian_manifolds.liegroups.numpy import SE3
    from liesvf.trainers import fix_center, goto_train, regression_trainer

    with np.load(request_path, allow_pickle=False) as request:
        demos = [request[f"train_{i}"] for i in range(sum(k.startswith("train_") for k in request.files))]
        starts = request["starts"]
        far_starts = request["far_starts"] if "far_starts" in request.files else None
    chart, dt, epochs = settings["chart"], float(settings["dt"]), int(settings["epochs"])
    device = torch.device("cpu")
    if chart == "se3":
        goal = POURING_SE3.compute_se3_center(None, demos)
        goal_inverse = np.linalg.inv(goal)
        tangent = [POURING_SE3.rot_traj_2_ax_angle_traj(None, goal_inverse @ demo) for demo in demos]
        starts_tangent = np.stack([SE3.from_matrix(goal_inverse @ H, normalize=True).log() for H in starts])
        bijection, manifold, dim = SE3_models.SE3DynamicFlows(), riemannian_manifolds.SE3Map(), 6
        origin = {"H_origin": torch.from_numpy(goal).float()}
        lr, weight_decay, batch_size = 1e-4, 1e-5, 100
    else:
        goal, tangent, starts_tangent = np.zeros(2), demos, starts
        bijection, manifold, dim = S2_models.S2DynamicFlows(), riemannian_manifolds.S2Map(), 2
        origin = {}  # its S² script passes none: the tangent data are already at the goal
        lr, weight_decay, batch_size = 1e-3, 1e-6, 64
    dataset = VDataset(trajs=tangent, dt=dt)
    model = loading_models.MainManifoldModel(
        device=device, bijective_map=bijection, dynamics=dynamic_systems.ScaledLinearDynamics(dim=dim),
        manifold=manifold, **origin,
    )  # fmt: skip
    field = model.get_msvf()
    optimizer = torch.optim.Adamax(list(field.parameters()), lr=lr, weight_decay=weight_decay)

    def loss_fn(network, x, y):
        return goto_train(network, x, y) + fix_center(field, dim=dim, device=device)

    epoch = [0]

    def report_epoch(_network):
        epoch[0] += 1
        stream.write(f"epoch {epoch[0]} {epochs}\n")

    log = LossLog()
    began = time.perf_counter()
    best, _ = regression_trainer(
        model=field, loss_fn=loss_fn, optimizer=optimizer, dataset=dataset, n_epochs=epochs, batch_size=batch_size,
        device=device, vis_fn=report_epoch, vis_freq=1, logger=log, log_freq=1, model_save_file=None,
    )  # fmt: skip
    fit_s = time.perf_counter() - began

    rollout = tangent_rollout(best, starts_tangent, int(settings["steps"]), float(settings["rollout_dt"]))
    far = {}
    if far_starts is not None:  # only where they end: S² tangent coordinates
        ends = tangent_rollout(best, far_starts, int(settings["far_steps"]), float(settings["far_dt"]))[:, -1]
        far["far_final"] = ends
    finite = np.isfinite(rollout).all(axis=2)
    diverged = ~finite.all(axis=1)
    for k in np.flatnonzero(diverged):
        last = int(np.argmin(finite[k])) - 1
        rollout[k, last + 1 :] = rollout[k, max(last, 0)]
    if chart == "se3":
        paths = np.stack([[goal @ SE3.exp(point).as_matrix() for point in path] for path in rollout])
    else:
        paths = rollout
    versions = {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__}
    np.savez(
        out_path, paths=paths, goal=goal, diverged=diverged, loss_epochs=np.array(log.epochs),
        loss=np.array(log.losses), fit_s=np.array(fit_s), versions=np.array(json.dumps(versions)), **far,
    )  # fmt: skip
    stream.write("done\n")


if __name__ == "__main__":
    main(*sys.argv[1:4])
