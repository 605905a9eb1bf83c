"""Seeded episode runner behind every `mg eval`: one `EpisodeJob` in, one result row out.

An `EpisodeJob` names everything an episode depends on (env id and kwargs, policy factory and
kwargs, seed, step limit), so it is picklable and runs the same in this process, in a process
pool or on a Ray cluster: `run_episodes(jobs, workers=..., backend=...)` returns the rows in
the order of `jobs` whatever the backend and completion order.

Policy factory contract
-----------------------
`EpisodeJob.policy` is the import path `"module:function"` of a factory

    factory(env, seed: int, **policy_kwargs) -> policy

called once per episode, after `gymnasium.make` and before `env.reset(seed=seed)`, with the
episode seed (use it for any randomness of the policy, e.g. `np.random.default_rng(seed)` or
`torch.Generator().manual_seed(seed)`). The policy is a callable `policy(obs) -> action`; if it
has a `reset()` method, the runner calls it right after `env.reset`. The factory must be
importable by that path in a fresh interpreter (worker processes are spawned, Ray workers
import it too): a module-level function of an installed module, not a lambda or a function
of `__main__`. `training.scripted` has baselines (`hold_still`, `random_actions`).

Result row
----------
`{**job.tags, "seed", "success", *env.failure_flags, "steps", "time_to_goal_s", "return"}`:
`success` and each of the env's failure flags (its `failure_flags` attribute, e.g. CageReach's
`collision` and `diverged`; none for an env without it) are whether `info[...]` was ever true
(at reset or after a step); `steps` the env steps taken; `time_to_goal_s` the sim time (steps x `control_dt`) of the
first success, 0.0 if already at the goal at reset, None if never; `return` the sum of rewards.
An episode ends at termination, truncation (the env's registered time limit), `max_steps`, or,
with `stop_on_success`, the first success.

Each episode runs with one torch CPU thread (`torch.set_num_threads(1)`), so `workers`
episodes use `workers` cores; in-process runs restore the caller's thread count afterwards.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import math
import multiprocessing
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

from tqdm import tqdm

from mg_envs.errors import UsageError
from training.arguments import positive_int, seed_int
from training.output_paths import add_json_option

BACKENDS = ("process", "ray")
RESULT_KEYS = ("seed", "success", "steps", "time_to_goal_s", "return")
SUMMARY_KEYS = ("episodes", "success", "collide", "mean_time_to_goal_s")


class PolicyPathError(UsageError):
    """An `EpisodeJob.policy` that does not name an importable callable (on the command line,
    a usage error)."""


@dataclass
class EpisodeJob:
    """One seeded episode: env, policy factory, seed, limits and labels for the result row."""

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    policy: str = "training.scripted:hold_still"
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    max_steps: int | None = None  # None: the env's registered limit
    stop_on_success: bool = True
    tags: dict[str, Any] = field(default_factory=dict)  # copied into the row, e.g. method/scene/goal

    def __post_init__(self) -> None:
        clash = sorted(set(self.tags) & set(RESULT_KEYS))
        if clash:
            raise ValueError(f"tags {clash} would be overwritten by the result columns {list(RESULT_KEYS)}")
        if self.max_steps is not None and self.max_steps < 0:
            raise ValueError(f"max_steps must be >= 0 or None, got {self.max_steps}")


def resolve_policy(path: str) -> Callable[..., Any]:
    """The factory named by `"module:function"` (dots after the colon walk attributes)."""
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise PolicyPathError(f"policy {path!r} is not a 'module:function' path (e.g. 'training.scripted:hold_still')")
    try:
        target: Any = importlib.import_module(module_name)
    except ImportError as error:
        raise PolicyPathError(f"policy {path!r}: cannot import module {module_name!r} ({error})") from error
    for part in attr.split("."):
        try:
            target = getattr(target, part)
        except AttributeError:
            raise PolicyPathError(f"policy {path!r}: module {module_name!r} has no attribute {attr!r}") from None
    if not callable(target):
        raise PolicyPathError(f"policy {path!r} is a {type(target).__name__}, not a callable factory")
    return target


@contextlib.contextmanager
def _one_torch_thread() -> Iterator[None]:
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def control_dt_of(env) -> float:
    """Seconds per env step: the env's `control_dt` or `dt`."""
    unwrapped = env.unwrapped
    dt = getattr(unwrapped, "control_dt", None) or getattr(unwrapped, "dt", None)
    if dt is None:
        raise ValueError(f"{env.spec.id if env.spec else env}: the env has neither `control_dt` nor `dt`")
    return float(dt)


