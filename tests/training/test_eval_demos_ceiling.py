"""`mg eval demos --ceiling` and `--lieflows`: the training demonstrations' own closeness, the peer's checks."""

import json
import os
import sys

import numpy as np
import pytest

from training.cli import main
from training.experiments.demo_ceiling import anchored, best_per_metric, candidates, held_at_end
from training.experiments.demos import path_metrics
from training.train.iflow import xyzrpy_to_matrix

from .test_eval_demos import curved_demos, s2_demos


def test_an_anchored_demonstration_starts_at_the_start_and_keeps_its_end():
    demos = [xyzrpy_to_matrix(rows) for rows in curved_demos(2)]
    goal = demos[0][-1]
    moved = anchored(demos[1], demos[0][0], goal, "se3")
    np.testing.assert_allclose(moved[0], demos[0][0], atol=1e-12)
    np.testing.assert_allclose(moved[-1], demos[1][-1], atol=1e-12)
    np.testing.assert_allclose(anchored(demos[1], demos[1][0], goal, "se3"), demos[1], atol=1e-12)
    on_sphere = anchored(s2_demos()[1], s2_demos()[0][0], np.array([0.0, 0.0, 1.0]), "s2")
    np.testing.assert_allclose(on_sphere[0], s2_demos()[0][0], atol=1e-12)


def test_the_ceiling_is_each_metrics_best_training_demonstration():
    demos = [xyzrpy_to_matrix(rows) for rows in curved_demos(4)]
    held, goal = demos[0], demos[0][-1]
    length = 2 * len(held)
    assert len(held_at_end(held, length)) == length and len(held_at_end(held, 10)) == 10


    def ceiling_of(train):
        moved = candidates(held, train, goal, "se3", length)
        return best_per_metric([path_metrics(path, held, goal, "se3") for path in moved])

    each = [path_metrics(held_at_end(anchored(d, held[0], goal, "se3"), length), held, goal, "se3") for d in demos[1:]]
    ceiling = ceiling_of(demos[1:])
    assert ceiling["timed_m"] == min(row["timed_m"] for row in each) > 0
    assert ceiling["frechet_m"] == min(row["frechet_m"] for row in each)
    # the held-out demonstration among the training ones: nothing is closer than itself
    itself = ceiling_of(demos)
    assert itself["timed_m"] < 1e-12 and itself["dtw_m"] < 1e-9 and itself["final_m_2x"] < 1e-12


def test_eval_demos_ceiling_rows(tmp_path):
    demos, out = tmp_path / "demos.npy", tmp_path / "demos.json"
    np.save(demos, curved_demos())
    main(["eval", "demos", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3", "--holdout", "0.34",
          "--iterations", "3", "--steps", "2", "--ceiling", "--json", str(out)])  # fmt: skip
    document = json.loads(out.read_text())
    ceiling = [row for row in document["rows"] if row["path"] == "ceiling"]
    assert [row["demo"] for row in ceiling] == document["meta"]["held_out"] and document["meta"]["ceiling"]
    assert all(0 < row["timed_m"] < 1 for row in ceiling)


@pytest.mark.parametrize(
    "options, message",
    [
        (["--lieflows", "."], "--lieflows needs --lieflows-python"),
        (["--lieflows-python", sys.executable], "--lieflows-python names the Python of --lieflows DIR"),
        (["--lieflows", ".", "--lieflows-python", "no-such-python"], "--lieflows-python no-such-python: no such"),
        (["--lieflows", ".", "--lieflows-python", sys.executable], "not a LieFlows checkout (no liesvf/__init__.py)"),
        (["--lieflows", ".", "--lieflows-python", sys.executable, "--chart", "se2"], "(--chart se3), not --chart se2"),
        (["--lieflows", ".", "--lieflows-python", sys.executable, "--lieflows-epochs", "0"], "--lieflows-epochs"),
    ],
)
def test_lieflows_options_are_checked_before_any_work(tmp_path, capsys, options, message):
    demos = tmp_path / "demos.npy"
    np.save(demos, curved_demos())
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "demos", "--demos", str(demos), "--format", "xyzrpy", "--chart", "se3", *options,
              "--json", str(tmp_path / "out.json")])  # fmt: skip
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out").exists()


