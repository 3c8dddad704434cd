"""Tests of verify/synth_constants.py, verify/synth_blocks.py, verify/synth_certificate.py, verify/lmi.py.

References are independent of the code: hand formulas (tests/support/_synth.py, derivations in the
comments), the complex stability radius by a frequency sweep (bounded-real lemma:
φ*(K) = min_ω σ_min(jωI − K)²), a joint cvxpy problem in the unscaled Schur form, scipy
root finding, and numpy eigenvalues of the dual certificate.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cvxpy as cp
import numpy as np
import pytest
import scipy.optimize

from mascot.design.loader import load_design, loads_design
from mascot.symbolic.hodo import observer_matrix
from mascot.verify.check import check_design
from mascot.verify.lmi import check_dual, observer_capacity
from mascot.verify.synth.constants import synth_constants
from _synth import crossing, scalar_design, scalar_doc


def radius2(K: np.ndarray) -> float:
    """min_ω σ_min(jωI − K)², a dense log sweep refined by a bounded minimiser (not an LMI)."""
    n = K.shape[0]
    f = lambda w: np.linalg.svd(1j * w * np.eye(n) - K, compute_uv=False)[-1]  # noqa: E731
    ws = np.r_[0.0, np.geomspace(1e-4, 1e4, 4000)]
    j = int(np.argmin([f(w) for w in ws]))
    lo, hi = ws[max(j - 1, 0)], ws[min(j + 1, len(ws) - 1)]
    best = min(f(ws[j]), scipy.optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                                         options={"xatol": 1e-12}).fun)
    return float(best) ** 2


@pytest.mark.parametrize("K", [np.array([[-100.0, 1], [-100, 0]]), np.array([[-2.0, 1], [-1, 0]]),
                               np.array([[-1.0, 5, 0], [0, -2, 1], [-1, 0, -3]])])
def test_capacity_is_the_squared_stability_radius(K):
    cap = observer_capacity(K)
    assert cap.phi == pytest.approx(radius2(K), rel=1e-6)
    assert cap.phi == pytest.approx(observer_capacity(K, solver="scs").phi, rel=1e-6)  # Clarabel vs SCS


def test_scalar_coupled_kappa_equals_hand_crossing():
    # m = r = 1, K = −2, Γ = 2, ι = 3: φ* = 4 (2kp − cp² peaks at k²/c), s = ι k²/γ² = 3.
    d = scalar_design(gains=(2.0,), gamma=2.0, lam=4.0, rules=3, k=5.0)
    r = synth_constants(d, a_max=10.0, pi_max=10.0)
    kap, b = crossing(phi=4.0, s=3.0, lam=4.0, a=10.0, pi=10.0)
    assert r.feasible and r.kappa == pytest.approx(kap, rel=1e-7)
    c = r.constants[0]
    assert (c.a, c.pi) == (10.0, 10.0) and c.b == pytest.approx(b, rel=1e-5)
    assert c.P[0, 0] == pytest.approx(2.0 / (1 / c.a + 1 / c.b), rel=1e-6)  # P = k/c
    assert r.solves == 1 and r.distinct_blocks == 1 and len(r.constants) == 2


@pytest.mark.parametrize("lam, exists", [(1.6, True), (1.4, False)])
def test_scalar_constants_exist_iff_2_lambda_gamma2_above_iota(lam, exists):
    # Brief: constants exist iff 2λγ² > ι (a, π unbounded). γ = 1, ι = 3: λ = 1.6 yes, 1.4 no.
    d = scalar_design(gains=(3.0,), gamma=1.0, lam=lam, rules=3, k=5.0)
    r = synth_constants(d, a_max=1e9, pi_max=1e9)
    assert r.feasible is exists
    if exists:
        return
    cert = r.certificate
    assert cert.kind == "limiting_lmi"
    it = cert.items[0]
    # margin = φ*λ/s − 1/2 = λγ²/ι − 1/2 (hand), c = s/λ = ι k²/(γ² λ)
    assert it["c"] == pytest.approx(27 / 1.4) and it["margin"] == pytest.approx(1.4 / 3 - 0.5, abs=1e-7)
    assert it["needs"]["leakage_above"] == pytest.approx(1.5, rel=1e-6)  # λ > ι/(2γ²)
    _verify_dual(np.array([[-3.0]]), it)


def _verify_dual(K: np.ndarray, it: dict) -> None:
    """The reviewer's check, with numpy only: Z ⪰ 0, W ⪰ 0, tr Z11 = 1, tr Z22 − 1/2 < 0."""
    n, c = K.shape[0], it["c"]
    Z = np.array(it["dual"]["Z"])
    Z11, Z12, Z22 = Z[:n, :n], Z[:n, n:], Z[n:, n:]
    W = K @ Z11 + Z11 @ K.T - math.sqrt(c) * (Z12 + Z12.T)
    assert np.trace(Z11) == pytest.approx(1.0)
    assert np.linalg.eigvalsh((Z + Z.T) / 2)[0] > -1e-7 and np.linalg.eigvalsh((W + W.T) / 2)[0] > -1e-6
    assert np.trace(Z22) - 0.5 == pytest.approx(it["margin"], abs=1e-6)
    assert np.trace(Z22) - 0.5 < 0 and it["dual"]["robust_bound"] < 0


