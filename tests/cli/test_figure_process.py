"""The figure process of ``mascot simulate`` and ``mascot report`` (mascot/figure_process.py) as a job server.

What it must do, checked against the jobs' own definitions (tests/support/_figure_jobs.py): run every job in
one other process, hand back each job's result to the wait for that job whatever order the waits come in,
and raise a job's exception at its wait without losing the jobs after it.
"""

from __future__ import annotations

import os

import pytest

from mascot.figure_process import FigureProcess
from _figure_jobs import exits, fails, square, where


def test_jobs_run_in_one_other_process_and_each_wait_gets_its_own_result() -> None:
    figures = FigureProcess()
    try:
        first = figures.later(where, "a")
        bad = figures.later(fails, "no such figure")
        third = figures.later(square, 3.0)
        assert third() == 9.0  # waited for before the others: the earlier results are kept for their waits
        with pytest.raises(ValueError, match="no such figure"):
            bad()
        tag, pid = first()
        assert tag == "a" and pid != os.getpid()
        assert figures.later(where, "b")()[1] == pid  # the same process serves every job
    finally:
        figures.stop()


def test_a_process_that_dies_is_named_with_its_exit_code() -> None:
    figures = FigureProcess()
    try:
        with pytest.raises(RuntimeError, match="the figure process ended with exit code 3"):
            figures.later(exits, 3)()
    finally:
        figures.stop()
