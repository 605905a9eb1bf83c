"""`mg bench train`: agent steps per second of whole training (envs, structured policy and the
learner's updates) and of the envs alone, per number of envs, for this tree and, side by side,
for another checkout of mg (`--peer-tree`, e.g. the revision before a change).

Each measurement runs `training/bench/train_worker.py` in a process of its own with the tree
it times first on PYTHONPATH (the same Python, so the same libraries), one after the other, so
that the two never compete for a core; with several rounds the trees take turns in
alternating order, so a slow spell of a shared host weighs on both alike. Rows: each
measurement, then per number of envs the ratio of this tree's medians to the peer's.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from tqdm import tqdm

from mg_envs.errors import PeerError, UsageError

WORKER = Path(__file__).with_name("train_worker.py")
THIS_TREE = Path(__file__).resolve().parents[2]


def check_tree(tree: Path) -> Path:
    """`tree` as a checkout of mg (its three packages at its top), else a UsageError."""
    tree = Path(tree).resolve()
    missing = [name for name in ("mg_envs", "mg_policies", "training") if not (tree / name / "__init__.py").is_file()]
    if missing:
        raise UsageError(f"--peer-tree {tree}: not a checkout of mg (no {', '.join(missing)} package at its top)")
    return tree


def run_worker(tree: Path, request: dict) -> dict:
    """One measurement of `tree` (train_worker.py's reply), in a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, str(WORKER), json.dumps(request)], capture_output=True, text=True, env=env)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if not lines:
        raise PeerError(f"the timing worker of {tree} gave no reply (exit {done.returncode}): {done.stderr[-2000:]}")
    reply = json.loads(lines[-1])
    if not reply.pop("ok"):
        raise PeerError(f"the timing worker of {tree} failed: {reply['error']}")
    return reply


def bench_train(
    env_id: str,
    wrapper: str,
    algo: str,
    env_counts: list[int],
    vectorization: str,
    steps: int,
    seed: int,
    rounds: int = 1,
    peer_tree: Path | None = None,
    peer_vectorization: str = "subprocess",
) -> list[dict]:
    """Rows of each measurement and, with a peer tree, of this tree's ratios to it."""
    trees = [("this", THIS_TREE, vectorization)] + ([("peer", peer_tree, peer_vectorization)] if peer_tree else [])
    plan = [(n, r) for n in env_counts for r in range(rounds)]
    rows = []
    bar = tqdm(total=len(plan) * len(trees), desc="bench train", unit="run")
    for envs, round_index in plan:
        order = trees if round_index % 2 == 0 else trees[::-1]
        for name, tree, mode in order:
            request = {"env_id": env_id, "wrapper": wrapper, "algo": algo, "envs": envs, "vectorization": mode,
                       "steps": steps, "seed": seed}  # fmt: skip
            reply = run_worker(tree, request)
            revision = reply["revision"] and reply["revision"][:10] + ("-dirty" if "dirty" in reply["revision"] else "")
            rows.append({"tree": name, "revision": revision, "envs": envs, "vectorization": mode,
                         "round": round_index, "env_steps_per_s": round(reply["env_steps_per_s"], 1),
                         "train_steps_per_s": round(reply["train_steps_per_s"], 1)})  # fmt: skip
            bar.update()
    bar.close()
    if peer_tree is not None:
        for envs in env_counts:
            ratio = {"tree": "this / peer", "revision": None, "envs": envs, "vectorization": None, "round": "median"}
            for metric in ("env_steps_per_s", "train_steps_per_s"):
                this, peer = (
                    statistics.median(row[metric] for row in rows if row["envs"] == envs and row["tree"] == tree)
                    for tree in ("this", "peer")
                )
                ratio[metric] = round(this / peer, 2)
            rows.append(ratio)
    return rows
