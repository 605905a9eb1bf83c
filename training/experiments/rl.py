"""`mg eval rl --task cage | peg | pick`: agents that learn through a structured policy, against the
untrained structured policy, a non-learned expert and a direct agent, on starts never trained on.

A task (`TASKS`) is an env and its rows. A *learned* row is one `mg train` run per training
seed (`training.train.agent`, in `OUT/<row>-s<seed>`, reused when it is there and continued
when it did fewer timesteps than asked), every learned row with the same budget in agent steps;
a *fixed* row is a policy that needs no training: the structured policy's zero action through
the same wrapper (the untrained structured policy) or one of the task's controllers. A task may
need a file made once before its rows run (`prepare_task`: the peg's field, fitted to its
demonstrations in `OUT/peg_field.pt`); its rows name it by `OutFile`. Every row
then runs `eval_episodes` deterministic episodes from the same held-out starts (seeds
`eval_seed + i`, default `EVAL_SEED`; training resets are seeded from the run's seed and its
envs', 0-99, and the wrappers' tuning used starts 10000-10019, docs/results/rl.md).

Success is the env's success at the episode's end (for the cage: the flange within 1 cm of the
target when the time runs out, so reaching and staying there). Rows: `{"task", "row", "wrapper",
"algo", "her", "seed", "timesteps", "wall_s", "success", "collisions_in_eval",
"safety_violations_in_training", "eval_episodes", "eval_seed"}`; a fixed row has no algo, seed, timesteps or
training. The figure (`rl_<task>.png`): per learned row, the training success rate, return and
accumulated safety violations (episodes with a robot collision) against agent steps, mean over
seeds with the min-max band, and each row's held-out success as bars.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from training.train.agent import train_or_continue
from training.train.epoch_log import read_progress
from training.train.run_config import RunConfig

EVAL_SEED = 20000

# SAC (SB3's defaults but) starting at the structured policy's own action (`prior_start`) and
# exploring with state-dependent noise (gSDE, std e^-2 at the start): the tuning is described on
# docs/results/rl.md
SAC_FROM_PRIOR = {"prior_start": True, "use_sde": True, "policy_kwargs": {"log_std_init": -2}}
# the cage's agents learn at 1e-4 (SB3's 3e-4 lost the prior on one seed of three) and scale the
# target metric within 1/3 to 3 (at 10x a random offset took the arm into the cage in 2 of 84
# episodes, at 3x in none of 60)
CAGE_SAC = {**SAC_FROM_PRIOR, "learning_rate": 1e-4}
CAGE_CEP = {"offset_range": 0.3, "offset_fade": 0.1, "max_metric_scale": 3.0}


@dataclass(frozen=True)
class OutFile:
    """A row's argument that is the path of a file its task makes in the experiment's folder."""

    name: str


# the peg with its wall moved by up to 3 cm and turned by up to 5 degrees per episode: the field
# fitted to the unmoved wall's demonstrations misses the hole unless the agent moves its goal
PEG_LAYOUT = {"wall_shift": 0.03, "wall_turn": math.radians(5)}
PEG_FIELD = OutFile("peg_field.pt")
PEG_FIELD_DEMOS, PEG_FIELD_ITERATIONS = 100, 3000  # the 10 % column of `mg eval peg`: 100 % success
# offsets up to 10 cm and 0.15 rad: the 5 cm of `mg eval peg`'s example cannot hold the peg back
# from the wall (it reaches 4.8 cm past the face), so an agent's only way out of a collision was
# to find the hole at once; eight gradient steps per vector step (one per agent step)
PEG_IFLOW = {"checkpoint": PEG_FIELD, "inner_steps": 10, "max_offset": 0.1, "max_angle": 0.15}
PEG_SAC = {**SAC_FROM_PRIOR, "gradient_steps": 8}

# the pick is one step per episode (a contextual bandit): SAC learns from its 100th pick, and
# 25 planner trajectories as in `mg eval pick`'s joint-dif row
PICK_COST = {"particles": 25}
PICK_SAC = {**SAC_FROM_PRIOR, "learning_starts": 100}


def make_peg_field(out: Path) -> None:
    """The bounded SE(2) field fitted to the first 100 RRT-Connect demonstrations (seed 0) of
    the unmoved wall, saved as `OUT/peg_field.pt` unless it is there."""
    from mg_envs.se2_peg.demos import peg_demonstrations
    from training.experiments.peg import fit_peg_field

    path = out / PEG_FIELD.name
    if not path.exists():
        print(f"fitting the peg's field to {PEG_FIELD_DEMOS} demonstrations into {path}")
        out.mkdir(parents=True, exist_ok=True)
        demos = peg_demonstrations(PEG_FIELD_DEMOS, seed=0)
        fit_peg_field("se2-bounded", demos, PEG_FIELD_ITERATIONS, seed=0, checkpoint=path)


@dataclass(frozen=True)
class LearnedRow:
    name: str
    wrapper: str
    algo: str
    her: bool = False
    wrapper_kwargs: dict = field(default_factory=dict)
    hyperparameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FixedRow:
    """A policy without training: the zero action through `wrapper`, or the task's `policy`."""

    name: str
    wrapper: str = "none"
    wrapper_kwargs: dict = field(default_factory=dict)
    policy: str | None = None  # a name of the task's declared policies (`mg_envs.task.Task.policies`)
    policy_kwargs: dict = field(default_factory=dict)  # the policy factory's arguments


