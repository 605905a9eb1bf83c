"""training.runner: seeded rows, serial = process pool = Ray, job order, summaries, errors."""

import argparse
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

from training.runner import (
    EpisodeJob,
    PolicyPathError,
    add_runner_arguments,
    episode_seeds,
    run_episode,
    run_episodes,
    runner_kwargs,
    summarise,
)

CAGE = "mg/CageReach-v0"
STEPS = 50


def cage_jobs(policy="random_actions", seeds=(0, 1, 2, 3)):
    return [
        EpisodeJob(
            CAGE,
            {"scene": "one_obstacle"},
            f"training.scripted:{policy}",
            seed=s,
            max_steps=STEPS,
            tags={"method": policy, "n": i},
        )
        for i, s in enumerate(seeds)
    ]


# Seeds in an order that is not sorted, so a backend returning rows by completion or by seed shows.
JOBS = cage_jobs(seeds=(3, 0, 2, 1)) + cage_jobs("hold_still", seeds=(1, 0))


@pytest.fixture(scope="module")
def serial_rows():
    return run_episodes(JOBS, progress=False)


@pytest.fixture(scope="module")
def process_rows():
    return run_episodes(JOBS, workers=2, backend="process", progress=False)


def test_same_seed_same_row_and_seeds_matter():
    first, again, other = (run_episode(job) for job in cage_jobs(seeds=(0, 0, 1)))
    assert first == {**again, "n": 0}
    assert list(first) == [
        "method",
        "n",
        "seed",
        "success",
        "collision",
        "diverged",
        "steps",
        "time_to_goal_s",
        "return",
    ]
    assert first["steps"] == STEPS and first["time_to_goal_s"] is None
    assert first["return"] != other["return"] and first != {**other, "n": 0}


def test_rows_come_back_in_job_order(serial_rows):
    assert [row["n"] for row in serial_rows] == [job.tags["n"] for job in JOBS]
    assert [row["seed"] for row in serial_rows] == [job.seed for job in JOBS]
    assert [row["seed"] for row in serial_rows] == [3, 0, 2, 1, 1, 0]


def test_process_pool_gives_the_serial_rows(serial_rows, process_rows):
    assert process_rows == serial_rows


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_ray_gives_the_process_pool_rows(process_rows):
    # ray is in the dev extra; skip only where it could not be installed.
    pytest.importorskip("ray")
    assert run_episodes(JOBS, workers=2, backend="ray", progress=False) == process_rows


def test_missing_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'mg\[ray\]'"):
        run_episodes(cage_jobs(seeds=(0, 1)), workers=2, backend="ray", progress=False)


