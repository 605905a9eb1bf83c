"""Ship the best agent of each learned row of an `mg eval rl` table (`training.agents`):

    python -m training.agents.export docs/rl_cage.json [--runs runs/rl_cage] [--check-episodes 2]

Per learned row, the seed with the highest held-out success (the lowest seed of a tie) is copied
from the table's runs folder (its `meta.out` unless `--runs`) into `training/agents/data/<task>-<row>/`:
its `run.json` and an acting `model.zip`. The first `--check-episodes` held-out episodes are run
with the run's own model and again with the shipped one, which must give the same returns; they
are recorded in `shipped.json` with the row and where the table was made.
"""

from __future__ import annotations

import argparse
import json
import shutil
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from training.agents import AGENTS, shipped_agents
from training.output_paths import write_atomically
from training.train.observation_norm import FILE as NORMALISATION


def best_seeds(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Row name -> its learned row of the highest held-out success (the lowest seed of a tie)."""
    best: dict[str, dict[str, Any]] = {}
    for row in sorted((row for row in rows if row.get("seed") is not None), key=lambda row: row["seed"]):
        if row["row"] not in best or row["success"] > best[row["row"]]["success"]:
            best[row["row"]] = row
    return best


def _episodes(folder: Path, count: int, seed: int, acting_only: bool) -> list[dict[str, Any]]:
    from training.experiments.policy import eval_policy

    _, rows = eval_policy(folder, count, seed, progress=False, acting_only=acting_only)
    return [{"seed": seed + row["episode"], "return": row["return"], "success": row["success"]} for row in rows]


def export_agent(run: Path, folder: Path, row: dict[str, Any], meta: dict[str, Any], check_episodes: int) -> dict:
    """Ship the run folder `run` as the agent folder `folder` (the module docstring); its record."""
    from training.train.run_config import RunConfig
    from training.train.sb3_files import write_acting_model

    config = RunConfig.read(run)
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run / "run.json", folder / "run.json")
    if (run / NORMALISATION).is_file():
        shutil.copyfile(run / NORMALISATION, folder / NORMALISATION)
    write_acting_model(run, folder / "model.zip", config.algo)
    expected = _episodes(run, check_episodes, row["eval_seed"], acting_only=False)
    shipped = _episodes(folder, check_episodes, row["eval_seed"], acting_only=True)
    if shipped != expected:
        raise RuntimeError(f"the shipped {folder} acts unlike its run {run}: {shipped} against {expected}")
    fields = ("task", "row", "seed", "wrapper", "algo", "her", "timesteps", "success", "eval_episodes", "eval_seed")
    return {
        **{key: row[key] for key in fields},
        "env_id": config.env_id,
        "check_episodes": expected,
        "table": {key: meta.get(key) for key in ("git", "host", "seeds", "timesteps", "eval_episodes", "out")},
        "exported": datetime.now(UTC).strftime("%Y-%m-%d"),
    }


def export_table(table: Path, runs: Path | None, check_episodes: int, into: Path | None = None) -> list[str]:
    """Ship the best agent of each learned row of the table into `into` (module docstring); their names."""
    document = json.loads(Path(table).read_text())
    meta = document["meta"]
    runs = Path(runs or meta["out"])
    into = into or AGENTS
    records, names = shipped_agents(into), []
    for row_name, row in best_seeds(document["rows"]).items():
        names.append(f"{row['task']}-{row_name}")
        print(f"shipping {names[-1]}: seed {row['seed']}, held-out success {row['success']:.0%}")
        run = runs / f"{row_name}-s{row['seed']}"
        records[names[-1]] = export_agent(run, into / names[-1], row, meta, check_episodes)
    text = json.dumps(dict(sorted(records.items())), indent=1) + "\n"
    write_atomically(into / "shipped.json", lambda temporary: temporary.write_text(text))
    return names


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m training.agents.export", description=__doc__.split("\n\n")[0])
    parser.add_argument("table", type=Path, help="an `mg eval rl --json` document")
    parser.add_argument("--runs", type=Path, default=None, help="the table's runs (default: its meta.out)")
    parser.add_argument("--check-episodes", type=int, default=2, help="held-out episodes reproduced (default 2)")
    args = parser.parse_args(argv)
    names = export_table(args.table, args.runs, args.check_episodes)
    print(f"shipped {', '.join(names)} into {AGENTS}")


if __name__ == "__main__":
    main()
