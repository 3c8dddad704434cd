"""The virtual controls, the control and the update laws of Section III-B, in CasADi.

Each law is a small function citing its equation; matrices of gains are numpy arrays,
signals SX (or MX). ``nn`` is :math:`(\\Gamma^q)^{-1}(\\hat W^q \\odot_m \\Phi^q)` where q
carries a network and ``dhat`` the HODO estimate :math:`\\hat D^{q(0)}` where q carries an
observer; ``None`` stands for 0 (no network / observer / switched off).

Where the printed laws are ambiguous, and how this module resolves them
-----------------------------------------------------------------------
1. **ζ (variant).** (36), (37), (45) use :math:`\\zeta = z^1 + \\varpi` with
   :math:`\\varpi_i = h_i y^d`: variant ``"as-printed"``. Since
   :math:`z_i^1 + \\varpi_i = \\sum_j a_{ij}(x_i^1 - x_j^1) + h_i x_i^1`, y^d cancels and these
   laws drive :math:`\\mathcal L(\\tilde L) X^1`, hence :math:`X^1`, to 0, not to y^d
   (consistent with V of (68), which is :math:`\\tfrac12 X^{1T}\\mathcal L(\\tilde L)X^1`).
   Variant ``"tracking"`` uses :math:`\\zeta = z^1`. :func:`zeta`.
2. **Signs.** (36), (45), (54) print :math:`(-G^q)^{-1}[\\dots]`, i.e. :math:`-(G^q)^{-1}[\\dots]`.
3. **No** :math:`\\dot{\\bar\\alpha}^{q-1}` **in (45), (54).** As printed, α^2 and α^q for
   3 <= q <= n-1 carry no filter-derivative feed-forward (only (63) does). Kept verbatim,
   so :math:`\\dot z^q` keeps an uncancelled :math:`-\\dot{\\bar\\alpha}^{q-1}` that (73) drops.
4. **Right inverse in (63).** The paper prints :math:`G^n(G^nG^{nT})^{-1}`, which is not
   defined for s != m; the right inverse :math:`G^{nT}(G^nG^{nT})^{-1}` is used.
5. **"α̇^{n-1}" in (63)** is the filter derivative
   :math:`\\dot{\\bar\\alpha}^{n-1} = (\\Upsilon^{n-1})^{-1}(\\alpha^{n-1} - \\bar\\alpha^{n-1})`
   of (19): DSC exists to avoid differentiating α.
6. **n = 2.** (63) couples :math:`G^{1T} z^1`, while (45) and the proof use
   :math:`G^{1T}(z^1 + \\varpi)`. Kept verbatim for ``"as-printed"`` (the caller passes
   z^1); then (72)'s cross term :math:`(z^1+\\varpi)^T G^1 z^2` leaves :math:`\\varpi^T G^1 z^2`.
   For ``"tracking"`` ζ = z^1 and both readings agree.
7. **n = 1** is not covered by the paper: :func:`control_first_order` uses
   :math:`u = -G^{1T}(G^1G^{1T})^{-1}[C^1\\zeta + F^1 + NN^1 + \\hat D^1]` with (37).
8. **Filters (19)** are printed for q = 2..n-1, but (65), (68) and step 2 (38) need
   :math:`\\bar\\alpha^1`: filters for q = 1..n-1.
9. **Update laws.** (37) uses ζ, (46), (55), (64) use z^q; :math:`\\Phi \\odot z` is
   :math:`z \\otimes \\bar\\Phi` (:mod:`.rbf`); :math:`\\Gamma^{-1}` multiplies the leakage
   too, as printed, and acts blockwise, :math:`\\Gamma^{-1} \\otimes I_\\iota`.
10. **D̂^q in the laws** is the HODO's first estimate :math:`\\hat D^{q(0)}`; its known
    rate (:func:`known_rate`) uses the measured :math:`x^{q+1}` (or u), see (30)-(61),
    and the resolution of (10) in :mod:`.hodo`.
11. (35) writes :math:`y^r` for :math:`y^d`; the same signal.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, eqs. (19),
(36)-(37), (45)-(46), (54)-(55), (63)-(64).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from mascot.kernel.errors import DesignError
from mascot.design.resolved import VARIANTS

from .rbf import gamma_inv_blocks, odot_m, phi_odot

__all__ = [
    "VARIANTS", "check_variant", "zeta", "nn_term", "known_rate", "alpha_1", "alpha_2", "alpha_q",
    "control", "control_first_order", "weight_rate", "filter_rate",
]

def check_variant(variant: object, key: str = "controller.variant") -> str:
    """Return ``variant`` if it is a known variant, else raise DesignError naming ``key``."""
    if variant not in VARIANTS:
        raise DesignError(f"unknown controller variant {variant!r} (allowed: {', '.join(VARIANTS)})", key=key)
    return str(variant)


def _dm(a: ArrayLike) -> ca.DM:
    return ca.DM(np.atleast_2d(np.asarray(a, dtype=float)))


def _or0(v: ca.SX | None, m: int) -> ca.SX | ca.DM:
    return ca.DM.zeros(m, 1) if v is None else v


def zeta(z1: ca.SX, varpi: ca.SX, variant: str) -> ca.SX:
    """ζ: :math:`z^1 + \\varpi` (``"as-printed"``, (36)) or :math:`z^1` (``"tracking"``)."""
    return z1 + varpi if check_variant(variant) == "as-printed" else z1


def nn_term(Gamma: ArrayLike, W: ca.SX, phi_bar: ca.SX) -> ca.SX:
    """:math:`(\\Gamma^q)^{-1}(\\hat W^q \\odot_m \\Phi^q)`, the network estimate of (6), m x 1."""
    G = np.asarray(Gamma, dtype=float)
    return ca.mtimes(_dm(np.linalg.inv(G)), odot_m(W, phi_bar, G.shape[0]))  # (6)


def known_rate(F: ca.SX, G: ca.SX, drive: ca.SX, nn: ca.SX | None) -> ca.SX:
    """The HODO's known rate :math:`F^q + G^q x^{q+1} + NN^q` (q < n; ``drive`` = u for q = n)."""
    return F + ca.mtimes(G, drive) + _or0(nn, F.shape[0])  # (10), (12)


