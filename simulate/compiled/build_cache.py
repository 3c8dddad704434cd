"""The build cache of compiled projects: one built project per structure.

:func:`cached_build` keeps one built project per *structure* under the cache
folder :func:`cache_root`: ``$MASCOT_CACHE`` if set, else ``$XDG_CACHE_HOME/mascot`` or
``~/.cache/mascot``. Two keys, both with the compiler, flags and generator version
(:func:`build_hash`):

- the design key (:func:`.project.project_hash`: design text, variant, switches, real
  type): ``by-design/<key>`` names the built folder, so a design seen before costs
  one file read;
- the structure key (:func:`.project.structure_hash`, the generated sources without
  the runtime inputs of :mod:`.runtime_inputs`): the folder ``c-<key>`` itself. A new design
  is generated (about 0.4 s for the paper example) to learn it; designs that differ
  only in initial states and plant-only parameters share the folder and are never
  compiled twice. Their own values reach the simulator at run time (``-i``,
  :func:`.backend.simulate_c`); the folder's ``mascot_inputs.h`` holds those of the
  first design that built it.

A build is made in a temporary folder beside its final place and renamed into it when
complete, so an interrupted or concurrent build never leaves a half-built entry.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from mascot.codegen import naming
from mascot.kernel.result_cache import cache_root  # the one cache folder (re-exported here)
from mascot.codegen.toolchain import CFLAGS, compiler, make, openmp_flag

__all__ = ["cache_root", "build_hash", "cached_build"]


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
        As :func:`.project.generate_project`.
    targets : tuple of str
        Make targets the folder must have built.
    cflags : str
        Compiler flags (part of both keys).

    Returns
    -------
    Path
        A complete build whose structure is ``design``'s (see the module docstring: its
        default runtime inputs may be another design's; pass ``design``'s with
        :func:`.runtime_inputs.write_inputs` and ``mascot_sim -i``).
    """
    from .project import generate_project, project_hash

    root = cache_root()
    sim_flags = openmp_flag()  # mascot_sim -t THREADS when the compiler has OpenMP (the simulator only)
    flags = f"{cflags} SIM_CFLAGS={sim_flags}" if sim_flags else cflags  # the key: both sets of flags
    index = root / "by-design" / build_hash(project_hash(design, variant, observer, network, real), flags)[:24]
    if index.is_file():
        known = root / index.read_text().strip()
        if known.parent == root and _complete(known, targets):
            return known
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    try:
        gen = generate_project(design, tmp, variant=variant, observer=observer, network=network, real=real,
                               force=True)
        final = root / f"c-{build_hash(gen.manifest['structure'], flags)[:24]}"
        if not _complete(final, targets):
            make(tmp, targets, cflags, variables={"SIM_CFLAGS": sim_flags})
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
