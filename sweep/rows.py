"""The row of one case: its columns, the check's part of it, the row of a case that failed.

:func:`check_fields` is the one place that turns a :class:`~mascot.verify.check.CheckReport`
into row values, used by every case (:mod:`.run`) and by the shared check of a build
design (:mod:`.runtime_plan`), so the two cannot disagree on a column.
"""

from __future__ import annotations

from typing import Any

from mascot.design.errors import DesignError

__all__ = ["empty_row", "failed_row", "error_text", "check_fields"]


def empty_row(case) -> dict[str, Any]:
    """Every column of ``case``'s row, unset."""
    return {"case": case.index, "verdict": "", "feasible": None, "kappa": None, "binding": "",
            "tracking_error_percent": None, "consensus_error_percent": None, "diverged": None, "backend": "",
            "wall_time": 0.0, "error": "", "hash": case.hash}


def error_text(exc: BaseException) -> str:
    """One line: a design error's message, else the exception's type and message."""
    text = str(exc) if isinstance(exc, DesignError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())


def failed_row(case, exc: BaseException) -> dict[str, Any]:
    """The row of a case that could not run (its build failed, its worker was lost): ``error`` set."""
    return {**empty_row(case), "error": error_text(exc)}


def check_fields(report) -> dict[str, Any]:
    """The columns verdict, feasible, kappa and binding of a check report."""
    b = report.binding
    binding = "" if b is None else f"{b.term} (agent {b.agent}" + (f", q = {b.subsystem})" if b.subsystem else ")")
    return {"verdict": report.verdict,  # certified | printed-only | not feasible (mascot.verify.check.VERDICTS)
            "feasible": bool(report.feasible), "kappa": None if report.kappa is None else float(report.kappa),
            "binding": binding}
