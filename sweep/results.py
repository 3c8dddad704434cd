"""The results of a sweep: the table of finished rows, its files, and what a failed case is.

One row per case: the varied values, then :data:`RESULT_COLUMNS`. A case *failed*
when its ``error`` is set to anything but a divergence (:func:`is_divergence`:
``run_case`` writes ``diverged`` or ``diverged: ...`` for a run that diverged);
diverged cases are counted apart. :func:`is_failed` is that one definition, used by the
sweep's summary and by the report's sweep section.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mascot.kernel.files import atomic_file

from .cases import Case
from .rows import COLUMNS

__all__ = ["RESULT_COLUMNS", "OUTPUT_SUFFIXES", "results_table", "write_results", "is_divergence", "is_failed"]

#: The columns of every row after the varied keys (:data:`.rows.COLUMNS`).
RESULT_COLUMNS = tuple(COLUMNS)
#: The results file formats, by extension.
OUTPUT_SUFFIXES = (".parquet", ".csv")


def is_divergence(error: str) -> bool:
    """Whether a row's ``error`` records a divergence of its simulation (not a failure)."""
    return error == "diverged" or error.startswith("diverged:")


def is_failed(row: dict[str, Any]) -> bool:
    """Whether a row is of a failed case: an error other than a divergence."""
    return bool(row["error"]) and not is_divergence(row["error"])


def _column_value(v: Any) -> Any:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def results_table(cases: list[Case], rows: dict[str, dict]) -> list[dict[str, Any]]:
    """The finished rows of ``cases`` in case order, the varied values first (numbers, else JSON text)."""
    keys = list(cases[0].values) if cases else []
    numeric = {k: all(isinstance(c.values[k], (int, float)) and not isinstance(c.values[k], bool) for c in cases)
               for k in keys}
    table = []
    for c in cases:
        row = rows.get(c.hash)
        if row is None:
            continue
        out = {k: (float(c.values[k]) if numeric[k] else json.dumps(c.values[k])) for k in keys}
        out.update({k: row.get(k) for k in RESULT_COLUMNS})
        out["case"] = c.index
        table.append(out)
    return table


def write_results(table: list[dict[str, Any]], output: Path, option: str = "-o", *, replace: bool = True) -> None:
    """Write the table as Parquet (``.parquet``) or CSV (``.csv``).

    Through a temporary file beside ``output`` renamed over it
    (:func:`mascot.kernel.files.atomic_file`): a failed write leaves ``output`` as it was,
    and an ``output`` that is a symbolic link is a :class:`~mascot.kernel.errors.UsageError`
    naming ``option``; so is, with ``replace=False``, a file at ``output`` by the time the
    table is complete.
    """
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix == ".csv":
        import csv

        with atomic_file(output, option=option, text=True, newline="", replace=replace) as f:
            if table:
                w = csv.DictWriter(f, fieldnames=list(table[0]))
                w.writeheader()
                w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in table)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not table:
        with atomic_file(output, option=option, replace=replace) as f:
            pq.write_table(pa.table({}), f)
        return
    cols = {k: [r[k] for r in table] for k in table[0]}
    arrow = {"int64": pa.int64(), "string": pa.string(), "bool": pa.bool_()}  # float64 columns: as the varied keys
    types = {k: arrow[kind] for k, (_, kind, _) in COLUMNS.items() if kind in arrow}
    arrays = {}
    for k, v in cols.items():
        t = types.get(k)
        if t is None:
            t = pa.string() if any(isinstance(x, str) for x in v) else pa.float64()
        arrays[k] = pa.array(v, type=t)
    with atomic_file(output, option=option, replace=replace) as f:
        pq.write_table(pa.table(arrays), f)
