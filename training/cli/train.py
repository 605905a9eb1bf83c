"""`mg train ENV_ID | iflow | grasp-dif`: the trainers' arguments and runs."""

from __future__ import annotations

import argparse
import sys

from training.arguments import TRUST_HELP, non_negative_float, non_negative_int, positive_float, positive_int, seed_int
from training.output_paths import output_file, output_folder


def cmd_train_agent(args: argparse.Namespace) -> None:
    from training.arguments import json_object
    from training.train.agent import train_agent
    from training.train.run_config import RunConfig

    config = RunConfig(
        env_id=args.env_id,
        algo=args.algo,
        wrapper=args.wrapper,
        env_kwargs=json_object(args.env_kwargs, "--env-kwargs"),
        wrapper_kwargs=json_object(args.wrapper_kwargs, "--wrapper-kwargs"),
        hyperparameters=json_object(args.hyperparameters, "--hyperparameters"),
        timesteps=args.timesteps,
        seed=args.seed,
        envs=args.envs,
        epoch_steps=args.epoch_steps,
        vectorization=args.vectorization,
        her=args.her,
    )
    try:
        summary = train_agent(config, args.out, resume=args.resume, trust_run_folder=args.trust_run_folder)
    except KeyboardInterrupt:
        sys.exit(f"interrupted; the last checkpoint is in {args.out}: add --resume to the same command to continue")
    nan = float("nan")
    row = {"return_mean": nan, "success_rate": nan, "collisions_total": 0, **(summary["last_epoch"] or {})}
    print(
        f"{args.algo} on {args.env_id} ({args.wrapper}): {summary['timesteps']} timesteps, {summary['epochs']} epochs; "
        f"last epoch: return {row['return_mean']:.2f}, success {row['success_rate']:.2f}, "
        f"collisions so far {row['collisions_total']}"
    )
    print(f"wrote {args.out}/ (run.json, progress.csv, tensorboard/, the model); mg eval policy {args.out} reloads it")


def cmd_train_iflow(args: argparse.Namespace) -> None:
    from training.train.iflow import train_iflow

    config = train_iflow(
        args.demos,
        args.format,
        args.chart,
        args.goal,
        args.dt,
        args.out,
        args.model,
        args.iterations,
        args.steps,
        args.seed,
        preparation_of(args),
        args.hidden,
        args.box_margin,
    )
    if config["left_out"]:
        print(f"left out as outliers: demonstrations {config['left_out']}")
    if config["diverged_at"] is not None:
        print(f"the fit diverged at iteration {config['diverged_at']}; kept the weights from {config['restored_from']}")
    print(f"velocity MSE {config['mse_before']:.4g} -> {config['mse_after']:.4g}; wrote {args.out}")
    print(f"goal: {config['goal']}")


def cmd_train_grasp_dif(args: argparse.Namespace) -> None:
    from mg_policies.grasp.training import TrainSettings
    from training.train.grasp import train_grasp_dif_run

    settings = TrainSettings(
        iterations=args.iterations, batch_grasps=args.batch, learning_rate=args.learning_rate, seed=args.seed
    )
    dataset = {"count": args.mugs, "grasps_per_mug": args.grasps_per_mug, "seed": args.data_seed}
    try:
        info = train_grasp_dif_run(
            args.out, dataset, settings, args.hidden, args.resume, args.workers, args.checkpoint_every
        )
    except KeyboardInterrupt:
        sys.exit(f"interrupted; the last checkpoint is in {args.out}: add --resume to the same command to continue")
    print(
        f"{info['iteration']} iterations in {info['seconds']:.0f} s: DSM loss {info['dsm_last']:.3g}, "
        f"SDF RMSE {100 * info['sdf_last'] ** 0.5:.2f} cm; wrote {args.out}/grasp_dif.pt"
    )


