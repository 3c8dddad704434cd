"""The journal of a sweep: one JSON line per finished case, appended as cases finish.

A rerun with the same output reads it and skips every case whose hash it holds. A
line cut by a crash (a torn last line) is ignored, so that case runs again.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["journal_path", "read_journal"]


def journal_path(output: Path) -> Path:
    """The journal of finished rows next to ``output``: ``results.parquet`` -> ``results.parquet.cases.jsonl``."""
    return output.with_name(output.name + ".cases.jsonl")


def read_journal(path: Path) -> dict[str, dict]:
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:  # a line cut by a crash: that case reruns
            continue
        if isinstance(row, dict) and isinstance(row.get("hash"), str):
            rows[row["hash"]] = row
    return rows
