"""Checkpoint files: round trip, and a clear error for every kind of file that is not one."""

import pytest
import torch

from mg_envs.errors import CheckpointError
from mg_policies.common.checkpoints import load_payload, save_payload


def test_round_trip_and_reserved_keys(tmp_path):
    path = tmp_path / "new" / "a.pt"
    save_payload(path, "thing", {"weights": torch.arange(3.0), "config": {"n": 3}})
    payload = load_payload(path, "thing")
    assert payload["config"] == {"n": 3} and torch.equal(payload["weights"], torch.arange(3.0))
    with pytest.raises(ValueError, match=r"reserved"):
        save_payload(path, "thing", {"kind": "other"})


def test_missing_corrupt_foreign_and_other_kind_files_have_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint file at"):
        load_payload(tmp_path / "missing.pt", "thing")
    text = tmp_path / "notes.pt"
    text.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable torch file"):
        load_payload(text, "thing")
    good = tmp_path / "good.pt"
    save_payload(good, "thing", {"weights": torch.ones(100)})
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(CheckpointError, match="not a readable torch file"):
        load_payload(truncated, "thing")
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": {"w": torch.ones(2)}}, foreign)
    with pytest.raises(CheckpointError, match="a torch file but not an mg checkpoint"):
        load_payload(foreign, "thing")
    with pytest.raises(CheckpointError, match="is an mg 'thing' checkpoint, not 'field'"):
        load_payload(good, "field")


class Pickled:
    """Any object torch.save pickles: weights_only=True refuses to run its code on load."""


def test_a_file_with_pickled_objects_is_refused_not_executed(tmp_path):
    path = tmp_path / "pickled.pt"
    torch.save({"format": "mg", "version": 1, "kind": "thing", "object": Pickled()}, path)
    with pytest.raises(CheckpointError, match="holds objects other than tensors and plain data"):
        load_payload(path, "thing")
