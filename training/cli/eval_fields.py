"""`mg eval lasa-s2 | lasa-2d | peg | pour | demos`: the stable-field experiments' arguments and runs."""

from __future__ import annotations

import argparse

from mg_envs.errors import UsageError
from training.arguments import fraction, non_negative_int, positive_float, positive_int
from training.output_paths import add_json_option, output_folder, results_folder


def cmd_eval_lasa_s2(args: argparse.Namespace) -> None:

    import numpy as np
    import torch

    from mg_envs.s2_field.lasa import LASA_SHAPES, LIEFLOWS_RADIUS, NORTH_POLE, lasa_on_sphere
    from mg_policies.iflow import load_checkpoint
    from mg_policies.iflow.models import MODELS
    from training.arguments import parse_list
    from training.experiments.lasa import (
        LieFlowsS2Job,
        lasa_s2_iterations,
        lasa_s2_jobs,
        plot_antipode_fields,
        plot_metric_bars,
        plot_reproductions,
        reproductions_path,
        run_lasa_s2_job,
        run_lieflows_s2_job,
        summary_rows,
    )
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, MODELS, "models")
    shapes = parse_list(args.shapes, LASA_SHAPES, "shapes")
    peer = lieflows_peer(args)
    out = results_folder(args.out, args.json, "runs/lasa_s2")
    checkpoints = out / "checkpoints"
    radius = LIEFLOWS_RADIUS if args.radius is None else args.radius
    iterations = lasa_s2_iterations(models, args.iterations)
    jobs = lasa_s2_jobs(shapes, args.seed, iterations, str(checkpoints), radius)
    meta = run_metadata(args.seed, iterations=iterations, radius=radius, checkpoints=str(checkpoints))
    rows = run_jobs(run_lasa_s2_job, jobs, desc="eval lasa-s2", unit="fit", **runner_kwargs(args))
    if peer is not None:
        meta["lieflows"] = {"epochs": peer.epochs, "source": peer.source}
        peer_jobs = [
            LieFlowsS2Job(shape, args.seed, peer.python, peer.source, peer.epochs, radius, str(checkpoints))
            for shape in shapes
        ]
        rows += run_jobs(run_lieflows_s2_job, peer_jobs, desc="LieFlows lasa-s2", unit="fit", **runner_kwargs(args))
    report("eval lasa-s2", rows, meta, args.json)
    print()
    report("eval lasa-s2 summary", summary_rows(rows), meta, None)
    plot_metric_bars(rows, out / "metrics.png")
    for shape in shapes:
        paths = {model: checkpoints / f"{model}_{shape}.pt" for model in models}
        fields = {model: load_checkpoint(path)[0] for model, path in paths.items()}
        reproduced = {model: np.load(reproductions_path(path)) for model, path in paths.items()}
        demos = lasa_on_sphere(shape, radius=radius)
        plot_reproductions(fields, reproduced, demos, out / "reproductions" / f"{shape}.png")
        if shape == shapes[0]:
            plot_antipode_fields(fields, torch.tensor(NORTH_POLE, dtype=torch.float64), out / f"antipode_{shape}.png")
    print(f"wrote {out}/metrics.png, {out}/antipode_{shapes[0]}.png, {out}/reproductions/<shape>.png")
    print(f"and the fitted fields in {checkpoints}")


def cmd_eval_lasa_2d(args: argparse.Namespace) -> None:
    from mg_envs.s2_field.lasa import LASA_SHAPES
    from training.arguments import parse_list
    from training.experiments.lasa import LasaPlanarJob, plot_planar_reproductions, run_lasa_2d_job
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    shapes = parse_list(args.shapes, LASA_SHAPES, "shapes")
    out = results_folder(args.out, args.json, "runs/lasa_2d")
    saved = out / "reproductions"
    jobs = [LasaPlanarJob(shape, args.seed, args.iterations, args.training, str(saved)) for shape in shapes]
    meta = run_metadata(args.seed, iterations=args.iterations, training=args.training)
    rows = run_jobs(run_lasa_2d_job, jobs, desc="eval lasa-2d", unit="fit", **runner_kwargs(args))
    report("eval lasa-2d", rows, meta, args.json)
    plot_planar_reproductions(rows, saved, out / "reproductions.png")
    print(f"wrote {out}/reproductions.png")