def failure_flags(env, job: EpisodeJob) -> tuple[str, ...]:
    """The `info` keys that flag the env's failures (its `failure_flags`), checked against the
    job's tags and the other result columns."""
    flags = tuple(getattr(env.unwrapped, "failure_flags", ()))
    clash = sorted(set(flags) & (set(job.tags) | set(RESULT_KEYS)))
    if clash:
        raise ValueError(f"{job.env_id}: failure flags {clash} clash with the job's tags or the result columns")
    return flags


def run_episode(job: EpisodeJob) -> dict[str, Any]:
    """Run one episode of `job` in this process and return its result row."""
    import gymnasium as gym

    import mg_envs  # noqa: F401  (registers the mg/ ids in a fresh worker)

    factory = resolve_policy(job.policy)
    with _one_torch_thread():
        env = gym.make(job.env_id, **job.env_kwargs)
        try:
            if job.max_steps is None and env.spec is not None and env.spec.max_episode_steps is None:
                raise ValueError(f"{job.env_id} has no registered step limit: give the job a max_steps")
            dt = control_dt_of(env)
            flags = failure_flags(env, job)
            policy = factory(env, job.seed, **job.policy_kwargs)
            obs, info = env.reset(seed=job.seed)
            if callable(getattr(policy, "reset", None)):
                policy.reset()
            success = bool(info.get("success"))
            failed = {flag: bool(info.get(flag)) for flag in flags}
            time_to_goal = 0.0 if success else None
            steps, total = 0, 0.0
            limit = math.inf if job.max_steps is None else job.max_steps
            while steps < limit and not (job.stop_on_success and success):
                obs, reward, terminated, truncated, info = env.step(policy(obs))
                steps += 1
                total += float(reward)
                for flag in flags:
                    failed[flag] = failed[flag] or bool(info.get(flag))
                if info.get("success") and not success:
                    success, time_to_goal = True, steps * dt
                if terminated or truncated:
                    break
        finally:
            env.close()
    return {
        **job.tags,
        "seed": job.seed,
        "success": success,
        **failed,
        "steps": steps,
        "time_to_goal_s": time_to_goal,
        "return": total,
    }


# --- many episodes ---------------------------------------------------------------------------
def run_episodes(
    jobs: Sequence[EpisodeJob],
    workers: int = 1,
    backend: str = "process",
    address: str | None = None,
    progress: bool = True,
    desc: str = "episodes",
) -> list[dict[str, Any]]:
    """Rows of `jobs`, in job order.

    `workers=1` (and no `address`) runs in this process. `backend="process"`: a spawn-context
    process pool of `workers` processes. `backend="ray"`: the Ray cluster at `address`, or a
    local one with `workers` CPUs that is shut down afterwards (an already initialised Ray
    session is used as is and left running). Every policy path is checked here first, so a bad
    one fails before any worker starts.
    """
    jobs = list(jobs)
    for path in dict.fromkeys(job.policy for job in jobs):
        resolve_policy(path)
    return run_jobs(run_episode, jobs, workers, backend, address, progress, desc, unit="episode", count_successes=True)


def run_jobs(
    function: Callable[[Any], dict[str, Any]],
    jobs: Sequence[Any],
    workers: int = 1,
    backend: str = "process",
    address: str | None = None,
    progress: bool = True,
    desc: str = "jobs",
    unit: str = "job",
    count_successes: bool = False,
) -> list[dict[str, Any]]:
    """`[function(job) for job in jobs]` in job order, on the backends of `run_episodes`.

    `function` must be a module-level function and the jobs picklable (workers are spawned).
    `count_successes` shows the number of rows with a true `"success"` next to the bar.
    """
    jobs = list(jobs)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if address is not None and backend != "ray":
        raise ValueError("address is the Ray cluster to use: it needs backend='ray'")
    if not jobs:
        return []
    with tqdm(total=len(jobs), desc=desc, unit=unit, disable=not progress) as bar:

        def advance(rows: list[dict[str, Any] | None]) -> None:
            bar.update(1)
            if count_successes:
                bar.set_postfix(success=sum(bool(row and row["success"]) for row in rows), refresh=False)

        if workers == 1 and address is None:
            return _run_serial(function, jobs, advance)
        if backend == "process":
            return _run_process_pool(function, jobs, min(workers, len(jobs)), advance)
        return _run_ray(function, jobs, workers, address, advance, bar)


def _run_serial(function, jobs: list, advance) -> list[dict[str, Any]]:
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    with _one_torch_thread():
        for index, job in enumerate(jobs):
            rows[index] = function(job)
            advance(rows)
    return rows  # type: ignore[return-value]


