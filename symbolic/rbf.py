"""The Gaussian RBF network of (2)-(6) and the two products the laws use, in CasADi.

One network per subsystem q (agent index dropped) approximates the m-vector
:math:`\\Delta f^q` as :math:`(\\Gamma^q)^{-1}(W^{q*} \\odot_m \\Phi^q)` (6). Its weights are
stacked as m blocks of ι (the number of rules), :math:`W = [W_1; \\dots; W_m]`,
:math:`W_l \\in \\mathbb R^\\iota`, and every output channel shares one basis vector
:math:`\\bar\\Phi(Z) \\in \\mathbb R^\\iota`; :math:`\\Phi = 1_m \\otimes \\bar\\Phi`.

Network input
-------------
The paper never states :math:`Z_i^q`. Here :math:`Z_i^q = x_i^q`, the subsystem's own
state (:func:`network_input`): Section IV's :math:`\\Delta f_i^2 = c_i x_i^2` depends on
:math:`x^2` only, and with "centres in [-3, 3]" a scalar grid per coordinate fits an
m-dimensional input. Each centre is :math:`c_j 1` (c_j times the all-ones vector of
Z's dimension), j = 1..ι, with the centres of ``network.centers``.

Every function works on SX and MX alike (only CasADi arithmetic is used).

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, IEEE Access 11 (2023) 104393-104404, Lemma 2,
eqs. (2)-(6), (37), (46), (55), (64).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["network_input", "rbf_basis", "stacked_basis", "odot_m", "phi_odot", "gamma_inv_blocks"]


def network_input(x: Sequence[ca.SX], q: int) -> ca.SX:
    """The network input :math:`Z_i^q = x_i^q` (a documented choice, see the module notes).

    Parameters
    ----------
    x : sequence of SX
        The state vectors x^1..x^n.
    q : int
        The subsystem, counted from 1.
    """
    return x[q - 1]


def rbf_basis(Z: ca.SX, centers: ArrayLike, width: float) -> ca.SX:
    """The Gaussian basis vector :math:`\\bar\\Phi(Z)` of (4)/(6).

    .. math:: \\bar\\Phi_j(Z) = \\exp\\left(-\\frac{(Z - c_j 1)^T (Z - c_j 1)}{\\mu^2}\\right),
              \\quad j = 1, \\dots, \\iota

    Parameters
    ----------
    Z : SX or MX
        The network input, a column.
    centers : array_like, shape (iota,)
        The scalars c_j; centre j is c_j times the all-ones vector.
    width : float
        μ > 0.

    Returns
    -------
    SX or MX
        ι x 1.
    """
    c = np.asarray(centers, dtype=float).ravel()
    if not width > 0 or c.size == 0:
        raise ValueError(f"rbf_basis: need width > 0 and at least one centre; found {width!r}, {c.size}")
    return ca.vertcat(*[ca.exp(-ca.sumsqr(Z - cj) / width**2) for cj in c])  # (4)


def stacked_basis(phi_bar: ca.SX, m: int) -> ca.SX:
    """:math:`\\Phi = 1_m \\otimes \\bar\\Phi`, (m ι) x 1 (6)."""
    return ca.repmat(phi_bar, m, 1)


def odot_m(W: ca.SX, phi_bar: ca.SX, m: int) -> ca.SX:
    """The product :math:`W \\odot_m \\Phi = [W_1^T \\bar\\Phi; \\dots; W_m^T \\bar\\Phi]` of (6).

    Parameters
    ----------
    W : SX or MX
        (m ι) x 1, the m weight blocks stacked.
    phi_bar : SX or MX
        ι x 1.
    m : int

    Returns
    -------
    SX or MX
        m x 1.
    """
    iota = phi_bar.shape[0]
    if W.shape != (m * iota, 1):
        raise ValueError(f"odot_m: W must be {m * iota} x 1; found {W.shape}")
    return ca.vertcat(*[ca.dot(W[l * iota:(l + 1) * iota], phi_bar) for l in range(m)])  # (6)


def phi_odot(phi_bar: ca.SX, z: ca.SX) -> ca.SX:
    """The update-law product :math:`\\Phi \\odot z := z \\otimes \\bar\\Phi` (block l is z_l Φ̄).

    It is the gradient of :math:`z^T (W \\odot_m \\Phi)` in W, which is what (74) needs.

    Parameters
    ----------
    phi_bar : SX or MX
        ι x 1.
    z : SX or MX
        m x 1.

    Returns
    -------
    SX or MX
        (m ι) x 1.
    """
    return ca.vertcat(*[z[l] * phi_bar for l in range(z.shape[0])])  # (37), (46), (55), (64)


def gamma_inv_blocks(Gamma: ArrayLike, v: ca.SX, iota: int) -> ca.SX:
    """:math:`(\\Gamma^{-1} \\otimes I_\\iota) v`: Γ⁻¹ acting blockwise on stacked weights.

    Parameters
    ----------
    Gamma : array_like, m x m
        The learning gain Γ^q (symmetric positive definite).
    v : SX or MX
        (m ι) x 1.
    iota : int
    """
    G_inv = np.linalg.inv(np.asarray(Gamma, dtype=float))
    return ca.mtimes(ca.DM(np.kron(G_inv, np.eye(iota))), v)
