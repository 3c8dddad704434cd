"""A build cache folder for a test module: ``MASCOT_CACHE`` set while the module runs."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def build_cache(root: Path) -> Iterator[Path]:
    """Point ``MASCOT_CACHE`` at ``root`` inside the block, then restore what was there."""
    old = os.environ.get("MASCOT_CACHE")
    os.environ["MASCOT_CACHE"] = str(root)
    try:
        yield root
    finally:
        if old is None:
            os.environ.pop("MASCOT_CACHE", None)
        else:
            os.environ["MASCOT_CACHE"] = old


def session_cache(tmp_path_factory) -> Iterator[Path]:
    """The session's shared build cache (one folder under pytest's base temp): what one module
    compiles, the next reuses. Use as ``cache = pytest.fixture(scope="module", autouse=True,
    name="cache")(session_cache)``."""
    with build_cache(tmp_path_factory.getbasetemp() / "mascot-cache") as root:
        yield root
