"""Writing designs: a loaded design's TOML document, edited per agent, back to TOML text.

mascot never regenerates a design from its resolved form: it takes the text the
:class:`~mascot.design.Design` was loaded from (``Design.text``, checked against its
SHA-256), applies :class:`Edit`
objects to that document and writes it with ``tomli_w``. Keys the edits do not touch stay
as written (comments are lost; :func:`dumps` puts a header in their place). An edit sets
one key of ``controller``, ``observer``, ``network`` or ``analysis`` to one value per
agent: in the global section when every agent gets the same value and none overrides the
key, otherwise in each agent's own table. :func:`diff` compares two documents written by
the same writer, so it shows the changed keys only.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .design import Design
from .errors import DesignError

__all__ = ["Edit", "source_document", "apply_edits", "dumps", "diff", "write_text", "toml_gain", "toml_value", "per_q"]

_SECTIONS = ("controller", "observer", "network", "analysis")


@dataclass(frozen=True)
class Edit:
    """Set ``section.key`` to ``values[i]`` for agent i (1-based); ``why`` explains it."""

    section: str
    key: str
    values: Mapping[int, Any]
    why: str = ""


def toml_gain(M: Any) -> Any:
    """A gain as the shortest design-file form: scalar g (g·I), diagonal list, or rows."""
    A = np.atleast_2d(np.asarray(M, dtype=float))
    if A.shape[0] == A.shape[1]:
        d = np.diag(A)
        if np.array_equal(A, np.diag(d)):
            return float(d[0]) if np.all(d == d[0]) else [float(x) for x in d]
    return [[float(x) for x in row] for row in A]


def toml_value(v: Any) -> Any:
    """Numbers, arrays, tuples and dicts as plain TOML-writable Python values."""
    if isinstance(v, Mapping):
        return {str(k): toml_value(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return toml_value(v.tolist())
    if isinstance(v, (list, tuple)):
        return [toml_value(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) + 0.0  # no -0.0 in files
    return v


def per_q(table: Mapping[int, Any]) -> Any:
    """A per-subsystem value: one value when every subsystem has the same, else a table."""
    vals = [toml_value(v) for v in table.values()]
    if vals and all(v == vals[0] for v in vals):
        return vals[0]
    return {str(q): toml_value(v) for q, v in table.items()}


def source_document(design: Design) -> tuple[str, dict[str, Any]]:
    """The text and parsed document the design was loaded from (``Design.text``)."""
    text = design.text
    if not text or hashlib.sha256(text.encode("utf-8")).hexdigest() != design.text_sha256:
        raise DesignError("the design does not carry the text it was loaded from; load it with "
                          "mascot.loader.load_design", source=design.source)
    return text, tomllib.loads(text)


def _equal(x: Any, y: Any) -> bool:
    return toml_value(x) == toml_value(y)


def apply_edits(document: Mapping[str, Any], edits: Sequence[Edit]) -> dict[str, Any]:
    """A deep copy of ``document`` with ``edits`` applied (see the module notes)."""
    doc = copy.deepcopy(dict(document))
    agents = doc.get("agents", [])
    for e in edits:
        if e.section not in _SECTIONS:
            raise ValueError(f"cannot edit section {e.section!r}")
        values = {int(i): toml_value(v) for i, v in e.values.items()}
        if not values:
            continue
        first = next(iter(values.values()))
        uniform = len(values) == len(agents) and all(_equal(v, first) for v in values.values())
        overridden = any(e.key in (a.get(e.section) or {}) for a in agents)
        if uniform and not overridden:
            doc.setdefault(e.section, {})[e.key] = first
        else:
            for i, v in values.items():
                agents[i - 1].setdefault(e.section, {})[e.key] = v
    return doc


def dumps(document: Mapping[str, Any], header: Sequence[str] = ()) -> str:
    """TOML text of ``document``, each ``header`` line as a comment above it."""
    import tomli_w

    head = "".join(f"# {line}\n" if line else "#\n" for line in header)
    return head + ("\n" if head else "") + tomli_w.dumps(toml_value(document), multiline_strings=False)


def diff(old: Mapping[str, Any], new: Mapping[str, Any], old_name: str, new_name: str) -> str:
    """Unified diff of two documents, both written by :func:`dumps` (no header)."""
    a, b = dumps(old).splitlines(keepends=True), dumps(new).splitlines(keepends=True)
    return "".join(difflib.unified_diff(a, b, fromfile=old_name, tofile=new_name, n=1))


def write_text(path: str | Path, text: str, force: bool = False) -> Path:
    """Write ``text`` to a new file; an existing file only with ``force``."""
    p = Path(path)
    if p.exists() and not force:
        raise DesignError("exists; use --force to overwrite", key="-o", source=str(p))
    if p.exists() and p.is_dir():
        raise DesignError("is a directory", key="-o", source=str(p))
    try:
        p.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise DesignError(f"cannot write: {exc.strerror or exc}", key="-o", source=str(p)) from None
    return p
