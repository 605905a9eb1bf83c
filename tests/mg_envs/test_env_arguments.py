"""Env arguments of the wrong kind are refused by name at construction, actions that are not
real numbers by the name `action`, and GraspMug's renderers stay bounded."""

import math

import gymnasium as gym
import numpy as np
import pytest


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [
        ("mg/CageReach-v0", {"width": "480"}, "width must be an integer >= 1, got '480'"),
        ("mg/PuckHit-v0", {"width": math.nan}, "width must be an integer >= 1, got nan"),
        ("mg/SE3Pour-v0", {"height": 480.5}, "height must be an integer >= 1, got 480.5"),
        ("mg/S2VectorField-v0", {"width": True}, "width must be an integer >= 1, got True"),
        ("mg/GraspMug-v0", {"height": 0}, "height must be an integer >= 1, got 0"),
        ("mg/CageReach-v0", {"max_joint_acceleration": "10"}, "max_joint_acceleration must be a number or 7 numbers"),
        ("mg/PuckHit-v0", {"max_joint_acceleration": True}, "max_joint_acceleration must be a number or 7 numbers"),
        ("mg/PickClutter-v0", {"level": ["easy"]}, "level must be one of"),
        ("mg/GraspMug-v0", {"family_size": 10**7}, "family_size must be an integer in [1, 10000], got 10000000"),
        ("mg/PickClutter-v0", {"family_size": 40.0}, "family_size must be an integer in [1, 10000], got 40.0"),
        ("mg/GraspMug-v0", {"family_seed": -3}, "family_seed must be an integer >= 0, got -3"),
        ("mg/GraspMug-v0", {"mugs": ["all"]}, "mugs must be one of"),
    ],
)
def test_bad_env_arguments_name_the_argument(env_id, kwargs, message):
    with pytest.raises(ValueError) as error:
        gym.make(env_id, **kwargs)
    assert message in str(error.value)


def test_a_render_mode_that_is_no_string_is_refused_by_the_env_and_by_mg(capsys):
    """gymnasium.make itself calls str methods on render_mode; the env class and `mg` say what is wrong."""
    from mg_envs.cage_reach.env import CageReachEnv
    from training.cli import main

    with pytest.raises(ValueError, match="render_mode must be one of"):
        CageReachEnv(render_mode=1)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "mg/CageReach-v0", "--algo", "ppo", "--env-kwargs", '{"render_mode": 1}', "--timesteps", "10",
              "--out", "/tmp/mg-never-written"])  # fmt: skip
    assert exit_info.value.code == 2 and "render_mode must be a string or None" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["record", "mg/CageReach-v0", "--env-kwargs", '{"width": 3}', "--out", "/tmp/mg-never.gif"])
    assert exit_info.value.code == 2 and "which mg record sets itself" in capsys.readouterr().err


@pytest.mark.parametrize("env_id", ["mg/CageReach-v0", "mg/PuckHit-v0", "mg/GraspMug-v0"])
@pytest.mark.parametrize(
    ("action", "message"),
    [
        ("go", "action must be an array of numbers"),
        ({"x": 1.0}, "action must be an array of numbers"),
        ("complex", "action must be real, got complex numbers"),
    ],
)
def test_actions_that_are_not_real_numbers_are_refused(env_id, action, message):
    env = gym.make(env_id)
    env.reset(seed=0)
    if action == "complex":
        action = np.ones(env.action_space.shape, dtype=complex) * 0.1j
    with pytest.raises(ValueError, match=message):
        env.unwrapped.step(action)


def test_grasp_mug_keeps_one_renderer_and_frees_it_on_close():
    env = gym.make("mg/GraspMug-v0", mugs="all", render_mode="rgb_array", width=64, height=64)
    seen = set()
    for seed in range(12):
        env.reset(seed=seed)
        assert env.render().shape == (64, 64, 3)
        seen.add(env.unwrapped.mug_index)
        assert env.unwrapped._renderer[0] == env.unwrapped.mug_index
    assert len(seen) > 3  # several mugs rendered, one renderer held
    env.close()
    assert env.unwrapped._renderer is None


def test_pick_clutter_refuses_a_second_pick_until_reset():
    env = gym.make("mg/PickClutter-v0")
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(env.action_space.sample())
    assert terminated
    with pytest.raises(gym.error.ResetNeeded, match="call env.reset"):
        env.unwrapped.step(env.action_space.sample())
    env.reset(seed=1)
    env.unwrapped.step(np.zeros(env.action_space.shape))  # a new episode steps again


GRASP_RENDERING_RSS = """
import gymnasium as gym, mg_envs
def rss_mb():
    return int(next(line for line in open("/proc/self/status") if line.startswith("VmRSS")).split()[1]) / 1024
env = gym.make("mg/GraspMug-v0", mugs="all", render_mode="rgb_array")
seen, seed = set(), 0
while len(seen) < 40:  # every mug drawn (its grasp test and renderer made) at least once
    seen.add(env.reset(seed=seed)[1]["mug_index"])
    env.render()
    seed += 1
early = rss_mb()
for more in range(200):
    env.reset(seed=seed + more)
    env.render()
print(early, rss_mb())
env.close()
"""


@pytest.mark.slow  # 200 renders, about a minute: .ci/run's second pass
def test_grasp_mug_rendering_stays_bounded_over_200_resets_of_all_40_mugs():
    """One renderer at a time: once every mug has been drawn and rendered, 200 more resets add
    almost nothing (one renderer per mug grew by ~100 MB a mug). Alone this process stays at
    410-460 MB here; the bound checked is the growth, which does not depend on what runs beside."""
    import subprocess
    import sys

    early, late = map(float, subprocess.run([sys.executable, "-c", GRASP_RENDERING_RSS], capture_output=True,
                                            text=True, check=True).stdout.split()[-2:])  # fmt: skip
    assert late - early < 25, f"RSS grew from {early:.0f} MB to {late:.0f} MB"
    assert late < 600, f"RSS {late:.0f} MB"
