"""The RRT-Connect peg demonstrations: deterministic, collision-free, within limits, cached."""

import multiprocessing

import gymnasium as gym
import numpy as np
import pytest

from mg_envs.core import cache
from mg_envs.se2_peg import demos, planning


@pytest.fixture
def cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path))
    return tmp_path


@pytest.fixture
def three_demos(cache_folder):
    return demos.peg_demonstrations(3, seed=5, workers=1, progress=False)


def test_same_seed_gives_identical_demos_whatever_the_workers(three_demos, tmp_path, monkeypatch):
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "other"))
    again = demos.peg_demonstrations(3, seed=5, workers=2, progress=False)
    for a, b in zip(three_demos.configurations + three_demos.poses, again.configurations + again.poses):
        np.testing.assert_array_equal(a, b)
    other_seed = demos.peg_demonstrations(1, seed=6, workers=1, progress=False)
    assert not np.array_equal(other_seed.configurations[0][0], three_demos.configurations[0][0])


def test_demos_end_at_rest_at_the_insertion_pose_within_the_speed_limits(three_demos):
    for q, poses in zip(three_demos.configurations, three_demos.poses):
        np.testing.assert_allclose(q[-1], three_demos.goal_configuration, atol=1e-9)
        np.testing.assert_allclose(poses[-1], three_demos.goal_pose, atol=1e-6)
        speeds = np.abs(np.diff(q, axis=0)) / three_demos.dt
        assert speeds.max() <= planning.MAX_JOINT_SPEED * 1.01
        assert speeds[-1].max() < 0.05 and speeds[0].max() < 0.05  # from rest, to rest
        np.testing.assert_allclose(poses[:, 2], np.broadcast_to([0.0, 0.0, 1.0], (len(poses), 3)))
        assert np.abs(np.arctan2(poses[:, 1, 0], poses[:, 0, 0])).max() <= planning.MAX_HEADING + 1e-9


def test_demos_replayed_in_the_simulation_insert_the_peg_without_contact(three_demos):
    env = gym.make("mg/SE2Peg-v0").unwrapped
    for q in three_demos.configurations:
        env.reset(seed=0)
        env.set_robot_state(q[0])
        for t in range(1, len(q) + 50):
            target = q[min(t, len(q) - 1)]
            _, _, terminated, _, info = env.step(np.clip((target - env.q) / env.control_dt / 2.0, -1, 1))
            assert not terminated and not info["collision"]
        assert info["success"]


def test_demo_configurations_keep_their_final_clearance(three_demos):
    planner_checker = gym.make("mg/SE2Peg-v0").unwrapped.checker
    for q in three_demos.configurations:
        assert min(planner_checker.distance(c) for c in q) >= planning.FINAL_CLEARANCE


def test_the_cache_serves_the_second_call_and_rebuilds_a_corrupted_file(three_demos, cache_folder, monkeypatch):
    (path,) = cache_folder.glob("se2_peg_demos-*.npz")
    generate, calls = demos._generate, []
    monkeypatch.setattr(demos, "_generate", lambda *args: calls.append(args) or generate(*args))
    cached = demos.peg_demonstrations(3, seed=5, workers=1, progress=False)
    assert calls == []
    np.testing.assert_array_equal(cached.poses[2], three_demos.poses[2])
    path.write_bytes(path.read_bytes()[:-10])  # truncated: its checksum no longer matches
    rebuilt = demos.peg_demonstrations(3, seed=5, workers=1, progress=False)
    assert len(calls) == 1
    np.testing.assert_array_equal(rebuilt.poses[2], three_demos.poses[2])


def test_the_generators_source_is_part_of_the_cache_key(monkeypatch):
    key = cache.source_version(demos, planning)
    monkeypatch.setattr(cache.inspect, "getsource", lambda module: "edited")
    assert cache.source_version(demos, planning) != key


def _plan_twice(queue):
    import gymnasium as gym

    env = gym.make("mg/SE2Peg-v0").unwrapped
    planner = planning.InsertionPlanner(env.robot, env.checker, env.goal_configuration)
    env.reset(seed=0)
    planner.rrt_connect(env.q, seed=3)
    try:
        planner.rrt_connect(env.q, seed=4)
    except RuntimeError as error:
        queue.put(str(error))
    else:
        queue.put("no error")


def test_planning_twice_in_one_process_is_refused_because_ompls_seed_is_set_once():
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    process = context.Process(target=_plan_twice, args=(queue,))
    process.start()
    message = queue.get(timeout=60)
    process.join()
    assert "OMPL's random generator was used before in this process" in message


def test_subset_and_bad_counts(three_demos):
    assert len(three_demos.subset(2)) == 2
    with pytest.raises(ValueError, match="count must be in 1 ... 3"):
        three_demos.subset(4)
    with pytest.raises(ValueError, match="count must be >= 1"):
        demos.peg_demonstrations(0)
