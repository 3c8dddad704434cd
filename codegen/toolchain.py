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

__all__ = ["CFLAGS", "compiler", "have_compiler", "run_tool", "make", "openmp_flag"]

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
         timeout: float = 600.0, variables: dict[str, str] | None = None) -> str:
    """Run ``make`` in ``project`` (any folder, relative or absolute); return its output. Raises BuildError on failure.

    ``variables`` are further ``NAME=value`` arguments (e.g. ``SIM_CFLAGS``), empty values left out.
    """
    cc = compiler()
    if cc is None or shutil.which("make") is None:
        raise BuildError("no C compiler (cc, gcc, clang or $CC) or no make on PATH")
    cmd = ["make", f"-j{max(1, jobs)}", f"CC={cc}", *targets]
    if cflags is not None:
        cmd.append(f"CFLAGS={cflags}")
    cmd += [f"{k}={v}" for k, v in (variables or {}).items() if v]
    return run_tool(cmd, project, timeout, f"make {' '.join(targets)}").stdout


_OPENMP_PROBE = """#include <omp.h>
int main(void) { return omp_get_max_threads() > 0 ? 0 : 1; }
"""


def openmp_flag() -> str:
    """``"-fopenmp"`` when the C compiler builds and runs an OpenMP program with it, else ``""``.

    Probed once per compiler and remembered in the cache folder (``openmp-<key>``), so a
    command pays the 0.1 s probe only the first time.
    """
    import hashlib
    import tempfile

    from mascot.kernel.result_cache import cache_root

    cc = compiler()
    if cc is None:
        return ""
    exe = shutil.which(cc.split()[0]) or cc
    try:
        st = os.stat(exe)
        stamp = f"{cc}\t{exe}\t{st.st_size}\t{st.st_mtime_ns}"
    except OSError:
        stamp = cc
    memo = cache_root() / f"openmp-{hashlib.sha256(stamp.encode()).hexdigest()[:16]}"
    try:
        return memo.read_text().strip()
    except OSError:
        pass
    flag = ""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text(_OPENMP_PROBE)
        try:
            ok = subprocess.run([*cc.split(), "-fopenmp", str(src), "-o", str(Path(tmp) / "probe")],
                                capture_output=True, timeout=60).returncode == 0
            ok = ok and subprocess.run([str(Path(tmp) / "probe")], capture_output=True, timeout=60).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        flag = "-fopenmp" if ok else ""
    try:
        memo.parent.mkdir(parents=True, exist_ok=True)
        memo.write_text(flag + "\n")
    except OSError:
        pass
    return flag
