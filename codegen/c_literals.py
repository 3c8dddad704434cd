"""C literals of numbers and tables, as the generated headers write them."""

from __future__ import annotations

__all__ = ["c_double", "c_table"]


def c_double(v: float) -> str:
    """``v`` as a C double literal that round-trips (``repr``; ``1.0``, not ``1``)."""
    r = repr(float(v))
    return r if ("." in r or "e" in r or "inf" in r or "nan" in r) else r + ".0"


def c_table(values, per_line: int = 8) -> str:
    """C initialiser text ``{...}`` of ``values`` (strings), ``per_line`` a line; ``{0}`` when empty."""
    vals = list(values) or ["0"]
    rows = [", ".join(vals[k:k + per_line]) for k in range(0, len(vals), per_line)]
    return "{\n  " + ",\n  ".join(rows) + "\n}"
