"""Run the command line in-process: ``mascot.cli.main`` with its exit code and captured output."""

from __future__ import annotations

import pytest

from mascot.cli import main


def run_main(capsys, *args: str) -> tuple[int, str, str]:
    """``mascot <args>`` in this process: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def run_mascot(*args: str, env: dict | None = None, timeout: float = 900):
    """``python -m mascot <args>`` in a subprocess, as a user runs it: a CompletedProcess with text output."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "mascot", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)
