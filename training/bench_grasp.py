"""`mg bench grasp-sampling`: seconds to sample grasps for one mug from SE(3)-DiF with the full
annealed Langevin schedule (70 annealed + 50 noise-free steps, `AnnealedSchedule`), rows
{"grasps", "steps", "device", "seconds"} (the median of `rounds` runs after one warm-up).

The model is a trained checkpoint's when one is given, else a fresh one of the default
architecture: the time depends on the architecture, not on the weights.
"""

from __future__ import annotations

import statistics
import time

import torch
from tqdm import tqdm

from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.model import GraspDiF
from mg_policies.grasp.sampling import sample_grasps


def bench_grasp_sampling(
    grasps: list[int], devices: list[str], rounds: int = 3, threads: int = 1, model: GraspDiF | None = None
) -> list[dict]:
    torch.set_num_threads(threads)
    schedule = AnnealedSchedule()
    steps = schedule.annealed_steps + schedule.noise_free_steps
    base = model or GraspDiF(objects=1)
    rows = []
    for device in devices:
        on_device = base.to(device)
        for count in tqdm(grasps, desc=f"bench grasp-sampling ({device})", unit="setting"):
            times = []
            for turn in range(rounds + 1):
                generator = torch.Generator(device=device).manual_seed(turn)
                if device.startswith("cuda"):
                    torch.cuda.synchronize()
                start = time.perf_counter()
                sample_grasps(on_device, on_device.code(0), count, schedule, generator)
                if device.startswith("cuda"):
                    torch.cuda.synchronize()
                if turn:  # the first is a warm-up
                    times.append(time.perf_counter() - start)
            rows.append({"grasps": count, "steps": steps, "device": device, "seconds": statistics.median(times)})
    return rows