def test_no_network_observer_term_is_k2a_minus_half():
    # Observer only: c = 1/a, max_p 2kp − p²/a − 1/2 = k²a − 1/2 = 100·0.02 − 0.5 = 1.5.
    r = synth_constants(scalar_design(gains=(10.0,), network=False, k=5.0), a_max=0.02)
    assert r.feasible and r.kappa == pytest.approx(1.5, rel=1e-7)
    c = r.constants[0]
    # R is accurate to ~1e-5 only (the optimum is flat in R); the value φ* to ~1e-9
    assert c.a == 0.02 and c.P[0, 0] == pytest.approx(0.2, rel=1e-4) and c.Q[0, 0] == pytest.approx(4.0, rel=1e-4)


def test_narrow_b_window():
    # K = −1, Γ = 1, ι = 1: s = 1. Observer > 0 iff 1/a + 1/b < 2, network > 0 iff b < λ(1 − 1/(2π)):
    # with a = π = 1e6 and λ = 0.52 only b in (0.50000025, 0.51999974) works.
    d = scalar_design(gains=(1.0,), gamma=1.0, lam=0.52, rules=1, k=5.0)
    r = synth_constants(d, a_max=1e6, pi_max=1e6)
    b = r.constants[0].b
    assert r.feasible and 0.50000025 < b < 0.51999974
    assert r.kappa == pytest.approx(crossing(1.0, 1.0, 0.52, 1e6, 1e6)[0], rel=1e-6)
    for bad in (0.49, 0.53):
        an = {i: replace(ag.analysis, b={1: bad}) for i, ag in enumerate(r.design.agents)}
        other = replace(r.design, agents=tuple(replace(ag, analysis=an[i]) for i, ag in enumerate(r.design.agents)))
        assert not check_design(other).kappa > 0
    assert check_design(r.design).kappa == pytest.approx(r.kappa, rel=1e-6)


def test_paper_example_certificate():
    d = load_design()
    r = synth_constants(d)
    assert not r.feasible and r.certificate.kind == "limiting_lmi"
    it = r.certificate.items[0]
    K = observer_matrix([100 * np.eye(3)] * 2)
    rc2 = radius2(K)  # independent: the frequency sweep
    assert it["phi"] == pytest.approx(rc2, rel=1e-6) and it["s"] == pytest.approx(1400.0)
    assert it["margin"] == pytest.approx(rc2 * 2.0 / 1400 - 0.5, abs=1e-7)
    assert it["needs"]["leakage_above"] == pytest.approx(1400 / (2 * rc2), rel=1e-6)
    assert it["agents"] == [1, 2, 3, 4]
    _verify_dual(K, it)
    chk = check_dual(K, it["c"], np.array(it["dual"]["Z"]))
    assert chk.robust_bound < 0


def test_rigorous_scalar_matches_root_finding():
    # Rigorous, scalar: observer max_p (2kp − 1/2 − cp²)/p = 2k − sqrt(2c); network
    # 2[(λ/γ)(1 − 1/(2π)) − bs]. Both equal at the best b (scipy brentq on their difference).
    kk, gam, lam, rules, A, PI = 3.0, 2.0, 8.0, 2, 10.0, 10.0
    s = rules * kk ** 2 / gam ** 2
    obs = lambda b: 2 * kk - math.sqrt(2 * (1 / A + 1 / b))  # noqa: E731
    net = lambda b: 2 * ((lam / gam) * (1 - 1 / (2 * PI)) - b * s)  # noqa: E731
    b = scipy.optimize.brentq(lambda b: obs(b) - net(b), 1e-6, 10, xtol=1e-14)
    d = scalar_design(gains=(kk,), gamma=gam, lam=lam, rules=rules, k=5.0)
    r = synth_constants(d, a_max=A, pi_max=PI, rigorous=True)
    assert r.feasible and r.kappa_rigorous == pytest.approx(net(b), rel=1e-7)


