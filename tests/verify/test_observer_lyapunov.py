"""Tests of mascot.verify.observer_lyapunov: Hurwitz K and K^T P + P K = -Q of (15).

References, independent of the code under test: the scalar equation solved by hand
(-2 a p = -q); the vectorised (Kronecker) form of (15),
(I kron K^T + K^T kron I) vec P = -vec Q, solved with numpy.linalg.solve (an LU solve,
not the Bartels-Stewart algorithm of scipy / python-control); a 2 x 2 case solved by hand.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.symbolic.hodo import observer_matrix
from mascot.verify.observer_lyapunov import check_observer


def _kronecker_solution(K: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Solve (15) as a linear system in vec P (column-major vec: vec(A X B) = (B^T kron A) vec X)."""
    n = K.shape[0]
    M = np.kron(np.eye(n), K.T) + np.kron(K.T, np.eye(n))
    return np.linalg.solve(M, -Q.flatten(order="F")).reshape((n, n), order="F")


@pytest.mark.parametrize(("a", "q"), [(2.0, 3.0), (0.01, 1.0), (100.0, 5.0)])
def test_scalar_by_hand(a: float, q: float) -> None:
    # K = -a: -a p - a p = -q, so p = q / (2 a).
    chk = check_observer([[-a]], [[q]])
    assert chk.hurwitz and chk.positive_definite
    assert chk.P[0, 0] == pytest.approx(q / (2 * a), rel=1e-14)
    assert chk.max_real_eig == -a and chk.eigenvalues.dtype.kind == "c"


def test_two_by_two_hand_solved() -> None:
    # K = [[-1, 1], [0, -2]], Q = I. Entrywise (15): -2 p11 = -1; p11 - 3 p12 = 0;
    # 2 p12 - 4 p22 = -1, so p11 = 1/2, p12 = 1/6, p22 = 1/3.
    chk = check_observer([[-1.0, 1.0], [0.0, -2.0]], np.eye(2))
    np.testing.assert_allclose(chk.P, [[1 / 2, 1 / 6], [1 / 6, 1 / 3]], rtol=1e-13)


@pytest.mark.parametrize("seed", range(5))
def test_against_kronecker_linear_system(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 2 if seed < 3 else 4
    K = rng.normal(size=(n, n))
    K -= (np.linalg.eigvals(K).real.max() + 0.5) * np.eye(n)  # shift: spectral abscissa -0.5
    B = rng.normal(size=(n, n))
    Q = B @ B.T + n * np.eye(n)
    chk = check_observer(K, Q)
    assert chk.hurwitz and chk.max_real_eig == pytest.approx(-0.5, abs=1e-9)
    np.testing.assert_allclose(chk.P, _kronecker_solution(K, Q), rtol=1e-9, atol=1e-12)
    assert chk.positive_definite and chk.P_min_eig > 0
    np.testing.assert_allclose([chk.P_min_eig, chk.P_max_eig], np.linalg.eigvalsh(chk.P)[[0, -1]])
    assert chk.residual < 1e-12 and chk.backend_difference < 1e-12
    np.testing.assert_array_equal(chk.P, chk.P.T)
    assert np.all(np.diff(chk.eigenvalues.real) >= 0)


def test_paper_table1_observer() -> None:
    # Table 1, Jin et al. (2023): k^21 = k^22 = 100 I_3, r = 2; eigenvalues of
    # s^2 + 100 s + 100 (hand-derived characteristic polynomial per channel).
    K = observer_matrix([100 * np.eye(3), 100 * np.eye(3)])
    chk = check_observer(K, np.eye(6))
    assert chk.hurwitz and chk.positive_definite
    assert chk.max_real_eig == pytest.approx(np.roots([1.0, 100.0, 100.0]).real.max(), rel=1e-10)
    np.testing.assert_allclose(chk.P, _kronecker_solution(K, np.eye(6)), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("K", [[[1.0, 0.0], [0.0, -1.0]], [[0.0, 1.0], [-1.0, 0.0]], [[-1.0, 0.0], [0.0, 0.0]]])
def test_non_hurwitz_gives_no_P(K) -> None:
    # Unstable, purely oscillatory and marginal K: no P is trusted.
    chk = check_observer(K, np.eye(2))
    assert not chk.hurwitz and chk.max_real_eig >= 0
    assert chk.P is None and chk.P_min_eig is None and chk.P_max_eig is None
    assert not chk.positive_definite and chk.residual is None and chk.backend_difference is None


@pytest.mark.parametrize(
    ("Q", "fragment"),
    [
        ([[1.0, 1.0], [0.0, 1.0]], "symmetric Q; found q_12 = 1 but q_21 = 0"),
        ([[1.0, 2.0], [2.0, 1.0]], "positive definite Q; found eigenvalues from -1 to 3"),
        ([[1.0, 0.0], [0.0, 0.0]], "positive definite Q"),
        (np.zeros((2, 2)), "positive definite Q"),
        (np.eye(3), "Q to be 2 x 2 like K; found 3 x 3"),
        ([[1.0, np.nan], [np.nan, 1.0]], "finite entries in Q"),
        ([1.0, 2.0], "non-empty square matrix; found shape (2,)"),
    ],
)
def test_bad_Q_raises_design_error(Q, fragment: str) -> None:
    with pytest.raises(DesignError, match=re.escape(fragment)) as info:
        check_observer(-np.eye(2), Q)
    assert info.value.key is None


def test_bad_K_raises_design_error() -> None:
    with pytest.raises(DesignError, match="K as a non-empty square matrix"):
        check_observer(np.ones((2, 3)), np.eye(2))


def test_result_is_frozen() -> None:
    chk = check_observer([[-1.0]], [[1.0]])
    with pytest.raises(dataclasses.FrozenInstanceError):
        chk.hurwitz = False  # type: ignore[misc]
    assert not chk.P.flags.writeable


@pytest.mark.subprocess
def test_the_cross_check_is_a_second_algorithm_and_needs_no_python_control():
    """For K up to KRONECKER_MAX the Kronecker LU solve cross-checks Bartels-Stewart; python-control is not imported
    (it cost ~0.8 s of every `mascot check`)."""
    import subprocess
    import sys

    code = ("import sys; from mascot.design.loader import load_design; from mascot.verify.check import check_design; "
            "r = check_design(load_design()); print(max(o.check.backend_difference for o in r.observers), "
            "'control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    diff, imported = out.stdout.split()
    assert float(diff) < 1e-10 and imported == "False"
