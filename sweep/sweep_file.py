"""The sweep file format (``mascot sweep``): TOML, validated with pydantic.

A sweep names a base design (``base``, relative to the sweep file; omitted: the
embedded paper example), the keys to vary (``[[vary]]``), how to combine them
(``mode = "grid"`` or ``"monte-carlo"``) and what to run per case (``[run]``).
Unknown keys are errors; every error is a one-line
:class:`~mascot.kernel.errors.DesignError` naming its key path (``vary[2].grid.count``).
See docs/sweep.md.
"""

from __future__ import annotations

import math
import sys
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from mascot.kernel.errors import DesignError
from mascot.kernel.files import read_regular_file
from mascot.design.schema import format_key
from mascot.simulate.backends import BACKEND_CHOICES, METHODS

__all__ = ["SweepSpec", "VarySpec", "RunSpec", "GridRange", "UniformRange", "NormalRange", "load_sweep",
           "loads_sweep", "MAX_CASES", "MODES", "WHATS", "BACKENDS"]

#: The largest number of cases a sweep may expand to.
MAX_CASES = 100_000
MODES = ("grid", "monte-carlo")
WHATS = ("check", "simulate")
#: What ``[run] backend`` accepts: the dispatcher's choices (:data:`mascot.simulate.backends.BACKEND_CHOICES`).
BACKENDS = BACKEND_CHOICES
_MAX_BYTES = 5_000_000


def _finite(v: float, what: str) -> float:
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, found {v}")
    return v


