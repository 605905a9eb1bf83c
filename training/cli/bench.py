"""`mg bench env | iflow | grasp-sampling | cep`: the benchmarks' arguments and runs."""

from __future__ import annotations

import argparse
import sys

from mg_envs.errors import UsageError
from training.arguments import positive_int, seed_int, torch_device
from training.cli.eval_grasp import grasp_checkpoint
from training.output_paths import add_json_option


def cmd_bench_env(args: argparse.Namespace) -> None:
    from training.arguments import registered_env_ids
    from training.bench.env import bench_envs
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
    from training.bench.env import DEFAULT_STEPS
    from training.bench.peer import Peer, bench_against_peer, local_versions
    from training.registry import mg_env_ids
    from training.report import report, run_metadata

    python = args.peer_python or sys.executable
    rounds = args.rounds or 5
    steps = args.steps or DEFAULT_STEPS
    with Peer(python, args.peer, args.seed) as peer:  # a bad Python or id is a usage error here
        meta = run_metadata(
            args.seed,
            steps_per_round=steps,
            rounds=rounds,
            versions=local_versions(),
            peer={"env": args.peer, "python": python, "versions": peer.versions},
        )
        rows, envs = bench_against_peer(args.envs or mg_env_ids(), peer, steps, rounds, args.seed)
    report("bench env peer", rows, {**meta, "envs": envs}, args.json)


def cmd_bench_cep(args: argparse.Namespace) -> None:
    from training.arguments import parse_scenes, positive_int_list
    from training.bench.cep import ablation, bench_cep, with_threads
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
        fast_noise=args.fast_noise,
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


def cmd_bench_grasp_sampling(args: argparse.Namespace) -> None:
    from mg_policies.grasp.sampling import MATMUL_DTYPES
    from training.arguments import parse_list, positive_int_list
    from training.bench.grasp import bench_grasp_sampling, cpu_description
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
    from training.bench.iflow import CHARTS, MODELS, bench_iflow
    from training.report import report, run_metadata

    charts = parse_list(args.charts, CHARTS, "charts")
    models = parse_list(args.models, MODELS, "models")
    batches = positive_int_list(args.batch, "--batch")
    meta = run_metadata(None, threads=args.threads, calls=args.calls, rounds=args.rounds, dtype="float32")
    rows = bench_iflow(charts, models, batches, threads=args.threads, calls=args.calls, rounds=args.rounds)
    report("bench iflow", rows, meta, args.json)


def cmd_bench_train(args: argparse.Namespace) -> None:
    from mg_envs.task import task_of
    from training.arguments import positive_int_list, registered_env_ids
    from training.bench.train import bench_train, check_tree
    from training.report import report, run_metadata

    registered_env_ids([args.env_id])
    task = task_of(args.env_id)
    if args.wrapper not in task.wrappers:
        fitting = ", ".join(task.wrappers)
        raise UsageError(f"--wrapper {args.wrapper!r} does not fit {args.env_id}; its wrappers: {fitting}")
    env_counts = positive_int_list(args.envs, "--envs")
    peer = check_tree(args.peer_tree) if args.peer_tree is not None else None
    meta = run_metadata(args.seed, steps=args.steps, rounds=args.rounds, peer_tree=str(peer) if peer else None)
    rows = bench_train(args.env_id, args.wrapper, args.algo, env_counts, args.vectorization, args.steps, args.seed,
                       rounds=args.rounds, peer_tree=peer, peer_vectorization=args.peer_vectorization)  # fmt: skip
    report("bench train", rows, meta, args.json)


def add_bench_train(subparsers) -> None:
    """`mg bench train`."""
    from training.train.run_config import VECTORIZATIONS

    train = subparsers.add_parser(
        "train", help="agent steps/s of whole training and of the envs alone, per number of envs, vs another tree"
    )
    train.add_argument("env_id", help="a registered id, e.g. mg/PuckHit-v0")
    train.add_argument("--wrapper", required=True, help="the structured policy the agent acts through, e.g. cep")
    train.add_argument("--algo", choices=("ppo", "sac", "td3", "ddpg"), required=True)
    train.add_argument("--envs", default="1,4,16", help="numbers of envs, comma-separated (default 1,4,16)")
    train.add_argument("--vectorization", choices=VECTORIZATIONS, default="batched",
                       help="this tree's (default batched)")  # fmt: skip
    train.add_argument("--steps", type=positive_int, default=2000, help="agent steps per measurement (default 2000)")
    train.add_argument("--rounds", type=positive_int, default=1, help="measurements per tree and number of envs")
    train.add_argument("--peer-tree", default=None, help="another checkout of mg to time side by side (same Python)")
    train.add_argument("--peer-vectorization", choices=VECTORIZATIONS, default="subprocess",
                       help="the peer tree's (default subprocess: a tree before batching has only it)")  # fmt: skip
    train.add_argument("--seed", type=seed_int, default=0)
    add_json_option(train)
    train.set_defaults(run=cmd_bench_train)