def cmd_eval_peg(args: argparse.Namespace) -> None:
    from mg_envs.se2_peg.demos import peg_demonstrations
    from training.arguments import fraction_list, parse_list
    from training.experiments.peg import MODELS, peg_jobs, plot_demonstrations, plot_success_vs_data, run_peg_job
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, MODELS, "models")
    fractions = fraction_list(args.data_fractions, "--data-fractions")
    out = results_folder(args.out, args.json, "runs/peg")
    demos = peg_demonstrations(args.demos, seed=0, workers=args.workers)  # generated (or found) once, before the fits
    jobs = peg_jobs(models, fractions, args.seed, args.episodes, args.iterations, str(out / "checkpoints"), args.demos)
    meta = run_metadata(args.seed, iterations=args.iterations, demos=args.demos, checkpoints=str(out / "checkpoints"))
    rows = run_jobs(run_peg_job, jobs, desc="eval peg", unit="fit", **runner_kwargs(args))
    report("eval peg", rows, meta, args.json)
    plot_success_vs_data(rows, out / "success_vs_data.png")
    plot_demonstrations(demos, out / "demonstrations.png")
    print(f"wrote {out}/success_vs_data.png, {out}/demonstrations.png and the fitted fields in {out}/checkpoints")


def cmd_eval_pour(args: argparse.Namespace) -> None:
    from mg_envs.se3_pour.demos import pour_demonstrations
    from training.arguments import parse_list
    from training.experiments import pour as eval_pour
    from training.report import format_table, report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, eval_pour.MODELS, "models")
    starts = parse_list(args.starts, eval_pour.STARTS, "starts")
    scenarios = parse_list(args.scenarios, eval_pour.SCENARIOS, "scenarios")
    out = results_folder(args.out, args.json, "runs/pour")
    checkpoints = out / "checkpoints"
    checkpoints.mkdir(parents=True, exist_ok=True)
    demos = pour_demonstrations(args.demos + args.held_out, seed=0)  # generated (or found) once, before the fits
    fits = [
        eval_pour.PourFit(m, args.seed, args.iterations, str(checkpoints / f"{m}.pt"), args.demos, args.held_out)
        for m in models
    ]
    fitted = run_jobs(eval_pour.run_pour_fit, fits, desc="fit pour fields", unit="fit", **runner_kwargs(args))
    jobs = [
        eval_pour.PourEpisodes(fit.model, fit.checkpoint, start, scenario, args.seed, args.episodes)
        for fit in fits
        for start in starts
        for scenario in scenarios
    ]
    rows = run_jobs(eval_pour.run_pour_episodes, jobs, desc="eval pour", unit="cell", **runner_kwargs(args))
    train_times = {row["model"]: row["train_time_s"] for row in fitted}
    for row in rows:
        row["train_time_s"] = train_times[row["model"]]
    print(format_table(fitted))
    meta = run_metadata(
        args.seed, iterations=args.iterations, demos=args.demos, checkpoints=str(checkpoints), fit_quality=fitted
    )
    report("eval pour", rows, meta, args.json)
    eval_pour.plot_pour_results(rows, out / "pour_results.png")
    eval_pour.plot_demonstrations(demos.subset(args.demos), out / "demonstrations.png")
    print(f"wrote {out}/pour_results.png, {out}/demonstrations.png and the fitted fields in {checkpoints}")