def test_bound_minimised_matches_hand_formula():
    # feasible_scalar.toml with k = 3.9: per agent M = ½B̄² + β²a + (λ‖W‖²/2)π, a = (1/2 + t)/φ*,
    # φ* = 100 (K = −10), π = λ/(2(λ − t)), λ = 4; 3 agents; minimise 2M(t)/t on (0, 3.9].
    text = open("tests/data/designs/feasible_scalar.toml").read().replace("k = 1.0", "k = 3.9")
    d = loads_design(text)
    M = lambda t: 3 * (0.5 + 0.25 * (0.5 + t) / 100 + 8 * 4 / (2 * (4 - t)))  # noqa: E731
    ts = np.linspace(1e-3, 3.9, 200001)
    ref = float(np.sqrt(2 * M(ts) / ts).min())
    r = synth_constants(d)
    assert r.minimised == "bound" and r.bound == pytest.approx(ref, rel=1e-6)
    assert check_design(r.design).bounds.z_radius == pytest.approx(r.bound, rel=1e-9)
    assert synth_constants(d, rigorous=True).minimised == "kappa"  # the rigorous M needs Ȳ₁ (tracking, §4c)
    d = loads_design(text.replace("weight = 2.0", "weight = 2.0\nleader_rate = 0.5"))
    rr = synth_constants(d, rigorous=True)  # the rigorous M (network part × λ_max(Γ⁻¹), −z¹ᵀẏ^d) and rate
    assert rr.minimised == "bound" and check_design(rr.design).bounds_rigorous.z_radius == pytest.approx(rr.bound,
                                                                                                         rel=1e-9)


def test_blocks_decompose_like_the_joint_problem():
    # Two agents with different observer gains (r = 2) and leakage: synth solves two blocks
    # separately; here one cvxpy problem over (P_i, a_i, b_i, π_i, t) in the unscaled Schur form
    # [[X_i − tI, P_i, P_i], [P_i, a_i I, 0], [P_i, 0, b_i I]] ⪰ 0 with the network terms.
    doc = scalar_doc(gains=(3.0, 2.0), gamma=10.0, lam=3.0, rules=2, k=50.0, C=500.0,
                     agents={2: {"observer": {"gains": [[4.0, 1.0]]}, "network": {"leakage": 10.0}}})
    import tomli_w

    d = loads_design(tomli_w.dumps(doc))
    A, PI = 20.0, 20.0
    r = synth_constants(d, a_max=A, pi_max=PI)
    t = cp.Variable()
    cons = [t <= 50.0]
    for ag, (k1, k2), lam in ((1, (3.0, 2.0), 3.0), (2, (4.0, 1.0), 10.0)):
        K = np.array([[-k1, 1.0], [-k2, 0.0]])
        s = 2 * (k1 ** 2 + k2 ** 2) / 100.0  # ι Σ_ℓ k_ℓ²/γ², ι = 2, γ = 10
        P, a, b, pi = cp.Variable((2, 2), symmetric=True), cp.Variable(), cp.Variable(), cp.Variable()
        X = -(K.T @ P + P @ K) - 0.5 * np.eye(2) - t * np.eye(2)
        Z = np.zeros((2, 2))
        M = cp.bmat([[X, P, P], [P, a * np.eye(2), Z], [P, Z, b * np.eye(2)]])
        cons += [(M + M.T) / 2 >> 0, a <= A, pi <= PI, t <= lam - lam / 2 * cp.inv_pos(pi) - b * s]
    prob = cp.Problem(cp.Maximize(t), cons)
    prob.solve(solver="SCS", eps_abs=1e-10, eps_rel=1e-10, max_iters=500000)
    assert prob.status in ("optimal", "optimal_inaccurate")
    assert r.feasible and r.kappa > 0.1  # agent 2's block binds (0.152)
    assert r.solves == 2 and r.kappa == pytest.approx(float(t.value), rel=1e-5)
