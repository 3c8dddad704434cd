"""The default of the report's ``draw`` callables: a figure job run at once.

:func:`mascot.reports.pdf.build_report` and :func:`mascot.reports.simulation_section.simulation_section`
take ``draw(function, *args, **kwargs)``, which takes a figure job and returns a function that gives
its result. ``mascot report`` passes its figure process's
:meth:`~mascot.figure_process.FigureProcess.offer` (the job runs in that process, or here if it has
not begun it when the result is asked for); without one, :func:`draw_here` draws at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["draw_here"]


def draw_here(fn: Callable, *args, **kwargs) -> Callable[[], Any]:
    """Run the figure job ``fn(*args, **kwargs)`` now; return a function that gives its result."""
    value = fn(*args, **kwargs)
    return lambda: value