def cmd_eval_demos(args: argparse.Namespace) -> None:
    from training.cli.train import preparation_of
    from training.experiments import demos as eval_demos
    from training.report import report, run_metadata
    from training.train.iflow import read_inputs

    if args.lieflows is not None and args.chart != "se3":
        raise UsageError(f"--lieflows runs LieFlows' SE(3) model here (--chart se3), not --chart {args.chart}")
    peer = lieflows_peer(args)
    demos, goal = read_inputs(args.demos, args.format, args.chart, args.goal, args.dt)
    out = results_folder(args.out, args.json, "runs/demos")
    if len(demos) < 3:
        raise UsageError(f"--demos {args.demos} holds {len(demos)} demonstrations; a held-out split needs at least 3")
    job = eval_demos.DemoEvaluation(
        args.chart, args.dt, args.holdout, args.seed, args.model, args.iterations, args.steps, args.hidden,
        args.box_margin, preparation_of(args), args.ceiling,
    )  # fmt: skip
    rows, fit_meta, paths = eval_demos.evaluate(demos, job, goal, peer)
    meta = run_metadata(args.seed, demos=str(args.demos), format=args.format, **fit_meta)
    report("eval demos", rows, meta, args.json)
    print()
    report("eval demos summary", eval_demos.summary_rows(rows), meta, None)
    eval_demos.plot_reproductions(paths, args.chart, args.dt, out / "reproductions.png")
    print(f"fit in {fit_meta['fit_s']:.1f} s; wrote {out}/reproductions.png")


def lieflows_peer(args: argparse.Namespace):
    """The LieFlows peer of `--lieflows` (None without it), its options checked before any work."""
    if args.lieflows is None:
        if args.lieflows_python is not None:
            raise UsageError("--lieflows-python names the Python of --lieflows DIR, which is missing")
        return None
    if args.lieflows_python is None:
        raise UsageError("--lieflows needs --lieflows-python: the Python of a venv where LieFlows runs")
    from training.experiments.lieflows_peer import LieFlowsPeer

    return LieFlowsPeer(args.lieflows_python, args.lieflows, args.lieflows_epochs)


def lasa_radius(text: str) -> float:
    """An argparse type: a radius in (0, pi) rad, inside the first cover of S²'s chart."""
    import math

    radius = positive_float(text)
    if radius >= math.pi:
        raise argparse.ArgumentTypeError(f"must be below pi (the first cover), got {text}")
    return radius


def add_lieflows_arguments(parser, what: str, epochs: int, budget: str) -> None:
    """`--lieflows DIR --lieflows-python PY --lieflows-epochs N`: the authors' LieFlows beside mg's fields."""
    peer = parser.add_argument_group(f"the authors' LieFlows: {what} (training/experiments/lieflows_worker.py)")
    peer.add_argument("--lieflows", metavar="DIR", default=None, help="a robotgradient/LieFlows checkout")
    peer.add_argument("--lieflows-python", metavar="PY", default=None, help="the Python of a venv where it runs")
    peer.add_argument(
        "--lieflows-epochs", type=positive_int, default=epochs,
        help=f"its training epochs (default {epochs}: {budget}; its scripts ask 40,000)",
    )  # fmt: skip


def add_eval_lasa_s2(subparsers) -> None:
    """`mg eval lasa-s2`."""
    from training.runner import add_job_arguments

    lasa_s2 = subparsers.add_parser("lasa-s2", help="stable vector fields on S² from LASA (thesis Fig. 3.8, 3.9)")
    lasa_s2.add_argument("--models", default="bounded,coupling,kernel", help="bounded, coupling, kernel, mlp or all")
    lasa_s2.add_argument("--shapes", default="all", help="LASA shape names or all (default all 30)")
    lasa_s2.add_argument(
        "--iterations",
        type=positive_int,
        default=None,
        help="training iterations per fit (default: bounded 1000, the others 3000)",
    )
    lasa_s2.add_argument(
        "--radius",
        type=lasa_radius,
        default=None,
        help="distance (rad, < pi) of the farthest demonstration point from the goal (default pi - 0.1, as LieFlows)",
    )
    lasa_s2.add_argument(
        "--out", type=output_folder, default=None, help="figures and checkpoints (default: the JSON path without .json)"
    )
    add_lieflows_arguments(lasa_s2, "its S² model on each shape", 100, "~10x the bounded field's fit here")
    add_job_arguments(lasa_s2)
    lasa_s2.set_defaults(run=cmd_eval_lasa_s2)


