"""The row of one case: its columns, the check's part of it, the row of a case that failed.

:func:`check_fields` is the one place that turns a :class:`~mascot.verify.check.CheckReport`
into row values, used by every case (:mod:`.run`) and by the shared check of a build
design (:mod:`.runtime_plan`), so the two cannot disagree on a column.
"""

from __future__ import annotations

from typing import Any

from mascot.design.errors import DesignError

__all__ = ["COLUMNS", "empty_row", "failed_row", "error_text", "check_fields"]

#: Every column of a row after the varied keys, in order: name -> (the value of an unset row, its
#: Arrow type); the one definition of the row (:mod:`.results` writes these columns).
COLUMNS: dict[str, tuple[Any, str]] = {
    "case": (None, "int64"), "verdict": ("", "string"), "feasible": (None, "bool"), "kappa": (None, "float64"),
    "binding": ("", "string"), "kappa_rigorous": (None, "float64"), "binding_rigorous": ("", "string"),
    "tracking_error_percent": (None, "float64"), "consensus_error_percent": (None, "float64"),
    "diverged": (None, "bool"), "backend": ("", "string"), "wall_time": (0.0, "float64"), "error": ("", "string"),
    "hash": ("", "string"),
}


def empty_row(case) -> dict[str, Any]:
    """Every column of ``case``'s row, unset."""
    return {**{k: v for k, (v, _) in COLUMNS.items()}, "case": case.index, "hash": case.hash}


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
