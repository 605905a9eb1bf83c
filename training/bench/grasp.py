"""`mg bench grasp-sampling`: seconds to sample grasps for one mug from SE(3)-DiF with the full
annealed Langevin schedule (70 annealed + 50 noise-free steps, `AnnealedSchedule`), rows
{"grasps", "steps", "device", "dtype", "seconds"} (the median of `rounds` runs after one
warm-up). `dtype` is that of the network's matrix products (`sample_grasps`'s `autocast`):
float32, or bfloat16, fast only on CPUs with bfloat16 instructions (`cpu_description`).

The model is the shipped checkpoint's unless another is given: the time depends on the
architecture, not on the weights.
"""

from __future__ import annotations

import platform
import statistics
import time
from pathlib import Path

import torch
from tqdm import tqdm

from mg_policies.common.langevin import AnnealedSchedule
from mg_policies.grasp.model import GraspDiF
from mg_policies.grasp.sampling import MATMUL_DTYPES, sample_grasps

BF16_FLAGS = ("avx512_bf16", "amx_bf16")


def cpu_description() -> dict:
    """The CPU's model name and which of its bfloat16 instructions (`BF16_FLAGS`) it has."""
    cpuinfo = Path("/proc/cpuinfo")
    text = cpuinfo.read_text() if cpuinfo.exists() else ""
    lines = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    name = lines.get("model name\t", platform.processor()).strip()
    flags = set(lines.get("flags\t\t", "").split())
    return {"cpu": name, "cpu_bf16": [flag for flag in BF16_FLAGS if flag in flags]}


def bench_grasp_sampling(
    model: GraspDiF, grasps: list[int], devices: list[str], dtypes: list[str], rounds: int = 3, threads: int = 1
) -> list[dict]:
    torch.set_num_threads(threads)
    schedule = AnnealedSchedule()
    steps = schedule.annealed_steps + schedule.noise_free_steps
    settings = [(device, dtype, count) for device in devices for dtype in dtypes for count in grasps]
    rows = []
    for device, dtype, count in tqdm(settings, desc="bench grasp-sampling", unit="setting"):
        on_device = model.to(device)
        times = []
        for turn in range(rounds + 1):
            generator = torch.Generator(device=device).manual_seed(turn)
            if device.startswith("cuda"):
                torch.cuda.synchronize()
            start = time.perf_counter()
            sample_grasps(on_device, on_device.code(0), count, schedule, generator, autocast=MATMUL_DTYPES[dtype])
            if device.startswith("cuda"):
                torch.cuda.synchronize()
            if turn:  # the first is a warm-up
                times.append(time.perf_counter() - start)
        row = {"grasps": count, "steps": steps, "device": device, "dtype": dtype}
        rows.append(row | {"seconds": statistics.median(times)})
    return rows
