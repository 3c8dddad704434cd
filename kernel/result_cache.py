"""Results that depend only on a design's text and on the tool, computed once and kept on disk.

The main job recomputes nothing it knows (issue 32): the report's synthesis section (the
rigorous constants, the gain search for a fix and its region: 10–15 s for the paper example)
is a function of the design file's text and of the code that computes it. :func:`cached_result`
keeps such a result as JSON under ``<cache>/results/<kind>/<key>.json``, next to the compiled
builds (:func:`cache_root`), keyed by

- the design's text (its SHA-256, ``Design.text_sha256``),
- :func:`tool_fingerprint`: the SHA-256 of every source file of the installed mascot package
  and the versions of Python and of the numerical libraries that decide the numbers (numpy,
  scipy, casadi, cvxpy, clarabel, scs, python-flint), so a changed line of mascot or an upgraded
  solver is a new key, never a stale answer.

An entry is written to a temporary file and renamed into place, so a concurrent or interrupted
run never leaves half an entry; an entry that does not parse is recomputed. ``MASCOT_NO_CACHE=1``
turns the cache off (every result recomputed, nothing written).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata as md
import json
import os
import platform
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["cache_root", "tool_fingerprint", "cached_result"]

#: The libraries whose versions are part of every key (the numbers depend on them).
LIBRARIES = ("numpy", "scipy", "casadi", "cvxpy", "clarabel", "scs", "python-flint")
_SOURCES = (".py", ".typ", ".c", ".h", ".in", ".toml")


def cache_root() -> Path:
    """The cache folder: ``$MASCOT_CACHE`` if set, else ``$XDG_CACHE_HOME/mascot`` or ``~/.cache/mascot``."""
    env = os.environ.get("MASCOT_CACHE")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "mascot"


#: The package's layers (the order of README "Layout"; tests/test_layers.py checks this list against its own).
LAYERS = ("kernel", "design", "symbolic", "verify", "codegen", "simulate", "deploy", "sweep", "reports", "mascot")


@functools.lru_cache(maxsize=1)
def tool_fingerprint() -> str:
    """SHA-256 of the installed package's source files and of the versions in :data:`LIBRARIES`.

    Each layer's folder is found by the import system (``mascot.<layer>``; ``mascot`` itself),
    so the same files are read from a checkout with an editable install and from site-packages.
    """
    import importlib.util

    digest = hashlib.sha256(f"python {platform.python_version()}\n".encode())
    for name in LIBRARIES:
        try:
            version = md.version(name)
        except md.PackageNotFoundError:
            version = "-"
        digest.update(f"{name} {version}\n".encode())
    for layer in LAYERS:
        spec = importlib.util.find_spec("mascot" if layer == "mascot" else f"mascot.{layer}")
        for folder in (spec.submodule_search_locations or []) if spec else []:
            base = Path(folder)
            files = sorted(p for p in base.rglob("*") if p.is_file() and p.suffix in _SOURCES
                           and "__pycache__" not in p.parts and not (layer == "mascot" and p.parent != base))
            for path in files:
                digest.update(f"{layer}/{path.relative_to(base)}".encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def cached_result(kind: str, design_sha256: str, compute: Callable[[], Any]) -> Any:
    """``compute()`` for this design and tool, from the cache when it was computed before.

    Parameters
    ----------
    kind : str
        What the result is (a folder name, e.g. ``"report-synthesis"``).
    design_sha256 : str
        The SHA-256 of the design file's text the result depends on.
    compute : callable
        Computes the result: a JSON value (dicts, lists, strings, finite numbers, None).

    Returns
    -------
    object
        The result, as ``json.loads`` gives it back when cached (tuples become lists).
    """
    if os.environ.get("MASCOT_NO_CACHE") == "1":
        return compute()
    key = hashlib.sha256(f"{kind}\n{tool_fingerprint()}\n{design_sha256}".encode()).hexdigest()
    path = cache_root() / "results" / kind / f"{key}.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    value = compute()
    try:
        text = json.dumps(value, allow_nan=False, ensure_ascii=False)
    except (TypeError, ValueError):  # not a JSON value (NaN, an object): returned, never cached
        return value
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError:  # a read-only or full cache: the result is still returned
        pass
    return json.loads(text)