def _non_finite(value: Any) -> str | None:
    """The first non-finite float in ``value`` (a number, or lists and tables of them), as text; else None."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    for x in items:
        bad = _non_finite(x)
        if bad is not None:
            return bad
    return None


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class GridRange(_Model):
    """``grid = {low, high, count}``: ``count`` points of ``numpy.linspace(low, high, count)``."""

    low: float
    high: float
    count: int

    @model_validator(mode="after")
    def _ok(self) -> "GridRange":
        _finite(self.low, "low"), _finite(self.high, "high")
        if not 1 <= self.count <= MAX_CASES:
            raise ValueError(f"count must be between 1 and {MAX_CASES}, found {self.count}")
        return self


class UniformRange(_Model):
    """``uniform = {low, high}``: samples of U(low, high) (monte-carlo only)."""

    low: float
    high: float

    @model_validator(mode="after")
    def _ok(self) -> "UniformRange":
        _finite(self.low, "low"), _finite(self.high, "high")
        if not self.low <= self.high:
            raise ValueError(f"low must be <= high, found low = {self.low}, high = {self.high}")
        return self


class NormalRange(_Model):
    """``normal = {mean, std}``: samples of N(mean, std²) (monte-carlo only)."""

    mean: float
    std: float

    @model_validator(mode="after")
    def _ok(self) -> "NormalRange":
        _finite(self.mean, "mean"), _finite(self.std, "std")
        if self.std < 0:
            raise ValueError(f"std must be >= 0, found {self.std}")
        return self


class VarySpec(_Model):
    """One ``[[vary]]`` entry: a design key path and exactly one of values, grid, uniform, normal."""

    key: str
    values: list[Any] | None = None
    grid: GridRange | None = None
    uniform: UniformRange | None = None
    normal: NormalRange | None = None

    @field_validator("values")
    @classmethod
    def _values(cls, v: list[Any] | None) -> list[Any] | None:
        if v is not None and not v:
            raise ValueError("values must not be empty")
        for j, x in enumerate(v or (), 1):
            bad = _non_finite(x)
            if bad is not None:
                raise ValueError(f"values[{j}] holds {bad}: every number a sweep sets must be finite")
        return v

    @model_validator(mode="after")
    def _one(self) -> "VarySpec":
        given = [k for k in ("values", "grid", "uniform", "normal") if getattr(self, k) is not None]
        if len(given) != 1:
            found = ", ".join(given) if given else "none"
            raise ValueError(f"give exactly one of values, grid, uniform, normal (found {found})")
        return self

    @property
    def kind(self) -> str:
        """``"values"``, ``"grid"``, ``"uniform"`` or ``"normal"``."""
        return next(k for k in ("values", "grid", "uniform", "normal") if getattr(self, k) is not None)


class RunSpec(_Model):
    """``[run]``: what each case runs.

    ``what``: ``"check"`` (Lemma 4 / Theorem 1 only) or ``"simulate"`` (check, then the
    closed loop with the observer over ``t_final`` s and the final-window metrics).
    ``backend``: ``"auto"`` (C when a compiler is found, else python), ``"c"`` or ``"python"``.
    ``t_final`` and ``step`` default to the design's ``[simulation]``; ``variant`` to the design's.
    ``method``: as ``mascot simulate --method`` (rk4, the default, on both backends; rk45,
    rodas5p, auto and vern6 on c; cvodes and bdf on python), the adaptive ones with the default
    tolerances (rtol 1e-8, atol 1e-10); ``step`` then only sets the sample grid.
    """

    what: Literal["check", "simulate"] = "check"
    t_final: float | None = None
    step: float | None = None
    variant: str | None = None
    backend: str = "auto"
    method: str = "rk4"

    @field_validator("backend")
    @classmethod
    def _backend(cls, v: str) -> str:
        if v not in BACKEND_CHOICES:
            raise ValueError(f"expected one of {', '.join(BACKEND_CHOICES)}, found {v!r}")
        return v

    @field_validator("method")
    @classmethod
    def _method(cls, v: str) -> str:
        known = sorted({m for ms in METHODS.values() for m in ms})
        if v not in known:
            raise ValueError(f"expected one of {', '.join(known)}, found {v!r}")
        return v

    @model_validator(mode="after")
    def _ok(self) -> "RunSpec":
        for name in ("t_final", "step"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, found {v}")
        return self


class SweepSpec(_Model):
    """A whole sweep file."""

    name: str | None = None
    base: str | None = None
    mode: Literal["grid", "monte-carlo"] = "grid"
    samples: int | None = None
    seed: int = 0
    vary: list[VarySpec]
    run: RunSpec = RunSpec()

    @model_validator(mode="after")
    def _ok(self) -> "SweepSpec":
        if not self.vary:
            raise ValueError("vary: give at least one [[vary]] entry")
        return self


def _check_semantics(spec: SweepSpec) -> None:
    """Checks that need the whole spec; each names its key."""
    seen: dict[str, int] = {}
    for i, v in enumerate(spec.vary, 1):
        if v.key in seen:
            raise DesignError(f"key {v.key!r} is already varied by vary[{seen[v.key]}]", key=f"vary[{i}].key")
        seen[v.key] = i
        if spec.mode == "grid" and v.kind in ("uniform", "normal"):
            raise DesignError(f"{v.kind} samples need mode = \"monte-carlo\" (mode is \"grid\")",
                              key=f"vary[{i}].{v.kind}")
    if spec.mode == "monte-carlo":
        if spec.samples is None:
            raise DesignError("mode = \"monte-carlo\" needs samples = N", key="samples")
        if not 1 <= spec.samples <= MAX_CASES:
            raise DesignError(f"must be between 1 and {MAX_CASES}, found {spec.samples}", key="samples")
    elif spec.samples is not None:
        raise DesignError("samples is only for mode = \"monte-carlo\"", key="samples")
    if spec.seed < 0:
        raise DesignError(f"must be >= 0, found {spec.seed}", key="seed")
    method, backend = spec.run.method, spec.run.backend
    if backend in METHODS and method not in METHODS[backend]:
        allowed = METHODS[backend]
        raise DesignError(f"{method} is not a method of the {backend} backend ({', '.join(allowed)})",
                          key="run.method")


def _pydantic_error(exc: ValidationError) -> DesignError:
    err = min(exc.errors(), key=lambda e: (len(e["loc"]), e["type"] != "extra_forbidden"))
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    kind = err["type"]
    if kind == "extra_forbidden":
        message = "unknown key"
    elif kind == "missing":
        message = "required key is missing"
    elif kind == "literal_error":
        message = f"{err['msg'].lower()}, found {err.get('input')!r}"
    elif kind == "value_error":
        message = str(err["msg"]).removeprefix("Value error, ")
    else:
        message = f"{err['msg'].lower()}, found {type(err.get('input')).__name__} {err.get('input')!r}"
    return DesignError(message, key=format_key(loc) or None)


def loads_sweep(text: str, source: str = "<string>") -> SweepSpec:
    """Parse and validate a sweep from its TOML text."""
    try:
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"not valid TOML: {exc}") from None
        except (RecursionError, ValueError):
            raise DesignError(f"not valid TOML (nested too deeply or integers beyond {sys.get_int_max_str_digits()}"
                              " digits)") from None
        if "vary" not in document:
            raise DesignError("a sweep needs at least one [[vary]] entry", key="vary")
        if not isinstance(document.get("vary"), list):
            raise DesignError("expected [[vary]] entries (an array of tables)", key="vary")
        try:
            spec = SweepSpec.model_validate(document)
        except ValidationError as exc:
            raise _pydantic_error(exc) from None
        _check_semantics(spec)
        return spec
    except DesignError as exc:
        raise exc.with_source(source) from None


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (see :func:`loads_sweep`)."""
    source = str(path)
    # regular files only: a FIFO or a device is refused before it could block the read
    data = read_regular_file(path, limit=_MAX_BYTES, expected="a sweep file (.toml)", source=source)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(f"not UTF-8 text (offset {exc.start})", source=source) from None
    return loads_sweep(text, source)
