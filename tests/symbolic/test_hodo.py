"""Tests of mascot.symbolic.hodo: the HODO (9)-(12) and its error dynamics (14).

References are independent of the code under test: the block matrix K of (14) typed in
by hand from the paper (Jin et al. 2023, eq. (14)), and the characteristic polynomial of
the scalar second-order observer derived by hand.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.symbolic import hodo
from mascot.symbolic.hodo import hodo_estimates, hodo_eta_dot, observer_error_dynamics, observer_matrix


def _gains(rng: np.random.Generator, r: int, m: int) -> list[np.ndarray]:
    """Random, in general non-diagonal and non-symmetric, m x m gains."""
    return [rng.normal(scale=3.0, size=(m, m)) for _ in range(r)]


def _paper_K(gains: list[np.ndarray]) -> np.ndarray:
    """K of (14) typed in from the paper: first block column -k^l, I_m on the super-diagonal."""
    r, m = len(gains), gains[0].shape[0]
    K = np.zeros((m * r, m * r))
    for l, k in enumerate(gains):
        K[l * m:(l + 1) * m, 0:m] = -k
        if l + 1 < r:
            K[l * m:(l + 1) * m, (l + 1) * m:(l + 2) * m] = np.eye(m)
    return K


@pytest.mark.parametrize("r", [1, 2, 3])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_observer_matrix_equals_printed_block_pattern(r: int, m: int) -> None:
    # Reference: the block pattern of K_i^q printed under (14), Jin et al. (2023).
    rng = np.random.default_rng(100 * r + m)
    gains = _gains(rng, r, m)
    K = observer_matrix(gains)
    assert K.shape == (m * r, m * r)
    np.testing.assert_allclose(K, _paper_K(gains), rtol=0, atol=1e-12)


@pytest.mark.parametrize("r", [1, 2, 3])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_error_dynamics_equals_eq14(r: int, m: int) -> None:
    # Reference: (14), dD~ = K D~ + [0; ...; 0; D^(r)] + [-k^1; ...; -k^r] Wterm, hand-typed K.
    rng = np.random.default_rng(7 + 10 * r + m)
    gains = _gains(rng, r, m)
    f = observer_error_dynamics(gains)
    assert f.name_in() == ["Dtilde", "Wterm", "Dr"] and f.name_out() == ["dDtilde"]
    K = _paper_K(gains)
    for _ in range(5):
        d_tilde, w_term, d_r = rng.normal(size=m * r), rng.normal(size=m), rng.normal(size=m)
        expected = K @ d_tilde + np.concatenate([np.zeros(m * (r - 1)), d_r])
        expected += np.concatenate([-k @ w_term for k in gains])
        got = np.array(f(d_tilde, w_term, d_r)).ravel()
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_scalar_second_order_characteristic_polynomial() -> None:
    # Hand derivation, m = 1, r = 2: K = [[-k1, 1], [-k2, 0]],
    # det(sI - K) = s (s + k1) + k2 = s^2 + k1 s + k2.
    k1, k2 = 7.0, 12.0  # roots -3 and -4
    K = observer_matrix([[[k1]], [[k2]]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(K)), np.sort_complex(np.roots([1.0, k1, k2])))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(K)), [-4.0, -3.0])
    # Table 1 of the paper: k^21 = k^22 = 100 I_3; per channel s^2 + 100 s + 100.
    K = observer_matrix([100 * np.eye(3), 100 * np.eye(3)])
    expected = np.repeat(np.sort_complex(np.roots([1.0, 100.0, 100.0])), 3)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(K)), np.sort_complex(expected), rtol=1e-10)


def test_estimates_and_eta_dot_by_hand() -> None:
    # Hand evaluation of (9)-(12) for m = 1, r = 2 at numbers.
    eta, x, f = ca.SX.sym("eta", 2), ca.SX.sym("x"), ca.SX.sym("f")
    gains = [[[2.0]], [[5.0]]]
    fun = ca.Function("t", [eta, x, f], [hodo_estimates(eta, x, gains), hodo_eta_dot(eta, x, f, gains)])
    d_hat, eta_dot = (np.array(v).ravel() for v in fun([1.0, -1.0], 3.0, 0.5))
    np.testing.assert_allclose(d_hat, [1 + 2 * 3, -1 + 5 * 3])  # (9), (11): [7, 14]
    np.testing.assert_allclose(eta_dot, [-2 * (0.5 + 7) + 14, -5 * (0.5 + 7)])  # (10), (12)


def test_printed_eq10_does_not_give_eq14(monkeypatch: pytest.MonkeyPatch) -> None:
    # The printed (10) adds Dhat^(l-1) instead of Dhat^(l): the error dynamics then depend
    # on the true disturbance, not on D~ alone, and the derivation must refuse it.
    def printed(eta, x_q, known_rate, gains):
        m = np.asarray(gains[0]).shape[0]
        d_hat = hodo_estimates(eta, x_q, gains)
        return ca.vertcat(*[
            -ca.mtimes(ca.DM(np.asarray(k, float)), known_rate + d_hat[l * m:(l + 1) * m]) for l, k in enumerate(gains)
        ])

    monkeypatch.setattr(hodo, "hodo_eta_dot", printed)
    with pytest.raises(RuntimeError, match="still depend"):
        observer_error_dynamics([np.eye(2), 2 * np.eye(2)])


@pytest.mark.parametrize(
    ("gains", "fragment"),
    [
        ([], "non-empty sequence"),
        (5.0, "non-empty sequence"),
        ([np.ones((2, 3))], "shape (2, 3)"),
        ([np.eye(2), np.eye(3)], "k^2 as 2 x 2 like k^1; found 3 x 3"),
        ([np.eye(2), [[1.0, np.nan], [0.0, 1.0]]], "finite"),
        ([[1.0, 2.0]], "shape (2,)"),
        ([[["a"]]], "matrix of numbers"),
    ],
)
def test_bad_gains_raise_design_error(gains, fragment: str) -> None:
    with pytest.raises(DesignError, match=re.escape(fragment)):
        observer_matrix(gains)


def test_bad_gain_key_names_the_gain() -> None:
    with pytest.raises(DesignError) as info:
        observer_matrix([np.eye(2), np.eye(3)])
    assert info.value.key == "[2]"
    assert info.value.within("agents[1].observer.gains").key == "agents[1].observer.gains[2]"


def test_symbol_shapes_are_checked() -> None:
    with pytest.raises(ValueError, match="eta must be 4 x 1"):
        hodo_estimates(ca.SX.sym("eta", 3), ca.SX.sym("x", 2), [np.eye(2), np.eye(2)])
