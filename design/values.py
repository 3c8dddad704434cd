"""Checking and expanding the values of a design file against its dimensions.

One place turns what a user wrote (a scalar, a list, a nested list, a table keyed by
subsystem) into numbers and matrices of the right size, and says what was expected
when it cannot. Every function takes the key path of the value so its error names it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError, UsageError
from mascot.kernel.limits import MAX_MAGNITUDE, MIN_POSITIVE

__all__ = ["agent_ranges", "figure_text", "as_number", "as_magnitude", "as_numbers", "as_option_number", "as_gain", "per_subsystem", "as_subsystem_list", "describe", "printable"]


def agent_ranges(ids, dash: str = "\u2013") -> str:
    """Agent numbers with runs of three or more written as ranges.

    >>> agent_ranges([1, 2, 3, 5, 7, 8, 9, 10])
    '1–3, 5, 7–10'
    >>> agent_ranges([2, 4], dash="-")
    '2, 4'
    """
    ids = sorted(int(i) for i in ids)
    parts, k = [], 0
    while k < len(ids):
        j = k
        while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
            j += 1
        parts += [f"{ids[k]}{dash}{ids[j]}"] if j - k >= 2 else [str(i) for i in ids[k:j + 1]]
        k = j + 1
    return ", ".join(parts)


def printable(text: str) -> str:
    """``text`` with control and other non-printable characters escaped (``\\x1b``), for a
    key path or name from the file: it can neither break the one-line message nor drive a terminal."""
    return text if text.isprintable() else "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def figure_text(text: str) -> str:
    """User text (a design's or a sweep's name, a key) for a matplotlib string: ``$`` escaped.

    Matplotlib reads text between two ``$`` as mathtext, and a name like ``$\\frac{1}$``
    makes drawing fail; escaped, it is printed as written.

    >>> figure_text("cost $5 or $6")
    'cost \\\\$5 or \\\\$6'
    """
    return str(text).replace("$", r"\$")


def describe(value: Any) -> str:
    """A short repr of a user value for an error message."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"an integer of {len(str(abs(value))) if value.bit_length() < 14_000 else 'over 4000'} digits"
    if isinstance(value, float) and math.isfinite(value) and abs(value) >= 1e12 and value.is_integer():
        return next(t for t in (f"{value:.{d}g}" for d in (6, 12, 17)) if float(t) == value)  # 1e+13, not 1000...0.0
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def as_number(
    value: Any,
    key: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    below: float | None = None,
) -> float:
    """A finite real number, optionally > 0 or >= 0 (and < ``below``).

    Raises
    ------
    DesignError
        Naming ``key`` when the value is not such a number.
    """
    if not _is_number(value):
        raise DesignError(f"expected a number, found {describe(value)}", key=key)
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range
        x = math.inf
    if not math.isfinite(x):
        raise DesignError(f"expected a finite number, found {describe(value)}", key=key)
    if abs(x) > MAX_MAGNITUDE:
        raise DesignError(f"expected a magnitude at most {MAX_MAGNITUDE:g} (what the analysis can certify), "
                          f"found {describe(value)}", key=key)
    if positive and not x >= MIN_POSITIVE:
        raise DesignError(f"expected a number >= {MIN_POSITIVE:g}, found {describe(value)}" if x > 0 else
                          f"expected a number > 0, found {describe(value)}", key=key)
    if nonnegative and not x >= 0:
        raise DesignError(f"expected a number >= 0, found {describe(value)}", key=key)
    if below is not None and not x < below:
        raise DesignError(f"expected a number < {below:g}, found {describe(value)}", key=key)
    return x


def as_magnitude(value: Any, key: str) -> float:
    """A finite number that is 0 or of magnitude :data:`~.limits.MIN_POSITIVE` ... :data:`~.limits.MAX_MAGNITUDE`.

    For the numbers whose size, not only whose sign, the analysis depends on: a graph
    weight a_ij or h_i (0: no edge, no pin), a model parameter (an inertia of 1e-308 makes
    G = l/I overflow).

    Raises
    ------
    DesignError
        Naming ``key``.

    Examples
    --------
    >>> as_magnitude(0, "graph.pinning[2]"), as_magnitude(-2.5, "system.parameters.c")
    (0.0, -2.5)
    >>> as_magnitude(1e-300, "system.parameters.I_phi")
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.DesignError: system.parameters.I_phi: expected 0 or a magnitude at least 1e-12 (what the analysis can certify), found 1e-300
    """
    x = as_number(value, key)
    if x != 0 and abs(x) < MIN_POSITIVE:
        raise DesignError(f"expected 0 or a magnitude at least {MIN_POSITIVE:g} (what the analysis can certify), "
                          f"found {describe(value)}", key=key)
    return x


def as_numbers(values: Any, key: str, *, tiny: bool = True) -> np.ndarray:
    """``values`` (numbers, or nested lists of them) as a float array inside the magnitude limits.

    Every entry is checked as :func:`as_number` does (finite, magnitude at most
    :data:`~.limits.MAX_MAGNITUDE`), and with ``tiny=False`` as :func:`as_magnitude` (0 or
    at least :data:`~.limits.MIN_POSITIVE`), at numpy speed: a 1000 x 1000 adjacency
    costs milliseconds. The error names the first entry outside, ``key[i][j]`` counted
    from 1.

    Examples
    --------
    >>> as_numbers([[0, 1e13], [1, 0]], "graph.adjacency")
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.DesignError: graph.adjacency[1][2]: expected a magnitude at most 1e+12 (what the analysis can certify), found 1e+13
    """
    a = np.asarray(values, dtype=float)
    mag = np.abs(a)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(a) | (mag > MAX_MAGNITUDE)
        if not tiny:
            bad |= (mag < MIN_POSITIVE) & (a != 0)
    if bad.any():
        at = tuple(int(i) for i in np.argwhere(bad)[0])
        where = key + "".join(f"[{i + 1}]" for i in at)
        (as_number if tiny else as_magnitude)(float(a[at]), where)
    return a


