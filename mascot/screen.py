"""The progress lines of a command on stderr: one phase a line, a bar for a simulation (rich)."""

from __future__ import annotations

import contextlib

__all__ = ["Screen", "SHOW_AFTER"]

#: A phase shorter than this (s) leaves no line on the screen once it is done.
SHOW_AFTER = 1.0

class Screen:
    """The progress lines of one command on stderr (one rich display; nothing at all when ``quiet``).

    Every phase gets a line with its name and elapsed time while it runs (a bar for a
    simulation, a spinner otherwise); a phase that took less than :data:`SHOW_AFTER`
    seconds is removed when it ends, longer ones stay, so the screen keeps where the
    time went and is never silent for more than a moment. Like rich's own live displays,
    it draws only on a terminal (``TTY_COMPATIBLE=1`` forces it): stderr piped to a file
    or captured stays clean, errors aside.
    """

    def __init__(self, quiet: bool = False, console=None) -> None:
        self.quiet = quiet
        self._console = console
        self._bar = None
        self._start: dict[int, float] = {}

    def _progress(self):
        if self._bar is None and not self.quiet:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            console = self._console or Console(stderr=True)
            if not console.is_terminal:
                self.quiet = True
                return None
            from rich.table import Column

            # on a narrow terminal the label gives way (ellipsis), never the elapsed time
            self._bar = Progress(SpinnerColumn(finished_text="✓"),
                                 TextColumn("{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis", ratio=1)),
                                 BarColumn(bar_width=20), TextColumn("{task.fields[info]}",
                                                                     table_column=Column(no_wrap=True, min_width=12)),
                                 TimeElapsedColumn(table_column=Column(no_wrap=True, min_width=7)),
                                 console=console, transient=False, expand=True)
            self._bar.start()
        return self._bar

    def start(self, label: str, total: float | None = None) -> int | None:
        """Show a running phase (with ``total``: a bar of simulated time up to it); return its handle."""
        bar = None if self.quiet else self._progress()
        if bar is None:
            return None
        import time

        task = bar.add_task(label, total=total, info="")
        self._start[task] = time.perf_counter()
        return task

    def advance(self, task: int | None, t: float) -> None:
        """Move a simulation's bar to the simulated time ``t``, s."""
        if task is not None:
            self._bar.update(task, completed=t, info=f"t = {t:.3f} s")

    def done(self, task: int | None) -> None:
        """End a phase: its line stays when it took :data:`SHOW_AFTER` s or more, else it goes."""
        if task is None:
            return
        import time

        bar = self._bar
        if time.perf_counter() - self._start.pop(task, 0.0) < SHOW_AFTER:
            bar.remove_task(task)
        else:
            total = bar.tasks[[t.id for t in bar.tasks].index(task)].total
            bar.update(task, total=total or 1.0, completed=total or 1.0)
            bar.stop_task(task)

    @contextlib.contextmanager
    def phase(self, label: str):
        """A phase as a block: ``with screen.phase("Lyapunov audit"): ...``."""
        task = self.start(label)
        try:
            yield
        finally:
            self.done(task)

    def step(self, label: str) -> None:
        """End the phase :meth:`step` started last, if any, and start ``label`` (for a callback that says
        what it is doing now, e.g. ``mascot refute``'s search)."""
        self.done(getattr(self, "_step", None))
        self._step = self.start(label)

    def close(self) -> None:
        """Stop the display (the lines kept stay on the screen)."""
        self.done(getattr(self, "_step", None))
        self._step = None
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