LIEFLOWS = os.environ.get("MG_LIEFLOWS"), os.environ.get("MG_LIEFLOWS_PYTHON")


@pytest.mark.slow
@pytest.mark.skipif(None in LIEFLOWS, reason="needs MG_LIEFLOWS (a LieFlows checkout) and MG_LIEFLOWS_PYTHON")
def test_lieflows_is_fitted_and_rolled_out_by_its_own_code(tmp_path):
    out = tmp_path / "demos.json"
    np.save(tmp_path / "demos.npy", curved_demos())
    main(["eval", "demos", "--demos", str(tmp_path / "demos.npy"), "--format", "xyzrpy", "--chart", "se3",
          "--holdout", "0.34", "--iterations", "3", "--steps", "2", "--lieflows", LIEFLOWS[0],
          "--lieflows-python", LIEFLOWS[1], "--lieflows-epochs", "2", "--json", str(out)])  # fmt: skip
    document = json.loads(out.read_text())
    peer = document["meta"]["lieflows"]
    rows = [row for row in document["rows"] if row["path"] == "lieflows"]
    assert [row["demo"] for row in rows] == document["meta"]["held_out"] and peer["epochs"] == 2
    assert peer["fit_s"] > 0 and peer["diverged"] == [] and peer["goal_from_mg_goal_m"] < 1e-6
    assert all(np.isfinite(row["timed_m"]) and row["timed_m"] < 1 for row in rows)


def test_a_failing_lieflows_worker_is_reported_with_its_stderr(tmp_path):
    from mg_envs.errors import PeerError
    from training.experiments.lieflows_peer import PACKAGE_FILES, LieFlowsPeer

    for name in PACKAGE_FILES:  # the files the check looks for, without the modules the worker imports
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("")
    demos = [xyzrpy_to_matrix(rows) for rows in curved_demos(3)]
    peer = LieFlowsPeer(sys.executable, str(tmp_path), epochs=1)
    message = "(?s)exited with status 1; its stderr ends: .*cannot import name 'dynamic_systems' from 'liesvf'"
    with pytest.raises(PeerError, match=message):
        peer.fit_and_reproduce(demos[:2], np.stack([demos[2][0]]), dt=0.01, steps=3, seed=0)


@pytest.mark.parametrize(
    "options, message",
    [
        (["--lieflows", "."], "--lieflows needs --lieflows-python"),
        (["--lieflows", ".", "--lieflows-python", sys.executable], "not a LieFlows checkout (no liesvf/__init__.py)"),
    ],
)
def test_lasa_s2_checks_its_lieflows_options_before_any_fit(tmp_path, capsys, options, message):
    with pytest.raises(SystemExit) as exit_info:
        main(["eval", "lasa-s2", "--shapes", "Angle", "--models", "bounded", *options,
              "--json", str(tmp_path / "out.json")])  # fmt: skip
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.skipif(None in LIEFLOWS, reason="needs MG_LIEFLOWS (a LieFlows checkout) and MG_LIEFLOWS_PYTHON")
def test_lieflows_s2_rows_sit_beside_the_fields_rows(tmp_path):
    out = tmp_path / "lasa.json"
    main(["eval", "lasa-s2", "--shapes", "Angle", "--models", "bounded", "--iterations", "3", "--lieflows",
          LIEFLOWS[0], "--lieflows-python", LIEFLOWS[1], "--lieflows-epochs", "1", "--json", str(out)])  # fmt: skip
    rows = {row["model"]: row for row in json.loads(out.read_text())["rows"]}
    assert set(rows) == {"bounded", "lieflows"} and rows["lieflows"]["shape"] == "Angle"
    assert 0 <= rows["lieflows"]["instability_pct"] <= 100 and np.isfinite(rows["lieflows"]["mse"])
    assert (tmp_path / "lasa" / "checkpoints" / "lieflows_Angle_reproductions.npy").is_file()
