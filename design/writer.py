"""Writing designs: a loaded design's TOML document, edited per agent, back to TOML text.

mascot never regenerates a design from its resolved form: it parses the text the
:class:`~mascot.design.resolved.Design` was loaded from (``Design.text``, checked against its
SHA-256) with ``tomlkit``, applies :class:`Edit` objects to that document and writes it
back with ``tomlkit``. Everything the edits do not change stays byte for byte, comments
included. A changed value keeps its trailing comment, prefixed with what it was
(``k = 3.0  # mascot synth: was 2.0; paper: k_i = 2``); :func:`dumps` puts a header above
the text, and :func:`diff` shows exactly the lines that changed.

An edit sets one key of ``controller``, ``observer``, ``network`` or ``analysis`` to one
value per agent, where :mod:`mascot.design.loader` reads it: an agent's value is the last of the
global ``[section]``, ``[agents_default.section]`` and its own ``[[agents]]`` entry's
section that sets the key. When the edit covers every agent, its most frequent value
(ties: the first agent's) goes to the default layer, ``[agents_default.section]`` if that
sets the key, else ``[section]`` (unless every agent's entry sets it: then no agent reads
the default); agents whose entry sets the key are updated there, and the others that
differ get an override in their entry (``section = { key = ... }``, a new
``[[agents]] index = i`` entry when they have none). An edit that covers only some agents
writes overrides for those whose value changes. Plain ``dict`` documents (``tomllib``) are
edited the same way, without notes.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import re
from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomlkit
from tomlkit.container import Container, OutOfOrderTableProxy
from tomlkit.items import InlineTable, Item

from .resolved import Design
from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.files import check_replaceable, write_file

__all__ = ["Edit", "source_document", "apply_edits", "dumps", "diff", "write_text", "toml_gain", "toml_value", "per_q"]

_SECTIONS = ("controller", "observer", "network", "analysis")
_NOTE = "mascot synth:"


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
    """Numbers, arrays, tuples and dicts (also ``tomlkit`` items) as plain TOML-writable Python values."""
    if isinstance(v, (Item, Container)):
        v = v.unwrap()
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


def source_document(design: Design) -> tuple[str, tomlkit.TOMLDocument]:
    """The text the design was loaded from (``Design.text``) and its style-preserving ``tomlkit`` document."""
    text = design.text
    if not text or hashlib.sha256(text.encode("utf-8")).hexdigest() != design.text_sha256:
        raise DesignError("the design does not carry the text it was loaded from; load it with "
                          "mascot.design.loader.load_design", source=design.source)
    return text, tomlkit.parse(text)


def apply_edits(document: Mapping[str, Any], edits: Sequence[Edit]) -> Any:
    """A copy of ``document`` (a ``tomlkit`` document or a plain dict) with ``edits`` applied (module notes)."""
    styled = isinstance(document, tomlkit.TOMLDocument)
    doc = tomlkit.parse(tomlkit.dumps(document)) if styled else copy.deepcopy(dict(document))
    writer = _Writer(doc)
    for e in edits:
        writer.apply(e)
    writer.flush()
    return doc


def dumps(document: Mapping[str, Any], header: Sequence[str] = ()) -> str:
    """TOML text of ``document``, each ``header`` line as a comment above it."""
    head = "".join(f"# {line}\n" if line else "#\n" for line in header)
    return head + ("\n" if head else "") + _text(document)


def diff(old: str | Mapping[str, Any], new: str | Mapping[str, Any], old_name: str, new_name: str,
         context: int = 1) -> str:
    """Unified diff of two TOML texts (or documents, written without header): the changed lines."""
    a, b = _text(old).splitlines(keepends=True), _text(new).splitlines(keepends=True)
    return "".join(difflib.unified_diff(a, b, fromfile=old_name, tofile=new_name, n=context))


def write_text(path: str | Path, text: str, force: bool = False) -> Path:
    """Write ``text`` to a new file; an existing file only with ``force``, a symbolic link never.

    The text goes to a temporary file beside ``path`` that replaces it atomically
    (:func:`~mascot.kernel.files.write_file`); without ``force`` only where no file is by
    then (one that appeared after the check above is kept, and the write refused).
    """
    p = check_replaceable(path, option="-o", force=force)
    try:
        write_file(p, text, option="-o", replace=force)
    except OSError as exc:
        raise UsageError(f"cannot write {p}: {exc.strerror or exc}", option="-o") from None
    return p


# -- placement -------------------------------------------------------------------------
def _text(document: str | Mapping[str, Any]) -> str:
    if isinstance(document, str):
        return document
    if isinstance(document, tomlkit.TOMLDocument):
        return tomlkit.dumps(document)
    return tomlkit.dumps(toml_value(document))


def _equal(x: Any, y: Any) -> bool:
    return toml_value(x) == toml_value(y)


def _sets(table: Any, section: str, key: str) -> bool:
    """Whether ``table`` (the document, [agents_default] or an [[agents]] entry) sets ``section.key``."""
    sec = table.get(section) if isinstance(table, Mapping) else None
    return isinstance(sec, Mapping) and key in sec


def _most_frequent(values: list[Any]) -> Any:
    """The most frequent value; ties go to the one that comes first."""
    groups: list[list[Any]] = []
    for v in values:
        for g in groups:
            if g[0] == v:
                g[1] += 1
                break
        else:
            groups.append([v, 1])
    return max(groups, key=lambda g: g[1])[0]  # max keeps the first of equal counts


class _Writer:
    """The layers of :mod:`mascot.design.loader` (``_agent_entries``, ``_layers``) over one document."""

    def __init__(self, doc: MutableMapping[str, Any]):
        self.doc = doc
        self.styled = isinstance(doc, tomlkit.TOMLDocument)
        try:
            self.N = int(toml_value(doc["system"]["agents"]))
        except (KeyError, TypeError, ValueError):
            raise DesignError("missing required key", key="system.agents") from None
        entries = list(doc.get("agents", ()))
        self.defaults = doc.get("agents_default")
        indexed = any("index" in e for e in entries)
        if indexed:
            self.entries = {int(toml_value(e["index"])): e for e in entries}
        elif len(entries) == self.N:
            self.entries = dict(enumerate(entries, start=1))
        elif not entries and self.defaults is not None:
            self.entries = {}
        else:
            raise DesignError(f"expected {self.N} [[agents]] entries (system.agents = {self.N}), found "
                              f"{len(entries)}", key="agents")
        self.can_add = self.defaults is not None and (indexed or not entries)
        self.new: list[dict[str, Any]] = []  # entries to append, plain until flush()
        self.noted: set[tuple[int, str]] = set()  # (table, key) whose note this call wrote
        self.fresh: set[tuple[int, str]] = set()  # (table, key) this call added: no note

    def apply(self, e: Edit) -> None:
        if e.section not in _SECTIONS:
            raise ValueError(f"cannot edit section {e.section!r}")
        values = {int(i): toml_value(v) for i, v in e.values.items()}
        bad = sorted(i for i in values if not 1 <= i <= self.N)
        if bad:
            raise ValueError(f"edit of {e.section}.{e.key}: agent {bad[0]} is not in 1..{self.N}")
        sec, key = e.section, e.key
        if set(values) != set(range(1, self.N + 1)):
            for i, v in sorted(values.items()):
                if not _equal(self._resolved(i, sec, key), v):
                    self._put(self._entry(i), sec, key, v)
            return
        common = _most_frequent([values[i] for i in range(1, self.N + 1)])
        own = {i for i in range(1, self.N + 1) if _sets(self.entries.get(i), sec, key)}
        if len(own) < self.N:  # some agent reads the default layer
            self._put(self.defaults if _sets(self.defaults, sec, key) else self.doc, sec, key, common)
        for i in range(1, self.N + 1):
            if i in own or not _equal(values[i], common):
                self._put(self._entry(i), sec, key, values[i])

    def _resolved(self, i: int, sec: str, key: str) -> Any:
        """The value agent ``i`` reads now (the last layer that sets the key), or None."""
        value = None
        for layer in (self.doc, self.defaults, self.entries.get(i)):
            if _sets(layer, sec, key):
                value = layer[sec][key]
        return value

    def _entry(self, i: int) -> MutableMapping[str, Any]:
        if i not in self.entries:
            if not self.can_add:
                raise DesignError(f"agent {i} has no [[agents]] entry and none can be added "
                                  "(needs [agents_default] and entries with index = i)", key="agents")
            self.entries[i] = {"index": i}
            if self.styled:
                self.new.append(self.entries[i])
            else:
                self.doc.setdefault("agents", []).append(self.entries[i])
        return self.entries[i]

    def _put(self, table: MutableMapping[str, Any], sec: str, key: str, value: Any) -> None:
        """``table[sec][key] = value`` unless equal; tomlkit tables keep their style and get a note."""
        section = table.get(sec)
        if section is not None and key in section and _equal(section[key], value):
            return
        if not isinstance(table, (Container, Item, OutOfOrderTableProxy)):  # plain dicts; entries not yet flushed
            table.setdefault(sec, {})[key] = value
        elif section is None:
            if table is self.doc:
                section = tomlkit.table()
                section[key] = _item(value, indent=len(_key(key)) + 4)
                table[sec] = section
            else:
                table[sec] = _item({key: value})
            self.fresh.add((id(table), sec))
        elif isinstance(section, InlineTable):
            self._put_inline(table, sec, key, value)
        else:
            new = _item(value, indent=len(_key(key)) + 4)
            mark = (id(section), key)
            if key not in section:
                self.fresh.add(mark)
            elif mark not in self.fresh:
                _note(section, key, new, None if mark in self.noted else f"was {_raw(section, key)}", "")
                self.noted.add(mark)
            section[key] = new

    def _put_inline(self, table: Any, sec: str, key: str, value: Any) -> None:
        """Rewrite ``sec = { ... }`` with ``key`` set; the note goes on that line."""
        old = table[sec]
        parts, found = [], False
        for k, v in old.value.body:
            if k is None:
                continue
            text = v.as_string()
            if k.key == key:
                text, found = _render(value), True
            parts.append(f"{k.as_string().strip()} = {text}")
        if not found:
            parts.append(f"{_key(key)} = {_render(value)}")
        pad = " " if old.as_string().startswith("{ ") else ""
        new = tomlkit.value("{" + pad + ", ".join(parts) + pad + "}")
        mark = (id(table), sec)
        if mark not in self.fresh:
            was = f"{key} was {_raw(old, key)}" if found else f"{key} added"
            _note(table, sec, new, was, "merge" if mark in self.noted else "")
            self.noted.add(mark)
        table[sec] = new

    def flush(self) -> None:
        """Append the new [[agents]] entries, separated like the existing ones."""
        if not self.new:
            return
        tables = []
        for entry in self.new:
            t = tomlkit.table()
            for k, v in entry.items():
                t[k] = _item(v)
            tables.append(t)
        if not len(self.doc.get("agents", ())):  # no [[agents]] (or agents = []: replaced)
            self.doc.pop("agents", None)
            aot = tomlkit.aot()
            for t in tables:
                aot.append(t)
            self.doc["agents"] = aot
            return
        aot = self.doc["agents"]
        tail = aot[-1].as_string()
        for t in tables:
            if tail.endswith("\n\n"):  # a blank line after each entry
                t.add(tomlkit.nl())
            else:  # a blank line before, after a last line maybe without its newline
                t.trivia.indent = "\n" if tail.endswith("\n") else "\n\n"
            aot.append(t)
            tail = t.as_string()


# -- tomlkit text ----------------------------------------------------------------------
def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else tomlkit.item(k).as_string()


def _render(v: Any) -> str:
    """A plain value as one line of TOML: inline tables ``{ k = v }``, arrays ``[a, b]``."""
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(str(k))} = {_render(x)}" for k, x in v.items()) + " }" if v else "{}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_render(x) for x in v) + "]"
    return tomlkit.item(toml_value(v)).as_string()


def _item(v: Any, indent: int | None = None) -> Item:
    """A value as a tomlkit item; with ``indent``, a matrix one row a line, rows aligned at that column."""
    v = toml_value(v)
    if indent is not None and isinstance(v, list) and len(v) > 1 and all(isinstance(r, list) for r in v):
        return tomlkit.value("[" + (",\n" + " " * indent).join(_render(r) for r in v) + "]")
    return tomlkit.value(_render(v))


def _raw(table: Any, key: str) -> str:
    """The source text of ``table[key]``, on one line."""
    return " ".join(table[key].as_string().split())


def _body(table: Any) -> list:
    c = table if isinstance(table, Container) else getattr(table, "value", None)
    return c.body if isinstance(c, Container) else []


def _note(table: Any, key: str, new: Item, was: str | None, how: str) -> None:
    """Give ``new`` (replacing ``table[key]``) the old trailing comment, prefixed with ``was``.

    ``was`` None keeps the comment as it is (this call noted it already); ``how = "merge"``
    adds ``was`` to this call's note (several keys of one inline table).
    """
    old = table[key]
    comment = old.trivia.comment.lstrip("#").strip()
    if was is not None:
        head, rest = "", comment
        if comment.startswith(_NOTE):  # a note of this call, or of an earlier run (replaced)
            head, _, rest = comment.partition("; ")
        if how == "merge" and head:
            comment = head + ("" if was in head else f", {was}") + (f"; {rest}" if rest else "")
        else:
            comment = f"{_NOTE} {was}" + (f"; {rest}" if rest else "")
    if not comment:
        return
    column = None
    for k, v in _body(table):
        if k is not None and k.key == key and "\n" not in v.as_string():
            start = len(v.trivia.indent.rsplit("\n", 1)[-1]) + len(k.as_string()) + len(k.sep)
            if v.trivia.comment:
                column = start + len(v.as_string()) + len(v.trivia.comment_ws)
            text = new.as_string()
            width = len(text.rsplit("\n", 1)[-1]) if "\n" in text else start + len(text)
            break
    else:
        width = 0
    new.trivia.comment_ws = " " * (max(2, column - width) if column is not None else 2)
    new.trivia.comment = f"# {comment}"
