"""The pouring demonstrations: rest to rest at the pouring pose, a late tilt, clear of
everything, pouring when replayed, deterministic and cached."""

import numpy as np
import pytest

from mg_envs.se3_pour import demos, poses, scene
from mg_envs.se3_pour.env import SE3PourEnv

COUNT = 3


@pytest.fixture(scope="module")
def demo_set(tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MG_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        first = demos.pour_demonstrations(COUNT, seed=7, progress=False)
        again = demos.pour_demonstrations(COUNT, seed=7, progress=False)  # from the cache
    return first, again


def test_demonstrations_run_from_an_upright_start_to_the_pouring_pose(demo_set):
    demo_set, _ = demo_set
    robot = SE3PourEnv().robot
    assert len(demo_set) == COUNT
    for joints, path in zip(demo_set.configurations, demo_set.poses):
        assert np.abs(path[-1] - demo_set.goal_pose).max() < demos.CONVERGED
        assert np.degrees(poses.cup_tilt(path[0])) <= 15.0 + 1e-6
        np.testing.assert_allclose(path, [robot.fk(q) @ scene.cup_offset_from_flange() for q in joints], atol=1e-12)
        speeds = np.linalg.norm(np.diff(path[:, :3, 3], axis=0), axis=1) / demos.DT
        assert speeds[0] < 0.01 and speeds[-1] < 0.05 and speeds.max() < 1.0  # from rest, smooth
        tilts = np.degrees([poses.cup_tilt(pose) for pose in path])
        late = len(path) - int(round((demos.TILT_DURATION[1] + demos.TILT_LEAD[1] + demos.MAX_CONVERGENCE) / demos.DT))
        assert tilts[: max(late, 1)].max() < 30.0  # upright until the tilt
        assert tilts[-1] == pytest.approx(140.0, abs=0.5)


def test_demonstrations_keep_clear_and_pour_when_replayed(demo_set):
    demo_set, _ = demo_set
    env = SE3PourEnv(start="demo")
    assert (demo_set.balls >= demos.MIN_BALLS).all()
    for joints in demo_set.configurations:
        assert min(env.checker.clearances(q)[0] for q in joints) >= demos.PATH_CLEARANCE
        env.reset(seed=0)
        balls, collided = demos.replay(env, joints)
        assert balls >= demos.MIN_BALLS and not collided


def test_demonstrations_are_deterministic_and_cached(demo_set, tmp_path, monkeypatch):
    first, again = demo_set
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path))
    fresh = demos.pour_demonstrations(1, seed=7, progress=False)  # generated anew: the same first demo
    np.testing.assert_array_equal(fresh.poses[0], first.poses[0])
    for a, b in zip(first.poses + first.configurations, again.poses + again.configurations):
        np.testing.assert_array_equal(a, b)
    starts = np.array([path[0, :3, 3] for path in first.poses])
    assert np.linalg.norm(starts[0] - starts[1]) > 0.05  # different starts
