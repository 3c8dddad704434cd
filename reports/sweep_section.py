"""The report's sweep section: a summary of a ``mascot sweep`` results file.

:func:`read_results` reads the table :func:`mascot.sweep.run.write_results` wrote
(Parquet with pyarrow, CSV with the csv module) and checks it: the file exists, has a
known extension and the columns ``case``, ``feasible`` and ``kappa``, and every cell
has the type of its column. Every problem is a one-line :class:`~mascot.kernel.errors.DesignError`
naming ``--sweep``. :func:`summarise` computes the section's numbers from the rows and
:func:`sweep_section` formats them (with :func:`.mathfmt.num`), copies the summary
figure ``RESULTS.png`` (written by :func:`mascot.sweep.run.summary_figure`, may be
absent) into the report's work folder and lists the worst cases.

A case *failed* as :func:`mascot.sweep.results.is_failed` says (an error other than a
divergence); diverged cases are counted apart.
The 95th percentile is numpy's default (linear interpolation between order statistics).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shutil
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError, UsageError
from mascot.sweep.results import OUTPUT_SUFFIXES, RESULT_COLUMNS, is_failed

from .mathfmt import num

__all__ = ["SweepTable", "read_results", "summarise", "sweep_section", "REQUIRED_COLUMNS", "WORST_ROWS"]

#: The columns a results file must have; the others of RESULT_COLUMNS are read as empty when absent.
REQUIRED_COLUMNS = ("case", "feasible", "kappa")
#: Rows of the worst-case table.
WORST_ROWS = 10
#: Varied keys shown in the worst-case table (all of them are in the summary paragraph).
_TABLE_KEYS = 4
_BOOL = ("feasible", "diverged")
_FLOAT = ("kappa", "tracking_error_percent", "consensus_error_percent", "wall_time")
_TEXT = ("verdict", "binding", "backend", "error", "hash")
_METRICS = (("tracking_error_percent", "tracking error"), ("consensus_error_percent", "consensus error"))
_KEY = "--sweep"


@dataclass(frozen=True)
class SweepTable:
    """A results file, read and checked.

    Attributes
    ----------
    path : Path
        The file as given.
    keys : tuple of str
        The varied keys (every column not in RESULT_COLUMNS), in file order.
    rows : list of dict
        One per case: ``case`` int, ``feasible``/``diverged`` bool or None, the float
        columns float or None, the text columns str ("" when empty), each varied key
        a float (numeric column), a str (JSON text) or None.
    sha256 : str
        SHA-256 of the file's bytes (the report names the file it summarises).
    """

    path: Path
    keys: tuple[str, ...]
    rows: list[dict[str, Any]]
    sha256: str


def _breakable(key: str) -> str:
    """A key path with zero-width spaces after ``.`` and ``]`` so a narrow table column can wrap it."""
    return key.replace(".", ".\u200b").replace("]", "]\u200b")


def _bad(path: Path, message: str) -> DesignError:
    return UsageError(f"{path}: {message}", option=_KEY)


def _read_parquet(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _bad(path, f"cannot read it as Parquet ({type(exc).__name__}: {exc})") from None
    return list(table.column_names), table.to_pylist()


def _float_cell(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader, [])
            lines = [line for line in reader if line]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise _bad(path, f"cannot read it as CSV ({type(exc).__name__}: {exc})") from None
    for i, line in enumerate(lines, 2):
        if len(line) != len(header):
            raise _bad(path, f"line {i}: {len(line)} cells, the header has {len(header)}")
    varied = [c for c in header if c not in RESULT_COLUMNS]
    numeric = {c: all(_float_cell(line[j]) is not None for line in lines if line[j] != "")
               for j, c in enumerate(header) if c in varied}
    rows = []
    for i, line in enumerate(lines, 2):
        row: dict[str, Any] = {}
        for c, cell in zip(header, line):
            if cell == "":
                row[c] = None
            elif c in _BOOL:
                low = cell.lower()
                if low not in ("true", "false"):
                    raise _bad(path, f"line {i}, column {c}: expected True or False, found {cell!r}")
                row[c] = low == "true"
            elif c in _FLOAT or c == "case" or numeric.get(c):
                value = _float_cell(cell)
                if value is None:
                    raise _bad(path, f"line {i}, column {c}: expected a number, found {cell!r}")
                row[c] = value
            else:
                row[c] = cell
        rows.append(row)
    return header, rows


def _check_row(path: Path, i: int, raw: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """Check the types of one row (either format) and fill the absent columns."""
    def where(c: str) -> str:
        return f"row {i}, column {c}"

    row: dict[str, Any] = {}
    case = raw.get("case")
    if isinstance(case, bool) or not isinstance(case, (int, float)) or not float(case).is_integer():
        raise _bad(path, f"{where('case')}: expected a case number, found {case!r}")
    row["case"] = int(case)
    for c in _BOOL:
        v = raw.get(c)
        if v is not None and not isinstance(v, bool):
            raise _bad(path, f"{where(c)}: expected True, False or empty, found {v!r}")
        row[c] = v
    for c in _FLOAT:
        v = raw.get(c)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise _bad(path, f"{where(c)}: expected a number or empty, found {v!r}")
        row[c] = None if v is None else float(v)
    for c in _TEXT:
        v = raw.get(c)
        row[c] = "" if v is None else str(v)
    for k in keys:
        v = raw.get(k)
        row[k] = json.dumps(v) if isinstance(v, bool) else (float(v) if isinstance(v, (int, float)) else v)
    return row


def read_results(path: str | Path) -> SweepTable:
    """Read and check a sweep results file (see the module docstring).

    Parameters
    ----------
    path : path
        ``.parquet`` or ``.csv``, as written by :func:`mascot.sweep.run.write_results`.

    Returns
    -------
    SweepTable

    Raises
    ------
    DesignError
        With key ``--sweep``: missing file, unknown extension, a column of
        :data:`REQUIRED_COLUMNS` missing, a cell of the wrong type.
    """
    path = Path(path)
    if path.suffix not in OUTPUT_SUFFIXES:
        raise _bad(path, f"unknown extension {path.suffix or '(none)'!r}, expected .parquet or .csv")
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:  # missing, a name too long, a NUL byte
        missing = isinstance(exc, FileNotFoundError)
        raise _bad(path, "no such file" if missing else f"cannot open: {getattr(exc, 'strerror', None) or exc}")             from None
    if not stat.S_ISREG(st.st_mode):
        raise _bad(path, "not a file")
    columns, raw = _read_parquet(path) if path.suffix == ".parquet" else _read_csv(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing:
        raise _bad(path, f"not a sweep results file: missing column(s) {', '.join(missing)} "
                   f"(found {', '.join(columns) or 'none'})")
    keys = tuple(c for c in columns if c not in RESULT_COLUMNS)
    rows = [_check_row(path, i, r, keys) for i, r in enumerate(raw, 1)]
    return SweepTable(path=path, keys=keys, rows=rows, sha256=hashlib.sha256(path.read_bytes()).hexdigest())


def _stats(values: list[float | None]) -> dict[str, float] | None:
    """count, min, median, 95th percentile and max of the finite values; None when there are none."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return None
    return {"count": int(v.size), "min": float(v.min()), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def summarise(table: SweepTable) -> dict[str, Any]:
    """The section's numbers, unformatted.

    Returns
    -------
    dict
        ``cases``, ``feasible``, ``diverged``, ``failed`` (counts), ``failed_cases``
        (case numbers), ``keys`` (per varied key: ``key``, ``numeric``, ``min``,
        ``max`` (numeric keys, else None), ``distinct``), and ``kappa``,
        ``tracking_error_percent``, ``consensus_error_percent`` (each the dict of
        ``_stats`` over the cases with a finite value, or None).
    """
    rows = table.rows
    keys = []
    for k in table.keys:
        values = [r[k] for r in rows if r[k] is not None]
        numeric = all(isinstance(v, float) for v in values)
        finite = [v for v in values if numeric and math.isfinite(v)]
        keys.append({"key": k, "numeric": numeric, "distinct": len(set(values)),
                     "min": min(finite) if finite else None, "max": max(finite) if finite else None})
    out: dict[str, Any] = {
        "cases": len(rows), "feasible": sum(r["feasible"] is True for r in rows),
        "diverged": sum(r["diverged"] is True for r in rows), "failed": sum(is_failed(r) for r in rows),
        "failed_cases": [r["case"] for r in rows if is_failed(r)], "keys": keys,
        "kappa": _stats([r["kappa"] for r in rows]),
    }
    for m, _ in _METRICS:
        out[m] = _stats([r[m] for r in rows])
    return out


def _worst(table: SweepTable, simulated: bool) -> tuple[str, list[dict[str, Any]]]:
    """The worst rows and how they were chosen."""
    if simulated:
        def badness(r: dict) -> float:
            v = r["tracking_error_percent"]
            return math.inf if v is None or not math.isfinite(v) else v

        pool = [r for r in table.rows if r["diverged"] is True or r["tracking_error_percent"] is not None]
        pool.sort(key=lambda r: (r["diverged"] is not True, -badness(r), r["case"]))
        how = "the largest final tracking error, diverged runs first"
    else:
        pool = [r for r in table.rows if r["kappa"] is not None]
        pool.sort(key=lambda r: (not math.isfinite(r["kappa"]), r["kappa"] if math.isfinite(r["kappa"]) else 0.0,
                                 r["case"]))
        how = "the smallest κ as printed"
    return how, pool[:WORST_ROWS]


def _cut(text: str, width: int) -> str:
    return text if len(text) <= width else text[:width - 1] + "…"


def _value(v: Any) -> str:
    return "—" if v is None else (num(v, 4) if isinstance(v, float) else _cut(str(v), 24))


def _range(s: dict[str, float] | None, percentile: bool, unit: str = "") -> str:
    if s is None:
        return ""
    parts = [f"min {num(s['min'])}{unit}", f"median {num(s['median'])}{unit}"]
    if percentile:
        parts.append(f"95th percentile {num(s['p95'])}{unit}")
    parts.append(f"max {num(s['max'])}{unit}")
    return ", ".join(parts)


def _paragraph(table: SweepTable, s: dict[str, Any]) -> str:
    n = s["cases"]
    parts = [f"The sweep results {table.path.name} (SHA-256 {table.sha256[:12]}…) hold {_cases(n)}: "
             f"{s['feasible']} feasible as printed, {s['diverged']} diverged, {s['failed']} failed "
             "(an error other than a divergence)."]
    if s["keys"]:
        varied = []
        for k in s["keys"]:
            if k["numeric"] and k["min"] is not None:
                varied.append(f"{k['key']} from {num(k['min'])} to {num(k['max'])}"
                              + (f" ({k['distinct']} distinct values)" if k["distinct"] < s["cases"] else ""))
            else:
                varied.append(f"{k['key']} ({k['distinct']} distinct values)")
        parts.append("Varied: " + "; ".join(varied) + ".")
    if s["failed_cases"]:
        shown = ", ".join(str(c) for c in s["failed_cases"][:5])
        more = len(s["failed_cases"]) - 5
        first = next(r for r in table.rows if is_failed(r))
        parts.append(f"Failed: case{'s' if len(s['failed_cases']) > 1 else ''} {shown}" + (f" and {more} more" if more > 0 else "")
                     + f" (case {first['case']}: {_cut(first['error'], 120)}).")
    k = s["kappa"]
    parts.append(f"κ as printed over the {_cases(k['count'])} with a κ: {_range(k, False)}." if k
                 else "No case has a κ.")
    metrics = [(label, s[m]) for m, label in _METRICS if s[m] is not None]
    if metrics:
        parts.append("Final-window " + "; ".join(f"{label} over the {_cases(st['count'])} with it: "
                                                 f"{_range(st, True, ' %')}" for label, st in metrics)
                     + " (percent of the leader's amplitude).")
    else:
        parts.append("No case has simulation metrics (a check-only sweep).")
    return " ".join(parts)


def _formatted(s: dict[str, Any]) -> dict[str, Any]:
    """The numbers of :func:`summarise` as text (counts stay integers)."""
    def fmt(st: dict[str, float] | None) -> dict[str, Any] | None:
        return None if st is None else {k: (v if k == "count" else num(v)) for k, v in st.items()}

    out = {k: s[k] for k in ("cases", "feasible", "diverged", "failed", "failed_cases")}
    out["keys"] = [{**k, "min": num(k["min"]), "max": num(k["max"])} for k in s["keys"]]
    for m in ("kappa",) + tuple(m for m, _ in _METRICS):
        out[m] = fmt(s[m])
    return out


def _cases(n: int) -> str:
    return f"{n} case" if n == 1 else f"{n} cases"


def sweep_section(table: SweepTable, work: Path, index: int = 1) -> dict[str, Any]:
    """The data of one sweep in the report's Sweep section (see reports/template.typ).

    Parameters
    ----------
    table : SweepTable
        From :func:`read_results`.
    work : Path
        The report's work folder; the summary figure is copied there as ``sweep<index>.png``.
    index : int
        The sweep's number in the report (1 for the first ``--sweep``).

    Returns
    -------
    dict
        ``title`` (the file name), ``file``, ``sha256``, ``summary`` (the paragraph),
        ``stats`` (:func:`summarise`, formatted), ``figure`` (the name of the figure in
        the report's figures, or None), ``figure_file`` and ``worst`` (``caption``,
        ``header``, ``cells``; None when no case has a κ or a metric).
    """
    s = summarise(table)
    figure = figure_file = None
    png = table.path.with_suffix(".png")
    if png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n":
        figure_file = f"sweep{index}.png"
        shutil.copyfile(png, work / figure_file)
        figure = f"sweep{index}"
    simulated = any(s[m] is not None for m, _ in _METRICS) or s["diverged"] > 0
    how, worst = _worst(table, simulated)
    keys = table.keys[:_TABLE_KEYS]
    header = ["case", *(_breakable(k) for k in keys), "feasible", "κ"] \
        + (["tracking, % of A", "consensus, % of A"] if simulated else []) + ["error"]
    cells: list[str] = []
    for r in worst:
        cells += [str(r["case"]), *(_value(r[k]) for k in keys),
                  {True: "yes", False: "no", None: "—"}[r["feasible"]], num(r["kappa"])]
        if simulated:
            cells += [num(r["tracking_error_percent"]), num(r["consensus_error_percent"])]  # 6 digits: they rank
        cells.append(_cut(r["error"], 60) or "—")
    caption = (f"The {_cases(len(worst))} with {how}"
               + (f" (the first {_TABLE_KEYS} of {len(table.keys)} varied keys shown)" if len(table.keys) > _TABLE_KEYS
                  else "") + ":")
    return {
        "title": table.path.name, "file": str(table.path), "sha256": table.sha256,
        "summary": _paragraph(table, s), "stats": _formatted(s),
        "figure": figure, "figure_file": figure_file,
        "worst": {"caption": caption, "header": header, "cells": cells} if worst else None,
    }
