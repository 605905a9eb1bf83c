"""`mg bench cep`: control-step time of CEP, RMP and APF on the same recorded states.

States are recorded once per scene by rolling CEP (50 particles, one step) out from a seeded
start, so every controller is timed on identical, realistic states (arm near obstacles, in
motion). The controllers take turns every `BLOCK` states (each CEP setting, then RMP and APF),
over `repeats` passes of the states after a warm-up: a slow spell of a shared host (they last
seconds here and can double a step's time) then weighs on all of them alike, so their ratios
hold, while each runs long enough to keep its caches warm, as in a control loop (turns at
every state slowed every controller down by ~1.7x in one comparison here). Rows give the
median and 95th percentile in milliseconds. On CUDA each call ends with the action on the
host, so the timing includes the device round trip a controller pays.
"""

from __future__ import annotations

import time
from dataclasses import replace
from itertools import product
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import mg_envs  # noqa: F401
from mg_policies.arm.reach import reach_problem
from mg_policies.baselines import apf_policy, rmp_policy
from mg_policies.cep.reach import CEPReachController, cep_policy
from mg_policies.common.sampling import OptimiserConfig

BASELINES = {"rmp": rmp_policy, "apf": apf_policy}
WARMUP = 20
BLOCK = 50  # states a controller runs before the next one takes its turn


def record_states(scene: str, goal: str, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q, qdot) along a CEP rollout; restarted from the next seed at an episode's end."""
    env = gym.make("mg/CageReach-v0", scene=scene, goal=goal)
    states, episode = [], seed
    obs, _ = env.reset(seed=episode)
    policy = cep_policy(env, seed=episode)
    while len(states) < count:
        arm = env.unwrapped
        states.append((arm.q, arm.qdot))
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated or info["success"]:
            episode += 1
            obs, _ = env.reset(seed=episode)
            policy = cep_policy(env, seed=episode)
    env.close()
    return states


def time_controllers(
    controllers: list, states: list[tuple[np.ndarray, np.ndarray]], repeats: int, desc: str = "bench cep"
) -> list[dict[str, float]]:
    """Median and p95 (ms) of each controller's `joint_acceleration`, the controllers taking
    turns every `BLOCK` states, over `repeats` passes of the states."""
    for controller in controllers:
        for q, qdot in states[:WARMUP]:
            controller.joint_acceleration(q, qdot)
    times = [[] for _ in controllers]
    blocks = [states[i : i + BLOCK] for i in range(0, len(states), BLOCK)] * repeats
    for block in tqdm(blocks, desc=desc, unit="block"):
        for controller, spent in zip(controllers, times):
            for q, qdot in block:
                start = time.perf_counter()
                controller.joint_acceleration(q, qdot)
                spent.append(time.perf_counter() - start)
    return [{"median_ms": 1e3 * float(np.median(t)), "p95_ms": 1e3 * float(np.percentile(t, 95))} for t in times]


def bench_cep(
    scenes: list[str],
    particles: list[int],
    steps: list[int],
    goal: str = "position",
    device: str = "cpu",
    states_per_scene: int = 500,
    seed: int = 0,
    baselines: tuple[str, ...] = ("rmp", "apf"),
    repeats: int = 3,
    fast_noise: bool = False,
) -> list[dict[str, Any]]:
    """Rows {method, scene, particles, steps, device, median_ms, p95_ms}: CEP at every
    (particles, steps), compiled and (on the CPU) its numpy reference, with `fast_noise` also
    compiled with float32 draws (`OptimiserConfig.fast_noise`), then the baselines."""
    rows = []
    for scene in scenes:
        states = record_states(scene, goal, states_per_scene, seed)
        env = gym.make("mg/CageReach-v0", scene=scene, goal=goal)
        problem = reach_problem(env)
        settings = list(product(particles, steps))
        # on the CPU the compiled step (the default) and the numpy reference it is tested against
        variants = [("cep", False, False)]  # (label, numpy reference, fast noise)
        variants += [("cep (float32 noise)", False, True)] if fast_noise else []
        variants += [("cep (numpy reference)", True, False)] if torch.device(device).type == "cpu" else []
        controllers = [
            CEPReachController(problem, optimiser=OptimiserConfig(particles=n, steps=i, fast_noise=fast), device=device,
                               seed=seed, reference=reference)  # fmt: skip
            for _, reference, fast in variants
            for n, i in settings
        ] + [BASELINES[name](env, seed).controller for name in baselines]
        timings = time_controllers(controllers, states, repeats, desc=f"bench cep {scene}")
        labels = [(label, n, i, device) for label, _, _ in variants for n, i in settings]
        labels += [(name, None, None, "cpu") for name in baselines]
        for (method, count, iterations, where), timing in zip(labels, timings):
            row = {"method": method, "scene": scene, "particles": count, "steps": iterations, "device": where}
            rows.append(row | timing)
        env.close()
    return rows


def with_threads(threads: int | None):
    """Set torch's intra-op threads (None leaves them); returns the count in force."""
    if threads is not None:
        torch.set_num_threads(threads)
    return torch.get_num_threads()


def ablation(
    scenes: list[str], particles: list[int], steps: list[int], goal: str, episodes: int, seed: int, **runner
) -> list[dict[str, Any]]:
    """Successes per particles x steps setting (thesis Table 4.6), same starts for every setting."""
    from training.experiments.cage import cage_jobs
    from training.runner import run_episodes, summarise

    jobs = []
    for count, iterations in product(particles, steps):
        for job in cage_jobs(["cep"], scenes, goal, episodes, seed, {"particles": count, "steps": iterations}):
            # not "steps": an episode row's own "steps" (its length) would overwrite it
            jobs.append(replace(job, tags={**job.tags, "particles": count, "optimisation_steps": iterations}))
    rows = run_episodes(jobs, desc="ablation", **runner)
    table = summarise(rows, by=("method", "scene", "goal", "particles", "optimisation_steps"))
    return [{("steps" if key == "optimisation_steps" else key): value for key, value in row.items()} for row in table]
