"""The second process of ``mascot simulate`` and ``mascot report`` that draws the figures while the first one audits.

:class:`FigureProcess` starts a ``spawn`` process before the simulations (its start-up,
about 0.7 s here, is then off the critical path); it imports matplotlib and the figure
code, draws a small figure to warm matplotlib's caches
(:func:`mascot.reports.paper_figures.warm_up`: fonts, the mathtext parser, the renderer; about
0.4 s of the first real figure, taken while the parent simulates), then runs the drawing jobs
it is sent (:func:`draw_figures` for ``simulate``, the report's
:func:`mascot.reports.small_multiples.report_figures`) and sends back each one's result or
exception (:mod:`.background`). Measured (paper example, 2 cores, load about 1, three runs each):
``mascot simulate`` 5.2-5.5 s with the warm-up. Two figure processes, each drawing half of
the figures, were slower (5.6-5.9 s): the second one's start-up and drawing took the core
the runs and the audit need.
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
                 window: tuple[float, float], agents: list | None = None, metrics=None) -> list[str]:
    """Figs. 3-15 of a run into ``out`` (:func:`mascot.reports.paper_figures.write_figures`); run in a second process.

    Module level so that a ``spawn`` process can import it; returns the files' names.
    """
    from mascot.reports.paper_figures import write_figures

    paths = write_figures(out, res, title=title, comparison=comparison, model=model, bands=bands, window=window,
                          agents=agents, metrics=metrics)
    return [p.name for p in paths]


def _figures_child(conn) -> None:
    """The process of :class:`FigureProcess`: import, warm up, then for each job ``(function, args, kwargs)`` received
    send ``(True, result)`` or ``(False, exception)``, until the parent closes the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what a Ctrl-C stops, and ends this process
    from mascot.reports.paper_figures import warm_up  # imported while the parent simulates

    from .background import send_outcome

    try:
        warm_up()
    except Exception:  # noqa: BLE001 - only a head start: the figures themselves report what fails
        pass
    while True:
        try:
            fn, args, kwargs = conn.recv()
        except EOFError:  # the parent needs no more figures
            break
        send_outcome(conn, lambda: fn(*args, **kwargs), close=False)
    conn.close()


class FigureProcess:
    """A ``spawn`` process, started now, that imports matplotlib and then draws what it is sent.

    :meth:`later` sends a job (a module-level function, such as :func:`draw_figures` or
    :func:`mascot.reports.small_multiples.report_figures`, and its arguments; the process runs them in the
    order they were sent) and returns a function that waits for its result; :meth:`stop` ends the process.
    It is started before the simulations so that its start-up (~0.7 s here) is not on the critical path.
    """

    def __init__(self) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self._conn, theirs = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(target=_figures_child, args=(theirs,), name="mascot-figures", daemon=True)
        self._proc.start()
        theirs.close()
        self._sent = 0
        self._results: list = []  # (ok, value) of the jobs received so far, in order

    def _outcome(self, k: int):
        """Job ``k``'s result (receiving the results before it first), or its exception raised."""
        while len(self._results) <= k:
            try:
                self._results.append(self._conn.recv())
            except EOFError:
                self._proc.join(10)  # it has closed its end: it is ending
                raise RuntimeError(f"the figure process ended with exit code {self._proc.exitcode}") from None
        ok, value = self._results[k]
        if not ok:
            raise value
        return value

    def later(self, fn, *args, **kwargs):
        """Send the job ``fn(*args, **kwargs)``; return a function that waits for its result (and raises its
        exception)."""
        k = self._sent
        self._conn.send((fn, args, kwargs))
        self._sent += 1
        return lambda: self._outcome(k)

    def stop(self) -> None:
        """End the child if it still runs (it is ours: by its handle), and close the pipe."""
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join()
        self._conn.close()
