"""mg/GraspMug-v0: the action ↔ pose mapping, a known grasp through the env, a collision, the
mug sets."""

import gymnasium as gym
import numpy as np
import pytest
import torch

from mg_envs.grasp_mug.env import REACH, action_to_pose, pose_to_action, reference_pose
from mg_envs.grasp_mug.family import is_held_out
from mg_envs.grasp_mug.grasp_check import TCP_OFFSET
from mg_envs.lie import se3


def test_actions_and_poses_map_both_ways():
    env = gym.make("mg/GraspMug-v0").unwrapped
    env.reset(seed=0)
    generator = torch.Generator().manual_seed(0)
    poses = se3.random((50,), generator=generator).numpy()
    poses[:, :3, 3] = reference_pose(env.mug)[:3, 3] + 0.9 * REACH * (2 * np.random.default_rng(0).random((50, 3)) - 1)
    for pose in poses:
        action = pose_to_action(pose, env.mug)
        assert np.all(np.abs(action) <= 1.0)
        np.testing.assert_allclose(action_to_pose(action, env.mug), pose, atol=1e-6)
    np.testing.assert_allclose(action_to_pose(np.zeros(6), env.mug), reference_pose(env.mug))
    far = reference_pose(env.mug)
    far[0, 3] += 2 * REACH
    assert pose_to_action(far, env.mug)[0] == 1.0  # beyond the reach: moved to its edge


def rim_grasp(env) -> np.ndarray:
    """A hand-placed grasp of the wall at the rim, opposite the handle: approach down, the pads
    either side of the wall, the tool centre 1.5 cm below the rim."""
    mug = env.mug
    azimuth = mug.handle_azimuth + np.pi
    radial = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    pose = np.eye(4)
    pose[:3, 2] = [0.0, 0.0, -1.0]
    pose[:3, 1] = radial
    pose[:3, 0] = np.cross(pose[:3, 1], pose[:3, 2])
    tcp = (mug.radius - mug.wall_thickness / 2) * radial + [0.0, 0.0, mug.height - 0.015]
    pose[:3, 3] = tcp - TCP_OFFSET * pose[:3, 2]
    return pose


def test_a_hand_placed_rim_grasp_holds_and_a_pose_inside_the_mug_collides():
    env = gym.make("mg/GraspMug-v0")
    obs, info = env.reset(seed=2)
    assert env.observation_space.contains(obs) and not is_held_out(info["mug_index"])
    obs, reward, terminated, truncated, info = env.step(pose_to_action(rim_grasp(env.unwrapped), env.unwrapped.mug))
    assert info["success"] and reward == 1.0 and terminated and not truncated
    assert info["carried"][2] > 0.05  # lifted with the palm
    env.reset(seed=2)
    _, reward, _, _, info = env.step(np.zeros(6, dtype=np.float32))  # the palm on the mug's axis: in the walls
    assert info["collision"] and not info["success"] and reward == 0.0


def test_the_mug_sets_follow_the_familys_split():
    held = gym.make("mg/GraspMug-v0", mugs="held-out").unwrapped
    drawn = {held.reset(seed=seed)[1]["mug_index"] for seed in range(20)}
    assert drawn <= {4, 9, 14, 19, 24, 29, 34, 39} and len(drawn) > 3
    with pytest.raises(ValueError, match="mugs must be one of"):
        gym.make("mg/GraspMug-v0", mugs="test")
    with pytest.raises(ValueError, match="has no 'held-out' mugs"):
        gym.make("mg/GraspMug-v0", mugs="held-out", family_size=3)


def test_mg_record_runs_the_dif_policy(tmp_path, capsys):
    from training.cli import main

    main(
        [
            "record",
            "mg/GraspMug-v0",
            "--policy",
            "dif",
            "--steps",
            "1",
            "--size",
            "48",
            "--out",
            str(tmp_path / "g.gif"),
        ]
    )
    printed = capsys.readouterr().out
    assert "dif in mg/GraspMug-v0:" in printed and "after 1 steps (3.00 s)" in printed  # one step: the whole test
    assert (tmp_path / "g.gif").stat().st_size > 0 and (tmp_path / "g.png").stat().st_size > 0
