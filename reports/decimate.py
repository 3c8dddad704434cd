"""Decimating a curve to what a figure can show, keeping its extremes."""

from __future__ import annotations

import numpy as np

__all__ = ["envelope"]


def envelope(t: np.ndarray, v: np.ndarray, columns: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Decimate ``v(t)`` to at most ``4 * columns`` points keeping every column's extremes.

    The samples are cut into ``columns`` consecutive groups; each contributes its first,
    smallest, largest and last sample, in time order. Short series are returned as they are.

    >>> t = np.arange(10.0); v = np.array([0, 5, 0, 0, -3, 0, 0, 0, 0, 1.0])
    >>> tt, vv = envelope(t, v, columns=2)
    >>> float(vv.max()), float(vv.min()), tt.size <= 8
    (5.0, -3.0, True)
    """
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    K = t.size
    if K <= 4 * columns:
        return t, v
    width = -(-K // columns)
    cols = -(-K // width)
    pad = np.full(cols * width, np.nan)
    pad[:K] = v
    block = pad.reshape(cols, width)
    base = np.arange(cols) * width
    with np.errstate(invalid="ignore"):
        safe_lo = np.where(np.isfinite(block), block, np.inf)
        safe_hi = np.where(np.isfinite(block), block, -np.inf)
    lo = base + np.argmin(safe_lo, axis=1)
    hi = base + np.argmax(safe_hi, axis=1)
    last = np.minimum(base + width - 1, K - 1)
    sel = np.unique(np.concatenate([base, lo, hi, last]))
    return t[sel], v[sel]
