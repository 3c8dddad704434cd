"""Consensus error and error surfaces (16)-(18) of one agent, in CasADi (SX or MX).

.. math::

    z_i^1 = \\sum_j a_{ij}(x_i^1 - x_j^1) + h_i (x_i^1 - y^d), \\qquad
    \\varpi_i = h_i y^d, \\qquad z_i^q = x_i^q - \\bar\\alpha_i^{q-1}

Only the neighbours with :math:`a_{ij} > 0` enter (their outputs :math:`x_j^1`), and
:math:`y^d` only when :math:`h_i > 0`: an unpinned agent does not see the leader.
Note :math:`z_i^1 + \\varpi_i = \\sum_j a_{ij}(x_i^1 - x_j^1) + h_i x_i^1`, the i-th block
of :math:`\\mathcal L(\\tilde L) X^1` (Lemma 4): it does not depend on :math:`y^d`.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (16)-(20).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

__all__ = ["consensus_error", "leader_term", "surface"]


def consensus_error(
    x1: ca.SX,
    neighbours: Sequence[ca.SX],
    weights: Sequence[float],
    h: float,
    yd: ca.SX | None,
) -> ca.SX:
    """The consensus tracking error :math:`z_i^1` of (16).

    Parameters
    ----------
    x1 : SX or MX
        :math:`x_i^1`, m x 1.
    neighbours : sequence of SX or MX
        :math:`x_j^1` of the neighbours (``a_ij > 0``), each m x 1.
    weights : sequence of float
        :math:`a_{ij}`, in the order of ``neighbours``.
    h : float
        :math:`h_i \\ge 0`.
    yd : SX or MX or None
        :math:`y^d`, needed when ``h > 0``.
    """
    if len(neighbours) != len(weights):
        raise ValueError(f"consensus_error: {len(neighbours)} neighbours but {len(weights)} weights")
    z = ca.DM.zeros(x1.shape[0], 1)
    for xj, a in zip(neighbours, weights):
        z = z + a * (x1 - xj)  # (16)
    if h > 0:
        if yd is None:
            raise ValueError("consensus_error: a pinned agent (h > 0) needs y^d")
        z = z + h * (x1 - yd)  # (16)
    return z


def leader_term(h: float, yd: ca.SX | None, m: int) -> ca.SX:
    """:math:`\\varpi_i = h_i y^d` (Lemma 4); zero for an unpinned agent."""
    if h > 0:
        if yd is None:
            raise ValueError("leader_term: a pinned agent (h > 0) needs y^d")
        return h * yd
    return ca.DM.zeros(m, 1)


def surface(xq: ca.SX, alpha_bar_prev: ca.SX) -> ca.SX:
    """The error surface :math:`z_i^q = x_i^q - \\bar\\alpha_i^{q-1}` of (17), (18), q >= 2."""
    return xq - alpha_bar_prev  # (17), (18)
