"""The second process of ``mascot simulate`` and ``mascot report`` that draws the figures while the first one audits.

:class:`FigureProcess` starts a ``spawn`` process before the simulations (its start-up,
about 0.7 s here, is then off the critical path); it imports matplotlib and the figure
code, draws a small figure to warm matplotlib's caches
(:func:`mascot.reports.paper_figures.warm_up`: fonts, the mathtext parser, the renderer; about
0.4 s of the first real figure, taken while the parent simulates), then runs the drawing jobs
it is sent (:func:`draw_figures` for ``simulate``, the report's
:func:`mascot.reports.small_multiples.report_figures` and graph) and sends back each one's result or
exception (:mod:`.background`). Measured (paper example, 2 cores, load about 1, three runs each):
``mascot simulate`` 5.2-5.5 s with the warm-up. Two figure processes, each drawing half of
the figures, were slower (5.6-5.9 s): the second one's start-up and drawing took the core
the runs and the audit need.

The two processes share the figures out (:meth:`FigureProcess.offer`): each figure is a job of
its own; the child draws them in order while the parent audits, and the parent, once its own
work is done, draws from the last job back those the child has not begun (a flag per job in
shared memory says who took it). A job's arrays go through a file in ``/dev/shm``, not the pipe
(:func:`_message`), so that sending never waits for a busy child. Measured (session 12, paper
example, warm, alternated, load 1.1-2.2): ``simulate`` 4.26-4.55 s against 5.00-5.13 s, ``report``
6.74-7.01 s against 8.72-9.52 s (with the audit's compiled loop, function_cache, and the two
runs side by side).
"""

from __future__ import annotations

import signal
from pathlib import Path

__all__ = ["FigureProcess", "draw_figures", "light"]


def light(res):
    """``res`` without its state w (the figures draw y, y^d, z¹, u only): cheap to send to another process."""
    from dataclasses import replace

    import numpy as np

    return replace(res, w=np.zeros((res.t.size, 0)))


def draw_figures(out: Path, res, comparison, title: str, model: str | None, bands: dict,
                 window: tuple[float, float], agents: list | None = None, metrics=None,
                 only: tuple[str, ...] | None = None) -> list[str]:
    """Figs. 3-15 of a run into ``out`` (:func:`mascot.reports.paper_figures.write_figures`; ``only``: those of its
    ``FIGURES``); run in either process.

    Module level so that a ``spawn`` process can import it; returns the files' names.
    """
    from mascot.reports.paper_figures import write_figures

    paths = write_figures(out, res, title=title, comparison=comparison, model=model, bands=bands, window=window,
                          agents=agents, metrics=metrics, only=only)
    return [p.name for p in paths]


#: Jobs a :class:`FigureProcess` can share with its parent over its life (:meth:`FigureProcess.offer`); later
#: offers are plain jobs of the child.
OFFERS = 64
_FREE, _CHILD, _PARENT = 0, 1, 2  # who took an offered job
_TAKEN = "taken by the parent"  # the child's answer to an offered job the parent runs itself


def _claim(claims, slot: int, who: int) -> bool:
    """Take offered job ``slot`` for ``who`` unless the other process has: whether it is ``who``'s now."""
    with claims.get_lock():
        if claims[slot] == _FREE:
            claims[slot] = who
        return claims[slot] == who


#: Jobs whose pickle holds more bytes than this go through a file (:func:`_message`), not the pipe (whose buffer,
#: a Unix socket's, holds about 200 kB here: the 1000-agent ring's figure jobs of 0.3-1 MB waited 1.9 s in it).
INLINE_BYTES = 1 << 16


def _message(entries: list) -> tuple[tuple, str | None]:
    """The message that carries ``entries`` to the child, and the file it uses (or None).

    Sent whole through the pipe, a message larger than the pipe's buffer blocks the sender until
    the child has read it, and the child reads only between jobs: the report's second variant's
    figures held the parent 2 s this way while the child drew the first's. So a large message
    (its pickle, protocol 5, then the arrays' buffers out of band) goes to a file, in ``/dev/shm``
    (in memory) where there is one, and the pipe carries ``("file", path, pickle size, buffer sizes)``;
    a small one, or one no file can take, is ``("inline", pickle, buffers)``: pickled once either way.
    """
    import os
    import pickle
    import tempfile

    buffers: list = []
    data = pickle.dumps(entries, protocol=5, buffer_callback=buffers.append)
    raws = [b.raw() for b in buffers]

    def inline():
        return ("inline", data, [bytes(r) for r in raws]), None

    if len(data) + sum(r.nbytes for r in raws) <= INLINE_BYTES:
        return inline()
    shm = "/dev/shm"
    try:
        fd, path = tempfile.mkstemp(prefix="mascot-figure-job-", dir=shm if os.path.isdir(shm) and os.access(
            shm, os.W_OK) else None)
    except OSError:  # no temporary folder to write: the pipe, blocking while the child is busy
        return inline()
    try:
        with open(fd, "wb") as f:
            f.write(data)
            for r in raws:
                f.write(r)
    except OSError:  # full (a container's /dev/shm is 64 MB by default)
        os.unlink(path)
        return inline()
    return ("file", path, len(data), [r.nbytes for r in raws]), path


