"""The journal of a sweep: one JSON line per finished case, appended as cases finish.

A rerun with the same output reads it and skips every case whose hash it holds. A
line cut by a crash (a torn last line) is ignored, so that case runs again; and
:func:`open_journal` ends such a line before the first new row is appended, so the row
is not glued onto it. The journal is never opened through a symbolic link.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TextIO

from mascot.design.files import open_append

__all__ = ["journal_path", "read_journal", "open_journal"]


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


def open_journal(path: Path, option: str = "-o") -> TextIO:
    """``path`` opened for appending rows (created if missing), its last line ended first.

    A journal whose last line has no newline (a crash cut it) gets one, so the next row
    starts on a line of its own. Never through a link (:func:`mascot.design.files.open_append`:
    a :class:`~mascot.design.errors.UsageError` naming ``option``).
    """
    fd = open_append(path, option=option)
    try:
        size = os.fstat(fd).st_size
        if size:
            os.lseek(fd, size - 1, os.SEEK_SET)
            if os.read(fd, 1) != b"\n":
                os.write(fd, b"\n")  # O_APPEND: at the end
        return os.fdopen(fd, "a", encoding="utf-8")
    except BaseException:
        os.close(fd)
        raise
