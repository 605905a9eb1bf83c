"""The `mg` command line."""

from __future__ import annotations

import argparse
import sys

from training.arguments import UsageError, non_negative_int, positive_float, positive_int, seed_int, torch_device


class CommandParser(argparse.ArgumentParser):
    """Every usage error reads `mg: error: ...` (exit 2), the subcommand named in the message."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        command = self.prog.partition(" ")[2]
        self.exit(2, f"mg: error: {command + ': ' if command else ''}{message}\n")

    def _check_value(self, action, value):
        if not isinstance(action, TrainTargets):  # after `mg train` any first word passes: an env id
            super()._check_value(action, value)


def cmd_list(args: argparse.Namespace) -> None:
    from training.registry import mg_env_ids

    for env_id in mg_env_ids():
        print(env_id)


def cmd_demo(args: argparse.Namespace) -> None:
    from training.demo import run_demo

    summary = run_demo(out=args.out, seed=args.seed)
    outcome = "reached the target" if summary["success"] else "did not reach the target"
    print(
        f"{summary['controller']} in {summary['env']} ({summary['scene']}): {outcome} after {summary['time_s']:.2f} s, "
        f"collision: {summary['collision']}, final distance {summary['final_distance_m']:.4f} m, "
        f"CEP step {summary['mean_control_step_ms']:.2f} ms"
    )
    print(f"wrote {args.out}/demo.gif, {args.out}/demo.png, {args.out}/summary.json")


def cmd_record(args: argparse.Namespace) -> None:
    from pathlib import Path

    from training.arguments import json_object
    from training.record import record

    env_kwargs = json_object(args.env_kwargs, "--env-kwargs")
    policy_kwargs = json_object(args.policy_kwargs, "--policy-kwargs")
    out = Path(args.out)
    summary = record(
        args.env_id, args.policy, out, args.seed, env_kwargs, policy_kwargs, args.steps, args.every, args.size
    )
    outcome = "succeeded" if summary["success"] else "did not succeed"
    print(f"{args.policy} in {args.env_id}: {outcome} after {summary['steps']} steps ({summary['time_s']:.2f} s)")
    print(f"wrote {out} ({summary['frames']} frames) and {out.with_suffix('.png')}")


def cmd_bench_env(args: argparse.Namespace) -> None:
    from training.arguments import registered_env_ids
    from training.bench_env import bench_envs
    from training.report import report, run_metadata

    if args.envs is not None:
        registered_env_ids(args.envs)
    if args.peer is not None:
        return bench_env_against_peer(args)
    for flag, value in (("--peer-python", args.peer_python), ("--rounds", args.rounds)):
        if value is not None:
            raise UsageError(f"{flag} needs --peer ENV_ID, the env to time against")
    from mg_policies.wrappers import WRAPPER_NAMES
    from training.arguments import parse_list

    wrappers = parse_list(args.wrappers, WRAPPER_NAMES, "wrappers")
    meta = run_metadata(args.seed, steps=args.steps)  # the revision that runs, taken before the run
    rows = bench_envs(steps=args.steps, seed=args.seed, env_ids=args.envs, wrappers=wrappers)
    report("bench env", rows, meta, args.json)


def bench_env_against_peer(args: argparse.Namespace) -> None:
    from training.bench_peer import Peer, bench_against_peer, local_versions
    from training.registry import mg_env_ids
    from training.report import report, run_metadata

    python = args.peer_python or sys.executable
    rounds = args.rounds or 5
    with Peer(python, args.peer, args.seed) as peer:  # a bad Python or id is a usage error here
        meta = run_metadata(
            args.seed,
            steps_per_round=args.steps,
            rounds=rounds,
            versions=local_versions(),
            peer={"env": args.peer, "python": python, "versions": peer.versions},
        )
        rows, envs = bench_against_peer(args.envs or mg_env_ids(), peer, args.steps, rounds, args.seed)
    report("bench env peer", rows, {**meta, "envs": envs}, args.json)


def cmd_bench_cep(args: argparse.Namespace) -> None:
    from training.arguments import parse_scenes, positive_int_list
    from training.bench_cep import ablation, bench_cep, with_threads
    from training.report import report, run_metadata

    threads = with_threads(args.threads)
    scenes = parse_scenes(args.scenes)
    particles, steps = positive_int_list(args.particles, "--particles"), positive_int_list(args.steps, "--steps")
    meta = run_metadata(
        args.seed, torch_threads=threads, states_per_scene=args.states, repeats=args.repeats, goal=args.goal
    )
    rows = bench_cep(
        scenes,
        particles,
        steps,
        args.goal,
        args.device,
        args.states,
        args.seed,
        repeats=args.repeats,
    )
    report("bench cep", rows, meta, args.json)
    if args.ablation:
        from training.runner import runner_kwargs

        table = ablation(
            scenes,
            particles,
            steps,
            args.goal,
            args.episodes,
            args.seed,
            **runner_kwargs(args),
        )
        report("bench cep ablation", table, meta, args.json and args.json.replace(".json", "_ablation.json"))


def grasp_checkpoint(path: str | None):
    """(path, model, info) of an `mg train grasp-dif` checkpoint, the shipped one for None; a
    missing or foreign file is a usage error."""
    from mg_policies.common.checkpoints import CheckpointError
    from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint

    try:
        checkpoint = path or shipped_checkpoint()
        model, info, _ = load_grasp_dif(checkpoint)
    except (FileNotFoundError, CheckpointError) as error:
        raise UsageError(str(error)) from None
    return checkpoint, model, info


def cmd_bench_grasp_sampling(args: argparse.Namespace) -> None:
    from mg_policies.grasp.sampling import MATMUL_DTYPES
    from training.arguments import parse_list, positive_int_list
    from training.bench_grasp import bench_grasp_sampling, cpu_description
    from training.report import report, run_metadata

    grasps = positive_int_list(args.grasps, "--grasps")
    dtypes = parse_list(args.dtypes, tuple(MATMUL_DTYPES), "dtypes")
    devices = [args.device] if args.device else ["cpu"]
    checkpoint, model, _ = grasp_checkpoint(args.checkpoint)
    meta = run_metadata(
        None, threads=args.threads, rounds=args.rounds, checkpoint=str(checkpoint), config=model.config,
        **cpu_description(),
    )  # fmt: skip
    rows = bench_grasp_sampling(model, grasps, devices, dtypes, rounds=args.rounds, threads=args.threads)
    report("bench grasp-sampling", rows, meta, args.json)


def cmd_bench_iflow(args: argparse.Namespace) -> None:
    from training.arguments import parse_list, positive_int_list
    from training.bench_iflow import CHARTS, MODELS, bench_iflow
    from training.report import report, run_metadata

    charts = parse_list(args.charts, CHARTS, "charts")
    models = parse_list(args.models, MODELS, "models")
    batches = positive_int_list(args.batch, "--batch")
    meta = run_metadata(None, threads=args.threads, calls=args.calls, rounds=args.rounds, dtype="float32")
    rows = bench_iflow(charts, models, batches, threads=args.threads, calls=args.calls, rounds=args.rounds)
    report("bench iflow", rows, meta, args.json)


def cmd_eval_cage(args: argparse.Namespace) -> None:
    from pathlib import Path

    from training.arguments import parse_list, parse_scenes
    from training.eval_cage import POLICIES, evaluate_cage, plot_successes
    from training.report import report, run_metadata
    from training.runner import runner_kwargs

    methods = parse_list(args.methods, tuple(POLICIES), "methods")
    cep_options = {"particles": args.particles, "steps": args.steps, "method": args.optimizer, "device": args.device}
    meta = run_metadata(args.seed, episodes=args.episodes, cep=cep_options)
    rows, _ = evaluate_cage(
        methods, parse_scenes(args.scenes), args.goal, args.episodes, args.seed, cep_options, **runner_kwargs(args)
    )
    report("eval cage", rows, meta, args.json)
    if args.json:
        figure = Path(args.json).with_suffix(".png")
        plot_successes(rows, figure)
        print(f"wrote {figure}")


def cmd_eval_lasa_s2(args: argparse.Namespace) -> None:
    from pathlib import Path

    import numpy as np
    import torch

    from mg_envs.s2_field.lasa import LASA_SHAPES, LIEFLOWS_RADIUS, NORTH_POLE, lasa_on_sphere
    from mg_policies.iflow import load_checkpoint
    from mg_policies.iflow.models import MODELS
    from training.arguments import parse_list
    from training.eval_lasa import (
        lasa_s2_iterations,
        lasa_s2_jobs,
        plot_antipode_fields,
        plot_metric_bars,
        plot_reproductions,
        reproductions_path,
        run_lasa_s2_job,
        summary_rows,
    )
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, MODELS, "models")
    shapes = parse_list(args.shapes, LASA_SHAPES, "shapes")
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/lasa_s2"))
    checkpoints = out / "checkpoints"
    radius = LIEFLOWS_RADIUS if args.radius is None else args.radius
    iterations = lasa_s2_iterations(models, args.iterations)
    jobs = lasa_s2_jobs(shapes, args.seed, iterations, str(checkpoints), radius)
    meta = run_metadata(args.seed, iterations=iterations, radius=radius, checkpoints=str(checkpoints))
    rows = run_jobs(run_lasa_s2_job, jobs, desc="eval lasa-s2", unit="fit", **runner_kwargs(args))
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
    from pathlib import Path

    from mg_envs.s2_field.lasa import LASA_SHAPES
    from training.arguments import parse_list
    from training.eval_lasa import LasaPlanarJob, plot_planar_reproductions, run_lasa_2d_job
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    shapes = parse_list(args.shapes, LASA_SHAPES, "shapes")
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/lasa_2d"))
    saved = out / "reproductions"
    jobs = [LasaPlanarJob(shape, args.seed, args.iterations, args.training, str(saved)) for shape in shapes]
    meta = run_metadata(args.seed, iterations=args.iterations, training=args.training)
    rows = run_jobs(run_lasa_2d_job, jobs, desc="eval lasa-2d", unit="fit", **runner_kwargs(args))
    report("eval lasa-2d", rows, meta, args.json)
    plot_planar_reproductions(rows, saved, out / "reproductions.png")
    print(f"wrote {out}/reproductions.png")


def cmd_eval_peg(args: argparse.Namespace) -> None:
    from pathlib import Path

    from mg_envs.se2_peg.demos import peg_demonstrations
    from training.arguments import fraction_list, parse_list
    from training.eval_peg import MODELS, peg_jobs, plot_demonstrations, plot_success_vs_data, run_peg_job
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, MODELS, "models")
    fractions = fraction_list(args.data_fractions, "--data-fractions")
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/peg"))
    demos = peg_demonstrations(args.demos, seed=0, workers=args.workers)  # generated (or found) once, before the fits
    jobs = peg_jobs(models, fractions, args.seed, args.episodes, args.iterations, str(out / "checkpoints"), args.demos)
    meta = run_metadata(args.seed, iterations=args.iterations, demos=args.demos, checkpoints=str(out / "checkpoints"))
    rows = run_jobs(run_peg_job, jobs, desc="eval peg", unit="fit", **runner_kwargs(args))
    report("eval peg", rows, meta, args.json)
    plot_success_vs_data(rows, out / "success_vs_data.png")
    plot_demonstrations(demos, out / "demonstrations.png")
    print(f"wrote {out}/success_vs_data.png, {out}/demonstrations.png and the fitted fields in {out}/checkpoints")


def cmd_eval_pour(args: argparse.Namespace) -> None:
    from pathlib import Path

    from mg_envs.se3_pour.demos import pour_demonstrations
    from training import eval_pour
    from training.arguments import parse_list
    from training.report import format_table, report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    models = parse_list(args.models, eval_pour.MODELS, "models")
    starts = parse_list(args.starts, eval_pour.STARTS, "starts")
    scenarios = parse_list(args.scenarios, eval_pour.SCENARIOS, "scenarios")
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/pour"))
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


def cmd_train_iflow(args: argparse.Namespace) -> None:
    from training.train_iflow import train_iflow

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
    )
    if config["diverged_at"] is not None:
        print(f"the fit diverged at iteration {config['diverged_at']}; kept the weights from {config['restored_from']}")
    print(f"velocity MSE {config['mse_before']:.4g} -> {config['mse_after']:.4g}; wrote {args.out}")
    print(f"goal: {config['goal']}")


def cmd_train_grasp_dif(args: argparse.Namespace) -> None:
    from mg_policies.grasp.training import TrainSettings
    from training.train_grasp import train_grasp_dif_run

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


def cmd_eval_grasp(args: argparse.Namespace) -> None:
    from pathlib import Path

    from training.arguments import parse_list
    from training.eval_grasp import (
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
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/grasp"))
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
    from pathlib import Path

    from mg_envs.pick_clutter.scene import LEVELS
    from mg_policies.pick.policy import METHODS
    from training.arguments import parse_list, positive_int_list
    from training.eval_pick import pick_jobs, plot_pick_results, run_pick, summarise
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    methods = parse_list(args.methods, METHODS, "methods")
    particles = positive_int_list(args.particles, "--particles")
    decoupled = None
    if args.decoupled_particles is not None:
        decoupled = positive_int_list(args.decoupled_particles, "--decoupled-particles")
    levels = parse_list(args.levels, tuple(LEVELS), "levels")
    checkpoint, _, _ = grasp_checkpoint(args.checkpoint)
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/pick"))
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


def cmd_train_agent(args: argparse.Namespace) -> None:
    from training.arguments import json_object
    from training.train_agent import RunConfig, train_agent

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
    )
    try:
        summary = train_agent(config, args.out, resume=args.resume)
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


def cmd_eval_policy(args: argparse.Namespace) -> None:
    from training.eval_policy import eval_policy
    from training.report import report, run_metadata

    meta = run_metadata(args.seed, run=str(args.folder), episodes=args.episodes)
    config, rows = eval_policy(args.folder, args.episodes, args.seed)
    report(
        "eval policy", rows, {**meta, "env": config.env_id, "algo": config.algo, "wrapper": config.wrapper}, args.json
    )
    successes = sum(row["success"] for row in rows)
    collisions = sum(row["collision"] for row in rows)
    mean_return = sum(row["return"] for row in rows) / len(rows)
    print(f"{successes}/{len(rows)} successes, {collisions} with a collision, mean return {mean_return:.2f}")


def cmd_eval_puck_rl(args: argparse.Namespace) -> None:
    from pathlib import Path

    from training.arguments import parse_list
    from training.eval_puck_rl import POLICIES, REWARDS, plot_puck_rl, puck_rl_runs, train_and_evaluate
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs
    from training.train_agent import ALGOS

    policies = parse_list(args.policies, tuple(POLICIES), "policies")
    rewards = parse_list(args.rewards, REWARDS, "rewards")
    algos = parse_list(args.algos, ALGOS, "algos")
    out = Path(args.out or (Path(args.json).with_suffix("") if args.json else "runs/puck_rl"))
    runs = puck_rl_runs(policies, rewards, algos, args.seeds, args.timesteps, args.seed, out, args.eval_episodes)
    meta = run_metadata(args.seed, seeds=args.seeds, timesteps=args.timesteps, eval_episodes=args.eval_episodes,
                        out=str(out))  # fmt: skip
    rows = run_jobs(train_and_evaluate, runs, desc="eval puck-rl", unit="run", **runner_kwargs(args))
    out.mkdir(parents=True, exist_ok=True)
    plot_puck_rl(runs, out / "puck_rl.png")
    report("eval puck-rl", rows, meta, args.json)
    print(f"wrote {out}/puck_rl.png and one mg train run per row in {out}/ (mg eval policy reloads each)")


class TrainTargets(argparse._SubParsersAction):
    """`mg train iflow ...` or `mg train ENV_ID ...`: a first word that names no trainer is an
    env id, for the `agent` trainer."""

    def __call__(self, parser, namespace, values, option_string=None):
        if values and values[0] not in self._name_parser_map:
            values = ["agent", *values]
        super().__call__(parser, namespace, values, option_string)


def add_train_agent_parser(trainers) -> None:
    from mg_policies.wrappers.by_name import WRAPPER_NAMES
    from training.train_agent import ALGOS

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
    agent.add_argument(
        "--envs", type=positive_int, default=1, help="envs stepped together, in subprocesses (default 1)"
    )
    agent.add_argument(
        "--epoch-steps", type=positive_int, default=3000, help="agent steps per logged epoch (default 3000)"
    )
    agent.add_argument("--seed", type=seed_int, default=0)
    agent.add_argument("--out", required=True, help="the run's folder (new, or the interrupted run's with --resume)")
    agent.add_argument("--resume", action="store_true", help="continue the run in --out up to --timesteps")
    agent.set_defaults(run=cmd_train_agent)


def lasa_radius(text: str) -> float:
    """An argparse type: a radius in (0, pi) rad, inside the first cover of S²'s chart."""
    import math

    radius = positive_float(text)
    if radius >= math.pi:
        raise argparse.ArgumentTypeError(f"must be below pi (the first cover), got {text}")
    return radius


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="mg", description="mg: robot motion-generation environments and structured policies")
    commands = parser.add_subparsers(dest="command", required=True)

    commands.add_parser("list", help="print the registered mg/ environment ids").set_defaults(run=cmd_list)

    demo = commands.add_parser("demo", help="run the main demo and write its outputs")
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--seed", type=seed_int, default=0)
    demo.set_defaults(run=cmd_demo)

    rec = commands.add_parser("record", help="render one episode of a policy to a GIF and a PNG strip")
    rec.add_argument("env_id", help="a registered id, e.g. mg/CageReach-v0 (see mg list)")
    rec.add_argument(
        "--policy", default="random", help="cep, rmp, apf, random, hold or a module:function factory (default random)"
    )
    rec.add_argument("--env-kwargs", default="{}", help='env arguments as JSON, e.g. \'{"scene": "cage_2"}\'')
    rec.add_argument("--policy-kwargs", default="{}", help="policy arguments as JSON, e.g. '{\"particles\": 500}'")
    rec.add_argument("--seed", type=seed_int, default=0)
    rec.add_argument("--steps", type=positive_int, default=1000, help="most env steps (default 1000)")
    rec.add_argument("--every", type=positive_int, default=10, help="env steps per GIF frame (default 10)")
    rec.add_argument("--size", type=positive_int, default=400, help="image width and height (default 400)")
    rec.add_argument("--out", default="runs/record.gif", help="the GIF (default runs/record.gif); a PNG goes beside")
    rec.set_defaults(run=cmd_record)

    bench = commands.add_parser("bench", help="benchmarks")
    targets = bench.add_subparsers(dest="target", required=True)
    env = targets.add_parser("env", help="env steps/s with random actions vs raw mj_step/s of the same model")
    env.add_argument(
        "--steps", type=positive_int, default=2000, help="env steps per env, per round with --peer (default 2000)"
    )
    env.add_argument("--seed", type=seed_int, default=0)
    env.add_argument("--envs", nargs="*", default=None, help="ids to bench (default: every mg/ id)")
    env.add_argument(
        "--wrappers",
        default="all",
        help="structured-policy wrappers to time on each env that takes them, agent steps of --steps/10 "
        "(cep, direct-osc, residual-osc, iflow-goal, all, or none for the bare envs only)",
    )
    env.add_argument(
        "--peer",
        default=None,
        metavar="ENV_ID",
        help="time each env in turns against this gymnasium id, made by --peer-python (e.g. FetchReach-v4)",
    )
    env.add_argument(
        "--peer-python", default=None, metavar="PATH", help="the Python that makes --peer (default: this one)"
    )
    env.add_argument("--rounds", type=positive_int, default=None, help="turns of each side with --peer (default 5)")
    env.add_argument("--json", default=None, metavar="PATH", help="write the result document here")
    env.set_defaults(run=cmd_bench_env)

    iflow_bench = targets.add_parser("iflow", help="query speed of the stable vector fields per chart, model, batch")
    iflow_bench.add_argument("--charts", default="s2,se2,se3", help="s2, se2, se3 or all")
    iflow_bench.add_argument("--models", default="all", help="bounded, coupling, mlp or all")
    iflow_bench.add_argument("--batch", default="1,64", help="points per query (default 1,64)")
    iflow_bench.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    iflow_bench.add_argument("--calls", type=positive_int, default=50, help="queries per timed turn (default 50)")
    iflow_bench.add_argument("--rounds", type=positive_int, default=5, help="timed turns per setting (default 5)")
    iflow_bench.add_argument("--json", default=None, metavar="PATH", help="write the result document here")
    iflow_bench.set_defaults(run=cmd_bench_iflow)

    grasp_bench = targets.add_parser("grasp-sampling", help="seconds to sample grasps for one mug from SE(3)-DiF")
    grasp_bench.add_argument("--grasps", default="200", help="grasps per run (default 200)")
    grasp_bench.add_argument("--device", type=torch_device, default=None, help="torch device (default cpu; cuda)")
    grasp_bench.add_argument(
        "--dtypes", default="float32,bfloat16", help="the matrix products' dtypes (default float32,bfloat16)"
    )
    grasp_bench.add_argument("--checkpoint", default=None, help="an mg train grasp-dif checkpoint (default shipped)")
    grasp_bench.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    grasp_bench.add_argument("--rounds", type=positive_int, default=3, help="timed runs per setting (default 3)")
    grasp_bench.add_argument("--json", default=None, metavar="PATH", help="write the result document here")
    grasp_bench.set_defaults(run=cmd_bench_grasp_sampling)

    from training.runner import add_job_arguments, add_runner_arguments

    cep = targets.add_parser("cep", help="CEP control-step time vs particles and steps, next to RMP and APF")
    cep.add_argument("--scenes", default="cage_2", help="scene names, 'all' or JSON paths (default cage_2)")
    cep.add_argument("--particles", default="2,5,10,20,50,100,500,1000,5000")
    cep.add_argument("--steps", default="1,2,3,4,5", help="optimisation steps (default 1,...,5)")
    cep.add_argument("--goal", choices=("position", "pose"), default="position")
    cep.add_argument("--device", type=torch_device, default="cpu", help="torch device of the CEP particles (cpu, cuda)")
    cep.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    cep.add_argument("--states", type=positive_int, default=500, help="recorded states per scene (default 500)")
    cep.add_argument("--repeats", type=positive_int, default=3, help="passes over the states (default 3)")
    cep.add_argument("--ablation", action="store_true", help="also the particles x steps success table (Table 4.6)")
    add_runner_arguments(cep, episodes=10)
    cep.set_defaults(run=cmd_bench_cep)

    train = commands.add_parser("train", help="training: mg train iflow ... or mg train ENV_ID --algo ...")
    trainers = train.add_subparsers(dest="trainer", required=True, action=TrainTargets)
    add_train_agent_parser(trainers)
    iflow = trainers.add_parser("iflow", help="a stable vector field from your demonstrations (.npy / .npz)")
    iflow.add_argument("--demos", required=True, help="a .npy (N, T, ...) or .npz (one array per trajectory)")
    iflow.add_argument(
        "--format", choices=("matrix", "xyzrpy"), default="matrix", help="points or x,y,z,roll,pitch,yaw rows"
    )
    iflow.add_argument("--chart", choices=("s2", "se2", "se3"), required=True, help="the manifold of the points")
    iflow.add_argument(
        "--goal", default="mean-final", help="mean-final (Karcher mean of the last points) or a .npy point"
    )
    iflow.add_argument("--dt", type=positive_float, default=0.01, help="seconds between points (default 0.01)")
    iflow.add_argument("--model", choices=("bounded", "coupling", "mlp"), default="bounded")
    iflow.add_argument("--iterations", type=positive_int, default=3000, help="training iterations (default 3000)")
    iflow.add_argument("--steps", type=positive_int, default=20, help="Euler steps of the bounded flow (default 20)")
    iflow.add_argument("--seed", type=seed_int, default=0)
    iflow.add_argument("--out", required=True, help="the checkpoint to write (.pt)")
    iflow.set_defaults(run=cmd_train_iflow)

    grasp = trainers.add_parser("grasp-dif", help="SE(3)-DiF, the diffusion grasp energy, on the procedural mugs")
    grasp.add_argument("--out", required=True, help="the run's folder: grasp_dif.pt is written there")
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

    evaluate = commands.add_parser("eval", help="experiments")
    experiments = evaluate.add_subparsers(dest="experiment", required=True)
    cage = experiments.add_parser("cage", help="reaching through clutter: CEP, RMP, APF (thesis Tables 4.2, 4.3)")
    cage.add_argument("--methods", default="cep,rmp,apf", help="comma-separated: cep, rmp, apf (default all three)")
    cage.add_argument("--scenes", default="all", help="scene names, 'all' or JSON paths (default all)")
    cage.add_argument("--goal", choices=("position", "pose"), default="position")
    cage.add_argument("--particles", type=positive_int, default=50, help="CEP particles (default 50)")
    cage.add_argument("--steps", type=positive_int, default=1, help="CEP optimisation steps (default 1)")
    cage.add_argument("--optimizer", choices=("cem", "rwr"), default="cem")
    cage.add_argument("--device", type=torch_device, default="cpu", help="torch device of the CEP particles")
    add_runner_arguments(cage, episodes=100)
    cage.set_defaults(run=cmd_eval_cage)

    lasa_s2 = experiments.add_parser("lasa-s2", help="stable vector fields on S² from LASA (thesis Fig. 3.8, 3.9)")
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
    lasa_s2.add_argument("--out", default=None, help="figures and checkpoints (default: the JSON path without .json)")
    add_job_arguments(lasa_s2)
    lasa_s2.set_defaults(run=cmd_eval_lasa_s2)

    lasa_2d = experiments.add_parser("lasa-2d", help="the Euclidean iFlow on planar LASA, SEDS velocity error")
    lasa_2d.add_argument("--shapes", default="all", help="LASA shape names or all (default all 30)")
    lasa_2d.add_argument("--training", choices=("velocity", "density"), default="velocity", help="Alg. 5 or Alg. 4")
    lasa_2d.add_argument(
        "--iterations", type=positive_int, default=600, help="full-batch Adam iterations (default 600)"
    )
    lasa_2d.add_argument("--out", default=None, help="figure and reproductions (default: the JSON path without .json)")
    add_job_arguments(lasa_2d)
    lasa_2d.set_defaults(run=cmd_eval_lasa_2d)

    peg = experiments.add_parser("peg", help="SE(2) peg-in-hole: success against the amount of data (thesis Fig. 3.10)")
    peg.add_argument("--models", default="all", help="se2-bounded, se2-coupling, se2-mlp, config-space or all")
    peg.add_argument(
        "--data-fractions", default="0.01,0.05,0.1,0.25,0.5,1.0", help="shares of the demonstrations to fit on"
    )
    peg.add_argument("--demos", type=positive_int, default=1000, help="RRT-Connect demonstrations (default 1000)")
    peg.add_argument("--iterations", type=positive_int, default=3000, help="training iterations per fit (default 3000)")
    peg.add_argument("--out", default=None, help="figure and checkpoints (default: the JSON path without .json)")
    add_runner_arguments(peg, episodes=100)
    peg.set_defaults(run=cmd_eval_peg)

    pour = experiments.add_parser("pour", help="SE(3) pouring: stable fields against Euler angles (thesis Fig. 3.11)")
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
    pour.add_argument("--out", default=None, help="figures and checkpoints (default: the JSON path without .json)")
    add_runner_arguments(pour, episodes=10)
    pour.set_defaults(run=cmd_eval_pour)

    puck = experiments.add_parser(
        "puck-rl", help="RL through CEP, direct and residual OSC on mg/PuckHit-v0 (thesis Fig. 4.13)"
    )
    puck.add_argument("--policies", default="all", help="direct, residual, cep or all")
    puck.add_argument("--rewards", default="all", help="r1, r2, r3 or all")
    puck.add_argument("--algos", default="ppo,sac", help="ppo, sac, td3, ddpg, torchrl-ppo or all (default ppo,sac)")
    puck.add_argument("--seeds", type=positive_int, default=2, help="training seeds per setting (default 2)")
    puck.add_argument("--timesteps", type=positive_int, default=30000, help="agent steps per run (default 30000)")
    puck.add_argument(
        "--eval-episodes", type=positive_int, default=10, help="deterministic episodes after training (default 10)"
    )
    puck.add_argument("--out", default=None, help="the runs and the figure (default: the JSON path without .json)")
    add_job_arguments(puck)
    puck.set_defaults(run=cmd_eval_puck_rl)

    grasp_eval = experiments.add_parser(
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
    grasp_eval.add_argument("--out", default=None, help="figures and baselines (default runs/grasp, or --json's stem)")
    grasp_eval.add_argument(
        "--baseline-iterations",
        type=positive_int,
        default=10000,
        help="training iterations of each baseline (default 10000)",
    )
    add_job_arguments(grasp_eval)
    grasp_eval.set_defaults(run=cmd_eval_grasp)

    pick_eval = experiments.add_parser(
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
    pick_eval.add_argument("--out", default=None, help="figure and classifier (default runs/pick, or --json's stem)")
    pick_eval.add_argument(
        "--baseline-iterations", type=positive_int, default=10000, help="the classifier's training iterations"
    )
    add_job_arguments(pick_eval)
    pick_eval.set_defaults(run=cmd_eval_pick)

    policy = experiments.add_parser("policy", help="reload an agent trained by mg train and run it")
    policy.add_argument("folder", metavar="DIR", help="the run's folder (mg train's --out)")
    policy.add_argument("--episodes", type=positive_int, default=10, help="episodes (default 10)")
    policy.add_argument("--seed", type=seed_int, default=0, help="seed of the first episode; the next ones count up")
    policy.add_argument("--json", default=None, metavar="PATH", help="write the result document here")
    policy.set_defaults(run=cmd_eval_policy)
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except UsageError as error:
        parser.exit(2, f"{parser.prog}: error: {error}\n")


if __name__ == "__main__":
    main()
