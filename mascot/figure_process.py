"""The second process of ``mascot simulate`` that draws Figs. 3-15 while the first one audits.

:class:`FigureProcess` starts a ``spawn`` process before the simulations (its start-up,
about 0.7 s here, is then off the critical path); it imports matplotlib and the figure
code, draws a small figure to warm matplotlib's caches
(:func:`mascot.reports.paper_figures.warm_up`: fonts, the mathtext parser, the renderer; about
0.4 s of the first real figure, taken while the parent simulates), waits for
:func:`draw_figures`' arguments and sends back the files' names or the exception
(:mod:`.background`). Measured (paper example, 2 cores, load about 1, three runs each):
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
    """The second process of :class:`FigureProcess`: import, wait for the arguments, draw, send
    ``(True, names)`` or ``(False, exception)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what a Ctrl-C stops, and ends this process
    from mascot.reports.paper_figures import warm_up  # imported while the parent simulates

    from .background import send_outcome

    try:
        warm_up()
    except Exception:  # noqa: BLE001 - only a head start: the figures themselves report what fails
        pass
    try:
        args = conn.recv()
    except EOFError:  # the parent needs no figures after all
        conn.close()
        return
    send_outcome(conn, lambda: draw_figures(*args))


class FigureProcess:
    """A ``spawn`` process, started now, that imports matplotlib and then runs :func:`draw_figures`.

    :meth:`submit` sends the arguments, :meth:`result` waits, :meth:`stop` ends it. It is
    started before the simulations so that its start-up (~0.7 s here) is not on the
    critical path.
    """

    def __init__(self) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self._conn, theirs = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(target=_figures_child, args=(theirs,), name="mascot-figures", daemon=True)
        self._proc.start()
        theirs.close()

    def submit(self, *args) -> None:
        """Send :func:`draw_figures`' arguments."""
        self._conn.send(args)

    def result(self) -> list[str]:
        """The files' names; the child's exception is raised here."""
        try:
            ok, value = self._conn.recv()
        except EOFError:
            raise RuntimeError(f"the figure process ended with exit code {self._proc.exitcode}") from None
        self._proc.join()
        if not ok:
            raise value
        return value

    def stop(self) -> None:
        """End the child if it still runs (it is ours: by its handle), and close the pipe."""
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join()
        self._conn.close()
