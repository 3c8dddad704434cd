"""The row of one case: its columns, the check's part of it, the row of a case that failed.

:func:`check_fields` is the one place that turns a :class:`~mascot.verify.check.CheckReport`
into row values, used by every case (:mod:`.run`) and by the shared check of a build
design (:mod:`.runtime_plan`), so the two cannot disagree on a column. :func:`is_row`
says whether a value read back (from the journal) is a row as :func:`empty_row` and the
runs make them: every column present with its type.
"""

from __future__ import annotations

import re
from typing import Any

from mascot.kernel.errors import DesignError

__all__ = ["COLUMNS", "BACKENDS", "empty_row", "failed_row", "error_text", "check_fields", "is_row"]

#: Every column of a row after the varied keys, in order: name -> (the value of an unset row, its Arrow
#: type, what it holds: "number" is an int or float, not a bool); the one definition of the row
#: (:mod:`.results` writes these columns, :func:`is_row` checks them).
COLUMNS: dict[str, tuple[Any, str, str]] = {
    "case": (None, "int64", "int"), "verdict": ("", "string", "verdict"),
    "feasible": (None, "bool", "bool or None"), "kappa": (None, "float64", "number or None"),
    "binding": ("", "string", "str"), "kappa_rigorous": (None, "float64", "number or None"),
    "binding_rigorous": ("", "string", "str"),
    "tracking_error_percent": (None, "float64", "number or None"),
    "consensus_error_percent": (None, "float64", "number or None"),
    "diverged": (None, "bool", "bool or None"), "backend": ("", "string", "backend"),
    "wall_time": (0.0, "float64", "number"), "error": ("", "string", "str"), "hash": ("", "string", "hash"),
}
#: The ``backend`` of a row: empty (check only, or the case failed before it ran), ``python`` or ``c``.
BACKENDS = ("", "python", "c")
_HASH = re.compile(r"[0-9a-f]{64}")


def empty_row(case) -> dict[str, Any]:
    """Every column of ``case``'s row, unset."""
    return {**{k: v for k, (v, _, _) in COLUMNS.items()}, "case": case.index, "hash": case.hash}


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _verdict(v: Any) -> bool:
    from mascot.verify.check import VERDICTS

    return v == "" or (isinstance(v, str) and v in VERDICTS)


_CHECKS = {"int": lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
           "verdict": _verdict,
           "bool or None": lambda v: v is None or isinstance(v, bool),
           "number or None": lambda v: v is None or _number(v),
           "number": lambda v: _number(v) and v >= 0,
           "str": lambda v: isinstance(v, str),
           "backend": lambda v: isinstance(v, str) and v in BACKENDS,
           "hash": lambda v: isinstance(v, str) and _HASH.fullmatch(v) is not None}


def is_row(row: Any) -> bool:
    """Whether ``row`` is a row of one case: a dict with every column of :data:`COLUMNS`, each of its type.

    The journal's reader trusts only such rows (a line that is valid JSON but not a row
    mascot wrote, such as ``kappa = "abc"`` or ``feasible = "maybe"``, is not a finished
    case); columns beyond :data:`COLUMNS` are not allowed either.

    >>> from types import SimpleNamespace
    >>> row = empty_row(SimpleNamespace(index=1, hash="0" * 64))
    >>> is_row(row), is_row({**row, "kappa": "abc"}), is_row({**row, "feasible": "maybe"})
    (True, False, False)
    """
    if not isinstance(row, dict) or set(row) != set(COLUMNS):
        return False
    return all(_CHECKS[kind](row[name]) for name, (_, _, kind) in COLUMNS.items())


def error_text(exc: BaseException) -> str:
    """One line: a design error's message, else the exception's type and message."""
    text = str(exc) if isinstance(exc, DesignError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())


def failed_row(case, exc: BaseException) -> dict[str, Any]:
    """The row of a case that could not run (its build failed, its worker was lost): ``error`` set."""
    return {**empty_row(case), "error": error_text(exc)}


def _binding(b) -> str:
    return "" if b is None else f"{b.term} (agent {b.agent}" + (f", q = {b.subsystem})" if b.subsystem else ")")


def check_fields(report) -> dict[str, Any]:
    """The columns verdict, feasible, kappa, binding, kappa_rigorous and binding_rigorous of a check report."""
    return {"verdict": report.verdict,  # certified | printed-only | not feasible (mascot.verify.check.VERDICTS)
            "feasible": bool(report.feasible), "kappa": None if report.kappa is None else float(report.kappa),
            "binding": _binding(report.binding),
            "kappa_rigorous": None if report.kappa_rigorous is None else float(report.kappa_rigorous),
            "binding_rigorous": _binding(report.binding_rigorous)}
