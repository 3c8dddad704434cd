"""Compiling a generated project, and the build cache.

:func:`make` runs the project's Makefile (GNU make and the system C compiler, ``$CC`` or
``cc``). :func:`cached_build` keeps one built project per *structure* under the cache
folder :func:`cache_root`: ``$MASCOT_CACHE`` if set, else ``$XDG_CACHE_HOME/mascot`` or
``~/.cache/mascot``. Two keys, both with the compiler, flags and generator version
(:func:`build_hash`):

- the design key (:func:`.generate.project_hash`: design text, variant, switches, real
  type): ``by-design/<key>`` names the built folder, so a design seen before costs
  one file read;
- the structure key (:func:`.generate.structure_hash`, the generated sources without
  the runtime inputs of :mod:`.inputs`): the folder ``c-<key>`` itself. A new design
  is generated (about 0.4 s for the paper example) to learn it; designs that differ
  only in initial states and plant-only parameters share the folder and are never
  compiled twice. Their own values reach the simulator at run time (``-i``,
  :func:`.csim.simulate_c`); the folder's ``mascot_inputs.h`` holds those of the
  first design that built it.

A build is made in a temporary folder beside its final place and renamed into it when
complete, so an interrupted or concurrent build never leaves a half-built entry.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from mascot.kernel.errors import BuildError
from . import naming

__all__ = ["BuildError", "CFLAGS", "cache_root", "compiler", "have_compiler", "run_tool", "make", "build_hash",
           "cached_build"]

#: Flags of cached builds (never -ffast-math; the Makefile adds -std=c99 -fPIC -ffp-contract=off).
CFLAGS = "-O2"


def cache_root() -> Path:
    """The cache folder (see the module docstring); not created here."""
    env = os.environ.get("MASCOT_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "mascot"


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


def build_hash(source_hash: str, cflags: str) -> str:
    """The cache key: sources' hash, compiler and flags."""
    key = "\n".join([source_hash, str(compiler()), cflags, naming.GENERATOR_VERSION])
    return hashlib.sha256(key.encode()).hexdigest()


def _complete(folder: Path, targets: tuple[str, ...]) -> bool:
    stamp = folder / ".complete"
    return stamp.is_file() and stamp.read_text().split() == list(targets)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def cached_build(design, *, variant: str | None = None, observer: bool = True, network: bool = True,
                 real: str = "double", targets: tuple[str, ...] = ("mascot_sim", "shared"),
                 cflags: str = CFLAGS) -> Path:
    """The folder of a built project for these options, generated and compiled if not cached.

    Parameters
    ----------
    design : Design
    variant, observer, network, real
        As :func:`.generate.generate_project`.
    targets : tuple of str
        Make targets the folder must have built.
    cflags : str
        Compiler flags (part of both keys).

    Returns
    -------
    Path
        A complete build whose structure is ``design``'s (see the module docstring: its
        default runtime inputs may be another design's; pass ``design``'s with
        :func:`.inputs.write_inputs` and ``mascot_sim -i``).
    """
    from .generate import generate_project, project_hash

    root = cache_root()
    index = root / "by-design" / build_hash(project_hash(design, variant, observer, network, real), cflags)[:24]
    if index.is_file():
        known = root / index.read_text().strip()
        if known.parent == root and _complete(known, targets):
            return known
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    try:
        gen = generate_project(design, tmp, variant=variant, observer=observer, network=network, real=real,
                               force=True)
        final = root / f"c-{build_hash(gen.manifest['structure'], cflags)[:24]}"
        if not _complete(final, targets):
            make(tmp, targets, cflags)
            (tmp / ".complete").write_text(" ".join(targets))
            if final.exists() and not _complete(final, targets):  # stale or other targets (not a concurrent build)
                shutil.rmtree(final, ignore_errors=True)
            try:
                os.replace(tmp, final)
            except OSError:  # a concurrent build got there first
                if not _complete(final, targets):
                    raise
        _write_atomic(index, final.name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final