@dataclass(frozen=True)
class RLTask:
    env_id: str
    env_kwargs: dict
    learned: tuple[LearnedRow, ...]
    fixed: tuple[FixedRow, ...]
    envs: int = 8  # envs per training run, batched (`--vectorization batched`) unless `batched` is False
    prepare: Callable[[Path], None] | None = None  # makes the task's `OutFile`s in the folder
    batched: bool = True  # False: one process per env (a wrapper without a batched form, slow steps)
    epoch_steps: int = 2500  # agent steps per row of a run's learning curves

    def rows(self) -> tuple[str, ...]:
        return tuple(row.name for row in (*self.fixed, *self.learned))


TASKS = {
    "cage": RLTask(
        env_id="mg/CageReach-v0",
        env_kwargs={"scene": "cage_2", "max_episode_steps": 2500},  # 10 s: CEP reaches in ~2 s or not at all
        learned=(
            LearnedRow("cep-sac", "cep", "sac", False, CAGE_CEP, CAGE_SAC),
            LearnedRow("cep-sac-her", "cep", "sac", True, CAGE_CEP, CAGE_SAC),
            LearnedRow("direct-sac", "none", "sac", False, {}, CAGE_SAC),
        ),
        fixed=(
            FixedRow("cep-untrained", "cep", CAGE_CEP),
            FixedRow("cep", policy="cep"),
            FixedRow("rmp", policy="rmp"),
        ),
    ),
    "peg": RLTask(
        env_id="mg/SE2Peg-v0",
        env_kwargs=PEG_LAYOUT,
        learned=(
            LearnedRow("iflow-sac", "iflow-goal", "sac", False, PEG_IFLOW, PEG_SAC),
            LearnedRow("iflow-sac-her", "iflow-goal", "sac", True, PEG_IFLOW, PEG_SAC),
            LearnedRow("direct-sac", "none", "sac", False, {}, PEG_SAC),
        ),
        fixed=(
            FixedRow("iflow-untrained", "iflow-goal", PEG_IFLOW),
            # the expert told where the hole is: the same field towards the moved wall's goal
            FixedRow("field-at-hole", policy="field", policy_kwargs={"checkpoint": PEG_FIELD}),
        ),
        prepare=make_peg_field,
    ),
    # the hard level of the picking benchmark: the agent sets the joint planner's cost per layout
    "pick": RLTask(
        env_id="mg/PickClutter-v0",
        env_kwargs={"level": "hard"},
        learned=(LearnedRow("grasp-cost-sac", "grasp-cost", "sac", False, PICK_COST, PICK_SAC),),
        fixed=(
            FixedRow("grasp-cost-untrained", "grasp-cost", PICK_COST),  # joint-dif with its fixed weights
            FixedRow("decoupled", policy="decoupled"),
        ),
        envs=1,  # a pick plans for 2-3 s on one core; the table's runs share the cores instead
        batched=False,
        epoch_steps=50,
    ),
}


