"""The host toolchain: the C compiler, make, and running an external tool with a clear error.

:func:`make` runs a generated project's Makefile (GNU make and the system C compiler,
``$CC`` or ``cc``); :func:`run_tool` runs any external program (never through a shell)
and turns a failure into a :class:`~mascot.kernel.errors.BuildError` that names the
program, its exit code, the folder and the last line of its output. The build cache of
compiled simulators is :mod:`mascot.simulate.compiled.build_cache`.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from mascot.kernel.errors import BuildError

__all__ = ["CFLAGS", "compiler", "have_compiler", "run_tool", "make"]

#: Flags of cached builds (never -ffast-math; the Makefile adds -std=c99 -fPIC -ffp-contract=off).
CFLAGS = "-O2"


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` if it is on PATH, else ``cc`` or ``gcc``; None if none is."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand.split()[0]):
            return cand
    return None


def have_compiler() -> bool:
    """A C compiler and make are on PATH."""
    return compiler() is not None and shutil.which("make") is not None


def run_tool(cmd: list[str], cwd: Path | None, timeout: float, what: str) -> subprocess.CompletedProcess:
    """Run the external program ``cmd`` (never through a shell); raise :class:`BuildError` naming ``what``.

    A failure says the program, its exit code, the folder (absolute) and the last line of
    its output (stderr, else stdout), the line that usually says why.
    """
    where = Path(cwd).resolve() if cwd is not None else Path.cwd()
    try:
        p = subprocess.run(cmd, cwd=where, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise BuildError(f"{what} timed out after {timeout:.0f} s in {where}") from exc
    except OSError as exc:  # the program is missing or cannot run
        raise BuildError(f"{what} could not be started in {where}: {exc.strerror or exc}") from exc
    if p.returncode != 0:
        lines = (p.stderr or "").strip().splitlines() or (p.stdout or "").strip().splitlines()
        raise BuildError(f"{what} failed (exit {p.returncode}) in {where}: {lines[-1] if lines else 'no output'}")
    return p


def make(project: Path, targets: tuple[str, ...] = ("all",), cflags: str | None = None, jobs: int = 2,
         timeout: float = 600.0) -> str:
    """Run ``make`` in ``project`` (any folder, relative or absolute); return its output. Raises BuildError on failure."""
    cc = compiler()
    if cc is None or shutil.which("make") is None:
        raise BuildError("no C compiler (cc, gcc, clang or $CC) or no make on PATH")
    cmd = ["make", f"-j{max(1, jobs)}", f"CC={cc}", *targets]
    if cflags is not None:
        cmd.append(f"CFLAGS={cflags}")
    return run_tool(cmd, project, timeout, f"make {' '.join(targets)}").stdout