def add_train_agent(trainers) -> None:
    from mg_policies.wrappers.by_name import WRAPPER_NAMES
    from training.train.run_config import ALGOS, VECTORIZATIONS

    agent = trainers.add_parser(
        "agent",
        help="an RL agent through a structured policy: mg train ENV_ID --algo ppo --wrapper cep ...",
        description="Train an RL agent (SB3 or torchrl) whose action is a structured policy's parameters.",
    )
    agent.add_argument("env_id", help="a registered id, e.g. mg/PuckHit-v0 (see mg list)")
    agent.add_argument("--algo", choices=ALGOS, required=True)
    agent.add_argument(
        "--wrapper", choices=WRAPPER_NAMES, default="none", help="the structured policy the agent acts through"
    )
    agent.add_argument("--wrapper-kwargs", default="{}", help="its arguments as JSON, e.g. '{\"inner_steps\": 10}'")
    agent.add_argument("--env-kwargs", default="{}", help='env arguments as JSON, e.g. \'{"reward": "r3"}\'')
    agent.add_argument(
        "--hyperparameters", default="{}", help="JSON overrides of the algorithm's (thesis Tables A.3-A.5 on PuckHit)"
    )
    agent.add_argument("--timesteps", type=positive_int, required=True, help="agent steps in all (over every env)")
    agent.add_argument("--envs", type=positive_int, default=1, help="envs stepped together (default 1)")
    agent.add_argument(
        "--vectorization",
        choices=VECTORIZATIONS,
        default="subprocess",
        help="subprocess: one env per process; batched: all in this one, their structured policy solved for all "
        "at once (needs --wrapper; SB3's algorithms); batched-subprocess: batched groups, one process per core",
    )
    agent.add_argument(
        "--her",
        action="store_true",
        help="hindsight experience replay (SAC, TD3, DDPG on a goal-conditioned env): the agent sees the Dict "
        "observation and the replay buffer relabels its goals (4 future goals per transition)",
    )
    agent.add_argument(
        "--epoch-steps", type=positive_int, default=3000, help="agent steps per logged epoch (default 3000)"
    )
    agent.add_argument("--seed", type=seed_int, default=0)
    agent.add_argument(
        "--out",
        type=output_folder,
        required=True,
        help="the run's folder (new, or the interrupted run's with --resume)",
    )
    agent.add_argument("--resume", action="store_true", help="continue the run in --out up to --timesteps")
    agent.add_argument("--trust-run-folder", action="store_true", help=TRUST_HELP)
    agent.set_defaults(run=cmd_train_agent)


def odd_window(text: str) -> int:
    """An argparse type: 0 or an odd Savitzky-Golay window of at least 5 samples."""
    value = non_negative_int(text)
    if value and (value < 5 or value % 2 == 0):
        raise argparse.ArgumentTypeError(f"must be 0 (no smoothing) or an odd window of at least 5 samples, got {text}")
    return value


def rest_fraction(text: str) -> float:
    """An argparse type: a fraction in [0, 1) of the peak speed."""
    value = non_negative_float(text)
    if value >= 1:
        raise argparse.ArgumentTypeError(f"must be a fraction of the peak speed in [0, 1), got {text}")
    return value


def box_margin(text: str) -> float:
    """An argparse type: a finite number > 1 (the box must hold the demonstrations)."""
    value = positive_float(text)
    if value <= 1:
        raise argparse.ArgumentTypeError(f"must be a number > 1 (the box holds the demonstrations), got {text}")
    return value


