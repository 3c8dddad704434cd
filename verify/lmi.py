r"""The LMIs of Theorem 1's observer term, and solver handling (cvxpy: Clarabel, SCS).

The printed observer term of (77) is λ_min(X(P) − cP²), X(P) = −(KᵀP + PK) − I/2,
c = 1/a (+ 1/b where the network acts on the same q). Substituting R = cP,

.. math:: X(P) - cP^2 \succeq tI \iff -(K^TR + RK) - R^2 \succeq c(\tfrac12 + t) I,

so the best observer term for every c is φ*/c − 1/2 with the single number

.. math:: \varphi^*(K) = \max_{R \succeq 0} \lambda_{min}(-(K^TR + RK) - R^2),

one SDP per distinct K (:func:`observer_capacity`, in Schur form rescaled so that the
constant block is the identity: the unscaled form ``[[M, P], [P, cI]]`` came back
``optimal_inaccurate`` from Clarabel on the paper's blocks). By the bounded-real lemma φ* = r_C(K)², the squared complex
stability radius min_ω σ_min(jωI − K) (tests check this with an independent frequency
sweep). For the rigorous rate, S − μP ⪰ 0 is the same LMI for K + (μ/2)I.

:func:`limiting_margin` solves the P-form LMI for one c,
max t s.t. [[X(P) − tI, √c P], [√c P, I]] ⪰ 0, P ⪰ 0, and returns its normalised dual
Z, a certificate a reviewer checks with numpy (:func:`check_dual`): for Z ⪰ 0 with
tr Z₁₁ = 1 and W = KZ₁₁ + Z₁₁Kᵀ − √c(Z₁₂ + Z₁₂ᵀ) ⪰ 0, every feasible (P, t) has
t ≤ tr Z₂₂ − 1/2, since 0 ≤ tr(G Z) + tr(PW) = tr Z₂₂ − 1/2 − t.

Every status is sorted: ``optimal`` is re-checked with numpy eigenvalues before use;
``*_inaccurate`` and anything else are "not decided" and passed to the fallback solver;
a problem that cannot be infeasible but is reported so, or a failed re-check on every
solver, is a :class:`~mascot.kernel.errors.SolverError`.

References
----------
Jin et al. (2023), eqs. (14), (15), (76), (77). S. Boyd et al., *Linear Matrix
Inequalities in System and Control Theory*, SIAM 1994, §2.7 (bounded-real lemma).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mascot.kernel.errors import DesignError, SolverError, UsageError

__all__ = ["SOLVERS", "LMI_TOL", "Capacity", "Margin", "DualCheck", "solver_order", "observer_capacity",
           "limiting_margin", "check_dual"]

SOLVERS = ("clarabel", "scs")
"""Known solvers; the first is the default, the other the fallback."""
LMI_TOL = 1e-7
"""An LMI matrix M counts as ⪰ 0 when λ_min(M) ≥ −LMI_TOL·max(1, ‖M‖₂); a solver's
optimum is accepted when the numpy re-evaluation agrees within LMI_TOL·scale."""
_OPTS = {"CLARABEL": {}, "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000}}


@dataclass(frozen=True)
class Capacity:
    """φ*(A) = max_R λ_min(−(AᵀR + RA) − R²) and the R that attains it (re-checked)."""

    phi: float
    R: np.ndarray
    solver: str


@dataclass(frozen=True)
class Margin:
    """The P-form limiting LMI for one c: optimum ``t`` at ``P``, dual ``Z`` (tr Z₁₁ = 1)."""

    c: float
    t: float
    P: np.ndarray
    Z: np.ndarray
    solver: str


@dataclass(frozen=True)
class DualCheck:
    """What a reviewer computes from (K, c, Z): see :func:`check_dual`."""

    trace_Z11: float
    Z_min_eig: float
    W_min_eig: float
    bound: float
    robust_bound: float


def _lmin(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh((M + M.T) / 2)[0])


def solver_order(solver: str) -> tuple[str, ...]:
    """The solver asked for, then the fallback, as cvxpy names."""
    name = str(solver).lower()
    if name not in SOLVERS:
        raise UsageError(f"unknown solver {solver!r} (known: {', '.join(SOLVERS)})", option="--solver")
    return tuple(s.upper() for s in (name, *[x for x in SOLVERS if x != name]))


def _solve(problem, solver: str, accept) -> tuple[object, str]:
    """Solve with ``solver`` then the fallback; ``accept()`` re-checks an optimum (None: reject)."""
    import warnings

    import cvxpy as cp

    trouble = []
    for name in solver_order(solver):
        try:
            with warnings.catch_warnings():  # "may be inaccurate": handled below as not decided
                warnings.simplefilter("ignore", UserWarning)
                problem.solve(solver=name, **_OPTS[name])
        except (cp.error.SolverError, ArithmeticError, ValueError) as exc:
            trouble.append(f"{name}: {type(exc).__name__}: {exc}")
            continue
        if problem.status != cp.OPTIMAL:  # inaccurate: not decided; infeasible: impossible here
            trouble.append(f"{name}: status {problem.status}")
            continue
        out = accept()
        if out is not None:
            return out, name
        trouble.append(f"{name}: optimum failed the numpy re-check (tolerance {LMI_TOL:g})")
    raise SolverError("; ".join(trouble))


@lru_cache(maxsize=16)
def _capacity_problem(n: int):
    import cvxpy as cp

    A = cp.Parameter((n, n), name="A")
    R = cp.Variable((n, n), symmetric=True, name="R")
    s = cp.Variable(name="s")
    I = np.eye(n)
    M = cp.bmat([[-(A.T @ R + R @ A) - s * I, R], [R, I]])  # Schur form of −(AᵀR+RA) − R² ⪰ sI
    return cp.Problem(cp.Maximize(s), [(M + M.T) / 2 >> 0, R >> 0]), A, R, s


def _components(A: np.ndarray) -> list[np.ndarray]:
    """Index sets of the diagonal blocks of A (connected components of A + Aᵀ)."""
    from scipy.sparse.csgraph import connected_components

    count, label = connected_components(np.abs(A) + np.abs(A.T) > 0, directed=False)
    return [np.flatnonzero(label == j) for j in range(count)]


def _capacity_block(A: np.ndarray, solver: str) -> tuple[float, np.ndarray, str]:
    problem, Ap, R, s = _capacity_problem(A.shape[0])
    Ap.value = A
    scale = max(1.0, float(np.linalg.norm(A, 2)) ** 2)

    def accept():
        Rv = (R.value + R.value.T) / 2
        phi = _lmin(-(A.T @ Rv + Rv @ A) - Rv @ Rv)
        if _lmin(Rv) < -LMI_TOL * max(1.0, np.linalg.norm(Rv, 2)) or abs(phi - float(s.value)) > LMI_TOL * scale:
            return None
        return phi, Rv

    (phi, Rv), name = _solve(problem, solver, accept)
    return phi, Rv, name


def observer_capacity(A: np.ndarray, solver: str = "clarabel") -> Capacity:
    r"""φ*(A) = max over R ⪰ 0 of λ_min(−(AᵀR + RA) − R²), one SDP per distinct diagonal block.

    The printed observer term of (77) for K and c = 1/a (+1/b) is at most φ*(K)/c − 1/2,
    attained at P = R/c. φ* ≤ 0 exactly when A is not Hurwitz. For A = diag(A_j) (after
    a permutation) φ*(A) = min_j φ*(A_j) with R = diag(R_j): block-diagonal R attain the
    min, and no R does better since the j-th principal block of the matrix is
    ⪯ −(A_jᵀR_jj + R_jjA_j) − R_jj² (Cauchy interlacing). Identical blocks (the m axes of
    gains k = coefficient × I) are solved once; this also keeps the optimum unique, which
    the interior-point solvers need to report ``optimal``. The returned ``phi`` is the numpy
    value λ_min(−(AᵀR + RA) − R²) at the returned R, not a solver's objective.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    R = np.zeros_like(A)
    seen: dict[bytes, tuple[float, np.ndarray, str]] = {}
    names = []
    for idx in _components(A):
        sub = A[np.ix_(idx, idx)]
        key = sub.tobytes() + bytes(str(sub.shape), "ascii")
        if key not in seen:
            seen[key] = _capacity_block(sub, solver)
        R[np.ix_(idx, idx)] = seen[key][1]
        names.append(seen[key][2])
    phi = _lmin(-(A.T @ R + R @ A) - R @ R)
    return Capacity(phi=phi, R=R, solver=", ".join(sorted(set(names))))


