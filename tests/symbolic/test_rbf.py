"""Tests of mascot.symbolic.rbf: the Gaussian basis and the products of (6) and (37).

References are numpy transcriptions written here by hand from the paper (Jin et al. 2023,
Lemma 2 and the text under (6)): Φ̄_j(Z) = exp(-|Z - c_j 1|²/μ²); W ⊙_m Φ =
[W_1ᵀΦ̄; ...; W_mᵀΦ̄]; and Φ ⊙ z = z ⊗ Φ̄, the gradient of zᵀ(W ⊙_m Φ) in W.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from mascot.symbolic.rbf import gamma_inv_blocks, network_input, odot_m, phi_odot, rbf_basis, stacked_basis


def _eval(expr, syms, vals) -> np.ndarray:
    return np.array(ca.Function("f", syms, [expr])(*vals)).ravel()


@pytest.mark.parametrize("m", [1, 2, 3])
def test_basis_against_hand_formula(m: int) -> None:
    rng = np.random.default_rng(m)
    centers, width = np.linspace(-3, 3, 7), 1.3
    Z = ca.SX.sym("Z", m)
    z = rng.normal(size=m)
    got = _eval(rbf_basis(Z, centers, width), [Z], [z])
    # Hand: one Gaussian per centre c_j, the centre vector being c_j (1, ..., 1).
    want = np.array([np.exp(-sum((zk - c) ** 2 for zk in z) / width**2) for c in centers])
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
    assert got.shape == (7,)


def test_basis_value_at_a_centre() -> None:
    # Hand: at Z = c_j 1 basis j is exactly 1, a neighbour at distance sqrt(m)·Δc is exp(-m Δc²/μ²).
    Z = ca.SX.sym("Z", 2)
    got = _eval(rbf_basis(Z, [0.0, 1.0], 2.0), [Z], [[1.0, 1.0]])
    np.testing.assert_allclose(got, [np.exp(-2 / 4), 1.0], rtol=1e-15)


def test_bad_width_or_centres_raise() -> None:
    Z = ca.SX.sym("Z", 2)
    with pytest.raises(ValueError):
        rbf_basis(Z, [0.0], 0.0)
    with pytest.raises(ValueError):
        rbf_basis(Z, [], 1.0)


@pytest.mark.parametrize("m,iota", [(1, 1), (2, 7), (3, 4)])
def test_odot_m_and_phi_odot(m: int, iota: int) -> None:
    rng = np.random.default_rng(10 * m + iota)
    W, P, z = ca.SX.sym("W", m * iota), ca.SX.sym("P", iota), ca.SX.sym("z", m)
    w, p, zz = rng.normal(size=m * iota), rng.random(iota), rng.normal(size=m)
    # Hand: block l of W (entries l ι .. (l+1) ι - 1) dotted with Φ̄.
    want = np.array([w[l * iota:(l + 1) * iota] @ p for l in range(m)])
    np.testing.assert_allclose(_eval(odot_m(W, P, m), [W, P], [w, p]), want, rtol=1e-14, atol=1e-15)
    # Hand: block l of Φ ⊙ z is z_l Φ̄, i.e. np.kron(z, Φ̄).
    np.testing.assert_allclose(_eval(phi_odot(P, z), [P, z], [p, zz]), np.kron(zz, p), rtol=1e-15)
    # Φ ⊙ z is the gradient of zᵀ(W ⊙_m Φ) in W (what (74) uses).
    grad = ca.gradient(ca.dot(z, odot_m(W, P, m)), W)
    np.testing.assert_allclose(_eval(grad, [P, z], [p, zz]), np.kron(zz, p), rtol=1e-15)
    # Φ = 1_m ⊗ Φ̄.
    np.testing.assert_allclose(_eval(stacked_basis(P, m), [P], [p]), np.tile(p, m), rtol=0)


def test_odot_m_shape_check() -> None:
    with pytest.raises(ValueError):
        odot_m(ca.SX.sym("W", 5), ca.SX.sym("P", 2), 2)


def test_gamma_inverse_acts_blockwise() -> None:
    rng = np.random.default_rng(3)
    m, iota = 2, 3
    Gamma = np.array([[2.0, 0.3], [0.3, 1.0]])
    v = rng.normal(size=m * iota)
    V = ca.SX.sym("v", m * iota)
    got = _eval(gamma_inv_blocks(Gamma, V, iota), [V], [v])
    # Hand: reshape v into m rows of ι (row l = block l), multiply by Γ⁻¹ from the left.
    want = (np.linalg.inv(Gamma) @ v.reshape(m, iota)).ravel()
    np.testing.assert_allclose(got, want, rtol=1e-13)


def test_network_input_is_the_subsystem_state() -> None:
    x = (ca.SX.sym("x1", 2), ca.SX.sym("x2", 2))
    assert network_input(x, 2) is x[1]
