"""`mg eval demos`: the split, the geodesic baseline, the metrics' rows, the figure and the errors."""

import json

import numpy as np
import pytest
import torch

from mg_envs.lie import se3
from training.cli import main
from training.experiments.demos import geodesic, path_metrics, split
from training.train.iflow import demonstrations_file, read_demonstrations, xyzrpy_to_matrix


def curved_demos(count: int = 6, samples: int = 50) -> np.ndarray:
    """xyzrpy rows: bowed paths from spread starts to (0.5, 0, 0.3, 0, 0, 0), bell-shaped in time."""
    rng = np.random.default_rng(3)
    goal = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, samples))[:, None]
    demos = []
    for _ in range(count):
        start = goal + rng.uniform([-0.3, -0.3, -0.2, -0.6, -0.6, -0.6], [0.3, 0.3, 0.2, 0.6, 0.6, 0.6])
        bow = np.sin(np.pi * s) * np.array([0.0, 0.0, 0.08, 0.0, 0.0, 0.0])
        demos.append(start + (goal - start) * s + bow)
    return np.stack(demos)


def test_split_is_seeded_disjoint_and_leaves_two_to_fit():
    parts = split(10, 0.2, seed=4)
    assert parts == split(10, 0.2, seed=4) and parts != split(10, 0.2, seed=5)
    assert len(parts.held_out) == 2 and sorted(parts.train + parts.held_out) == list(range(10))
    assert len(split(3, 0.9, 0).train) == 2 and len(split(3, 0.01, 0).held_out) == 1


def test_the_geodesic_runs_at_constant_speed_then_rests_at_the_goal():
    generator = torch.Generator().manual_seed(0)
    start, goal = se3.random((), generator).numpy(), se3.random((), generator).numpy()
    path = geodesic(start, goal, "se3", samples=11, total=20)
    np.testing.assert_allclose(path[0], start, atol=1e-12)
    np.testing.assert_allclose(path[10:], np.broadcast_to(goal, (10, 4, 4)), atol=1e-12)
    steps = se3.log(se3.inverse(torch.as_tensor(path[:10])) @ torch.as_tensor(path[1:11])).numpy()
    np.testing.assert_allclose(steps, np.broadcast_to(steps[0], steps.shape), atol=1e-12)  # one twist each step


def test_a_path_measured_against_itself_has_no_error():
    demo = xyzrpy_to_matrix(curved_demos(1)[0])
    row = path_metrics(np.concatenate([demo, np.repeat(demo[-1:], len(demo), 0)]), demo, demo[-1], "se3")
    assert row["timed_m"] == row["timed_rad"] == row["dtw_m"] == row["frechet_m"] == 0.0
    assert row["shape_m"] < 1e-12 and row["final_m_1x"] == row["final_rad_2x"] == 0.0


