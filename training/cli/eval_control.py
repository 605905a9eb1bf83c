"""`mg eval cage | puck-rl | rl | policy`: the control and RL experiments' arguments and runs."""

from __future__ import annotations

import argparse

from mg_envs.errors import UsageError
from training.arguments import TRUST_HELP, positive_int, seed_int, torch_device
from training.output_paths import add_json_option, output_folder, results_folder


def cmd_eval_cage(args: argparse.Namespace) -> None:
    from pathlib import Path

    from training.arguments import parse_list, parse_scenes
    from training.experiments.cage import POLICIES, evaluate_cage, plot_successes
    from training.report import report, run_metadata
    from training.runner import runner_kwargs

    methods = parse_list(args.methods, tuple(POLICIES), "methods")
    cep_options = {"particles": args.particles, "steps": args.steps, "method": args.optimizer, "device": args.device}
    if args.fast_noise:
        cep_options["fast_noise"] = True
    meta = run_metadata(args.seed, episodes=args.episodes, cep=cep_options)
    rows, _ = evaluate_cage(
        methods, parse_scenes(args.scenes), args.goal, args.episodes, args.seed, cep_options, **runner_kwargs(args)
    )
    report("eval cage", rows, meta, args.json)
    if args.json:
        figure = Path(args.json).with_suffix(".png")
        plot_successes(rows, figure)
        print(f"wrote {figure}")


def cmd_eval_puck_rl(args: argparse.Namespace) -> None:
    from training.arguments import parse_list
    from training.experiments.puck_rl import POLICIES, REWARDS, plot_puck_rl, puck_rl_runs, train_and_evaluate
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs
    from training.train.run_config import ALGOS

    policies = parse_list(args.policies, tuple(POLICIES), "policies")
    rewards = parse_list(args.rewards, REWARDS, "rewards")
    algos = parse_list(args.algos, ALGOS, "algos")
    out = results_folder(args.out, args.json, "runs/puck_rl")
    runs = puck_rl_runs(policies, rewards, algos, args.seeds, args.timesteps, args.seed, out, args.eval_episodes)
    meta = run_metadata(args.seed, seeds=args.seeds, timesteps=args.timesteps, eval_episodes=args.eval_episodes,
                        out=str(out))  # fmt: skip
    rows = run_jobs(train_and_evaluate, runs, desc="eval puck-rl", unit="run", **runner_kwargs(args))
    out.mkdir(parents=True, exist_ok=True)
    plot_puck_rl(runs, out / "puck_rl.png")
    report("eval puck-rl", rows, meta, args.json)
    print(f"wrote {out}/puck_rl.png and one mg train run per row in {out}/ (mg eval policy reloads each)")


def cmd_eval_rl(args: argparse.Namespace) -> None:
    from training.arguments import parse_list
    from training.experiments.rl import TASKS, plot_rl, prepare_task, rl_jobs, train_and_evaluate
    from training.report import report, run_metadata
    from training.runner import run_jobs, runner_kwargs

    rows = parse_list(args.rows, TASKS[args.task].rows(), "rows")
    out = results_folder(args.out, args.json, f"runs/rl_{args.task}")
    jobs = rl_jobs(args.task, rows, args.seeds, args.timesteps, args.seed, out, args.eval_episodes, args.eval_seed)
    meta = run_metadata(args.seed, task=args.task, seeds=args.seeds, timesteps=args.timesteps,
                        eval_episodes=args.eval_episodes, eval_seed=args.eval_seed, out=str(out))  # fmt: skip
    prepare_task(args.task, out, rows)
    results = run_jobs(train_and_evaluate, jobs, desc=f"eval rl {args.task}", unit="row", **runner_kwargs(args))
    out.mkdir(parents=True, exist_ok=True)
    plot_rl(jobs, results, out / f"rl_{args.task}.png")
    report(f"eval rl {args.task}", results, meta, args.json)
    print(f"wrote {out}/rl_{args.task}.png and one mg train run per learned row and seed in {out}/")


def cmd_eval_policy(args: argparse.Namespace) -> None:
    from training.agents import agent_folder
    from training.experiments.policy import eval_policy
    from training.report import report, run_metadata

    if (args.folder is None) == (args.agent is None):
        raise UsageError("mg eval policy takes a run's folder DIR or --agent NAME (one of them)")
    if args.agent is not None and args.trust_run_folder:
        raise UsageError("--trust-run-folder is for run folders; a shipped --agent is read as it is")
    folder = agent_folder(args.agent) if args.agent is not None else args.folder
    meta = run_metadata(args.seed, run=str(args.folder or f"agent {args.agent}"), episodes=args.episodes)
    config, rows = eval_policy(
        folder, args.episodes, args.seed, trust=args.trust_run_folder, acting_only=args.agent is not None
    )
    report(
        "eval policy", rows, {**meta, "env": config.env_id, "algo": config.algo, "wrapper": config.wrapper}, args.json
    )
    successes = sum(row["success"] for row in rows)
    collisions = sum(row["collision"] for row in rows)
    mean_return = sum(row["return"] for row in rows) / len(rows)
    print(f"{successes}/{len(rows)} successes, {collisions} with a collision, mean return {mean_return:.2f}")