def _bracket(C: ArrayLike, e: ca.SX, F: ca.SX, nn: ca.SX | None, dhat: ca.SX | None) -> ca.SX:
    m = F.shape[0]
    return ca.mtimes(_dm(C), e) + F + _or0(nn, m) + _or0(dhat, m)


def alpha_1(G1: ca.SX, C1: ArrayLike, zeta1: ca.SX, F1: ca.SX, nn1: ca.SX | None, dhat1: ca.SX | None) -> ca.SX:
    """(36): :math:`\\alpha^1 = -(G^1)^{-1}[C^1\\zeta + F^1 + NN^1 + \\hat D^1]`."""
    return -ca.solve(G1, _bracket(C1, zeta1, F1, nn1, dhat1))  # (36)


def alpha_q(Gq: ca.SX, Cq: ArrayLike, zq: ca.SX, G_prev: ca.SX, e_prev: ca.SX, Fq: ca.SX,
            nnq: ca.SX | None, dhatq: ca.SX | None) -> ca.SX:
    """(54), 3 <= q <= n-1: :math:`\\alpha^q = -(G^q)^{-1}[C^q z^q + G^{q-1,T} z^{q-1} + F^q + NN^q + \\hat D^q]`.

    As printed, without a :math:`\\dot{\\bar\\alpha}^{q-1}` term (module notes, item 3).
    ``e_prev`` is :math:`z^{q-1}`.
    """
    return -ca.solve(Gq, _bracket(Cq, zq, Fq, nnq, dhatq) + ca.mtimes(G_prev.T, e_prev))  # (54)


def alpha_2(G2: ca.SX, C2: ArrayLike, z2: ca.SX, G1: ca.SX, zeta1: ca.SX, F2: ca.SX,
            nn2: ca.SX | None, dhat2: ca.SX | None) -> ca.SX:
    """(45), n >= 3: :math:`\\alpha^2 = -(G^2)^{-1}[C^2 z^2 + G^{1T}\\zeta + F^2 + NN^2 + \\hat D^2]`.

    As printed, without a :math:`\\dot{\\bar\\alpha}^1` term (module notes, item 3).
    """
    return alpha_q(G2, C2, z2, G1, zeta1, F2, nn2, dhat2)  # (45)


def control(Gn: ca.SX, Cn: ArrayLike, zn: ca.SX, G_prev: ca.SX, e_prev: ca.SX, Fn: ca.SX,
            nnn: ca.SX | None, alpha_bar_dot: ca.SX, dhatn: ca.SX | None) -> ca.SX:
    """(63), n >= 2: the control with the right inverse of :math:`G^n`.

    .. math:: u = -G^{nT}(G^nG^{nT})^{-1}[C^n z^n + G^{n-1,T} e + F^n + NN^n
              - \\dot{\\bar\\alpha}^{n-1} + \\hat D^n]

    with :math:`e = z^{n-1}` (n >= 3) or, as printed for n = 2, :math:`e = z^1` (items 4-6).
    """
    v = _bracket(Cn, zn, Fn, nnn, dhatn) + ca.mtimes(G_prev.T, e_prev) - alpha_bar_dot
    return -ca.mtimes(Gn.T, ca.solve(ca.mtimes(Gn, Gn.T), v))  # (63)


def control_first_order(G1: ca.SX, C1: ArrayLike, zeta1: ca.SX, F1: ca.SX,
                        nn1: ca.SX | None, dhat1: ca.SX | None) -> ca.SX:
    """n = 1 (not in the paper): :math:`u = -G^{1T}(G^1G^{1T})^{-1}[C^1\\zeta + F^1 + NN^1 + \\hat D^1]`."""
    v = _bracket(C1, zeta1, F1, nn1, dhat1)
    return -ca.mtimes(G1.T, ca.solve(ca.mtimes(G1, G1.T), v))  # (36) with (63)'s right inverse


def weight_rate(Gamma: ArrayLike, leakage: float, phi_bar: ca.SX, e: ca.SX, W: ca.SX) -> ca.SX:
    """(37), (46), (55), (64): :math:`\\dot{\\hat W} = \\Gamma^{-1}[\\Phi \\odot e - \\lambda \\hat W]`.

    ``e`` is ζ for q = 1 (37) and :math:`z^q` otherwise.
    """
    return gamma_inv_blocks(Gamma, phi_odot(phi_bar, e) - leakage * W, phi_bar.shape[0])  # (37)


def filter_rate(Upsilon: ArrayLike, alpha: ca.SX, alpha_bar: ca.SX) -> ca.SX:
    """(19): :math:`\\dot{\\bar\\alpha}^q = (\\Upsilon^q)^{-1}(\\alpha^q - \\bar\\alpha^q)`."""
    return ca.mtimes(_dm(np.linalg.inv(np.asarray(Upsilon, dtype=float))), alpha - alpha_bar)  # (19)
