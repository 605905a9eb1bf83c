"""`mg bench env --peer`: usage errors, the worker's imports, and the turn-taking protocol, with
this venv's Python as the peer and CartPole-v1 as its env (CI has no FetchReach venv)."""

import ast
import json
import statistics
import sys
from pathlib import Path

import pytest

import training.bench.peer as bench_peer
from training.bench.peer import WORKER, Peer, bench_against_peer
from training.cli import main

PEER = "CartPole-v1"
ENV = "mg/CageReach-v0"


def usage_error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err


def python_without_gymnasium(tmp_path: Path) -> str:
    """This Python without site-packages (-S), so gymnasium and numpy do not import."""
    script = tmp_path / "python"
    script.write_text(f'#!/bin/sh\nexec "{sys.executable}" -S "$@"\n')
    script.chmod(0o755)
    return str(script)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--peer-python", sys.executable], "--peer-python needs --peer ENV_ID"),
        (["--rounds", "3"], "--rounds needs --peer ENV_ID"),
        (["--peer", PEER, "--peer-python", "/no/such/bin/python"], "--peer-python /no/such/bin/python: no such"),
        (["--peer", PEER, "--rounds", "0"], "bench env: argument --rounds: must be an integer >= 1"),
    ],
)
def test_bad_peer_arguments_are_usage_errors(extra, message, capsys):
    err = usage_error(["bench", "env", "--envs", ENV, "--steps", "5", *extra], capsys)
    assert message in err.splitlines()[-1]
    assert err.splitlines()[-1].startswith("mg: error: ")


def test_a_peer_python_without_gymnasium_or_the_id_is_a_usage_error(tmp_path, capsys):
    python = python_without_gymnasium(tmp_path)
    err = usage_error(["bench", "env", "--envs", ENV, "--peer", PEER, "--peer-python", python], capsys)
    assert err.startswith(f"mg: error: --peer-python {python}: cannot import gymnasium and numpy: ModuleNotFound")
    err = usage_error(["bench", "env", "--envs", ENV, "--peer", "Nope-v0", "--peer-python", sys.executable], capsys)
    assert err.startswith(f"mg: error: --peer Nope-v0: {sys.executable} cannot make it: NameNotFound")


def test_the_worker_imports_only_the_standard_library_numpy_and_gymnasium():
    """It runs in a venv without mg (and without mg's other dependencies); mujoco is looked up
    with __import__, for its version only."""
    tree = ast.parse(WORKER.read_text())
    imported = {
        alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names
    }
    imported |= {
        node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
    }
    assert imported - set(sys.stdlib_module_names) - {"__future__"} == {"numpy", "gymnasium", "gymnasium_robotics"}


def test_the_envs_take_turns_block_by_block(monkeypatch):
    calls = []
    timed_steps, peer_steps = bench_peer.timed_steps, Peer.steps
    monkeypatch.setattr(
        bench_peer, "timed_steps", lambda env, steps: calls.append(("mg", steps)) or timed_steps(env, steps)
    )
    monkeypatch.setattr(Peer, "steps", lambda self, steps: calls.append(("peer", steps)) or peer_steps(self, steps))
    with Peer(sys.executable, PEER, seed=0) as peer:
        rows, envs = bench_against_peer([ENV], peer, steps=30, rounds=3, warmup=7)
    assert calls == [("mg", 7), ("peer", 7)] + [("mg", 30), ("peer", 30)] * 3
    assert [row["round"] for row in rows] == [1, 2, 3, "median"]
    assert envs[PEER]["side"] == "peer" and envs[ENV]["side"] == "mg"


def test_bench_env_against_a_peer_rows_and_medians(tmp_path):
    path = tmp_path / "peer.json"
    main(["bench", "env", "--envs", ENV, "--peer", PEER, "--peer-python", sys.executable, "--steps", "40",
          "--rounds", "3", "--json", str(path)])  # fmt: skip
    document = json.loads(path.read_text())
    assert document["experiment"] == "bench env peer"
    *turns, median = document["rows"]
    assert [row["round"] for row in turns] == [1, 2, 3]
    assert all((row["env"], row["peer"]) == (ENV, PEER) for row in document["rows"])
    for row in turns:
        assert row["env_steps_per_s"] > 0 and row["peer_steps_per_s"] > 0
        assert row["ratio"] == pytest.approx(row["env_steps_per_s"] / row["peer_steps_per_s"])
    assert sum(row["peer_resets"] for row in turns) >= 1  # random actions end CartPole episodes in tens of steps
    assert median["round"] == "median"
    for key in ("env_steps_per_s", "peer_steps_per_s", "ratio"):  # the ratio: the median of the rounds' ratios
        assert median[key] == statistics.median(row[key] for row in turns)
    meta = document["meta"]
    assert (meta["steps_per_round"], meta["rounds"], meta["peer"]["python"]) == (40, 3, sys.executable)
    assert meta["envs"][PEER]["wrappers"] == "<TimeLimit<OrderEnforcing<CartPoleEnv<CartPole-v1>>>>"
    assert meta["envs"][ENV]["wrappers"] == "<TimeLimit<OrderEnforcing<CageReachEnv<mg/CageReach-v0>>>>"
    assert meta["envs"][ENV]["mj_steps_per_env_step"] == 2


class FixedPeer:
    """A peer whose blocks take the given seconds: the medians below come out of set numbers."""

    env_id, info = PEER, {}

    def __init__(self, seconds):
        self.seconds = iter(seconds)

    def steps(self, steps):
        return {"steps": steps, "seconds": next(self.seconds), "resets": 0}


def test_the_median_ratio_is_the_median_of_the_rounds_ratios_not_the_ratio_of_the_medians(monkeypatch):
    mine = iter([9.0, 1.0, 2.0, 4.0])  # the warm-up block, then rounds 1-3
    monkeypatch.setattr(
        bench_peer, "timed_steps", lambda env, steps: {"steps": steps, "seconds": next(mine), "resets": 0}
    )
    rows, _ = bench_against_peer([ENV], FixedPeer([9.0, 2.0, 1.0, 8.0]), steps=30, rounds=3, warmup=5)
    assert [(r["env_steps_per_s"], r["peer_steps_per_s"], r["ratio"]) for r in rows[:3]] == [
        (30.0, 15.0, 2.0),
        (15.0, 30.0, 0.5),
        (7.5, 3.75, 2.0),
    ]
    assert (rows[3]["env_steps_per_s"], rows[3]["peer_steps_per_s"], rows[3]["ratio"]) == (15.0, 15.0, 2.0)
