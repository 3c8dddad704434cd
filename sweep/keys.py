"""Design key paths as sweeps write them: ``agents[2].initial_state[1]``, items counted from 1.

:func:`parse_key` splits a path into names and 0-based indices; :func:`set_key` replaces
the value at a path in a parsed TOML document (plain data: nothing is evaluated).
"""

from __future__ import annotations

import re
from typing import Any

from mascot.kernel.errors import DesignError

__all__ = ["parse_key", "set_key"]

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)|\[(\d+)\]|(\.)")


def parse_key(key: str, where: str = "key") -> tuple[str | int, ...]:
    """Split a dotted key path into names and 0-based list indices.

    >>> parse_key("agents[2].initial_state[1]")
    ('agents', 1, 'initial_state', 0)
    """
    parts: list[str | int] = []
    pos, expect_name = 0, True
    while pos < len(key):
        m = _TOKEN.match(key, pos)
        if m is None:
            raise DesignError(f"cannot parse key path {key!r} at character {pos + 1}", key=where)
        name, index, dot = m.groups()
        if name is not None:
            if not expect_name:
                raise DesignError(f"cannot parse key path {key!r}: expected '.' or '[' before {name!r}", key=where)
            parts.append(name)
            expect_name = False
        elif index is not None:
            if not parts:
                raise DesignError(f"key path {key!r} must start with a name", key=where)
            if int(index) < 1:
                raise DesignError(f"key path {key!r}: items are counted from 1", key=where)
            parts.append(int(index) - 1)
        else:
            if expect_name:
                raise DesignError(f"cannot parse key path {key!r}: empty name at character {pos + 1}", key=where)
            expect_name = True
        pos = m.end()
    if not parts or expect_name:
        raise DesignError(f"cannot parse key path {key!r}", key=where)
    return tuple(parts)


def _fmt(parts: tuple[str | int, ...]) -> str:
    out = ""
    for p in parts:
        out += f"[{p + 1}]" if isinstance(p, int) else ("." if out else "") + p
    return out


def set_key(document: dict, key: str, value: Any, where: str = "key") -> None:
    """Replace the value at ``key`` in ``document`` (in place).

    Every table and list on the way must exist in the base design; the last name may be
    new in its table (the loader then validates it, e.g. ``network.leakage``).
    """
    parts = parse_key(key, where)
    node: Any = document
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        here = _fmt(parts[:depth + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise DesignError(f"{_fmt(parts[:depth]) or 'the design'} is not a list in the base design, "
                                  f"cannot take item {part + 1}", key=where)
            if part >= len(node):
                raise DesignError(f"{here} does not exist: {_fmt(parts[:depth])} has {len(node)} items",
                                  key=where)
        else:
            if not isinstance(node, dict):
                raise DesignError(f"{_fmt(parts[:depth])} is not a table in the base design, cannot take {part!r}",
                                  key=where)
            if part not in node and not last:
                raise DesignError(f"{here} does not exist in the base design", key=where)
        if last:
            node[part] = value
        else:
            node = node[part]