# --- episode semantics on a toy env: success after `goal_at` steps, collision after `hit_at` -----
class Countdown(gym.Env):
    control_dt = 0.01
    failure_flags = ("collision",)
    observation_space = gym.spaces.Box(0.0, np.inf, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def __init__(self, goal_at=5, hit_at=None):
        self.goal_at, self.hit_at = goal_at, hit_at

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {"success": self.goal_at == 0, "collision": False}

    def step(self, action):
        self.t += 1
        hit = self.hit_at is not None and self.t >= self.hit_at
        info = {"success": self.t >= self.goal_at, "collision": hit, "diverged": False}
        return np.full(1, self.t, np.float32), 1.0, hit, False, info


gym.register("test_runner/Countdown-v0", entry_point=Countdown, max_episode_steps=20, disable_env_checker=True)

RESETS = []


def counting_policy(env, seed, scale=0.0):
    """A factory with a reset() hook, to check the runner calls it after env.reset (on one torch thread)."""

    class Policy:
        def reset(self):
            RESETS.append((seed, torch.get_num_threads()))

        def __call__(self, obs):
            return np.full(1, scale, np.float32)

    return Policy()


def countdown(seed=0, **kwargs):
    env_kwargs = {key: kwargs.pop(key) for key in ("goal_at", "hit_at") if key in kwargs}
    return EpisodeJob("test_runner/Countdown-v0", env_kwargs, f"{__name__}:counting_policy", seed=seed, **kwargs)


def test_stop_on_success_and_time_to_goal():
    RESETS.clear()
    torch.set_num_threads(2)
    row = run_episode(countdown(seed=7, goal_at=5, policy_kwargs={"scale": 0.5}))
    assert (row["success"], row["steps"], row["return"]) == (True, 5, 5.0)
    assert row["time_to_goal_s"] == pytest.approx(0.05)
    assert RESETS == [(7, 1)] and torch.get_num_threads() == 2  # the caller's thread count is restored


def test_success_is_ever_reached_and_limits_apply():
    keep_going = run_episode(countdown(goal_at=3, stop_on_success=False))  # to the registered limit (20)
    assert (keep_going["success"], keep_going["steps"], keep_going["time_to_goal_s"]) == (True, 20, pytest.approx(0.03))
    capped = run_episode(countdown(goal_at=30, max_steps=8))
    assert (capped["success"], capped["steps"], capped["time_to_goal_s"]) == (False, 8, None)
    crashed = run_episode(countdown(goal_at=2, hit_at=4, stop_on_success=False))
    assert (crashed["success"], crashed["collision"], crashed["steps"]) == (True, True, 4)
    assert "diverged" not in crashed  # only the env's own failure flags are columns


def test_rows_have_the_failure_flags_of_their_env():
    s2 = run_episode(EpisodeJob("mg/S2VectorField-v0", policy="training.scripted:hold_still", max_steps=3))
    assert list(s2) == ["seed", "success", "steps", "time_to_goal_s", "return"]  # S² has no failure flags
    with pytest.raises(ValueError, match=r"failure flags \['collision'\] clash with the job's tags"):
        run_episode(countdown(goal_at=2, tags={"collision": "x"}))
    at_goal = run_episode(countdown(goal_at=0))
    assert (at_goal["success"], at_goal["steps"], at_goal["time_to_goal_s"]) == (True, 0, 0.0)


# --- summaries -------------------------------------------------------------------------------------
def test_summarise_counts_per_group_in_first_seen_order():
    def row(method, scene, success, collision, time):
        return {
            "method": method,
            "scene": scene,
            "goal": "position",
            "success": success,
            "collision": collision,
            "time_to_goal_s": time,
        }

    rows = [
        row("cep", "cage_1", True, False, 2.0),
        row("random", "cage_1", False, True, None),
        row("cep", "cage_1", True, True, 4.0),
        row("cep", "cross", False, False, None),
        row("random", "cage_1", False, False, None),
        row("cep", "cage_1", False, True, None),
    ]
    assert summarise(rows) == [
        {
            "method": "cep",
            "scene": "cage_1",
            "goal": "position",
            "episodes": 3,
            "success": 2,
            "collide": 2,
            "mean_time_to_goal_s": 3.0,
        },
        {
            "method": "random",
            "scene": "cage_1",
            "goal": "position",
            "episodes": 2,
            "success": 0,
            "collide": 1,
            "mean_time_to_goal_s": None,
        },
        {
            "method": "cep",
            "scene": "cross",
            "goal": "position",
            "episodes": 1,
            "success": 0,
            "collide": 0,
            "mean_time_to_goal_s": None,
        },
    ]
    assert summarise(rows, by=("method",))[0] == {
        "method": "cep",
        "episodes": 4,
        "success": 2,
        "collide": 2,
        "mean_time_to_goal_s": 3.0,
    }
    with pytest.raises(KeyError, match="seed"):
        summarise(rows, by=("seed",))


# --- errors and the command-line helper ------------------------------------------------------------
@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("training.scripted.hold_still", "not a 'module:function' path"),
        ("training.no_such_module:policy", "cannot import module 'training.no_such_module'"),
        ("training.scripted:no_such_policy", "has no attribute 'no_such_policy'"),
        ("training.scripted:__doc__", "not a callable factory"),
    ],
)
def test_bad_policy_path_is_a_clear_error_before_any_worker_starts(path, message):
    job = EpisodeJob(CAGE, policy=path, max_steps=1)
    with pytest.raises(PolicyPathError, match=message):
        run_episodes([job], workers=2, progress=False)
    with pytest.raises(PolicyPathError, match=message):
        run_episode(job)


def test_bad_arguments():
    with pytest.raises(ValueError, match="overwritten"):
        EpisodeJob(CAGE, tags={"seed": 1})
    with pytest.raises(ValueError, match="backend"):
        run_episodes([], backend="dask")
    with pytest.raises(ValueError, match="backend='ray'"):
        run_episodes([], address="auto")
    assert run_episodes([], workers=2, progress=False) == []


def test_runner_arguments():
    parser = add_runner_arguments(argparse.ArgumentParser(), episodes=5)
    args = parser.parse_args([])
    assert (args.episodes, args.seed, args.json) == (5, 0, None)
    assert runner_kwargs(args) == {"workers": 1, "backend": "process", "address": None}
    args = parser.parse_args(["--workers", "4", "--address", "auto", "--seed", "3", "--json", "out.json"])
    assert runner_kwargs(args) == {"workers": 4, "backend": "ray", "address": "auto"}
    assert episode_seeds(args.seed, args.episodes) == [3, 4, 5, 6, 7]
    with pytest.raises(SystemExit):
        parser.parse_args(["--workers", "0"])