def _run_process_pool(function, jobs: list, workers: int, advance) -> list[dict[str, Any]]:
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    # spawn: fresh interpreters, nothing of torch's or MuJoCo's state is forked.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context, initializer=_single_thread_worker) as pool:
        pending = {pool.submit(function, job): index for index, job in enumerate(jobs)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)  # the bar advances per job
                for future in done:
                    rows[pending.pop(future)] = future.result()
                    advance(rows)
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return rows  # type: ignore[return-value]


def _single_thread_worker() -> None:
    """One torch thread per worker process: `workers` processes use `workers` cores."""
    import torch

    torch.set_num_threads(1)


def _import_ray():
    try:
        import ray
    except ImportError as error:
        raise ImportError(
            "the ray backend needs Ray: pip install 'mg[ray]' (or, in a checkout, pip install -e '.[ray]')"
        ) from error
    return ray


def _run_ray(function, jobs: list, workers: int, address: str | None, advance, bar: tqdm) -> list[dict[str, Any]]:
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        if address is not None:
            ray.init(address=address, logging_level=logging.WARNING)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, logging_level=logging.WARNING, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_single_threaded).remote
        rows: list[dict[str, Any] | None] = [None] * len(jobs)
        pending = {remote(function, job): index for index, job in enumerate(jobs)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    rows[pending.pop(ref)] = ray.get(ref)
                    advance(rows)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        return rows  # type: ignore[return-value]
    finally:
        bar.close()  # before the shutdown, so the bar shows the jobs' time, not Ray's
        if started:  # a session this call began (a local cluster, or a connection to `address`)
            ray.shutdown()


def _single_threaded(function, job):
    _single_thread_worker()
    return function(job)


# --- aggregation -------------------------------------------------------------------------------
def summarise(rows: Iterable[dict[str, Any]], by: Sequence[str] = ("method", "scene", "goal")) -> list[dict[str, Any]]:
    """Counts per group of the `by` columns, groups in first-seen order (the `mg eval cage` rows):

    `{**group, "episodes", "success" (count), "collide" (count), "mean_time_to_goal_s"}`, the mean
    over the successful episodes, None if none succeeded.
    """
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for number, row in enumerate(rows):
        missing = [key for key in by if key not in row]
        if missing:
            raise KeyError(f"row {number} has no {missing} column(s) to group by: {row}")
        groups.setdefault(tuple(row[key] for key in by), []).append(row)
    summary = []
    for key, members in groups.items():
        times = [row["time_to_goal_s"] for row in members if row["success"] and row["time_to_goal_s"] is not None]
        summary.append(
            {
                **dict(zip(by, key)),
                "episodes": len(members),
                "success": sum(bool(row["success"]) for row in members),
                "collide": sum(bool(row["collision"]) for row in members),
                "mean_time_to_goal_s": sum(times) / len(times) if times else None,
            }
        )
    return summary


# --- command line ------------------------------------------------------------------------------
def episode_seeds(seed: int, episodes: int) -> list[int]:
    """Episode i gets seed + i: every method meets the same start states for the same --seed."""
    return list(range(seed, seed + episodes))


def add_runner_arguments(parser: argparse.ArgumentParser, episodes: int = 10, seed: int = 0) -> argparse.ArgumentParser:
    """Add the options every eval subcommand shares; read them back with `runner_kwargs(args)`."""
    group = parser.add_argument_group("episodes")
    group.add_argument(
        "--episodes", type=positive_int, default=episodes, help=f"episodes per condition (default {episodes})"
    )
    _add_job_options(group, seed, f"episode i uses seed + i (default {seed})", "episodes")
    return parser


def add_job_arguments(parser: argparse.ArgumentParser, seed: int = 0) -> argparse.ArgumentParser:
    """The options of `add_runner_arguments` but --episodes, for `run_jobs` commands whose jobs
    are not episodes (fits, say); read them back with `runner_kwargs(args)`."""
    _add_job_options(parser.add_argument_group("jobs"), seed, f"seed of every job (default {seed})", "jobs")
    return parser


def _add_job_options(group, seed: int, seed_help: str, unit: str) -> None:
    group.add_argument("--seed", type=seed_int, default=seed, help=seed_help)
    group.add_argument("--workers", type=positive_int, default=1, help=f"{unit} run in parallel (default 1)")
    group.add_argument(
        "--backend", choices=BACKENDS, default=None, help="process pool or Ray (default process; ray with --address)"
    )
    group.add_argument("--address", default=None, help="Ray cluster address (e.g. auto or ray://host:10001)")
    add_json_option(group)


def runner_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """`run_episodes` keyword arguments from `add_runner_arguments` options."""
    backend = args.backend or ("ray" if args.address else "process")
    return {"workers": args.workers, "backend": backend, "address": args.address}