def add_bench_env(subparsers) -> None:
    """`mg bench env`."""
    env = subparsers.add_parser("env", help="env steps/s with random actions vs raw mj_step/s of the same model")
    env.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help="env steps per env (default 2000, and 3 for the envs whose every step is a whole episode), "
        "per round with --peer (default 2000)",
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
    add_json_option(env)
    env.set_defaults(run=cmd_bench_env)


def add_bench_iflow(subparsers) -> None:
    """`mg bench iflow`."""
    iflow_bench = subparsers.add_parser("iflow", help="query speed of the stable vector fields per chart, model, batch")
    iflow_bench.add_argument("--charts", default="s2,se2,se3", help="s2, se2, se3 or all")
    iflow_bench.add_argument(
        "--models", default="all", help="bounded, bounded-compiled, bounded-numpy (SE(3) only), coupling, mlp or all"
    )
    iflow_bench.add_argument("--batch", default="1,64", help="points per query (default 1,64)")
    iflow_bench.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    iflow_bench.add_argument("--calls", type=positive_int, default=50, help="queries per timed turn (default 50)")
    iflow_bench.add_argument("--rounds", type=positive_int, default=5, help="timed turns per setting (default 5)")
    add_json_option(iflow_bench)
    iflow_bench.set_defaults(run=cmd_bench_iflow)


def add_bench_grasp_sampling(subparsers) -> None:
    """`mg bench grasp-sampling`."""
    grasp_bench = subparsers.add_parser("grasp-sampling", help="seconds to sample grasps for one mug from SE(3)-DiF")
    grasp_bench.add_argument("--grasps", default="200", help="grasps per run (default 200)")
    grasp_bench.add_argument("--device", type=torch_device, default=None, help="torch device (default cpu; cuda)")
    grasp_bench.add_argument(
        "--dtypes", default="float32,bfloat16", help="the matrix products' dtypes (default float32,bfloat16)"
    )
    grasp_bench.add_argument("--checkpoint", default=None, help="an mg train grasp-dif checkpoint (default shipped)")
    grasp_bench.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    grasp_bench.add_argument("--rounds", type=positive_int, default=3, help="timed runs per setting (default 3)")
    add_json_option(grasp_bench)
    grasp_bench.set_defaults(run=cmd_bench_grasp_sampling)


def add_bench_cep(subparsers) -> None:
    """`mg bench cep`."""
    from training.runner import add_runner_arguments

    cep = subparsers.add_parser("cep", help="CEP control-step time vs particles and steps, next to RMP and APF")
    cep.add_argument("--scenes", default="cage_2", help="scene names, 'all' or JSON paths (default cage_2)")
    cep.add_argument("--particles", default="2,5,10,20,50,100,500,1000,5000")
    cep.add_argument("--steps", default="1,2,3,4,5", help="optimisation steps (default 1,...,5)")
    cep.add_argument("--goal", choices=("position", "pose"), default="position")
    cep.add_argument("--device", type=torch_device, default="cpu", help="torch device of the CEP particles (cpu, cuda)")
    cep.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads (default 1)")
    cep.add_argument("--states", type=positive_int, default=500, help="recorded states per scene (default 500)")
    cep.add_argument("--repeats", type=positive_int, default=3, help="passes over the states (default 3)")
    cep.add_argument("--fast-noise", action="store_true", help="also CEP with float32 noise draws (fast_noise)")
    cep.add_argument("--ablation", action="store_true", help="also the particles x steps success table (Table 4.6)")
    add_runner_arguments(cep, episodes=10)
    cep.set_defaults(run=cmd_bench_cep)
