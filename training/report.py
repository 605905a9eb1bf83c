"""Result tables: printed to the terminal and written as JSON.

JSON contract: {"experiment": name, "rows": [{...}, ...], "meta": {"seed", "git", "host", ...}}.
"""

from __future__ import annotations

import json
import platform
import subprocess
from pathlib import Path
from typing import Any

from training.output_paths import write_atomically


def git_revision() -> str | None:
    """The current commit (with '-dirty' if the tree has changes), or None outside git."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, check=True)
        status = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return commit.stdout.strip() + ("-dirty" if status.stdout.strip() else "")


def run_metadata(seed: int | None, **extra: Any) -> dict[str, Any]:
    return {"seed": seed, "git": git_revision(), "host": platform.node(), "python": platform.python_version(), **extra}


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:,.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    return str(value)


def format_table(rows: list[dict[str, Any]]) -> str:
    """A plain-text table with one column per key (in first-seen order)."""
    if not rows:
        return "(no rows)"
    columns = list(dict.fromkeys(key for row in rows for key in row))
    cells = [[_cell(row.get(c)) for c in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
    numeric = [all(isinstance(row.get(c), (int, float, type(None))) for row in rows) for c in columns]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths)), "  ".join("-" * w for w in widths)]
    for r in cells:
        lines.append("  ".join(v.rjust(w) if n else v.ljust(w) for v, w, n in zip(r, widths, numeric)))
    return "\n".join(lines)


def report(experiment: str, rows: list[dict[str, Any]], meta: dict[str, Any], json_path: str | None) -> None:
    """Print the table and, given a path, write the JSON document."""
    print(format_table(rows))
    if json_path:
        text = json.dumps({"experiment": experiment, "rows": rows, "meta": meta}, indent=1) + "\n"
        write_atomically(json_path, lambda temporary: temporary.write_text(text))
        print(f"wrote {json_path}")
