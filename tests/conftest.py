"""What every test shares: the import path, the markers and their skips, the session's build cache.

The import path. ``python -m pytest`` puts the current folder first on ``sys.path``; in a
checkout that is the repository root, whose ``mascot/`` folder (the command line alone)
would then shadow the installed package with every layer when mascot is installed
non-editable (``pip install .``). The root is taken off the path here, and child
interpreters (``python -m mascot``) start with ``PYTHONSAFEPATH=1`` for the same reason,
so the tests always run the installed mascot, editable or not. The test helpers
(``tests/support``) are on the path by pyproject's ``pythonpath``.

Markers (registered in pyproject.toml):

* ``build``: compiles C with the host compiler and make (skipped when there is none);
* ``qemu``: the Cortex-M cross toolchain and QEMU (skipped when a tool is missing);
* ``fmu``: FMPy (skipped when it is not installed);
* ``subprocess``: starts fresh interpreters (``python -m mascot ...``);
* ``dask``: starts a dask ``LocalCluster``;
* ``slow``: takes more than about 5 s here; ``python -m pytest -m "not slow"`` is the inner loop.

The build cache: every test runs with ``MASCOT_CACHE`` pointing at one folder under
pytest's base temporary folder (never the user's ``~/.cache/mascot``), shared by the
pytest-xdist workers of a run (builds land by atomic rename); what one module compiles
the next reuses. Tests that need an empty cache make their own
(``_cache.build_cache``).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import sys
from pathlib import Path

import pytest

from _cache import build_cache as _build_cache

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or os.curdir).resolve() != ROOT]
os.environ["PYTHONSAFEPATH"] = "1"


def _missing(marker: str) -> str | None:
    """Why the tests of ``marker`` cannot run here, or None when they can."""
    if marker == "build":
        from mascot.codegen.toolchain import have_compiler

        return None if have_compiler() else "no C compiler (cc, gcc, clang or $CC) and make"
    if marker == "qemu":
        from mascot.deploy.targets.boards import missing_tools

        missing = missing_tools()
        return f"missing {', '.join(missing)} (the Cortex-M toolchain and QEMU)" if missing else None
    if marker == "fmu":
        return None if importlib.util.find_spec("fmpy") is not None else "FMPy is not installed"
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    reasons: dict[str, str | None] = {}
    for item in items:
        for marker in ("build", "qemu", "fmu"):
            if item.get_closest_marker(marker) is None:
                continue
            if marker not in reasons:
                reasons[marker] = _missing(marker)
            if reasons[marker]:
                item.add_marker(pytest.mark.skip(reason=reasons[marker]))


@pytest.fixture(scope="session", autouse=True)
def build_cache_root(tmp_path_factory: pytest.TempPathFactory):
    """The session's shared build cache (``MASCOT_CACHE``), the folder it names."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # the workers of one run share one cache (builds are atomic renames)
        base = base.parent
    with _build_cache(base / "mascot-cache") as root:
        yield root


@pytest.fixture(scope="session")
def rigorous_paper(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, int, Path]:
    """``mascot synth --gains --rigorous`` on the paper example, once per session (about 11 s):
    its summary, exit code and the design it wrote. Tests must not modify the file."""
    from mascot.synth_cmd import run_synth

    out = tmp_path_factory.mktemp("rigorous-paper") / "rigorous.toml"
    summary, code = run_synth(None, gains=True, rigorous=True, out=out)
    return summary, code, out


@pytest.fixture(scope="session")
def pdftotext() -> str:
    """The path of poppler's ``pdftotext`` (skips the test without it)."""
    path = shutil.which("pdftotext")
    if path is None:
        pytest.skip("pdftotext (poppler-utils) not installed")
    return path
