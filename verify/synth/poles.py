"""Observer poles and gains: the coefficients of a pole polynomial and the matrix K of (14)."""

from __future__ import annotations

import numpy as np

__all__ = ["coefficients", "observer_block"]


def coefficients(poles) -> np.ndarray:
    """c₁..c_r of Π(s + p_j) = s^r + c₁s^{r−1} + ... + c_r."""
    return np.poly(-np.asarray(poles, dtype=float))[1:].real


def observer_block(c: np.ndarray) -> np.ndarray:
    """K of (14) for one axis: first column −c₁..−c_r, ones above the diagonal."""
    r = len(c)
    K = np.eye(r, k=1)
    K[:, 0] = -c  # (14) for one axis
    return K