def test_eval_demos_writes_rows_for_the_field_and_the_geodesic(tmp_path, capsys):
    demos, out = tmp_path / "demos.npy", tmp_path / "demos.json"
    np.save(demos, curved_demos())
    main(["eval", "demos", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3", "--holdout", "0.34",
          "--iterations", "5", "--steps", "2", "--smooth", "7", "--align-ends", "--json", str(out)])  # fmt: skip
    document = json.loads(out.read_text())
    rows, meta = document["rows"], document["meta"]
    assert meta["held_out"] == split(6, 0.34, 0).held_out and len(rows) == 2 * len(meta["held_out"])
    assert {row["path"] for row in rows} == {"field", "geodesic"}
    preparation = {"outlier_mads": 0.0, "trim_rest": 0.0, "smooth": 7, "align_ends": True, "retime": False}
    assert meta["preparation"] == preparation
    for row in rows:
        assert all(np.isfinite(value) for key, value in row.items() if key != "path" and value is not None)
        if row["path"] == "geodesic":  # it reaches the goal by the demonstration's end
            assert row["final_m_1x"] < 1e-12 and row["final_rad_1x"] < 1e-12
    assert (tmp_path / "demos" / "reproductions.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "held_out" in printed and "fit in" in printed  # the summary table and the fit time


def test_the_shipped_pouring_demonstrations_come_with_their_licence():
    path = demonstrations_file("lieflows-pouring")
    demos = read_demonstrations("lieflows-pouring", "xyzrpy", "se3")
    assert len(demos) == 63 and min(len(d) for d in demos) == 70 and max(len(d) for d in demos) == 393
    notice = (path.parent / "lieflows_pouring_LICENSE.txt").read_text()
    assert "MIT License" in notice and "Julen Urain" in notice


@pytest.mark.parametrize(
    "options, message",
    [
        (["--holdout", "1.5"], "--holdout: must be a number between 0 and 1"),
        (["--holdout", "0"], "--holdout: must be a number between 0 and 1"),
        (["--smooth", "4"], "--smooth: must be 0 (no smoothing) or an odd window"),
        (["--trim-rest", "1"], "--trim-rest: must be a fraction of the peak speed"),
        (["--outlier-mads", "nan"], "--outlier-mads: must be a finite number >= 0"),
    ],
)
def test_bad_options_are_usage_errors(tmp_path, capsys, options, message):
    demos = tmp_path / "demos.npy"
    np.save(demos, curved_demos())
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "demos", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3", *options])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_too_few_demonstrations_for_a_split_is_a_usage_error(tmp_path, capsys):
    demos = tmp_path / "demos.npy"
    np.save(demos, curved_demos(2))
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "demos", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3"])
    assert exit_info.value.code == 2 and "at least 3" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_a_slow_copy_of_the_demonstration_matches_it_once_given_the_duration():
    demo = xyzrpy_to_matrix(curved_demos(1, 60)[0])
    goal = demo[-1]
    slow = xyzrpy_to_matrix(np.concatenate([curved_demos(1, 150)[0], np.repeat(curved_demos(1, 150)[0][-1:], 30, 0)]))
    row = path_metrics(slow, demo, goal, "se3")  # the same path at 40 % of the speed
    assert row["timed_m"] > 0.05 and row["matched_m"] < 0.2 * row["timed_m"] and row["shape_m"] < 2e-3
    geodesic_row = path_metrics(geodesic(demo[0], goal, "se3", 60, 120), demo, goal, "se3")
    assert geodesic_row["matched_m"] == pytest.approx(geodesic_row["timed_m"], rel=1e-9)


def s2_demos(count: int = 5, samples: int = 40) -> np.ndarray:
    """Unit vectors along great-circle arcs from spread starts to the north pole."""
    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    demos = []
    for _ in range(count):
        azimuth, polar = rng.uniform(0, 2 * np.pi), rng.uniform(0.5, 1.5)
        angle = polar * (1 - s)
        demos.append(np.hstack([np.sin(angle) * np.cos(azimuth), np.sin(angle) * np.sin(azimuth), np.cos(angle)]))
    return np.stack(demos)


def se2_demos(count: int = 5, samples: int = 40) -> np.ndarray:
    """Planar poses (3, 3) along SE(2) geodesics Exp((1 - s)·ξ₀) to the identity."""
    from mg_envs.lie import se2

    rng = np.random.default_rng(6)
    s = torch.linspace(0.0, 1.0, samples, dtype=torch.float64)[:, None]
    starts = torch.as_tensor(rng.uniform([-0.4, -0.4, -1.0], [0.4, 0.4, 1.0], size=(count, 3)))
    return np.stack([se2.exp((1 - s) * xi).numpy() for xi in starts])


@pytest.mark.parametrize("chart, make", [("s2", s2_demos), ("se2", se2_demos)])
def test_eval_demos_measures_fields_on_s2_and_se2(tmp_path, chart, make):
    demos, out = tmp_path / "demos.npy", tmp_path / "demos.json"
    np.save(demos, make())
    main(["eval", "demos", "--demos", str(demos), "--chart", chart, "--iterations", "3", "--steps", "2",
          "--json", str(out)])  # fmt: skip
    rows = json.loads(out.read_text())["rows"]
    geodesic_rows = [row for row in rows if row["path"] == "geodesic"]
    assert geodesic_rows and all(row["final_m_1x"] < 1e-9 for row in geodesic_rows)
    assert ("timed_rad" in rows[0]) == (chart == "se2")
    # these demonstrations are geodesics to the goal at a constant rate: the baseline retraces them
    assert all(row["shape_m"] < 1e-6 and row["timed_m"] < 1e-9 for row in geodesic_rows)
    assert (tmp_path / "demos" / "reproductions.png").is_file()


@pytest.mark.parametrize("command", [["train", "iflow", "--out", "f.pt"], ["eval", "demos"]])
def test_the_command_line_defaults_are_the_models_own(command):
    """The parser keeps literals (`mg` starts without importing torch): they must be the constants."""
    from mg_policies.iflow.models import BOUNDED_HIDDEN, BOUNDED_STEPS
    from training.cli.main import build_parser
    from training.train.iflow import BOX_MARGIN

    args = build_parser().parse_args([*command, "--demos", "d.npy", "--chart", "se3"])
    assert (args.steps, args.hidden, args.box_margin) == (BOUNDED_STEPS, BOUNDED_HIDDEN, BOX_MARGIN)