def in_folder(kwargs: dict, out: str | Path) -> dict:
    """`kwargs` with each `OutFile` replaced by its path in the experiment's folder `out`."""
    return {key: str(Path(out) / value.name) if isinstance(value, OutFile) else value for key, value in kwargs.items()}


def prepare_task(task: str, out: Path, rows: list[str]) -> None:
    """Make the files the task's chosen `rows` need in `out` (once: kept for the next runs);
    nothing when none of them names an `OutFile`."""
    spec = TASKS[task]
    arguments = [row.wrapper_kwargs for row in (*spec.fixed, *spec.learned) if row.name in rows]
    arguments += [row.policy_kwargs for row in spec.fixed if row.name in rows]
    if spec.prepare is not None and any(isinstance(v, OutFile) for kwargs in arguments for v in kwargs.values()):
        spec.prepare(out)


@dataclass(frozen=True)
class RLJob:
    """One row of the table: a learned row's run of one seed, or a fixed row's evaluation."""

    task: str
    row: str
    seed: int | None
    timesteps: int
    out: str
    eval_episodes: int
    eval_seed: int = EVAL_SEED


def rl_jobs(
    task: str, rows: list[str], seeds: int, timesteps: int, seed: int, out: Path, eval_episodes: int,
    eval_seed: int = EVAL_SEED,
) -> list[RLJob]:  # fmt: skip
    spec = TASKS[task]
    evaluation = {"out": str(out), "eval_episodes": eval_episodes, "eval_seed": eval_seed}
    jobs = [RLJob(task, row.name, None, 0, **evaluation) for row in spec.fixed if row.name in rows]
    for row in spec.learned:
        if row.name in rows:
            jobs += [RLJob(task, row.name, seed + k, timesteps, **evaluation) for k in range(seeds)]
    return jobs


def run_config(job: RLJob) -> RunConfig:
    spec = TASKS[job.task]
    row = next(row for row in spec.learned if row.name == job.row)
    return RunConfig(
        env_id=spec.env_id,
        algo=row.algo,
        wrapper=row.wrapper,
        env_kwargs=dict(spec.env_kwargs),
        wrapper_kwargs=in_folder(row.wrapper_kwargs, job.out),
        hyperparameters=json.loads(json.dumps(row.hyperparameters)),
        timesteps=job.timesteps,
        seed=job.seed,
        envs=spec.envs,
        epoch_steps=spec.epoch_steps,
        vectorization="batched" if row.wrapper != "none" and spec.batched else "subprocess",
        her=row.her,
    )


def run_folder(job: RLJob) -> Path:
    return Path(job.out) / f"{job.row}-s{job.seed}"


def train_and_evaluate(job: RLJob) -> dict[str, Any]:
    """One row (module docstring): a learned row trained (or reused, or continued) then
    evaluated; a fixed row evaluated."""
    from training.experiments.policy import eval_policy

    spec = TASKS[job.task]
    base = {"task": job.task, "row": job.row, "eval_episodes": job.eval_episodes, "eval_seed": job.eval_seed}
    fixed = next((row for row in spec.fixed if row.name == job.row), None)
    if fixed is not None:
        episodes = fixed_row_episodes(spec, fixed, job.eval_episodes, job.eval_seed, Path(job.out))
        return {**base, "wrapper": fixed.wrapper, "algo": None, "her": False, "seed": None, "timesteps": 0,
                "wall_s": 0.0, **_outcomes(episodes), "safety_violations_in_training": None}  # fmt: skip
    folder, config = run_folder(job), run_config(job)
    last = train_or_continue(config, folder)
    _, episodes = eval_policy(folder, job.eval_episodes, job.eval_seed, progress=False)
    return {
        **base,
        "wrapper": config.wrapper,
        "algo": config.algo,
        "her": config.her,
        "seed": job.seed,
        "timesteps": int(last["timesteps"]),
        "wall_s": float(last["wall_s"]),
        **_outcomes(episodes),
        "safety_violations_in_training": int(last["collisions_total"]),
    }


