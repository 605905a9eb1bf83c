"""The peer side of `mg bench env --peer`: times a gymnasium env in another Python, on request.

Self-contained on purpose: it runs as `PEER_PYTHON path/to/peer_worker.py` in a venv where mg
is not installed, so it imports only the standard library, numpy and gymnasium (and, when
installed there, `gymnasium_robotics`, whose import registers the Fetch, Shadow hand and maze
ids; any other registering module can be named in the id as `module:EnvId`).

Protocol: one JSON object per line, requests on stdin, replies on stdout. The first reply
comes unasked, once gymnasium is imported: {"ok": true, "python", "gymnasium", "numpy",
"mujoco"}. Then
  {"cmd": "make", "env_id", "seed"} -> {"ok": true, **describe(env)}
  {"cmd": "run", "steps"}           -> {"ok": true, "steps", "seconds", "resets"}
  {"cmd": "close"}                  -> {"ok": true}, and the worker exits.
A failure replies {"ok": false, "error": "..."}. `run` times, with time.perf_counter, only
the loop over `steps` actions sampled beforehand from the seeded action space, resetting on
terminated or truncated: `timed_steps`, the same function that times mg's env in mg's process.
Anything else the imports or the env print goes to stderr, never into the protocol.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
import traceback


def protocol_stream():
    """A text stream on the process's original stdout, with file descriptor 1 (and sys.stdout)
    pointed at stderr from here on, so that a library's print cannot corrupt a reply."""
    sys.stdout.flush()
    stream = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return stream


def version(module_name: str) -> str | None:
    try:
        module = __import__(module_name)
    except ImportError:
        return None
    return getattr(module, "__version__", "unknown")


def describe(env) -> dict:
    """The wrapper stack, and what one env step simulates where the env says: `dt` (seconds)
    and MuJoCo steps per env step (`substeps` in mg, `n_substeps` in gymnasium-robotics,
    `frame_skip` in gymnasium's MuJoCo envs)."""
    unwrapped = env.unwrapped
    substeps = next(
        (getattr(unwrapped, name) for name in ("substeps", "n_substeps", "frame_skip") if hasattr(unwrapped, name)),
        None,
    )
    dt = getattr(unwrapped, "dt", None)
    model = getattr(unwrapped, "model", None)
    if dt is None and substeps is not None and hasattr(model, "opt"):
        dt = model.opt.timestep * substeps
    return {
        "wrappers": str(env),
        "max_episode_steps": env.spec.max_episode_steps if env.spec else None,
        "dt": None if dt is None else float(dt),
        "mj_steps_per_env_step": None if substeps is None else int(substeps),
    }


def make(env_id: str, seed: int):
    import gymnasium as gym

    try:
        import gymnasium_robotics  # noqa: F401  (registers its ids on import)
    except ImportError:
        pass
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env


def timed_steps(env, steps: int) -> dict:
    """`steps` random actions, sampled beforehand from the env's (seeded) action space, and
    the seconds of the loop that steps them, resetting on terminated or truncated."""
    actions = [env.action_space.sample() for _ in range(steps)]
    resets = 0
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            resets += 1
    seconds = time.perf_counter() - start
    return {"steps": steps, "seconds": seconds, "resets": resets}


def failure(error: Exception) -> str:
    """The error and where it was raised (an `assert` in a library says nothing else)."""
    frame = traceback.extract_tb(error.__traceback__)[-1]
    return f"{type(error).__name__}: {error} (at {frame.filename}:{frame.lineno})"


def serve(requests, replies) -> None:
    def reply(**fields) -> None:
        replies.write(json.dumps(fields) + "\n")
        replies.flush()

    try:
        import gymnasium
        import numpy
    except Exception as error:  # any import failure is the answer
        reply(ok=False, error=f"cannot import gymnasium and numpy: {failure(error)}")
        return
    reply(
        ok=True,
        python=platform.python_version(),
        gymnasium=gymnasium.__version__,
        numpy=numpy.__version__,
        mujoco=version("mujoco"),
    )
    env = None
    for line in requests:
        try:
            request = json.loads(line)
            command = request["cmd"]
            if command == "make":
                env = make(request["env_id"], int(request["seed"]))
                reply(ok=True, **describe(env))
            elif command == "run":
                if env is None:
                    raise RuntimeError("run before make")
                reply(ok=True, **timed_steps(env, int(request["steps"])))
            elif command == "close":
                if env is not None:
                    env.close()
                reply(ok=True)
                return
            else:
                raise ValueError(f"unknown command {command!r}")
        except Exception as error:  # reported to mg, which decides
            traceback.print_exc()
            reply(ok=False, error=failure(error))


if __name__ == "__main__":
    serve(sys.stdin, protocol_stream())
