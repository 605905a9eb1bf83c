"""The grasp dataset (Acronym-like): per procedural mug, palm poses with success flags from
the MuJoCo grasp test, deterministic from a seed, generated in worker processes and cached.

For mug i of `mug_family(count, seed)`, candidates (`mg_envs.grasp_mug.candidates`) are drawn
in rounds of `ROUND` from mug i's own random stream; those in collision with the open gripper
are dropped until `grasps_per_mug` remain (at most `MAX_ROUNDS` rounds), and each of those is
run through the grasp test (`GraspChecker.check`): close, lift, shake. Successes and failures
are both kept, as in Acronym. The arrays are cached (`mg_envs.core.cache`) under the count, the
grasps per mug, the seed and the hash of the generator's source (this module, the mug, the
family, the candidates and the grasp test), so editing any of them regenerates the data.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from mg_envs.core import cache
from mg_envs.grasp_mug import candidates, family, grasp_check, mug
from mg_envs.grasp_mug.family import mug_family
from mg_envs.grasp_mug.mug import MugShape

ROUND = 400
MAX_ROUNDS = 50


@dataclass(frozen=True)
class GraspDataset:
    """`poses[i]` (G, 4, 4): palm poses in mug i's frame; `success[i]` (G,) their outcomes."""

    mugs: list[MugShape]
    poses: np.ndarray
    success: np.ndarray
    seed: int

    def split(self) -> tuple[list[int], list[int]]:
        """(training mugs, held-out mugs), `mg_envs.grasp_mug.family.split`."""
        return family.split(self.mugs)


def verified_grasps(shape: MugShape, count: int, stream: np.random.SeedSequence) -> tuple[np.ndarray, np.ndarray]:
    """(`count` collision-free candidate poses, their grasp-test outcomes) for one mug."""
    rng = np.random.default_rng(stream)
    checker = grasp_check.GraspChecker(shape)
    kept: list[np.ndarray] = []
    for _ in range(MAX_ROUNDS):
        poses = candidates.grasp_candidates(shape, ROUND, rng)
        kept += [pose for pose in poses if not checker.in_collision(pose)]
        if len(kept) >= count:
            break
    else:
        raise RuntimeError(f"{len(kept)} collision-free candidates, not {count}, after {MAX_ROUNDS} rounds: {shape}")
    poses = np.array(kept[:count])
    return poses, np.array([checker.check(pose).success for pose in poses])


def _mug_job(job: tuple[MugShape, int, np.random.SeedSequence]) -> tuple[np.ndarray, np.ndarray]:
    return verified_grasps(*job)


def _generate(count: int, grasps: int, seed: int, workers: int, progress: bool) -> dict[str, np.ndarray]:
    # mug i's grasps come from a child of its shape's stream, so they do not depend on `count`
    streams = [stream.spawn(1)[0] for stream in np.random.SeedSequence(seed).spawn(count)]
    jobs = list(zip(mug_family(count, seed), [grasps] * count, streams))
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=spawn) if workers > 1 else contextlib.nullcontext() as pool:
        mapped = pool.map(_mug_job, jobs) if pool is not None else map(_mug_job, jobs)
        results = list(tqdm(mapped, total=count, desc="grasp dataset", unit="mug", disable=not progress))
    return {"poses": np.stack([r[0] for r in results]), "success": np.stack([r[1] for r in results])}


def grasp_dataset(
    count: int = 40, grasps_per_mug: int = 200, seed: int = 0, *, workers: int = 1, progress: bool = True
) -> GraspDataset:
    """Verified grasps on `count` mugs of the family of `seed` (module docstring), from the cache
    when it has them."""
    if count < 1 or grasps_per_mug < 1 or workers < 1:
        raise ValueError(f"count, grasps_per_mug and workers must be >= 1, got {count}, {grasps_per_mug}, {workers}")
    key = {
        "count": count, "grasps_per_mug": grasps_per_mug, "seed": seed,
        "generator": cache.source_version(mug, family, candidates, grasp_check, sys.modules[__name__]),
    }  # fmt: skip
    arrays = cache.cached_arrays(
        "grasp_mug_dataset", key, lambda: _generate(count, grasps_per_mug, seed, workers, progress)
    )
    return GraspDataset(mug_family(count, seed), arrays["poses"], arrays["success"].astype(bool), seed)