def _receive(message: tuple) -> list:
    """The jobs of a :func:`_message` (its file read, then removed)."""
    import os
    import pickle

    if message[0] == "inline":
        return pickle.loads(message[1], buffers=[bytearray(b) for b in message[2]])  # writable, as the parent's

    _, path, size, sizes = message
    blob = bytearray(size + sum(sizes))  # writable: the arrays are as the parent's were
    with open(path, "rb") as f:
        f.readinto(blob)
    os.unlink(path)
    view, buffers, at = memoryview(blob), [], size
    for n in sizes:
        buffers.append(view[at:at + n])
        at += n
    return pickle.loads(view[:size], buffers=buffers)


def _figures_child(conn, claims) -> None:
    """The process of :class:`FigureProcess`: import, warm up, then for each job ``(function, args, kwargs, slot)``
    of each list of them received send ``(True, result)`` or ``(False, exception)`` (an offered job the parent
    took: ``(True, _TAKEN)``), until the parent closes the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what a Ctrl-C stops, and ends this process
    from mascot.reports.paper_figures import warm_up  # imported while the parent simulates

    from .background import send_outcome

    try:
        warm_up()
    except Exception:  # noqa: BLE001 - only a head start: the figures themselves report what fails
        pass
    while True:
        try:
            jobs = _receive(conn.recv())
        except EOFError:  # the parent needs no more figures
            break
        for fn, args, kwargs, slot in jobs:
            if slot is not None and not _claim(claims, slot, _CHILD):
                conn.send((True, _TAKEN))
            else:
                send_outcome(conn, lambda: fn(*args, **kwargs), close=False)
    conn.close()


class FigureProcess:
    """A ``spawn`` process, started now, that imports matplotlib and then draws what it is sent.

    :meth:`later` sends a job (a module-level function, such as :func:`draw_figures` or
    :func:`mascot.reports.small_multiples.report_figures`, and its arguments; the process runs them in the
    order they were sent) and returns a function that waits for its result; :meth:`offer` sends one that
    this process runs itself when it asks for the result before the child has begun it; :meth:`stop` ends
    the process. It is started before the simulations so that its start-up (~0.7 s here) is not on the
    critical path.
    """

    def __init__(self) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self._conn, theirs = ctx.Pipe(duplex=True)
        self._claims = ctx.Array("b", OFFERS)  # per offered job: _FREE, or who took it (under its lock)
        self._proc = ctx.Process(target=_figures_child, args=(theirs, self._claims), name="mascot-figures",
                                 daemon=True)
        self._proc.start()
        theirs.close()
        self._sent = 0
        self._offered = 0
        self._results: list = []  # (ok, value) of the jobs received so far, in order
        self._files: list[str] = []  # the files of the messages sent (the child removes each once read)

    def _outcome(self, k: int):
        """Job ``k``'s result (receiving the results before it first), or its exception raised."""
        while len(self._results) <= k:
            try:
                self._results.append(self._conn.recv())
            except (EOFError, ConnectionResetError):  # it has closed its end (with a message unread: a reset)
                self._ended()
        ok, value = self._results[k]
        if not ok:
            raise value
        return value

    def later(self, fn, *args, **kwargs):
        """Send the job ``fn(*args, **kwargs)``; return a function that waits for its result (and raises its
        exception)."""
        return self._send([(fn, args, kwargs, None)])[0]

    def offer(self, fn, *args, **kwargs):
        """Send the job ``fn(*args, **kwargs)`` to be run by whichever process begins it first.

        Returns a function that runs the job here if the child has not begun it (the child then
        skips it) and returns its result, else waits for the child's result (or raises its
        exception); asked again, it returns the same result. Jobs offered in order and taken in the
        reverse order share the work out: the child works forward through them, this process
        backward from the last, and each job runs once. A job must give the same result in either
        process (the figures do: the same bytes).
        """
        slot = self._offered if self._offered < OFFERS else None  # beyond OFFERS: the child's
        self._offered += slot is not None
        wait = self._send([(fn, args, kwargs, slot)])[0]
        done: list = []  # the result of the job run here

        def take():
            if done:
                return done[0]
            if slot is not None and _claim(self._claims, slot, _PARENT):
                done.append(fn(*args, **kwargs))
                return done[0]
            return wait()
        return take

    def _send(self, entries: list) -> list:
        """Send jobs ``(fn, args, kwargs, slot)`` in one message (:func:`_message`); the waits for their results."""
        first = self._sent
        message, path = _message(entries)
        if path is not None:
            self._files.append(path)
        try:
            self._conn.send(message)
        except (BrokenPipeError, ConnectionResetError):
            self._ended()
        self._sent += len(entries)
        return [lambda k=k: self._outcome(k) for k in range(first, self._sent)]

    def _ended(self):
        """Raise: the child has ended (its exit code named)."""
        self._proc.join(10)
        raise RuntimeError(f"the figure process ended with exit code {self._proc.exitcode}") from None

    def stop(self) -> None:
        """End the child if it still runs (it is ours: by its handle), close the pipe, and remove the files of the
        messages it did not read."""
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join()
        self._conn.close()
        import os

        for path in self._files:  # those a child that ended early did not read
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
