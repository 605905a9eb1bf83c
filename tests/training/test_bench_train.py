"""`mg bench train`: its arguments are checked before any timing, and a run times this tree
and a peer tree side by side."""

import json
from pathlib import Path

import pytest

from training.cli import main

TREE = Path(__file__).resolve().parents[2]
BASE = ["bench", "train", "mg/PuckHit-v0", "--algo", "sac"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--wrapper", "iflow-goal"], "does not fit mg/PuckHit-v0"),
        (["--wrapper", "cep", "--envs", "1,x"], "--envs"),
        (["--wrapper", "cep", "--peer-tree", "/tmp"], "not a checkout of mg"),
    ],
)
def test_bad_arguments_are_usage_errors_before_any_timing(extra, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([*BASE, *extra])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.slow  # four timing processes: .ci/run's second pass
def test_a_run_times_both_trees_and_their_ratio(tmp_path, capsys):
    out = tmp_path / "bench.json"
    main([*BASE, "--wrapper", "direct-osc", "--envs", "1,2", "--steps", "12", "--peer-tree", str(TREE),
          "--json", str(out)])  # fmt: skip
    rows = json.loads(out.read_text())["rows"]
    assert [(row["tree"], row["envs"]) for row in rows] == [
        ("this", 1), ("peer", 1), ("this", 2), ("peer", 2), ("this / peer", 1), ("this / peer", 2)
    ]  # fmt: skip
    assert all(row["env_steps_per_s"] > 0 and row["train_steps_per_s"] > 0 for row in rows)
    assert rows[0]["vectorization"] == "batched" and rows[1]["vectorization"] == "subprocess"
