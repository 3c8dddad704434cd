"""The one way the commands hand a result back from a second process (report synthesis, simulate figures)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["send_outcome"]


def send_outcome(conn, compute: Callable[[], Any], close: bool = True) -> None:
    """Run ``compute()`` and send ``(True, result)`` or ``(False, exception)`` over ``conn``, then close it
    (unless ``close`` is False: a process that serves several requests).

    An exception that does not pickle is sent as a RuntimeError with its type and text.
    Warnings are printed as the command's own process prints them: one line each
    (:mod:`mascot.warning_lines`).
    """
    from .warning_lines import install

    install()
    try:
        conn.send((True, compute()))
    except Exception as exc:  # noqa: BLE001 - handed to the parent, which raises it
        try:
            conn.send((False, exc))
        except Exception:  # noqa: BLE001 - an exception that does not pickle
            conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        if close:
            conn.close()
