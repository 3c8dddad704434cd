"""Tests of mascot.sweep.journal and mascot.sweep.rows.is_row: a journal holds finished rows, nothing else is trusted.

Hostile journals, as a crash, another program or a person could leave them: a line of
invalid UTF-8, a line of 100,000 ``[`` (deeper than the JSON parser recurses), a row with
the right hash and a column of the wrong type (``kappa = "abc"``, ``feasible = "maybe"``),
a row with a column missing or one too many, a journal path that is a folder or a FIFO.
Each garbage line is skipped (its case is not finished: it runs again and its new row
is what the table holds); a journal that is not a regular file is a one-line error
naming ``-o``. The references are the rows of a clean run of the same sweep.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mascot.kernel.errors import UsageError
from mascot.sweep.journal import read_journal
from mascot.sweep.rows import COLUMNS, is_row
from mascot.sweep.run import run_sweep

SWEEP = """
name = "journal"
[[vary]]
key = "network.leakage"
values = [2.0, 4.0]
[run]
what = "check"
"""


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> tuple[Path, list[dict]]:
    """The sweep file and the two rows of a clean serial run (the reference)."""
    root = tmp_path_factory.mktemp("journal")
    (root / "s.toml").write_text(SWEEP)
    run_sweep(root / "s.toml", root / "clean.csv", serial=True)
    rows = [json.loads(line) for line in (root / "clean.csv.cases.jsonl").read_text().splitlines()]
    assert len(rows) == 2 and all(is_row(r) for r in rows)
    return root / "s.toml", rows


def _garbage(row: dict) -> list[bytes]:
    """Lines that must not count as the case of ``row`` being finished (module docstring)."""
    missing = {k: v for k, v in row.items() if k != "binding"}
    return [b"\xff\xfe" + json.dumps(row).encode()[2:],  # invalid UTF-8
            b"[" * 100_000,  # deeper than json recurses
            json.dumps({**row, "kappa": "abc"}).encode(),
            json.dumps({**row, "feasible": "maybe", "verdict": [1, 2]}).encode(),
            json.dumps({**row, "error": 5}).encode(),
            json.dumps({**row, "case": True}).encode(),
            json.dumps({**row, "backend": "fortran"}).encode(),
            json.dumps({**row, "wall_time": -1.0}).encode(),
            json.dumps({**row, "hash": row["hash"].upper()}).encode(),
            json.dumps(missing).encode(),
            json.dumps({**row, "extra": 1}).encode(),
            json.dumps([row]).encode(),
            b"NaN"]


def test_is_row_takes_the_rows_runs_write_and_nothing_else(clean):
    _, rows = clean
    for row in rows:
        assert is_row(row)
        assert is_row({**row, "kappa": None, "feasible": None, "tracking_error_percent": 1, "backend": "c"})
        for line in _garbage(row):
            try:
                value = json.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError):
                continue
            assert not is_row(value), line[:80]
    assert set(COLUMNS) == set(rows[0])


def test_garbage_lines_are_skipped_and_their_cases_run_again(tmp_path, clean):
    sweep, rows = clean
    for suffix in (".csv", ".parquet"):
        out = tmp_path / f"r{suffix}"
        journal = tmp_path / f"r{suffix}.cases.jsonl"
        lines = [json.dumps(rows[0]).encode()] + _garbage(rows[1])
        journal.write_bytes(b"\n".join(lines) + b"\n")
        assert list(read_journal(journal)) == [rows[0]["hash"]]  # only the good row counts as finished
        again = run_sweep(sweep, out, serial=True)
        assert (again["ran"], again["skipped"], again["feasible"]) == (1, 1, 0)
        assert again["failed"] == 0
        table = read_journal(journal)
        assert set(table) == {r["hash"] for r in rows}
        got = {k: v for k, v in table[rows[1]["hash"]].items() if k != "wall_time"}
        assert got == {k: v for k, v in rows[1].items() if k != "wall_time"}  # the rerun's row, as the clean run's
        if suffix == ".csv":
            text = out.read_text()
            assert "abc" not in text and "maybe" not in text and str(rows[1]["kappa"]) in text
        else:
            import pyarrow.parquet as pq

            assert [r["kappa"] for r in pq.read_table(out).to_pylist()] == [r["kappa"] for r in rows]


def test_a_journal_that_is_a_folder_or_a_fifo_is_refused_naming_the_option(tmp_path, clean):
    sweep, _ = clean
    (tmp_path / "d.csv.cases.jsonl").mkdir()
    with pytest.raises(UsageError) as info:
        run_sweep(sweep, tmp_path / "d.csv", serial=True)
    assert info.value.option == "-o" and "is a directory" in str(info.value)
    assert not (tmp_path / "d.csv").exists()
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "f.csv.cases.jsonl")
        with pytest.raises(UsageError, match="named pipe"):
            read_journal(tmp_path / "f.csv.cases.jsonl")  # refused at once, never blocks on the pipe


@pytest.mark.subprocess
def test_cli_journal_folder_exit_2_one_line(tmp_path, clean):
    sweep, _ = clean
    (tmp_path / "r.parquet.cases.jsonl").mkdir()
    p = subprocess.run([sys.executable, "-m", "mascot", "sweep", str(sweep), "-o", "r.parquet", "--serial"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("error: -o: ") and "directory" in p.stderr