def _outcomes(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "success": float(np.mean([row["success"] for row in episodes])),
        "collisions_in_eval": int(sum(row["collision"] for row in episodes)),
    }


def fixed_row_episodes(spec: RLTask, row: FixedRow, episodes: int, eval_seed: int, out: Path) -> list[dict[str, Any]]:
    """The fixed row's deterministic episodes from the held-out starts, measured as
    `mg eval policy` measures a trained agent (`training.experiments.policy.policy_episodes`)."""
    from training.experiments.policy import policy_episodes
    from training.policies import policy_path
    from training.runner import resolve_policy
    from training.train.run_config import make_env

    # a run's configuration for make_env, which reads its env and wrapper (no algorithm)
    config = RunConfig(env_id=spec.env_id, algo="sac", wrapper=row.wrapper, env_kwargs=dict(spec.env_kwargs),
                       wrapper_kwargs=in_folder(row.wrapper_kwargs, out))  # fmt: skip
    env = make_env(config, flatten=False)  # the controllers read the Dict observation
    factory = resolve_policy(policy_path(spec.env_id, row.policy or "hold"))
    policy_kwargs = in_folder(row.policy_kwargs, out)
    try:
        seeds = [eval_seed + i for i in range(episodes)]
        return policy_episodes(env, lambda seed: factory(env, seed, **policy_kwargs), seeds, gamma=0.99, progress=False)
    finally:
        env.close()


def _curves(series: list[list[dict[str, Any]]], key: str) -> tuple[np.ndarray, np.ndarray]:
    """(agent steps, (epochs, seeds) values of `key`) of a learned row's runs' progress rows,
    cut to the shortest run."""
    length = min(len(rows) for rows in series)
    steps = np.array([series[0][i]["timesteps"] for i in range(length)])
    return steps, np.array([[rows[i][key] for rows in series] for i in range(length)], dtype=float)


def plot_rl(jobs: list[RLJob], results: list[dict[str, Any]], path: Path) -> None:
    """Training success, return and accumulated safety violations of each learned row against
    agent steps (mean over seeds, min-max band), and every row's held-out success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    learned = list(dict.fromkeys(job.row for job in jobs if job.seed is not None))
    figure, axes = plt.subplots(1, 4, figsize=(17, 3.6))
    for row in learned:
        series = [read_progress(run_folder(job) / "progress.csv") for job in jobs if job.row == row]
        for axis, key in zip(axes[:3], ("success_rate", "return_mean", "collisions_total")):
            steps, values = _curves(series, key)
            line = axis.plot(steps, values.mean(1), label=row)[0]
            axis.fill_between(steps, values.min(1), values.max(1), color=line.get_color(), alpha=0.2)
    for axis, title in zip(axes[:3], ("training success (stochastic)", "training return", "safety violations (sum)")):
        axis.set_title(title)
        axis.set_xlabel("agent steps")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    names = list(dict.fromkeys(result["row"] for result in results))
    per_row = [[result["success"] for result in results if result["row"] == name] for name in names]
    axes[3].bar(range(len(names)), [np.mean(values) for values in per_row], color="tab:gray", alpha=0.6)
    for i, values in enumerate(per_row):
        axes[3].scatter([i] * len(values), values, color="black", s=12, zorder=3)
    axes[3].set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    axes[3].set_ylim(0, 1.05)
    axes[3].set_title("held-out success (each seed a dot)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
