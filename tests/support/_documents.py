"""Walking parsed design documents (plain dicts and lists), for the fuzz tests."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any


def key_paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every path into ``node`` (dict keys, 0-based list indices), ``prefix`` first, depth first."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from key_paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from key_paths(v, prefix + (i,))
