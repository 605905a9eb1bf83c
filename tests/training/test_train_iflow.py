"""`mg train iflow`: the user's demonstrations, their goal, their errors, and the checkpoint."""

import math

import numpy as np
import pinocchio as pin
import pytest
import torch

from mg_envs.lie import se3
from mg_policies.iflow import load_checkpoint
from mg_policies.iflow.preprocess import karcher_mean
from training.cli import main
from training.train.iflow import xyzrpy_to_matrix


def test_xyzrpy_rows_are_rz_ry_rx_poses():
    rows = np.array([[0.1, -0.2, 0.3, 0.3, -0.2, 1.1], [0.0, 0.0, 0.0, 0.0, 0.0, math.pi / 2]])
    poses = xyzrpy_to_matrix(rows)
    np.testing.assert_allclose(poses[0, :3, :3], pin.rpy.rpyToMatrix(0.3, -0.2, 1.1), atol=1e-12)
    np.testing.assert_allclose(poses[0, :3, 3], [0.1, -0.2, 0.3])
    np.testing.assert_allclose(poses[1, :3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)  # yaw: x -> y
    np.testing.assert_allclose(poses[:, 3], [[0, 0, 0, 1]] * 2)


def test_karcher_mean_of_symmetric_poses_is_their_centre():
    generator = torch.Generator().manual_seed(0)
    centre = se3.random((), generator)
    xi = 0.3 * torch.randn(4, 6, generator=generator, dtype=torch.float64)
    poses = centre @ se3.exp(torch.cat([xi, -xi]))
    np.testing.assert_allclose(karcher_mean(poses.numpy(), "se3"), centre.numpy(), atol=1e-9)
    north = np.array([0.0, 0.0, 1.0])
    ring = np.array(
        [
            [math.sin(0.4) * math.cos(a), math.sin(0.4) * math.sin(a), math.cos(0.4)]
            for a in (0, 2 * math.pi / 3, 4 * math.pi / 3)
        ]
    )
    np.testing.assert_allclose(karcher_mean(ring @ pin.rpy.rpyToMatrix(0, 0, 0.7).T, "s2"), north, atol=1e-9)


def straight_demos(count: int = 3, points: int = 40) -> np.ndarray:
    """xyzrpy rows of straight motions from spread starts to the pose (0.5, 0, 0.3, 0, 0, 0)."""
    starts = np.array(
        [[0.2, 0.3, 0.5, 0.4, -0.3, 0.8], [0.8, -0.2, 0.4, -0.5, 0.2, -1.0], [0.4, 0.1, 0.1, 0.2, 0.6, 0.3]]
    )
    goal = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    s = np.linspace(0.0, 1.0, points)[:, None] ** 0.5
    return np.stack([start + (goal - start) * s for start in starts[:count]])


def test_train_iflow_fits_xyzrpy_demos_and_records_their_goal(tmp_path, capsys):
    demos, out = tmp_path / "demos.npy", tmp_path / "field.pt"
    np.save(demos, straight_demos())
    main(["train", "iflow", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3", "--iterations", "20",
          "--out", str(out)])  # fmt: skip
    field, config = load_checkpoint(out)
    np.testing.assert_allclose(config["goal"], xyzrpy_to_matrix(np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0])), atol=1e-9)
    assert config["chart"] == "se3" and config["format"] == "xyzrpy" and config["mse_after"] < config["mse_before"]
    assert config["diverged_at"] is None and config["restored_from"] is None
    point = torch.as_tensor(xyzrpy_to_matrix(straight_demos()[0, 0]), dtype=torch.float32)
    velocity = field.velocity(point, torch.as_tensor(config["goal"], dtype=torch.float32))
    assert velocity.shape == (6,) and torch.isfinite(velocity).all()
    assert "wrote" in capsys.readouterr().out


def stretched_rotations() -> np.ndarray:
    """Matrix demos whose second demonstration's rotations are scaled by 1.1."""
    poses = xyzrpy_to_matrix(straight_demos())
    poses[1, :, :3, :3] *= 1.1
    return poses


def bad_demos(tmp_path, array, name="demos.npy"):
    path = tmp_path / name
    np.save(path, array)
    return str(path)


