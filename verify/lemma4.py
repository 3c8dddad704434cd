"""Lemma 4 of Jin et al. (2023): the augmented graph matrix and the identity (20).

For an undirected graph with adjacency :math:`\\mathcal A`, Laplacian
:math:`L = \\mathcal B - \\mathcal A` and pinning gains :math:`H = \\mathrm{diag}(h_i)`,
Lemma 4 claims :math:`\\mathcal L(\\tilde L) = (L + H) \\otimes I_m \\succ 0` and the identity
(20). Positive definiteness needs a pinned agent in every connected component;
:func:`check_lemma4` computes it rather than assumes it.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, "Distributed Adaptive Neural Anti-Disturbance
Cooperative Control of High-Order MIMO Nonlinear Multi-Agent Systems", IEEE Access 11
(2023) 104393-104404, eqs. (16), (20)-(29) and Section IV.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from mascot.kernel.errors import DesignError
from mascot.design.graph_structure import components as _components
from mascot.design.graph_structure import graph_structure as _structure
from mascot.design.graph_structure import square_matrix

__all__ = ["Lemma4Result", "laplacian", "check_lemma4", "PD_RTOL", "PD_FACTOR", "pd_bound", "IDENTITY_TOL"]

PD_RTOL = 1e-12
"""The relative threshold of the nonsymmetric cross-checks (:mod:`.digraph`'s M-matrix test)."""

PD_FACTOR = 8
"""A symmetric L~ counts as positive definite when lambda_min > PD_FACTOR * N * eps * lambda_max (:func:`pd_bound`)."""


def pd_bound(n: int, norm: float) -> float:
    """The rounding bound under which a computed λ_min of a symmetric n x n matrix says nothing about its sign.

    LAPACK's symmetric eigensolver is backward stable: the computed eigenvalues are exact for
    a matrix within a small multiple of n ε ‖L̃‖₂, so by Weyl's inequality each is within that
    of an exact one. mascot takes 8 n ε ‖L̃‖₂ (ε = 2⁻⁵²): a computed λ_min above it proves
    positive definiteness.
    """
    return PD_FACTOR * max(int(n), 1) * float(np.finfo(float).eps) * abs(float(norm))

IDENTITY_TOL = 1e-9
"""Largest coefficient of the differences in (20), relative to max(1, ||L~||_2)."""


@dataclass(frozen=True, eq=False)
class Lemma4Result:
    """Outcome of :func:`check_lemma4` (arrays are read-only)."""

    laplacian: np.ndarray
    """L = B - A, N x N."""
    L_tilde: np.ndarray
    """L~ = L + H, N x N."""
    augmented: np.ndarray | sp.csc_matrix
    """L(L~) = (L + H) kron I_m, Nm x Nm (a scipy sparse matrix when N m > DENSE_LIMIT)."""
    eigenvalues: np.ndarray
    """Eigenvalues of L(L~), ascending (those of L~, each repeated m times)."""
    positive_definite: bool
    """lambda_min > pd_bound(N, lambda_max): proven, not only computed, positive (:func:`pd_bound`)."""
    lambda_min: float
    """Smallest eigenvalue of L(L~)."""
    lambda_max: float
    """Largest eigenvalue of L(L~)."""
    lambda_max_delta: float | None
    """lambda_max(Delta) = 1 / lambda_min; None when L(L~) is not positive definite."""
    identity_verified: bool
    """(20) holds symbolically (both equalities); False when Delta does not exist."""
    identity_residual: float
    """Largest coefficient of the checked differences, relative to max(1, ||L~||_2)."""
    components: int
    """Number of connected components of the graph."""


def laplacian(adjacency: ArrayLike) -> np.ndarray:
    """Graph Laplacian.

    .. math:: L = \\mathcal B - \\mathcal A, \\qquad \\mathcal B = \\mathrm{diag}\\Big(\\sum_j a_{ij}\\Big)

    Parameters
    ----------
    adjacency : array_like
        Square adjacency matrix :math:`\\mathcal A`, finite entries.

    Returns
    -------
    numpy.ndarray
        :math:`L`, same shape as ``adjacency``.

    Raises
    ------
    DesignError
        If ``adjacency`` is not a finite square matrix (key ``"graph.adjacency"``).

    References
    ----------
    Jin et al. (2023), Section II and eq. (22).
    """
    a = square_matrix(adjacency, "graph.adjacency", "the adjacency matrix")
    return np.diag(a.sum(axis=1)) - a


#: Above this N m the identity's Δ form is checked numerically and L(L̃) is not stored densely.
DENSE_LIMIT = 96


def _identity_residual(a: np.ndarray, h: np.ndarray, m: int, augmented, delta: np.ndarray | None) -> float:
    """Largest coefficient of e1 - e3 (and e1 - e2 if ``delta`` is given), unscaled.

    Each difference is a quadratic polynomial in w = [X; y^d]: it vanishes identically iff
    its value and gradient at w = 0 and its Hessian (constant: checked structurally) do.
    """
    n = h.shape[0]
    big_x, y_d = ca.SX.sym("X", n * m), ca.SX.sym("yd", m)
    w = ca.vertcat(big_x, y_d)
    x = [big_x[i * m:(i + 1) * m] for i in range(n)]
    s = []  # z_i^1 + varpi_i, built agent by agent from the graph, not from L
    for i in range(n):
        z_i = ca.SX.zeros(m, 1)
        for j in np.flatnonzero(a[i]):
            z_i = z_i + a[i, j] * (x[i] - x[j])  # (16)
        z_i = z_i + h[i] * (x[i] - y_d)  # (16)
        s.append(z_i + h[i] * y_d)  # varpi_i = h_i y^d
    s = ca.vertcat(*s)
    e1 = 0.5 * ca.bilin(ca.DM(augmented), big_x, big_x)  # (20), left (a sparse DM keeps it O(edges))
    diffs = [e1 - 0.5 * ca.dot(s, big_x)]  # (29)
    if delta is not None:
        diffs.append(e1 - 0.5 * ca.bilin(ca.DM(delta), s, s))  # (28)
    worst = 0.0
    for d in diffs:
        hess, grad = ca.hessian(d, w)
        if ca.jacobian(ca.vec(hess), w).nnz() != 0:
            return float("inf")  # not a quadratic: cannot happen for (20)
        coeffs = ca.Function("coeffs", [w], [d, grad, ca.vec(hess)])(np.zeros(w.shape[0]))
        worst = max(worst, *(float(np.max(np.abs(c.nonzeros()), initial=0.0)) for c in coeffs))
    return worst


def _delta_form_numeric(a: np.ndarray, l_tilde: np.ndarray, h: np.ndarray, m: int, samples: int = 4) -> float:
    """Largest |½XᵀL(L̃)X − ½(Z+ϖ)ᵀΔ(Z+ϖ)| / (½‖X‖²) at fixed-seed random (X, y^d).

    Used above :data:`DENSE_LIMIT`, where Δ as a dense symbolic matrix would have (Nm)²
    entries: Z + ϖ = L(L̃)X by (16), and Δ(Z+ϖ) is a sparse solve, not an inverse.
    """
    from scipy.sparse.linalg import splu

    N = l_tilde.shape[0]
    rng = np.random.default_rng(20)
    lu = splu(sp.csc_matrix(l_tilde))
    worst = 0.0
    for _ in range(samples):
        X = rng.standard_normal((N, m))
        yd = rng.standard_normal(m)
        z = a.sum(axis=1)[:, None] * X - a @ X + h[:, None] * (X - yd)  # (16), from the graph
        z_plus = z + h[:, None] * yd  # ϖ_i = h_i y^d
        e1 = 0.5 * float(np.sum(X * (l_tilde @ X)))
        e2 = 0.5 * float(np.sum(z_plus * lu.solve(z_plus)))  # (28): Δ = L(L̃)⁻¹
        worst = max(worst, abs(e1 - e2) / max(1e-300, 0.5 * float(np.sum(X * X))))
    return worst


def check_lemma4(adjacency: ArrayLike, pinning: ArrayLike, m: int) -> Lemma4Result:
    """Check Lemma 4 for a graph: positive definiteness of (21) and the identity (20).

    .. math::

        \\mathcal L(\\tilde L) = (L + H) \\otimes I_m \\succ 0, \\qquad
        \\tfrac12 X^{1T}\\mathcal L(\\tilde L)X^1
        = \\tfrac12 (Z^1+\\varpi)^T \\Delta (Z^1+\\varpi) = \\tfrac12 (Z^1+\\varpi)^T X^1

    The spectrum of :math:`\\tilde L \\otimes I_m` is that of :math:`\\tilde L`
    (``numpy.linalg.eigh``), each eigenvalue repeated m times. Positive definite means
    :math:`\\lambda_{\\min} > 8N\\epsilon\\lambda_{\\max}` (:func:`pd_bound`: above the
    eigensolver's :math:`O(N\\epsilon\\lambda_{\\max})` error, so the sign is proven); then
    :math:`\\Delta = \\xi^T\\Lambda^{-1}\\xi \\otimes I_m` (28), :math:`\\lambda_{\\max}(\\Delta) = 1/\\lambda_{\\min}`.

    The identity is checked in CasADi with :math:`z_i^1` summed over each agent's
    neighbours as in (16), not taken from L. Each difference is quadratic in
    :math:`w = [X^1; y^d]`, so zero iff its value and gradient at 0 and its constant
    Hessian are; ``identity_residual`` is the largest such coefficient over
    :math:`\\max(1, \\|\\tilde L\\|_2)`, verified when :math:`\\le 10^{-9}` (``IDENTITY_TOL``).
    Without positive definiteness :math:`\\Delta` does not exist: only (29) is checked
    and ``identity_verified`` is False.

    Parameters
    ----------
    adjacency : array_like
        Symmetric, non-negative adjacency matrix :math:`\\mathcal A`, N x N, zero diagonal.
    pinning : array_like
        Pinning gains :math:`h_i \\ge 0`, length N.
    m : int
        Dimension of each agent's output :math:`y_i \\in \\mathbb R^m`.

    Returns
    -------
    Lemma4Result

    Raises
    ------
    DesignError
        As :func:`mascot.design.graph_structure.validate_graph`, except that a component without a pinned agent is
        reported (``positive_definite`` False) instead of raised; and if ``m`` is not a
        positive integer.

    References
    ----------
    Jin et al. (2023), Lemma 4, eqs. (16) and (20)-(29).
    """
    a, h = _structure(adjacency, pinning)
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise DesignError(f"expected the output dimension m as a positive integer; found {m!r}")
    m = int(m)
    lap = np.diag(a.sum(axis=1)) - a  # L = B - A
    l_tilde = lap + np.diag(h)  # (21)
    large = a.shape[0] * m > DENSE_LIMIT
    sparse_aug = sp.kron(sp.csc_matrix(l_tilde), sp.identity(m, format="csc"), format="csc")  # (21)
    augmented = sparse_aug if large else sparse_aug.toarray() + 0.0  # + 0.0 turns -0.0 into 0.0
    lam, xi = np.linalg.eigh(l_tilde)  # N x N: LAPACK's symmetric solver, backward stable
    lam_min, lam_max = float(lam[0]), float(lam[-1])
    pd = lam_max > 0 and lam_min > pd_bound(l_tilde.shape[0], lam_max)
    delta = None
    if pd and not large:
        delta = np.kron(xi @ np.diag(1.0 / lam) @ xi.T, np.eye(m))  # (28)
    residual = _identity_residual(a, h, m, sparse_aug if large else augmented, delta)
    if pd and large:
        residual = max(residual, _delta_form_numeric(a, l_tilde, h, m))
    residual /= max(1.0, abs(lam_min), abs(lam_max))  # ‖L̃‖₂ of the symmetric L̃: its largest |eigenvalue|
    arrays = [lap, l_tilde, augmented, np.repeat(lam, m)]
    for arr in arrays:
        if isinstance(arr, np.ndarray):
            arr.setflags(write=False)
    return Lemma4Result(
        *arrays,
        positive_definite=bool(pd),
        lambda_min=lam_min,
        lambda_max=lam_max,
        lambda_max_delta=1.0 / lam_min if pd else None,
        identity_verified=bool(pd and residual <= IDENTITY_TOL),
        identity_residual=residual,
        components=int(_components(a)[0]),
    )
