"""The peg-in-hole demonstrations: RRT-Connect insertions from seeded starts, cached.

`peg_demonstrations(count, seed)` gives `count` demonstrations (`planning.InsertionPlanner.plan`)
from starts drawn as the env draws its own (`scene.draw_start`), demonstration i from the seed
sequence (seed, i, attempt): a start whose plan fails (no path within the planner's check
budget, or a trajectory that is not clear) is replaced by the next attempt's. The result is
the same for a seed whatever the number of worker processes: each demonstration is planned in
its own freshly forked process (OMPL's seed can be set once per process), with a progress bar.

The set is cached (`mg_envs.core.cache`) under a key of the count, the seed, the time step and
the hash of this generator's source (this module, `planning` and `scene`, which holds the
start sampler), so editing the generator regenerates the demonstrations.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from mg_envs.core import cache
from mg_envs.se2_peg import planning, scene

DT = 0.01  # s between samples: the env's control step
MAX_ATTEMPTS = 20


@dataclass(frozen=True)
class PegDemonstrations:
    """Demonstrations i = 0 ... n-1: `configurations[i]` (T_i, 5) joint positions and `poses[i]`
    (T_i, 3, 3) the tip's SE(2) poses, every `dt` seconds, each ending at rest at the insertion
    pose `goal_pose` (and configuration `goal_configuration`); `attempts[i]` the attempt that
    succeeded (0 for the first)."""

    configurations: list[np.ndarray]
    poses: list[np.ndarray]
    dt: float
    goal_pose: np.ndarray
    goal_configuration: np.ndarray
    attempts: np.ndarray

    def __len__(self) -> int:
        return len(self.poses)

    def subset(self, count: int) -> PegDemonstrations:
        """The first `count` demonstrations (the fractions of the data-efficiency study)."""
        if not 1 <= count <= len(self):
            raise ValueError(f"count must be in 1 ... {len(self)}, got {count}")
        return PegDemonstrations(
            self.configurations[:count], self.poses[:count], self.dt,
            self.goal_pose, self.goal_configuration, self.attempts[:count],
        )  # fmt: skip


_planner: planning.InsertionPlanner | None = None  # set before the pool forks its workers


def _demo_seeds(seed: int, index: int, attempt: int) -> tuple[np.random.Generator, int]:
    """The start generator and OMPL's seed (a nonzero 32-bit integer) of one attempt."""
    sequence = np.random.SeedSequence([seed, index, attempt])
    start_sequence, planner_sequence = sequence.spawn(2)
    return np.random.default_rng(start_sequence), int(planner_sequence.generate_state(1)[0]) % (2**31 - 1) + 1


def _plan_attempt(task: tuple[int, int, int]) -> tuple[int, int, planning.Trajectory | None]:
    """One attempt at demonstration `index` of `seed` (in a fresh forked process)."""
    seed, index, attempt = task
    rng, planner_seed = _demo_seeds(seed, index, attempt)
    start = scene.draw_start(rng, _planner.robot, _planner.checker, _planner.goal)
    return index, attempt, _planner.plan(start, planner_seed, DT)


def _generate(count: int, seed: int, workers: int, progress: bool) -> dict[str, np.ndarray]:
    """Plan the demonstrations, attempt after attempt for those whose plan failed."""
    global _planner
    robot, goal_q = scene.planar_robot_and_goal()
    model = scene.peg_scene(robot).compile()
    _planner = planning.InsertionPlanner(robot, scene.clearance_checker(model, scene.qpos_ids(model, robot)), goal_q)
    found: dict[int, tuple[planning.Trajectory, int]] = {}
    pending = list(range(count))
    context = multiprocessing.get_context("fork")
    with tqdm(total=count, desc="peg demos (RRT-Connect)", disable=not progress) as bar:
        for attempt in range(MAX_ATTEMPTS):
            with context.Pool(min(workers, len(pending)), maxtasksperchild=1) as pool:
                for index, _, trajectory in pool.imap_unordered(_plan_attempt, [(seed, i, attempt) for i in pending]):
                    if trajectory is not None:
                        found[index] = (trajectory, attempt)
                        bar.update()
            pending = [i for i in pending if i not in found]
            if not pending:
                break
    if pending:
        raise RuntimeError(f"no plan for demonstrations {pending} in {MAX_ATTEMPTS} attempts each")
    ordered = [found[i] for i in range(count)]
    return {
        "configurations": np.concatenate([t.configurations for t, _ in ordered]),
        "poses": np.concatenate([t.poses for t, _ in ordered]),
        "lengths": np.array([len(t.configurations) for t, _ in ordered]),
        "attempts": np.array([a for _, a in ordered]),
        "goal_configuration": goal_q,
    }


def peg_demonstrations(
    count: int = 1000, seed: int = 0, *, workers: int | None = None, progress: bool = True
) -> PegDemonstrations:
    """`count` demonstrations for `seed` (module docstring), from the cache when it has them;
    `workers` processes plan them (default: the machine's cores)."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    workers = workers or os.cpu_count() or 1
    key = {
        "count": int(count), "seed": int(seed), "dt": DT,
        "generator": cache.source_version(scene, planning, sys.modules[__name__]),
    }  # fmt: skip
    arrays = cache.cached_arrays("se2_peg_demos", key, lambda: _generate(count, seed, workers, progress))
    splits = np.cumsum(arrays["lengths"])[:-1]
    return PegDemonstrations(
        configurations=np.split(arrays["configurations"], splits),
        poses=np.split(arrays["poses"], splits),
        dt=DT,
        goal_pose=scene.insertion_pose(),
        goal_configuration=arrays["goal_configuration"],
        attempts=arrays["attempts"],
    )
