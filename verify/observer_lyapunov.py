"""The observer Lyapunov equation (15): Hurwitz test of K and its solution P.

For the HODO matrix :math:`K^q` of (14) (see :func:`mascot.symbolic.hodo.observer_matrix`)
and a chosen :math:`Q^q = Q^{qT} \\succ 0`, the paper asserts a :math:`P^q \\succ 0` with
:math:`K^{qT} P^q + P^q K^q = -Q^q`. That holds iff :math:`K^q` is Hurwitz, which the
paper does not check; :func:`check_observer` does, before trusting any solution.

References
----------
F. Jin, L. Chen, W. Sun, Y. Wang, "Distributed Adaptive Neural Anti-Disturbance
Cooperative Control of High-Order MIMO Nonlinear Multi-Agent Systems", IEEE Access 11
(2023) 104393-104404, eqs. (14) and (15).
"""

from __future__ import annotations

from dataclasses import dataclass

import warnings

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from mascot.kernel.errors import DesignError

__all__ = ["ObserverCheck", "check_observer", "SPD_RTOL", "KRONECKER_MAX"]

SPD_RTOL = 1e-12
"""A symmetric matrix S counts as positive definite when lambda_min(S) > SPD_RTOL * lambda_max(S);
Q counts as symmetric when max|Q - Q^T| <= SPD_RTOL * max|Q|."""


@dataclass(frozen=True, eq=False)
class ObserverCheck:
    """Outcome of :func:`check_observer` (arrays are read-only)."""

    K: np.ndarray
    """The observer matrix checked."""
    eigenvalues: np.ndarray
    """Eigenvalues of K (complex), sorted by real part, then imaginary part."""
    max_real_eig: float
    """Spectral abscissa, the largest real part of an eigenvalue of K."""
    hurwitz: bool
    """max_real_eig < 0."""
    P: np.ndarray | None
    """Symmetrised solution of (15) (scipy); None when K is not Hurwitz."""
    P_min_eig: float | None
    """Smallest eigenvalue of P; None when there is no P."""
    P_max_eig: float | None
    """Largest eigenvalue of P; None when there is no P."""
    positive_definite: bool
    """P is positive definite (P_min_eig > SPD_RTOL * P_max_eig); False when there is no P."""
    residual: float | None
    """||K^T P + P K + Q||_F / ||Q||_F; None when there is no P."""
    backend_difference: float | None
    """||P_scipy - P_other||_F / ||P||_F (the Kronecker solve, or python-control for large K); None when there is no P."""


