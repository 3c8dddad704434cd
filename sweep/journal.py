"""The journal of a sweep: one JSON line per finished case, appended as cases finish.

A rerun with the same output reads it and skips every case whose hash it holds. A
line cut by a crash (a torn last line) is ignored, so that case runs again; and
:func:`open_journal` ends such a line before the first new row is appended, so the row
is not glued onto it. Any other line that is not a row as mascot writes them (not UTF-8,
not JSON, nested too deeply for the parser, a column missing, extra or of the wrong
type: :func:`~.rows.is_row`) is ignored the same way: its case is not finished, runs
again, and its new row, appended later, is the one read. The journal is never opened
through a symbolic link, and must be a regular file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TextIO

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.files import open_append, read_regular_file

from .rows import is_row

__all__ = ["journal_path", "read_journal", "open_journal", "MAX_JOURNAL_BYTES"]

#: The largest journal read back (100,000 cases of rows well under 5 kB each).
MAX_JOURNAL_BYTES = 512 * 1024 ** 2


def journal_path(output: Path) -> Path:
    """The journal of finished rows next to ``output``: ``results.parquet`` -> ``results.parquet.cases.jsonl``."""
    return output.with_name(output.name + ".cases.jsonl")


def read_journal(path: Path, option: str = "-o") -> dict[str, dict]:
    """The finished rows of the journal ``path`` by case hash (none if it does not exist).

    Lines that are not rows (module docstring) are skipped; of two rows of one hash the
    later wins.

    Raises
    ------
    UsageError
        ``path`` exists but is not a regular file (a directory, a FIFO), is larger than
        :data:`MAX_JOURNAL_BYTES` or cannot be read; naming ``option``.
    """
    if not os.path.lexists(path):
        return {}
    try:  # a regular file only (a directory or a FIFO is refused, never blocks), up to the limit
        data = read_regular_file(path, limit=MAX_JOURNAL_BYTES, expected="a sweep's journal (a regular file)")
    except DesignError as exc:
        raise UsageError(f"{path}: {exc.message}", option=option) from None
    rows: dict[str, dict] = {}
    for raw in data.split(b"\n"):
        try:
            row = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):  # torn, not UTF-8, not JSON, too deep
            continue
        if is_row(row):
            rows[row["hash"]] = row
    return rows


def open_journal(path: Path, option: str = "-o") -> TextIO:
    """``path`` opened for appending rows (created if missing), its last line ended first.

    A journal whose last line has no newline (a crash cut it) gets one, so the next row
    starts on a line of its own. Never through a link (:func:`mascot.kernel.files.open_append`:
    a :class:`~mascot.kernel.errors.UsageError` naming ``option``).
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