def as_option_number(value: Any, option: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A command-line option's number under the rules of :func:`as_number` (finite, magnitude, sign).

    Raises
    ------
    UsageError
        Naming ``option`` (``"--t-final"``), with what was expected and found.

    Examples
    --------
    >>> as_option_number(0.5, "--t-final", positive=True)
    0.5
    >>> as_option_number(float("inf"), "--t-final", positive=True)
    Traceback (most recent call last):
    ...
    mascot.kernel.errors.UsageError: --t-final: expected a finite number, found inf
    """
    try:
        return as_number(value, option, positive=positive, nonnegative=nonnegative)
    except DesignError as exc:
        raise UsageError(exc.message, option=option) from None


def as_gain(
    value: Any,
    size: int,
    key: str,
    *,
    spd: bool = False,
    cols: int | None = None,
) -> np.ndarray:
    """Expand a gain to a ``size x cols`` matrix.

    A gain is a scalar (times the identity), a list of ``size`` numbers (the
    diagonal) or a full matrix (a list of ``size`` rows).

    Parameters
    ----------
    value : number, list of numbers or list of lists of numbers
    size : int
        Number of rows (and columns unless ``cols`` is given).
    key : str
        Key path for errors.
    spd : bool
        Require a symmetric positive definite matrix (the paper's ``C = C^T > 0``).
    cols : int, optional
        Number of columns of a full matrix (scalar and diagonal forms need a square).
    """
    cols = size if cols is None else cols
    if _is_number(value):
        if cols != size:
            raise DesignError(f"expected a {size} x {cols} matrix, found the scalar {describe(value)}", key=key)
        out = as_number(value, key) * np.eye(size)
    elif isinstance(value, Sequence) and not isinstance(value, str) and value and all(_is_number(v) for v in value):
        if len(value) != size or cols != size:
            raise DesignError(
                f"expected a scalar, {size} diagonal entries or a {size} x {cols} matrix, "
                f"found a list of {len(value)} numbers",
                key=key,
            )
        out = np.diag([as_number(v, f"{key}[{j + 1}]") for j, v in enumerate(value)])
    elif isinstance(value, Sequence) and not isinstance(value, str) and value and all(
        isinstance(r, Sequence) and not isinstance(r, str) for r in value
    ):
        if len(value) != size or any(len(r) != cols for r in value):
            found = f"{len(value)} rows of lengths {sorted({len(r) for r in value})}"
            raise DesignError(f"expected a {size} x {cols} matrix, found {found}", key=key)
        out = np.array(
            [[as_number(v, f"{key}[{r + 1}][{c + 1}]") for c, v in enumerate(row)] for r, row in enumerate(value)],
            dtype=float,
        )
    else:
        raise DesignError(
            f"expected a scalar, a list of {size} numbers or a {size} x {cols} matrix, found {describe(value)}",
            key=key,
        )
    if spd:
        if not np.allclose(out, out.T, rtol=0, atol=1e-12 * max(1.0, np.abs(out).max())):
            raise DesignError("expected a symmetric matrix (the paper requires it symmetric positive definite)", key=key)
        lam = float(np.linalg.eigvalsh(0.5 * out + 0.5 * out.T).min())
        if not lam > 0:
            raise DesignError(f"expected a positive definite matrix, found smallest eigenvalue {lam:.6g}", key=key)
        if lam < MIN_POSITIVE:  # its inverse (Γ⁻¹, Υ⁻¹ in (77)) would exceed what the analysis can certify
            raise DesignError(f"expected a smallest eigenvalue >= {MIN_POSITIVE:g}, found {lam:.6g}", key=key)
    return out


def as_subsystem_list(value: Any, n: int, key: str) -> tuple[int, ...]:
    """A list of distinct subsystem numbers in 1..n."""
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise DesignError(f"expected a list of subsystem numbers in 1..{n}, found {describe(value)}", key=key)
    out: list[int] = []
    for j, q in enumerate(value):
        if not isinstance(q, int) or isinstance(q, bool) or not 1 <= q <= n:
            raise DesignError(f"expected a subsystem number in 1..{n}, found {describe(q)}", key=f"{key}[{j + 1}]")
        if q in out:
            raise DesignError(f"subsystem {q} is listed twice", key=f"{key}[{j + 1}]")
        out.append(q)
    return tuple(out)


def per_subsystem(value: Any, subsystems: Sequence[int], key: str) -> dict[int, Any]:
    """Spread a per-subsystem value over ``subsystems``.

    A table keyed by subsystem number (``{ 2 = ... }``) gives each listed subsystem
    its own value and must cover exactly ``subsystems``; anything else applies to all.
    """
    if isinstance(value, Mapping):
        out: dict[int, Any] = {}
        for name, v in value.items():
            if not (isinstance(name, str) and name.isascii() and name.isdigit()):
                raise DesignError(f"expected a subsystem number as key, found {describe(name)}", key=key)
            q = int(name)
            if q not in subsystems:
                raise DesignError(f"subsystem {q} is not one of {list(subsystems)}", key=f"{key}.{name}")
            out[q] = v
        missing = [q for q in subsystems if q not in out]
        if missing:
            raise DesignError(f"no value for subsystem(s) {missing}", key=key)
        return out
    return {q: value for q in subsystems}
