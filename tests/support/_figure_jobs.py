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