def add_eval_cage(subparsers) -> None:
    """`mg eval cage`."""
    from training.runner import add_runner_arguments

    cage = subparsers.add_parser("cage", help="reaching through clutter: CEP, RMP, APF (thesis Tables 4.2, 4.3)")
    cage.add_argument("--methods", default="cep,rmp,apf", help="comma-separated: cep, rmp, apf (default all three)")
    cage.add_argument("--scenes", default="all", help="scene names, 'all' or JSON paths (default all)")
    cage.add_argument("--goal", choices=("position", "pose"), default="position")
    cage.add_argument("--particles", type=positive_int, default=50, help="CEP particles (default 50)")
    cage.add_argument("--steps", type=positive_int, default=1, help="CEP optimisation steps (default 1)")
    cage.add_argument("--optimizer", choices=("cem", "rwr"), default="cem")
    cage.add_argument("--device", type=torch_device, default="cpu", help="torch device of the CEP particles")
    cage.add_argument("--fast-noise", action="store_true", help="CEP's noise drawn in float32 (faster, other draws)")
    add_runner_arguments(cage, episodes=100)
    cage.set_defaults(run=cmd_eval_cage)


def add_training_budget_arguments(parser, seeds: int, timesteps: int, eval_episodes: int) -> None:
    """The options of the experiments made of `mg train` runs: seeds, budget, evaluation, folder."""
    parser.add_argument("--seeds", type=positive_int, default=seeds, help=f"training seeds per row (default {seeds})")
    parser.add_argument(
        "--timesteps", type=positive_int, default=timesteps, help=f"agent steps per run (default {timesteps})"
    )
    parser.add_argument(
        "--eval-episodes",
        type=positive_int,
        default=eval_episodes,
        help=f"deterministic episodes after training (default {eval_episodes})",
    )
    parser.add_argument(
        "--out", type=output_folder, default=None, help="the runs and the figure (default: the JSON path without .json)"
    )


def add_eval_puck_rl(subparsers) -> None:
    """`mg eval puck-rl`."""
    from training.runner import add_job_arguments

    puck = subparsers.add_parser(
        "puck-rl", help="RL through CEP, direct and residual OSC on mg/PuckHit-v0 (thesis Fig. 4.13)"
    )
    puck.add_argument("--policies", default="all", help="direct, residual, cep or all")
    puck.add_argument("--rewards", default="all", help="r1, r2, r3 or all")
    puck.add_argument("--algos", default="ppo,sac", help="ppo, sac, td3, ddpg, torchrl-ppo or all (default ppo,sac)")
    add_training_budget_arguments(puck, seeds=2, timesteps=30000, eval_episodes=10)
    add_job_arguments(puck)
    puck.set_defaults(run=cmd_eval_puck_rl)


def add_eval_rl(subparsers) -> None:
    """`mg eval rl`."""
    from training.experiments.rl import EVAL_SEED, TASKS
    from training.runner import add_job_arguments

    rl = subparsers.add_parser(
        "rl", help="agents trained through a structured policy against its untrained self, an expert, a direct agent"
    )
    rl.add_argument("--task", choices=tuple(TASKS), required=True, help="the table (docs/results/rl.md)")
    rl.add_argument("--rows", default="all", help="the task's rows, comma-separated, or all (see docs/results/rl.md)")
    add_training_budget_arguments(rl, seeds=3, timesteps=40000, eval_episodes=50)
    rl.add_argument(
        "--eval-seed", type=seed_int, default=EVAL_SEED, help=f"seed of the first held-out start (default {EVAL_SEED})"
    )
    add_job_arguments(rl)
    rl.set_defaults(run=cmd_eval_rl)


def add_eval_policy(subparsers) -> None:
    """`mg eval policy DIR | --agent NAME`."""
    from training.agents import shipped_agents

    policy = subparsers.add_parser("policy", help="reload an agent trained by mg train, or a shipped one, and run it")
    policy.add_argument("folder", metavar="DIR", nargs="?", help="the run's folder (mg train's --out)")
    names = ", ".join(shipped_agents()) or "none yet"
    policy.add_argument(
        "--agent", metavar="NAME", help=f"a shipped agent instead ({names}); --seed 20000: its table's held-out starts"
    )
    policy.add_argument("--episodes", type=positive_int, default=10, help="episodes (default 10)")
    policy.add_argument("--seed", type=seed_int, default=0, help="seed of the first episode; the next ones count up")
    add_json_option(policy)
    policy.add_argument("--trust-run-folder", action="store_true", help=TRUST_HELP)
    policy.set_defaults(run=cmd_eval_policy)
