"""Module-level jobs for tests/cli/test_figure_process.py (a ``spawn`` process imports them by name)."""

from __future__ import annotations

import os


def square(x: float) -> float:
    return x * x


def where(tag: str) -> tuple[str, int]:
    """The tag and the process that ran it."""
    return tag, os.getpid()


def fails(text: str) -> None:
    raise ValueError(text)


def exits(code: int) -> None:
    """End the process at once, as a crash would."""
    os._exit(code)


def waits_for(path: str) -> str:
    """Block until the file ``path`` exists (the test creates it when the child may go on)."""
    import time
    from pathlib import Path

    while not Path(path).exists():
        time.sleep(0.01)
    return "released"


def total(values) -> tuple[float, tuple[int, ...], bool]:
    """The sum, shape and writability of an array sent to the child."""
    return float(values.sum()), values.shape, bool(values.flags.writeable)
