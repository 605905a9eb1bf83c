"""`mg bench env --peer`: mg envs and a peer env from another Python, timed in turns.

The peer (e.g. gymnasium-robotics' FetchReach-v4, whose mujoco pin cannot share mg's venv)
runs in a worker process of the peer Python, training/bench/peer_worker.py, which speaks JSON lines
over its stdin and stdout. Both sides make their env with `gym.make(id,
disable_env_checker=True)`, so both step through the same wrappers: TimeLimit (where the id
registers max_episode_steps) around OrderEnforcing, and no PassiveEnvChecker. Both time the
same loop, `training.bench.peer_worker.timed_steps`, in their own process: random actions sampled
beforehand, time.perf_counter around only the step loop, resets on terminated or truncated
inside it. After an untimed warm-up block on each side, each round runs mg's block of
`steps` and then the peer's; the worker waits on its stdin while mg's env runs, and mg waits
while the peer's runs, so the two never compete for a core.

Rows: per round, both steps/s and their ratio (mg / peer, of that round's blocks); then a
`median` row: the median steps/s of each side over the rounds and the median of the
per-round ratios (not the ratio of the medians), which follows a host whose speed drifts.
"""

from __future__ import annotations

import contextlib
import json
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from mg_envs.errors import PeerError, UsageError
from training.bench.peer_worker import describe, timed_steps

WORKER = Path(__file__).with_name("peer_worker.py")
START_TIMEOUT_S = 120  # importing gymnasium and making the env; stepping has no limit


class Peer:
    """A peer env in a worker of another Python; `Peer(...)` checks the Python and the id
    (a UsageError) before any timing. Use it as a context manager, which ends the worker."""

    def __init__(self, python: str, env_id: str, seed: int):
        self.python, self.env_id = python, env_id
        executable = shutil.which(python)
        if executable is None:
            raise UsageError(f"--peer-python {python}: no such executable")
        self._stderr = tempfile.TemporaryFile(mode="w+")
        try:
            self._process = subprocess.Popen(
                [executable, str(WORKER)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
                text=True,
            )
        except OSError as error:
            raise UsageError(f"--peer-python {python}: cannot run it: {error}") from None
        try:
            self.versions = self._receive(START_TIMEOUT_S)
            if not self.versions.pop("ok"):
                raise UsageError(f"--peer-python {python}: {self.versions['error']}")
            made = self.request({"cmd": "make", "env_id": env_id, "seed": seed}, START_TIMEOUT_S)
            if not made.pop("ok"):
                raise UsageError(f"--peer {env_id}: {python} cannot make it: {made['error']}")
            self.info = made
        except PeerError as error:
            self.close()
            raise UsageError(f"--peer-python {python}: {error}") from None
        except BaseException:
            self.close()
            raise

    def request(self, message: dict, timeout: float | None = None) -> dict:
        try:
            self._process.stdin.write(json.dumps(message) + "\n")
            self._process.stdin.flush()
        except BrokenPipeError:
            raise PeerError(f"the worker exited{self._stderr_tail()}") from None
        return self._receive(timeout)

    def steps(self, steps: int) -> dict:
        """The peer's timed block: {"steps", "seconds", "resets"}."""
        reply = self.request({"cmd": "run", "steps": steps})
        if not reply.pop("ok"):
            raise PeerError(f"{self.env_id}: {reply['error']}")
        return reply

    def _receive(self, timeout: float | None) -> dict:
        stdout = self._process.stdout
        if timeout is not None and not select.select([stdout], [], [], timeout)[0]:
            raise PeerError(f"no answer within {timeout} s{self._stderr_tail()}")
        line = stdout.readline()
        if not line:
            raise PeerError(f"the worker exited (status {self._process.wait()}){self._stderr_tail()}")
        try:
            return json.loads(line)
        except json.JSONDecodeError:
            raise PeerError(f"not a peer_worker answer: {line[:200]!r}{self._stderr_tail()}") from None

    def _stderr_tail(self, chars: int = 600) -> str:
        self._stderr.seek(0)
        tail = self._stderr.read()[-chars:].strip()
        return f"; its stderr ends: {tail}" if tail else ""

    def close(self) -> None:
        """Ask the worker to close its env and exit; kill it if it has not within 10 s."""
        process = self._process
        if process.poll() is None:
            with contextlib.suppress(OSError):  # it has just exited
                process.stdin.write(json.dumps({"cmd": "close"}) + "\n")
        with contextlib.suppress(OSError):
            process.stdin.close()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        process.stdout.close()
        self._stderr.close()

    def __enter__(self) -> Peer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def local_versions() -> dict:
    import mujoco
    import numpy

    return {
        "python": sys.version.split()[0],
        "gymnasium": gym.__version__,
        "numpy": numpy.__version__,
        "mujoco": mujoco.__version__,
    }


def bench_against_peer(
    env_ids: list[str], peer: Peer, steps: int, rounds: int, seed: int = 0, warmup: int = 200
) -> tuple[list[dict], dict]:
    """Rows (per round, then the medians) for each mg env against the peer, and what each
    env is (wrappers, dt, MuJoCo steps per env step) for the run's metadata."""
    rows, envs = [], {peer.env_id: {"side": "peer", **peer.info}}
    progress = tqdm(total=len(env_ids) * rounds, desc=f"bench env vs {peer.env_id}", unit="round")
    for env_id in env_ids:
        env = gym.make(env_id, disable_env_checker=True)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        envs[env_id] = {"side": "mg", **describe(env)}
        timed_steps(env, warmup)
        peer.steps(warmup)
        turns = []
        for number in range(1, rounds + 1):
            mine, theirs = timed_steps(env, steps), peer.steps(steps)
            mine_rate, their_rate = mine["steps"] / mine["seconds"], theirs["steps"] / theirs["seconds"]
            turns.append(
                {
                    "env": env_id,
                    "peer": peer.env_id,
                    "round": number,
                    "env_steps_per_s": mine_rate,
                    "peer_steps_per_s": their_rate,
                    "ratio": mine_rate / their_rate,
                    "env_resets": mine["resets"],
                    "peer_resets": theirs["resets"],
                }
            )
            progress.update()
        env.close()
        keys = ("env_steps_per_s", "peer_steps_per_s", "ratio")
        median = {key: statistics.median(turn[key] for turn in turns) for key in keys}
        rows += [*turns, {"env": env_id, "peer": peer.env_id, "round": "median", **median}]
    progress.close()
    return rows, envs
