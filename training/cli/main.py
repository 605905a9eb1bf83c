"""The `mg` command line: `build_parser` assembles the command groups, each a module of this
package that owns its arguments and its runs (`basic`, `bench`, `train`, `eval_control`,
`eval_fields`, `eval_grasp`)."""

from __future__ import annotations

import argparse

from mg_envs.errors import CheckpointError, SceneError, UsageError
from training.cli import basic, bench, eval_control, eval_fields, eval_grasp, train
from training.cli.parser import CommandParser, TrainTargets


def build_parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="mg", description="mg: robot motion-generation environments and structured policies")
    commands = parser.add_subparsers(dest="command", required=True)
    basic.add_list(commands)
    basic.add_demo(commands)
    basic.add_record(commands)

    targets = commands.add_parser("bench", help="benchmarks").add_subparsers(dest="target", required=True)
    bench.add_bench_env(targets)
    bench.add_bench_iflow(targets)
    bench.add_bench_grasp_sampling(targets)
    bench.add_bench_cep(targets)
    bench.add_bench_train(targets)

    train_parser = commands.add_parser("train", help="training: mg train iflow ... or mg train ENV_ID --algo ...")
    trainers = train_parser.add_subparsers(dest="trainer", required=True, action=TrainTargets)
    train.add_train_agent(trainers)
    train.add_train_iflow(trainers)
    train.add_train_grasp_dif(trainers)

    experiments = commands.add_parser("eval", help="experiments").add_subparsers(dest="experiment", required=True)
    eval_control.add_eval_cage(experiments)
    eval_fields.add_eval_lasa_s2(experiments)
    eval_fields.add_eval_lasa_2d(experiments)
    eval_fields.add_eval_peg(experiments)
    eval_fields.add_eval_pour(experiments)
    eval_fields.add_eval_demos(experiments)
    eval_control.add_eval_puck_rl(experiments)
    eval_control.add_eval_rl(experiments)
    eval_grasp.add_eval_grasp(experiments)
    eval_grasp.add_eval_pick(experiments)
    eval_control.add_eval_policy(experiments)
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.run(args)
    except (UsageError, CheckpointError, SceneError) as error:  # a bad argument, file or scene
        parser.exit(2, f"{parser.prog}: error: {error}\n")


if __name__ == "__main__":
    main()
