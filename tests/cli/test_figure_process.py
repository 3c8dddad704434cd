"""The figure process of ``mascot simulate`` and ``mascot report`` (mascot/figure_process.py) as a job server.

What it must do, checked against the jobs' own definitions (tests/support/_figure_jobs.py): run every job in
one other process, hand back each job's result to the wait for that job whatever order the waits come in,
and raise a job's exception at its wait without losing the jobs after it. An offered job runs exactly once:
here when this process asks for it before the child has begun it, else in the child. The tests order the
two processes with a job that blocks the child until the test lets it go on, not with timing.
"""

from __future__ import annotations

import os
import tempfile
import threading

import numpy as np
import pytest

from mascot.figure_process import FigureProcess
from _figure_jobs import exits, fails, square, total, waits_for, where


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


def test_offered_jobs_the_child_has_not_begun_run_here_once(tmp_path) -> None:
    figures = FigureProcess()
    go = tmp_path / "go"
    try:
        blocked = figures.later(waits_for, str(go))  # the child cannot begin the offers until ``go`` exists
        first, second = figures.offer(where, "a"), figures.offer(where, "b")
        assert second() == ("b", os.getpid())  # taken from the end, here
        assert first() == ("a", os.getpid())
        go.touch()
        assert blocked() == "released"
        tag, pid = figures.later(where, "after")()  # the child skipped both offers and serves the next job
        assert tag == "after" and pid != os.getpid()
        assert second() == ("b", os.getpid())  # a take is not a second run: still here, not the child's
    finally:
        figures.stop()


def test_offered_jobs_the_child_has_run_are_its_results() -> None:
    figures = FigureProcess()
    try:
        first, bad = figures.offer(where, "a"), figures.offer(fails, "offered and failed")
        child = figures.later(where, "marker")()[1]  # served after both offers: the child has run them
        assert child != os.getpid()
        with pytest.raises(ValueError, match="offered and failed"):
            bad()
        assert first() == ("a", child)
    finally:
        figures.stop()


def _recorded_files(monkeypatch) -> list[str]:
    """The files the parent makes for its messages (tempfile.mkstemp, recorded)."""
    made: list[str] = []
    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        fd, path = real(*args, **kwargs)
        made.append(path)
        return fd, path
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    return made


def test_large_jobs_do_not_wait_for_a_busy_child(tmp_path, monkeypatch) -> None:
    """Jobs whose arrays exceed a pipe's buffer are sent while the child is busy, and arrive whole and writable."""
    made = _recorded_files(monkeypatch)
    figures = FigureProcess()
    go = tmp_path / "go"
    fallback = threading.Timer(60.0, go.touch)  # only if sending blocked: the child would never be let go otherwise
    fallback.start()
    try:
        blocked = figures.later(waits_for, str(go))
        big = np.arange(4_000_000, dtype=float).reshape(2000, 2000)  # 32 MB
        waits = [figures.later(total, big), figures.later(total, 2.0 * big)]
        many = figures.later(len, [0.5 + k for k in range(300_000)])  # 2.7 MB of pickle, no array at all
        assert not go.exists()  # all sent while the child waits, not after it was let go
        go.touch()
        assert blocked() == "released"
        assert waits[0]() == (float(big.sum()), (2000, 2000), True)
        assert waits[1]() == (2.0 * float(big.sum()), (2000, 2000), True)
        assert many() == 300_000
        assert len(made) == 3 and not any(os.path.exists(p) for p in made)  # read, then removed by the child
    finally:
        fallback.cancel()
        figures.stop()


def test_the_files_of_jobs_a_dead_child_never_read_are_removed(tmp_path, monkeypatch) -> None:
    made = _recorded_files(monkeypatch)
    figures = FigureProcess()
    go = tmp_path / "go"
    try:
        figures.later(waits_for, str(go))  # every job is sent while the child is alive
        dead = figures.later(exits, 3)
        figures.later(total, np.ones(1_000_000))  # 8 MB: through a file the child never reads
        go.touch()
        with pytest.raises(RuntimeError, match="exit code 3"):
            dead()
        assert len(made) == 1
    finally:
        figures.stop()
    assert not os.path.exists(made[0])


def test_a_large_job_goes_through_the_pipe_when_no_file_can_be_written(tmp_path, monkeypatch) -> None:
    """A full temporary folder (written to /dev/full: ENOSPC) costs only the pipe's blocking, never the job."""
    stand_in = tmp_path / "full"
    stand_in.touch()
    monkeypatch.setattr(tempfile, "mkstemp", lambda *a, **k: (os.open("/dev/full", os.O_WRONLY), str(stand_in)))
    figures = FigureProcess()
    try:
        big = np.ones(1_000_000)
        assert figures.later(total, big)() == (1e6, (1_000_000,), True)
        assert not stand_in.exists()  # the file that could not be written is removed
    finally:
        figures.stop()
