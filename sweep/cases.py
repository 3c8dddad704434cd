"""Expanding a sweep into cases.

Each case is the base design's parsed TOML document with the varied keys replaced
(:func:`set_key`, on plain data: nothing is evaluated), written back to TOML and
validated by the loader when it runs. ``mode = "grid"`` is the cartesian product of
the varied keys (the first key varies slowest); ``mode = "monte-carlo"`` draws
``samples`` cases with ``numpy.random.default_rng(seed)`` (per sample, the keys in
file order: ``uniform``/``normal`` draw a number, ``values``/``grid`` pick one item).
A case's hash is the sha256 of its canonical JSON (the whole case document and the
``[run]`` settings), so a rerun recognises finished cases whatever their order. Each
case also carries the text of its *build design* (:mod:`.builds`): the base with only
its structural varied keys applied, whose compiled simulator serves the case.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError
from .keys import parse_key, set_key
from .sweep_file import MAX_CASES, SweepSpec, VarySpec

#: Memory for the design texts of a sweep's cases (each case carries its design's TOML text).
MAX_CASE_BYTES = 512 * 1024 ** 2

__all__ = ["Case", "parse_key", "set_key", "expand", "vary_values", "case_hash", "base_document"]

@dataclass(frozen=True)
class Case:
    """One case: its 1-based index, the varied values by key, the TOML text of its design, its hash,
    the TOML text of its build design (:mod:`.builds`; empty: the case's own text), and the
    varied keys that are runtime inputs of that build's simulator (the case's design is its
    build design with these keys set to ``values``)."""

    index: int
    values: dict[str, Any]
    text: str
    hash: str
    build_text: str = ""
    runtime_keys: tuple[str, ...] = ()

    @property
    def build(self) -> str:
        """The text of the design whose compiled simulator serves this case."""
        return self.build_text or self.text


def _plain(v: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (for TOML and JSON)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def vary_values(v: VarySpec) -> list[Any]:
    """The finite list of values of a ``values`` or ``grid`` entry."""
    if v.values is not None:
        return [_plain(x) for x in v.values]
    if v.grid is not None:
        return [float(x) for x in np.linspace(v.grid.low, v.grid.high, v.grid.count)]
    raise ValueError("uniform and normal entries have no finite list of values")


def case_hash(document: dict, run: dict) -> str:
    """sha256 of the canonical JSON of a case (its design document and run settings)."""
    text = json.dumps({"design": document, "run": run}, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def base_document(spec: SweepSpec, sweep_path: str | Path | None) -> tuple[dict, str]:
    """The parsed base design and its source name (``base`` is relative to the sweep file)."""
    from mascot.kernel.files import read_regular_file
    from mascot.design.loader import MAX_FILE_BYTES, default_design_text, load_design

    if spec.base is None:
        return tomllib.loads(default_design_text()), "<embedded paper example>"
    root = Path(sweep_path).parent if sweep_path is not None else Path.cwd()
    path = (root / spec.base)
    try:
        load_design(path)  # the base itself must be a valid design (a regular file: a FIFO never blocks)
        data = read_regular_file(path, limit=MAX_FILE_BYTES, expected="a design file (.toml)")
    except DesignError as exc:
        raise DesignError(f"base design {path}: {exc}", key="base") from None
    return tomllib.loads(data.decode("utf-8")), str(path)


def _combos(spec: SweepSpec) -> list[tuple[Any, ...]]:
    if spec.mode == "grid":
        lists = [vary_values(v) for v in spec.vary]
        total = math.prod(len(x) for x in lists)
        if total > MAX_CASES:
            raise DesignError(f"the grid has {total} cases, more than the limit of {MAX_CASES}", key="vary")
        return list(itertools.product(*lists))
    rng = np.random.default_rng(spec.seed)
    pools = [vary_values(v) if v.kind in ("values", "grid") else None for v in spec.vary]
    out = []
    for _ in range(spec.samples or 0):
        row = []
        for v, pool in zip(spec.vary, pools):
            if v.uniform is not None:
                row.append(float(rng.uniform(v.uniform.low, v.uniform.high)))
            elif v.normal is not None:
                row.append(float(rng.normal(v.normal.mean, v.normal.std)))
            else:
                row.append(pool[int(rng.integers(len(pool)))])
        out.append(tuple(row))
    return out


def _plant_only(base: dict) -> set[str]:
    """Parameter names that only plants use, for every agent of the base (see :func:`.builds.runtime_key`)."""
    import tomli_w

    from mascot.design.loader import loads_design
    from mascot.symbolic.plant import plant_parameters

    try:
        design = loads_design(tomli_w.dumps(base), source="base design")
    except (DesignError, TypeError, ValueError):
        return set()
    names = {n for a in design.agents for n in a.parameters}
    return {n for n in names
            if all(n not in a.parameters or n in plant_parameters(design, a) for a in design.agents)}


def expand(spec: SweepSpec, sweep_path: str | Path | None = None, base: dict | None = None) -> list[Case]:
    """The cases of ``spec``, in order. Key paths are checked against the base here (bad input)."""
    import tomli_w

    from .builds import runtime_key

    if base is None:
        base, _ = base_document(spec, sweep_path)
    for i, v in enumerate(spec.vary, 1):  # every path must fit the base, once, before any case runs
        probe = copy.deepcopy(base)
        set_key(probe, v.key, 0, where=f"vary[{i}].key")
    plant_only = _plant_only(base) if spec.run.what == "simulate" else set()
    runtime = [spec.run.what == "simulate" and runtime_key(parse_key(v.key), base, plant_only) for v in spec.vary]
    run = spec.run.model_dump()
    shared_build = tomli_w.dumps(base) if all(runtime) else None
    combos = _combos(spec)
    need = len(combos) * len(tomli_w.dumps(base)) * (1 if shared_build is not None or not any(runtime) else 2)
    if need > MAX_CASE_BYTES:  # every case holds its design text (and its build design's) until it has run
        raise DesignError(f"{len(combos)} cases of a {len(tomli_w.dumps(base))}-byte design need about "
                          f"{need / 1024 ** 2:.0f} MiB of design texts, at most {MAX_CASE_BYTES / 1024 ** 2:.0f} MiB",
                          key="samples" if spec.mode == "monte-carlo" else "vary")
    cases = []
    for n, combo in enumerate(combos, 1):
        doc = copy.deepcopy(base)
        for i, (v, value) in enumerate(zip(spec.vary, combo), 1):
            set_key(doc, v.key, value, where=f"vary[{i}].key")
        try:
            text = tomli_w.dumps(doc)
            digest = case_hash(doc, run)  # a non-finite number is refused here (JSON has none), not later
        except (TypeError, ValueError) as exc:
            raise DesignError(f"case {n}: cannot write the design as TOML and JSON: {exc}", key="vary") from None
        build = shared_build
        if build is None and any(runtime):
            bdoc = copy.deepcopy(base)
            for i, (v, value, rt) in enumerate(zip(spec.vary, combo, runtime), 1):
                if not rt:
                    set_key(bdoc, v.key, value, where=f"vary[{i}].key")
            build = tomli_w.dumps(bdoc)
        cases.append(Case(index=n, values={v.key: value for v, value in zip(spec.vary, combo)}, text=text,
                          hash=digest, build_text="" if build is None or build == text else build,
                          runtime_keys=tuple(v.key for v, rt in zip(spec.vary, runtime) if rt)))
    return cases
