"""A build cache folder: ``MASCOT_CACHE`` set inside a block (the session's is tests/conftest.py's)."""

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


