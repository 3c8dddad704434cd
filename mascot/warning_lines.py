"""Warnings as one line on stderr, in a command's process and in the second processes it starts."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from mascot.kernel.errors import MascotWarning

__all__ = ["show_warning", "install"]


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001 - warnings' signature
    """Print a warning as one line: ``warning: ...``.

    mascot's own (:class:`~mascot.kernel.errors.MascotWarning`) say only their message; any
    other (a numpy ``RuntimeWarning``, a scipy or matplotlib warning) also its category
    and where it arose (``RuntimeWarning: overflow encountered in matmul
    (verify/theorem1.py:120)``), never the source line and traceback-like block Python
    prints by default.
    """
    text = str(message)
    if not issubclass(category, MascotWarning):
        where = "/".join(Path(str(filename)).parts[-2:])
        text = f"{category.__name__}: {text} ({where}:{lineno})"
    stream = sys.stderr if file is None else file
    try:
        print(" ".join(f"warning: {text}".split()), file=stream)
    except (OSError, ValueError):  # stderr closed: a warning is not worth an error
        pass


def install() -> None:
    """Make :func:`show_warning` the way this process prints warnings."""
    warnings.showwarning = show_warning