XYZRPY_SE3 = ["--format", "xyzrpy", "--chart", "se3"]


@pytest.mark.parametrize(
    ("make", "options", "message"),
    [
        (lambda tmp: str(tmp / "missing.npy"), XYZRPY_SE3, "no such file"),
        (
            lambda tmp: bad_demos(tmp, straight_demos()[..., :5]),
            XYZRPY_SE3,
            "demonstration 0 has shape (40, 5); xyzrpy",
        ),
        (
            lambda tmp: bad_demos(tmp, np.where(np.arange(40)[:, None] == 3, np.nan, straight_demos()[1])[None]),
            XYZRPY_SE3,
            "demonstration 0 has NaN or infinite entries at rows [3]",
        ),  # fmt: skip
        (
            lambda tmp: bad_demos(tmp, straight_demos()),
            ["--format", "xyzrpy", "--chart", "se2"],
            "it needs --chart se3",
        ),
        (lambda tmp: bad_demos(tmp, stretched_rotations()), ["--chart", "se3"], "demonstration 1: rows [0, 1, 2"),
        (
            lambda tmp: bad_demos(tmp, straight_demos()),
            [*XYZRPY_SE3, "--goal", "nowhere.npy"],
            "--goal takes mean-final",
        ),
        (lambda tmp: bad_demos(tmp, np.zeros((0, 40, 6))), XYZRPY_SE3, "holds no demonstrations"),
        (lambda tmp: empty_npz(tmp), XYZRPY_SE3, "holds no demonstrations"),
        (lambda tmp: bad_demos(tmp, straight_demos()), [*XYZRPY_SE3, "--goal", "{tmp}/text.npy"], "is not a .npy file"),
        (lambda tmp: bad_demos(tmp, straight_demos()), [*XYZRPY_SE3, "--goal", "{tmp}/objects.npy"], "is not a .npy"),
        (lambda tmp: bad_demos(tmp, straight_demos()), [*XYZRPY_SE3, "--goal", "{tmp}/goal.npz"], "is an .npz archive"),
        (lambda tmp: bad_demos(tmp, straight_demos()), [*XYZRPY_SE3, "--goal", "{tmp}/words.npy"], "holds <U5 values"),
        (lambda tmp: bad_demos(tmp, straight_demos()), [*XYZRPY_SE3, "--dt", "1e-300"], "velocities overflow"),
    ],
)
def test_bad_demonstrations_are_usage_errors(tmp_path, capsys, make, options, message):
    (tmp_path / "text.npy").write_text("0 0 0 0 0 0")
    np.save(tmp_path / "objects.npy", np.array([{"x": 1}], dtype=object), allow_pickle=True)
    np.savez(tmp_path / "goal.npz", goal=np.zeros(6))
    np.save(tmp_path / "words.npy", np.array(["hello"] * 6))
    options = [option.format(tmp=tmp_path) for option in options]
    out = tmp_path / "x.pt"
    argv = ["train", "iflow", "--demos", make(tmp_path), *options, "--iterations", "2", "--out", str(out)]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2 and not out.exists()
    last = capsys.readouterr().err.splitlines()[-1]
    assert last.startswith("mg: error: ") and message in last


def empty_npz(tmp_path) -> str:
    np.savez(tmp_path / "empty.npz")
    return str(tmp_path / "empty.npz")


def test_demonstrations_through_a_half_turn_from_the_goal_leave_the_chart(tmp_path, capsys):
    """A demo whose first pose is turned by pi about z from the goal starts on the boundary of
    the first cover (the excluded set), where no field of the chart is defined."""
    rows = np.zeros((1, 20, 6))
    rows[0, :, 5] = np.linspace(math.pi, 0.0, 20)
    goal = tmp_path / "goal.npy"
    np.save(goal, np.zeros(6))
    argv = ["train", "iflow", "--demos", bad_demos(tmp_path, rows), "--format", "xyzrpy", "--chart", "se3"]
    with pytest.raises(SystemExit):
        main([*argv, "--goal", str(goal), "--iterations", "2", "--out", str(tmp_path / "x.pt")])
    assert "excluded set" in capsys.readouterr().err.splitlines()[-1]
