"""`mg eval grasp | pick`: the grasp experiments' arguments and runs, and the grasp checkpoint
that they and `mg bench grasp-sampling` read."""

from __future__ import annotations

import argparse

from mg_envs.errors import UsageError
from training.arguments import positive_int
from training.output_paths import output_folder, results_folder


def grasp_checkpoint(path: str | None):
    """(path, model, info) of an `mg train grasp-dif` checkpoint, the shipped one for None; a
    missing or foreign file is a usage error."""
    from mg_envs.errors import CheckpointError
    from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint

    try:
        checkpoint = path or shipped_checkpoint()
        model, info, _ = load_grasp_dif(checkpoint)
    except (FileNotFoundError, CheckpointError) as error:
        raise UsageError(str(error)) from None
    return checkpoint, model, info


def cmd_eval_grasp(args: argparse.Namespace) -> None:
    from training.arguments import parse_list
    from training.experiments.grasp import (
        MODELS,
        grasp_jobs,
        per_mug,
        plot_grasp_results,
        plot_grasp_samples,
        summarise,
        test_grasps,
    )
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, MODELS, "models")
    checkpoint, dif, info = grasp_checkpoint(args.checkpoint)
    out = results_folder(args.out, args.json, "runs/grasp")
    jobs, _ = grasp_jobs(
        dif, info, models, args.objects, args.grasps_per_object, args.seed, out, args.baseline_iterations, args.workers,
        dif_dtype=args.dif_dtype,
    )  # fmt: skip
    tested = run_jobs(test_grasps, jobs, desc="grasp tests", unit="mug", **runner_kwargs(args))
    values = per_mug(tested, models)
    rows = summarise(values, args.objects, args.grasps_per_object)
    meta = run_metadata(
        args.seed, checkpoint=str(checkpoint), dataset=info["dataset"], out=str(out),
        baseline_iterations=args.baseline_iterations, dif_dtype=args.dif_dtype, per_mug=values,
    )  # fmt: skip
    report("eval grasp", rows, meta, args.json)
    plot_grasp_results(values, args.objects, out / "grasp_results.png")
    written = [out / "grasp_results.png"]
    if "dif" in models:
        first = next(i for i, job in enumerate(jobs) if job.model == "dif")
        plot_grasp_samples(jobs[first].shape, jobs[first].poses, tested[first]["success"], out / "grasp_samples.png")
        written.append(out / "grasp_samples.png")
    if set(models) - {"dif"}:
        written.append(out / "baselines.pt")
    print("wrote " + ", ".join(map(str, written)))


def cmd_eval_pick(args: argparse.Namespace) -> None:
    from mg_envs.pick_clutter.scene import LEVELS
    from mg_policies.pick.policy import METHODS
    from training.arguments import parse_list, positive_int_list
    from training.experiments.pick import pick_jobs, plot_pick_results, run_pick, summarise
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    methods = parse_list(args.methods, METHODS, "methods")
    particles = positive_int_list(args.particles, "--particles")
    decoupled = None
    if args.decoupled_particles is not None:
        decoupled = positive_int_list(args.decoupled_particles, "--decoupled-particles")
    levels = parse_list(args.levels, tuple(LEVELS), "levels")
    checkpoint, _, _ = grasp_checkpoint(args.checkpoint)
    out = results_folder(args.out, args.json, "runs/pick")
    jobs = pick_jobs(
        methods, particles, levels, args.episodes, args.seed, checkpoint, out, args.baseline_iterations, args.workers,
        decoupled_particles=decoupled,
    )  # fmt: skip
    results = run_jobs(run_pick, jobs, desc="picks", unit="pick", count_successes=True, **runner_kwargs(args))
    rows = summarise(results)
    meta = run_metadata(
        args.seed, checkpoint=str(checkpoint), out=str(out), baseline_iterations=args.baseline_iterations
    )
    report("eval pick", rows, meta, args.json)
    plot_pick_results(rows, out / "pick_results.png")
    print(f"wrote {out / 'pick_results.png'}")


def add_eval_grasp(subparsers) -> None:
    """`mg eval grasp`."""
    from training.runner import add_job_arguments

    grasp_eval = subparsers.add_parser(
        "grasp", help="SE(3)-DiF against VAE, VAE+Refine and classifier grasps on held-out mugs (thesis Fig. 5.4)"
    )
    grasp_eval.add_argument(
        "--models", default="dif,vae,vae-refine,classifier", help="comma-separated (default all four)"
    )
    grasp_eval.add_argument("--objects", choices=("held-out", "train"), default="held-out", help="which mugs")
    grasp_eval.add_argument("--grasps-per-object", type=positive_int, default=200, help="samples per mug and model")
    grasp_eval.add_argument("--checkpoint", default=None, help="an mg train grasp-dif checkpoint (default the shipped)")
    grasp_eval.add_argument(
        "--dif-dtype", choices=("float32", "bfloat16"), default="float32", help="DiF's matrix products' dtype"
    )
    grasp_eval.add_argument(
        "--out", type=output_folder, default=None, help="figures and baselines (default runs/grasp, or --json's stem)"
    )
    grasp_eval.add_argument(
        "--baseline-iterations",
        type=positive_int,
        default=10000,
        help="training iterations of each baseline (default 10000)",
    )
    add_job_arguments(grasp_eval)
    grasp_eval.set_defaults(run=cmd_eval_grasp)


def add_eval_pick(subparsers) -> None:
    """`mg eval pick`."""
    from training.runner import add_job_arguments

    pick_eval = subparsers.add_parser(
        "pick", help="joint grasp-and-motion optimisation against the decoupled baseline in clutter (thesis Fig. 5.5)"
    )
    pick_eval.add_argument(
        "--methods",
        default="joint-dif,decoupled,joint-classifier",
        help="comma-separated: joint-dif, decoupled, joint-classifier (1 - p), joint-classifier-logp (-log p); "
        "default the first three",
    )
    pick_eval.add_argument("--particles", default="5,10,25,50,100,200,400,800", help="particle counts")
    pick_eval.add_argument(
        "--decoupled-particles", default=None, help="the decoupled baseline's grasp counts (default --particles)"
    )
    pick_eval.add_argument("--levels", default="easy,medium,hard", help="clutter levels (default all three)")
    pick_eval.add_argument("--episodes", type=positive_int, default=50, help="layouts per level (default 50)")
    pick_eval.add_argument("--checkpoint", default=None, help="an mg train grasp-dif checkpoint (default the shipped)")
    pick_eval.add_argument(
        "--out", type=output_folder, default=None, help="figure and classifier (default runs/pick, or --json's stem)"
    )
    pick_eval.add_argument(
        "--baseline-iterations", type=positive_int, default=10000, help="the classifier's training iterations"
    )
    add_job_arguments(pick_eval)
    pick_eval.set_defaults(run=cmd_eval_pick)
