"""The high-order disturbance observer (HODO) of one subsystem, in CasADi SX.

Subsystem ``q`` (agent index dropped) has state :math:`x^q \\in \\mathbb R^m`; an observer
of order ``r`` has auxiliary states :math:`\\eta^{q1..qr} \\in \\mathbb R^m` and gains
:math:`k^{q1..qr} \\in \\mathbb R^{m \\times m}` (13), and estimates the compounded
disturbance :math:`D^q` of (7) and its first ``r - 1`` derivatives. The error dynamics
(14) and the matrix :math:`K^q` are derived here from (8)-(12), not typed in.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, "Distributed Adaptive Neural Anti-Disturbance
Cooperative Control of High-Order MIMO Nonlinear Multi-Agent Systems", IEEE Access 11
(2023) 104393-104404, eqs. (8)-(14).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from mascot.kernel.errors import DesignError

__all__ = ["hodo_estimates", "hodo_eta_dot", "observer_error_dynamics", "observer_matrix"]


def _check_gains(gains: Sequence[ArrayLike]) -> list[np.ndarray]:
    """The gains k^{q1..qr} as float arrays, or DesignError (key ``"[l]"`` for gain l)."""
    if isinstance(gains, (str, bytes)) or not hasattr(gains, "__iter__") or len(gains := list(gains)) == 0:
        raise DesignError(f"expected a non-empty sequence of square gain matrices k^l; found {gains!r}")
    out: list[np.ndarray] = []
    for ell, gain in enumerate(gains, start=1):
        try:
            k = np.array(gain, dtype=float)
        except (TypeError, ValueError):
            raise DesignError(f"expected gain k^{ell} as a matrix of numbers; found {gain!r}", key=f"[{ell}]") from None
        if k.ndim != 2 or k.shape[0] != k.shape[1] or k.shape[0] == 0:
            problem = f"as a square m x m matrix; found shape {k.shape}"
        elif out and k.shape != out[0].shape:
            problem = f"as {out[0].shape[0]} x {out[0].shape[0]} like k^1; found {k.shape[0]} x {k.shape[0]}"
        elif not np.all(np.isfinite(k)):
            problem = f"with finite entries; found {k[~np.isfinite(k)][0]}"
        else:
            out.append(k)
            continue
        raise DesignError(f"expected gain k^{ell} {problem}", key=f"[{ell}]")
    return out


def _check_column(expr: ca.SX, n: int, name: str) -> None:
    """Raise ValueError unless ``expr`` is an ``n x 1`` column (a programming error)."""
    if expr.shape != (n, 1):
        raise ValueError(f"{name} must be {n} x 1; found {expr.shape[0]} x {expr.shape[1]}")


def hodo_estimates(eta: ca.SX, x_q: ca.SX, gains: Sequence[ArrayLike]) -> ca.SX:
    """Stacked HODO estimates of the disturbance and its derivatives.

    .. math:: \\hat D^{q(\\ell-1)} = \\eta^{q\\ell} + k^{q\\ell} x^q, \\qquad \\ell = 1, \\dots, r

    Parameters
    ----------
    eta : casadi.SX
        Auxiliary states :math:`[\\eta^{q1}; \\dots; \\eta^{qr}]`, ``m*r x 1``.
    x_q : casadi.SX
        State of the subsystem, ``m x 1``.
    gains : sequence of array_like
        The ``r`` gain matrices :math:`k^{q\\ell}` of (13), each ``m x m``.

    Returns
    -------
    casadi.SX
        :math:`[\\hat D^{q(0)}; \\dots; \\hat D^{q(r-1)}]`, ``m*r x 1``.

    Raises
    ------
    DesignError
        If the gains are not a non-empty sequence of finite square matrices of one size.

    References
    ----------
    Jin et al. (2023), eqs. (9) and (11).
    """
    ks = _check_gains(gains)
    m, r = ks[0].shape[0], len(ks)
    _check_column(eta, m * r, "eta")
    _check_column(x_q, m, "x_q")
    return ca.vertcat(*[eta[l * m:(l + 1) * m] + ca.mtimes(ca.DM(k), x_q) for l, k in enumerate(ks)])  # (9), (11)


def hodo_eta_dot(eta: ca.SX, x_q: ca.SX, known_rate: ca.SX, gains: Sequence[ArrayLike]) -> ca.SX:
    """Right-hand side of the HODO auxiliary states.

    .. math::

        \\dot\\eta^{q\\ell} = -k^{q\\ell}(f^q + \\hat D^{q(0)}) + \\hat D^{q(\\ell)},
        \\quad \\ell = 1, \\dots, r-1, \\qquad
        \\dot\\eta^{qr} = -k^{qr}(f^q + \\hat D^{q(0)}),

    with :math:`f^q = F^q + G^q x^{q+1} + (\\Gamma^q)^{-1}(\\hat W^q \\odot_m \\Phi^q)`
    the known part of :math:`\\dot x^q` (``G^n u`` for the last subsystem).

    Parameters
    ----------
    eta : casadi.SX
        Auxiliary states, ``m*r x 1``.
    x_q : casadi.SX
        State of the subsystem, ``m x 1``.
    known_rate : casadi.SX
        :math:`f^q`, ``m x 1``, assembled by the caller.
    gains : sequence of array_like
        The ``r`` gain matrices :math:`k^{q\\ell}`, each ``m x m``.

    Returns
    -------
    casadi.SX
        :math:`[\\dot\\eta^{q1}; \\dots; \\dot\\eta^{qr}]`, ``m*r x 1``.

    Raises
    ------
    DesignError
        If the gains are invalid.

    Notes
    -----
    The printed (10) ends with :math:`+ \\hat D^{q(\\ell-1)}` and an unclosed bracket.
    Here the bracket holds :math:`\\hat D^{q(0)}`, as in (12), and the added term is the
    next estimate :math:`\\hat D^{q(\\ell)}` (the standard HODO). Only this gives the
    derivation printed after (13) and hence (14): along (8),
    :math:`\\tfrac{d}{dt}\\hat D^{q(\\ell-1)} = \\dot\\eta^{q\\ell} + k^{q\\ell}\\dot x^q
    = k^{q\\ell}\\tilde D^{q(0)} + k^{q\\ell}(\\Gamma^q)^{-1}(\\tilde W^q \\odot_m \\Phi^q)
    + \\hat D^{q(\\ell)}`, so :math:`\\dot{\\tilde D}{}^{q(\\ell-1)} = \\tilde D^{q(\\ell)}
    - k^{q\\ell}\\tilde D^{q(0)} - k^{q\\ell}(\\Gamma^q)^{-1}(\\tilde W^q \\odot_m \\Phi^q)`,
    the identity blocks of :math:`K^q`. With :math:`\\hat D^{q(\\ell-1)}` the error would
    depend on :math:`D^{q(0)} - D^{q(\\ell-1)}`, not on :math:`\\tilde{\\mathcal D}^q`
    alone, and (14) would not hold. :func:`observer_error_dynamics` re-derives it.

    References
    ----------
    Jin et al. (2023), eqs. (10), (12) and (14).
    """
    ks = _check_gains(gains)
    m, r = ks[0].shape[0], len(ks)
    _check_column(known_rate, m, "known_rate")
    d_hat = hodo_estimates(eta, x_q, ks)
    innovation = known_rate + d_hat[0:m]
    rows = [-ca.mtimes(ca.DM(k), innovation) for k in ks]  # (10), (12)
    for l in range(r - 1):
        rows[l] = rows[l] + d_hat[(l + 1) * m:(l + 2) * m]  # (10): + Dhat^(l), see Notes
    return ca.vertcat(*rows)


def observer_error_dynamics(gains: Sequence[ArrayLike]) -> ca.Function:
    """HODO estimation error dynamics (14), derived symbolically from (8)-(12).

    .. math::

        \\dot{\\tilde{\\mathcal D}}{}^q = K^q \\tilde{\\mathcal D}^q + \\mathcal D^{q*}
        + K^{q*}(\\Gamma^q)^{-1}(\\tilde W^q \\odot_m \\Phi^q)

    Generic symbols stand for :math:`\\eta`, :math:`x^q`, :math:`F^q + G^q x^{q+1}`, the true
    and estimated network terms :math:`(\\Gamma^q)^{-1}(W^{q*} \\odot_m \\Phi^q)`,
    :math:`(\\Gamma^q)^{-1}(\\hat W^q \\odot_m \\Phi^q)` and :math:`D^{q(0..r)}`. The plant (8)
    gives :math:`\\dot x^q`; the estimates are differentiated by the chain rule,
    :math:`\\tfrac{d}{dt}\\hat D = \\partial_\\eta \\hat D\\,\\dot\\eta + \\partial_x \\hat D\\,\\dot x^q`;
    :math:`\\eta` is eliminated through :math:`\\tilde D = D - \\hat D` and the true network
    term through :math:`W^{q*} = \\hat W^q + \\tilde W^q`. All other symbols must cancel;
    this is checked (a failure is a bug: RuntimeError).

    Parameters
    ----------
    gains : sequence of array_like
        The ``r`` gain matrices :math:`k^{q\\ell}`, each ``m x m``.

    Returns
    -------
    casadi.Function
        ``hodo_error_dynamics(Dtilde[m*r], Wterm[m], Dr[m]) -> (dDtilde[m*r])`` with
        ``Wterm`` :math:`= (\\Gamma^q)^{-1}(\\tilde W^q \\odot_m \\Phi^q)`, ``Dr``
        :math:`= D^{q(r)}`.

    Raises
    ------
    DesignError
        If the gains are invalid.

    Notes
    -----
    (14) writes :math:`K^{q*} \\otimes (\\cdot)` with :math:`K^{q*} = [-k^{q1}; \\dots; -k^{qr}]`;
    by dimensions it is the product :math:`K^{q*}(\\cdot)`, which the derivation gives.

    References
    ----------
    Jin et al. (2023), eqs. (8)-(14).
    """
    ks = _check_gains(gains)
    m, r = ks[0].shape[0], len(ks)
    eta, x, f_known = ca.SX.sym("eta", m * r), ca.SX.sym("x_q", m), ca.SX.sym("f_known", m)
    net_true, net_hat = ca.SX.sym("net_true", m), ca.SX.sym("net_hat", m)
    d_true = [ca.SX.sym(f"D{l}", m) for l in range(r + 1)]  # D^(0), ..., D^(r)
    d_tilde, w_term = ca.SX.sym("Dtilde", m * r), ca.SX.sym("Wterm", m)

    x_dot = f_known + net_true + d_true[0]  # (8)
    d_hat = hodo_estimates(eta, x, ks)  # (9), (11)
    eta_dot = hodo_eta_dot(eta, x, f_known + net_hat, ks)  # (10), (12)
    d_hat_dot = ca.jtimes(d_hat, eta, eta_dot) + ca.jtimes(d_hat, x, x_dot)
    rate = ca.vertcat(*d_true[1:]) - d_hat_dot  # d/dt (D^(l-1) - Dhat^(l-1))

    # Eliminate eta through Dtilde = D - Dhat(eta, x); Dhat is eta + (terms free of eta).
    if not np.array_equal(np.array(ca.evalf(ca.jacobian(d_hat, eta))), np.eye(m * r)):
        raise RuntimeError("hodo: the estimates (9), (11) are not eta + k x")
    eta_of_tilde = ca.vertcat(*d_true[:r]) - d_tilde - ca.substitute(d_hat, eta, ca.SX.zeros(m * r))
    rate = ca.substitute(rate, ca.vertcat(eta, net_true), ca.vertcat(eta_of_tilde, net_hat + w_term))

    # The rest must cancel: rate is affine, so its Jacobian in them is a constant, zero.
    rest = ca.vertcat(x, f_known, net_hat, *d_true[:r])
    j_rest = ca.jacobian(rate, rest)
    scale = max(1.0, *(float(np.max(np.abs(k))) for k in ks)) ** 2
    if ca.jacobian(ca.vec(j_rest), ca.vertcat(rest, d_tilde, w_term, d_true[r])).nnz() != 0 or (
        j_rest.nnz() and float(np.max(np.abs(np.array(ca.evalf(j_rest))))) > 1e-12 * scale
    ):
        raise RuntimeError("hodo: the error dynamics still depend on eta, x or the true disturbance")
    rate = ca.substitute(rate, rest, ca.SX.zeros(rest.shape[0]))
    return ca.Function(
        "hodo_error_dynamics", [d_tilde, w_term, d_true[r]], [rate], ["Dtilde", "Wterm", "Dr"], ["dDtilde"]
    )


def observer_matrix(gains: Sequence[ArrayLike]) -> np.ndarray:
    """Observer matrix :math:`K^q` of (14), the Jacobian of the error dynamics.

    .. math:: K^q = \\partial \\dot{\\tilde{\\mathcal D}}{}^q / \\partial \\tilde{\\mathcal D}^q

    computed by CasADi from :func:`observer_error_dynamics`, i.e. from the observer
    equations (9)-(12) themselves rather than from the printed block pattern.

    Parameters
    ----------
    gains : sequence of array_like
        The ``r`` gain matrices :math:`k^{q\\ell}`, each ``m x m``.

    Returns
    -------
    numpy.ndarray
        :math:`K^q`, ``m*r x m*r``.

    Raises
    ------
    DesignError
        If the gains are not a non-empty sequence of finite square matrices of one size.

    References
    ----------
    Jin et al. (2023), eq. (14).
    """
    ks = _check_gains(gains)
    m, r = ks[0].shape[0], len(ks)
    d_tilde, w_term, d_r = ca.SX.sym("Dtilde", m * r), ca.SX.sym("Wterm", m), ca.SX.sym("Dr", m)
    jac = ca.jacobian(observer_error_dynamics(ks)(d_tilde, w_term, d_r), d_tilde)  # (14): affine, constant
    return np.array(ca.evalf(jac), dtype=float)