def _square(matrix: ArrayLike, name: str) -> np.ndarray:
    """``matrix`` as a finite, non-empty square float array, or DesignError."""
    try:
        a = np.array(matrix, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"expected {name} as a square matrix of numbers; found {matrix!r}") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise DesignError(f"expected {name} as a non-empty square matrix; found shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DesignError(f"expected finite entries in {name}; found {a[~np.isfinite(a)][0]}")
    return a


def _spd(q: np.ndarray, n: int) -> np.ndarray:
    """Check Q (n x n, symmetric positive definite) and return its symmetric part."""
    if q.shape != (n, n):
        raise DesignError(f"expected Q to be {n} x {n} like K; found {q.shape[0]} x {q.shape[1]}")
    asym = np.abs(q - q.T)
    if asym.max() > SPD_RTOL * np.abs(q).max():
        i, j = np.unravel_index(np.argmax(asym), q.shape)
        raise DesignError(
            f"expected a symmetric Q; found q_{i + 1}{j + 1} = {q[i, j]:g} but q_{j + 1}{i + 1} = {q[j, i]:g}"
        )
    q = (q + q.T) / 2
    lam = np.linalg.eigvalsh(q)
    if not (lam[-1] > 0 and lam[0] > SPD_RTOL * lam[-1]):
        raise DesignError(
            f"expected a positive definite Q; found eigenvalues from {lam[0]:.6g} to {lam[-1]:.6g}"
        )
    return q


#: Up to this size of K, (15) is cross-checked by the Kronecker form (an n² x n² LU solve).
KRONECKER_MAX = 40


def check_observer(K: ArrayLike, Q: ArrayLike) -> ObserverCheck:
    r"""Check that K is Hurwitz and solve the Lyapunov equation (15).

    .. math:: K^T P + P K = -Q

    The eigenvalues of K are checked first: only for a Hurwitz K is the solution unique
    and positive definite, so for any other K no P is returned (a Lyapunov solver returns
    an indefinite P for an unstable K without complaint). P comes from
    ``scipy.linalg.solve_continuous_lyapunov(K.T, -Q)`` (Bartels-Stewart) and is
    cross-checked by a second algorithm: the Kronecker form
    :math:`(I \otimes K^T + K^T \otimes I)\,\mathrm{vec}(P) = -\mathrm{vec}(Q)` solved by LU
    (numpy) for n ≤ :data:`KRONECKER_MAX`, else ``control.lyap(K.T, Q)`` (python-control,
    which without slycot runs the same scipy routine, so the difference then checks the
    conventions only). ``backend_difference`` is the relative difference; the
    ``residual`` is a third check.

    Parameters
    ----------
    K : array_like
        Observer matrix :math:`K^q` of (14), n x n.
    Q : array_like
        Symmetric positive definite n x n matrix :math:`Q^q`.

    Returns
    -------
    ObserverCheck

    Raises
    ------
    DesignError
        If K is not a finite square matrix, or Q is not a finite symmetric positive
        definite matrix shaped like K (key None: the caller adds it).

    References
    ----------
    Jin et al. (2023), eqs. (14) and (15).
    """
    k = _square(K, "K")
    q = _spd(_square(Q, "Q"), k.shape[0])
    eig = np.linalg.eigvals(k).astype(complex)
    eig = eig[np.lexsort((eig.imag, eig.real))]
    abscissa = float(eig.real.max())
    k.setflags(write=False)
    eig.setflags(write=False)
    if not abscissa < 0:
        return ObserverCheck(k, eig, abscissa, False, None, None, None, False, None, None)

    with warnings.catch_warnings():
        # K with two eigenvalues summing to nearly 0 (gains near 0): scipy perturbs the coefficients and warns.
        # The warning says nothing the check does not measure: the residual of (15) and the independent
        # Kronecker (or python-control) solve below are reported beside P.
        warnings.filterwarnings("ignore", message=".*eigenvalue pair whose sum is very close", category=RuntimeWarning)
        p = scipy.linalg.solve_continuous_lyapunov(k.T, -q)  # (15): K^T P + P K = -Q
    p = (p + p.T) / 2
    n = k.shape[0]
    if n <= KRONECKER_MAX:  # (15) as one linear system in vec(P) (column-major vec)
        eye = np.eye(n)
        p_other = np.linalg.solve(np.kron(eye, k.T) + np.kron(k.T, eye), -q.reshape(-1, order="F"))
        p_other = p_other.reshape(n, n, order="F")
    else:
        import control  # slow to import (about 1 s): only for large blocks

        p_other = np.asarray(control.lyap(k.T, q))  # (15) as A X + X A^T + Q = 0, A = K^T
    p_control = (p_other + p_other.T) / 2
    lam = np.linalg.eigvalsh(p)
    p.setflags(write=False)
    return ObserverCheck(
        K=k,
        eigenvalues=eig,
        max_real_eig=abscissa,
        hurwitz=True,
        P=p,
        P_min_eig=float(lam[0]),
        P_max_eig=float(lam[-1]),
        positive_definite=bool(lam[-1] > 0 and lam[0] > SPD_RTOL * lam[-1]),
        residual=float(np.linalg.norm(k.T @ p + p @ k + q, "fro") / np.linalg.norm(q, "fro")),
        backend_difference=float(np.linalg.norm(p - p_control, "fro") / np.linalg.norm(p, "fro")),
    )