def add_eval_lasa_2d(subparsers) -> None:
    """`mg eval lasa-2d`."""
    from training.runner import add_job_arguments

    lasa_2d = subparsers.add_parser("lasa-2d", help="the Euclidean iFlow on planar LASA, SEDS velocity error")
    lasa_2d.add_argument("--shapes", default="all", help="LASA shape names or all (default all 30)")
    lasa_2d.add_argument("--training", choices=("velocity", "density"), default="velocity", help="Alg. 5 or Alg. 4")
    lasa_2d.add_argument(
        "--iterations", type=positive_int, default=600, help="full-batch Adam iterations (default 600)"
    )
    lasa_2d.add_argument(
        "--out",
        type=output_folder,
        default=None,
        help="figure and reproductions (default: the JSON path without .json)",
    )
    add_job_arguments(lasa_2d)
    lasa_2d.set_defaults(run=cmd_eval_lasa_2d)


def add_eval_peg(subparsers) -> None:
    """`mg eval peg`."""
    from training.runner import add_runner_arguments

    peg = subparsers.add_parser("peg", help="SE(2) peg-in-hole: success against the amount of data (thesis Fig. 3.10)")
    peg.add_argument("--models", default="all", help="se2-bounded, se2-coupling, se2-mlp, config-space or all")
    peg.add_argument(
        "--data-fractions", default="0.01,0.05,0.1,0.25,0.5,1.0", help="shares of the demonstrations to fit on"
    )
    peg.add_argument("--demos", type=positive_int, default=1000, help="RRT-Connect demonstrations (default 1000)")
    peg.add_argument("--iterations", type=positive_int, default=3000, help="training iterations per fit (default 3000)")
    peg.add_argument(
        "--out", type=output_folder, default=None, help="figure and checkpoints (default: the JSON path without .json)"
    )
    add_runner_arguments(peg, episodes=100)
    peg.set_defaults(run=cmd_eval_peg)


def add_eval_pour(subparsers) -> None:
    """`mg eval pour`."""
    from training.runner import add_runner_arguments

    pour = subparsers.add_parser("pour", help="SE(3) pouring: stable fields against Euler angles (thesis Fig. 3.11)")
    pour.add_argument("--models", default="all", help="se3-bounded, se3-coupling, euler or all")
    pour.add_argument("--starts", default="all", help="close, far, random or all")
    pour.add_argument("--scenarios", default="all", help="normal, disturbance, moving-target or all")
    pour.add_argument("--demos", type=positive_int, default=30, help="pouring demonstrations to fit (default 30)")
    pour.add_argument(
        "--held-out",
        type=non_negative_int,
        default=8,
        help="more demonstrations, never fitted, for the fit quality (default 8)",
    )
    pour.add_argument(
        "--iterations", type=positive_int, default=3000, help="training iterations per fit (default 3000)"
    )
    pour.add_argument(
        "--out", type=output_folder, default=None, help="figures and checkpoints (default: the JSON path without .json)"
    )
    add_runner_arguments(pour, episodes=10)
    pour.set_defaults(run=cmd_eval_pour)


def add_eval_demos(subparsers) -> None:
    """`mg eval demos`."""
    from training.cli.train import add_demo_arguments

    demos = subparsers.add_parser(
        "demos", help="your demonstrations: fit on a split, measured on the held-out ones against the geodesic"
    )
    add_demo_arguments(demos)
    demos.add_argument(
        "--holdout", type=fraction, default=0.2, help="the share of demonstrations held out (default 0.2, by --seed)"
    )
    demos.add_argument(
        "--ceiling", action="store_true",
        help="also the best training demonstration moved to each held-out start, per metric (a bound on imitation)",
    )  # fmt: skip
    add_lieflows_arguments(demos, "its SE(3) model on the same split", 25, "9x mg's fit time on 50 pouring demos here")
    demos.add_argument(
        "--out", type=output_folder, default=None, help="the figure (default: the JSON path without .json)"
    )
    add_json_option(demos)
    demos.set_defaults(run=cmd_eval_demos)