def add_demo_arguments(parser: argparse.ArgumentParser) -> None:
    """The demonstrations, their preparation and the field's fit: `mg train iflow` and `mg eval demos`."""
    parser.add_argument(
        "--demos",
        required=True,
        help="a .npy (N, T, ...) or .npz (one array per trajectory), or a shipped set: lieflows-pouring",
    )
    parser.add_argument(
        "--format", choices=("matrix", "xyzrpy"), default="matrix", help="points or x,y,z,roll,pitch,yaw rows"
    )
    parser.add_argument("--chart", choices=("s2", "se2", "se3"), required=True, help="the manifold of the points")
    parser.add_argument(
        "--goal", default="mean-final", help="mean-final (Karcher mean of the last points) or a .npy point"
    )
    parser.add_argument("--dt", type=positive_float, default=0.01, help="seconds between points (default 0.01)")
    parser.add_argument("--model", choices=("bounded", "coupling", "mlp"), default="bounded")
    parser.add_argument("--iterations", type=positive_int, default=3000, help="training iterations (default 3000)")
    parser.add_argument("--steps", type=positive_int, default=20, help="Euler steps of the bounded flow (default 20)")
    parser.add_argument(
        "--hidden", type=positive_int, default=128, help="units per layer of the bounded flow's network (default 128)"
    )
    parser.add_argument(
        "--box-margin",
        type=box_margin,
        default=1.5,
        help="SE(n): the chart's box over the largest |rho| of the demonstrations per axis (> 1, default 1.5)",
    )
    parser.add_argument(
        "--seed", type=seed_int, default=0, help="the fit's weights and batches (eval demos: and the split; default 0)"
    )
    prepare = parser.add_argument_group("preparing real demonstrations (mg_policies.iflow.preprocess; default: none)")
    prepare.add_argument(
        "--outlier-mads",
        type=non_negative_float,
        default=0.0,
        help="leave out demonstrations ending further from the goal than median + K scaled MADs (0: keep all)",
    )
    prepare.add_argument(
        "--trim-rest",
        type=rest_fraction,
        default=0.0,
        help="cut leading and trailing samples slower than this fraction of the peak speed (0: none)",
    )
    prepare.add_argument(
        "--smooth", type=odd_window, default=0, help="a cubic Savitzky-Golay window in samples (odd, >= 5; 0: none)"
    )
    prepare.add_argument(
        "--retime", action="store_true", help="resample every demonstration to their median length (one speed scale)"
    )
    prepare.add_argument("--align-ends", action="store_true", help="bend each demonstration to end at the goal")


def preparation_of(args: argparse.Namespace):
    from mg_policies.iflow.preprocess import Preparation

    return Preparation(
        outlier_mads=args.outlier_mads, trim_rest=args.trim_rest, smooth=args.smooth, align_ends=args.align_ends,
        retime=args.retime,
    )  # fmt: skip


def add_train_iflow(trainers) -> None:
    """`mg train iflow`."""
    iflow = trainers.add_parser("iflow", help="a stable vector field from your demonstrations (.npy / .npz)")
    add_demo_arguments(iflow)
    iflow.add_argument("--out", type=output_file, required=True, help="the checkpoint to write (.pt)")
    iflow.set_defaults(run=cmd_train_iflow)


def add_train_grasp_dif(trainers) -> None:
    """`mg train grasp-dif`."""
    grasp = trainers.add_parser("grasp-dif", help="SE(3)-DiF, the diffusion grasp energy, on the procedural mugs")
    grasp.add_argument(
        "--out", type=output_folder, required=True, help="the run's folder: grasp_dif.pt is written there"
    )
    grasp.add_argument(
        "--mugs", type=positive_int, default=40, help="mugs in the dataset (default 40; 1 in 5 held out)"
    )
    grasp.add_argument("--grasps-per-mug", type=positive_int, default=200, help="tested grasps per mug (default 200)")
    grasp.add_argument("--data-seed", type=seed_int, default=0, help="the dataset's seed (default 0)")
    grasp.add_argument("--iterations", type=positive_int, default=20000, help="training iterations (default 20000)")
    grasp.add_argument("--batch", type=positive_int, default=128, help="grasps per iteration (default 128)")
    grasp.add_argument("--learning-rate", type=positive_float, default=1e-3, help="Adam's, cosine-annealed")
    grasp.add_argument("--hidden", type=positive_int, default=64, help="the networks' width (default 64)")
    grasp.add_argument("--seed", type=seed_int, default=0, help="weights and batches (default 0)")
    grasp.add_argument("--workers", type=positive_int, default=1, help="processes generating the dataset")
    grasp.add_argument("--checkpoint-every", type=positive_int, default=500, help="iterations between checkpoints")
    grasp.add_argument("--resume", action="store_true", help="continue the run in --out up to --iterations")
    grasp.set_defaults(run=cmd_train_grasp_dif)
