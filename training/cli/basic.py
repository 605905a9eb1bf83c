"""`mg list`, `mg demo` and `mg record`: the commands that need no experiment."""

from __future__ import annotations

import argparse

from training.arguments import positive_int, seed_int
from training.output_paths import output_file, output_folder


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


def add_list(commands) -> None:
    """`mg list`."""
    commands.add_parser("list", help="print the registered mg/ environment ids").set_defaults(run=cmd_list)


def add_demo(commands) -> None:
    """`mg demo`."""
    demo = commands.add_parser("demo", help="run the main demo and write its outputs")
    demo.add_argument("--out", type=output_folder, default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--seed", type=seed_int, default=0)
    demo.set_defaults(run=cmd_demo)


def add_record(commands) -> None:
    """`mg record ENV_ID`."""
    rec = commands.add_parser("record", help="render one episode of a policy to a GIF and a PNG strip")
    rec.add_argument("env_id", help="a registered id, e.g. mg/CageReach-v0 (see mg list)")
    rec.add_argument(
        "--policy",
        default="random",
        help="cep, rmp, apf, random, hold or a module:function factory (imports and runs your code; default random)",
    )
    rec.add_argument("--env-kwargs", default="{}", help='env arguments as JSON, e.g. \'{"scene": "cage_2"}\'')
    rec.add_argument("--policy-kwargs", default="{}", help="policy arguments as JSON, e.g. '{\"particles\": 500}'")
    rec.add_argument("--seed", type=seed_int, default=0)
    rec.add_argument("--steps", type=positive_int, default=1000, help="most env steps (default 1000)")
    rec.add_argument("--every", type=positive_int, default=10, help="env steps per GIF frame (default 10)")
    rec.add_argument("--size", type=positive_int, default=400, help="image width and height (default 400)")
    rec.add_argument(
        "--out",
        type=output_file,
        default="runs/record.gif",
        help="the GIF (default runs/record.gif); a PNG goes beside",
    )
    rec.set_defaults(run=cmd_record)