@lru_cache(maxsize=16)
def _margin_problem(n: int):
    import cvxpy as cp

    K = cp.Parameter((n, n), name="K")
    rc = cp.Parameter(nonneg=True, name="sqrt_c")
    P = cp.Variable((n, n), symmetric=True, name="P")
    t = cp.Variable(name="t")
    I = np.eye(n)
    M = cp.bmat([[-(K.T @ P + P @ K) - (0.5 + t) * I, rc * P], [rc * P, I]])  # (76)-(77), rescaled
    lmi = (M + M.T) / 2 >> 0
    return cp.Problem(cp.Maximize(t), [lmi, P >> 0]), K, rc, P, t, lmi


def limiting_margin(K: np.ndarray, c: float, solver: str = "clarabel") -> Margin:
    r"""max t s.t. −(KᵀP + PK) − I/2 − cP² ⪰ tI, P ⪰ 0 (Schur form), with its dual.

    .. math:: \max t \ \text{s.t.}\ \begin{bmatrix} -(K^TP + PK) - (\tfrac12 + t)I & \sqrt c P \\
              \sqrt c P & I\end{bmatrix} \succeq 0,\ P \succeq 0

    The optimum is φ*(K)/c − 1/2 (a second, independent SDP for it). ``Z`` is the dual
    matrix of the Schur block, normalised to tr Z₁₁ = 1; see :func:`check_dual`.
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    if not (math.isfinite(c) and c > 0):
        raise DesignError(f"expected c > 0, found {c!r}", key="c")
    n = K.shape[0]
    problem, Kp, rc, P, t, lmi = _margin_problem(n)
    Kp.value, rc.value = K, math.sqrt(c)

    def accept():
        Pv = (P.value + P.value.T) / 2
        Z = np.asarray(lmi.dual_value, dtype=float)
        Z = (Z + Z.T) / 2
        tr = float(np.trace(Z[:n, :n]))
        value = _lmin(-(K.T @ Pv + Pv @ K) - 0.5 * np.eye(n) - c * Pv @ Pv)
        if not tr > 0 or abs(value - float(t.value)) > LMI_TOL * max(1.0, abs(value)):
            return None
        return value, Pv, Z / tr

    (value, Pv, Z), name = _solve(problem, solver, accept)
    return Margin(c=float(c), t=value, P=Pv, Z=Z, solver=name)


def check_dual(K: np.ndarray, c: float, Z: np.ndarray) -> DualCheck:
    r"""Verify a dual certificate of the limiting LMI with numpy only.

    With Z₁₁, Z₁₂, Z₂₂ the blocks of Z (normalised here to tr Z₁₁ = 1) and
    W = KZ₁₁ + Z₁₁Kᵀ − √c(Z₁₂ + Z₁₂ᵀ): if Z ⪰ 0 and W ⪰ 0, every P ⪰ 0 with
    −(KᵀP + PK) − I/2 − cP² ⪰ tI has t ≤ ``bound`` = tr Z₂₂ − 1/2. Small negative
    eigenvalues ν(Z), ν(W) (sums of their magnitudes) are allowed for by
    ``robust_bound`` = bound + (4‖K‖²/c + 2‖K‖/√c + 1)ν(Z) + (2‖K‖/c)ν(W), valid for
    t ≥ 0 because then ‖P‖ ≤ 2‖K‖/c. ``robust_bound`` < 0 proves the LMI has no solution
    with t ≥ 0.
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    n = K.shape[0]
    Z = np.asarray(Z, dtype=float)
    Z = (Z + Z.T) / 2
    tr = float(np.trace(Z[:n, :n]))
    Z = Z / tr
    Z11, Z12, Z22 = Z[:n, :n], Z[:n, n:], Z[n:, n:]
    W = K @ Z11 + Z11 @ K.T - math.sqrt(c) * (Z12 + Z12.T)
    ez, ew = np.linalg.eigvalsh(Z), np.linalg.eigvalsh((W + W.T) / 2)
    nz, nw = float(-ez[ez < 0].sum()), float(-ew[ew < 0].sum())
    k = float(np.linalg.norm(K, 2))
    bound = float(np.trace(Z22)) - 0.5
    robust = bound + (4 * k * k / c + 2 * k / math.sqrt(c) + 1) * nz + (2 * k / c) * nw
    return DualCheck(trace_Z11=tr, Z_min_eig=float(ez[0]), W_min_eig=float(ew[0]), bound=bound,
                     robust_bound=float(robust))
