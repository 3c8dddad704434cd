"""Tests of mascot.verify.theorem1 against hand derivations.

Every reference value is derived by hand in the comments from the formulas of
Jin et al., IEEE Access 11 (2023), eqs. (15), (68)-(82), with the corrections written
in the module docstring of mascot.verify.theorem1 (V of (68) weighs z, ε, W̃ by 1/2 and
𝒟̃ by P; the update laws (37)/(46)/(55)/(64) carry Γ⁻¹ on the leakage). The numbers of
Section IV / Table 1 of the paper are used where stated.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mascot.design.resolved import AgentSpec, AnalysisSpec, NetworkSpec, ObserverSpec
from mascot.kernel.errors import DesignError
from mascot.verify.m_constant import Bounds, ultimate_bounds
from mascot.verify.theorem1 import Term, c1_condition, kappa, printed_terms, rigorous_terms


def _s(x: float) -> np.ndarray:
    return np.array([[float(x)]])


def _agent(*, C, Upsilon, g_bounds, k=1.0, index=1, observer=None, network=None, **analysis) -> AgentSpec:
    m, n = np.atleast_2d(C[0]).shape[0], len(C)
    an = dict(Q={}, a={}, b={}, pi={})
    an.update(analysis)
    return AgentSpec(index=index, initial_state=np.zeros(n * m), parameters={}, uncertainty={},
                     disturbance={}, k=k, C=tuple(np.atleast_2d(c) for c in C),
                     Upsilon=tuple(np.atleast_2d(u) for u in Upsilon), g_bounds=tuple(g_bounds),
                     g_bounds_computed=(False,) * n, variant="as-printed", observer=observer,
                     network=network, analysis=AnalysisSpec(**an))


def _by(terms: list[Term]) -> dict[tuple[str, int | None], float]:
    return {(t.term, t.subsystem): t.value for t in terms}


# Case A: m = 1, n = 2, r = 1, observer and network on q = 2.
#   K = −k^{21} = −3, Q = 12: (15) reads −3P − 3P = −12, so P = 2.
def _case_A(**extra) -> AgentSpec:
    return _agent(k=2.0, C=(10, 20), Upsilon=(0.25,), g_bounds=(1.0, 4.0),
                  observer=ObserverSpec(order=1, subsystems=(2,), gains={2: (_s(3),)}),
                  network=NetworkSpec(subsystems=(2,), centers=np.array([-1.0, 1.0]), width=1.0,
                                      learning_gain={2: _s(2)}, leakage={2: 40.0}),
                  Q={2: _s(12)}, a={2: 2.0}, b={2: 3.0}, pi={2: 1.0}, **extra)


P_A = {2: _s(2)}


def test_case_A_printed_terms():
    # k = 2; final = 20 − 1/2 = 19.5; filter = 1/0.25 − 1 = 3;
    # observer: c = 1/2 + 1/3 = 5/6, S = 12 − 1/2 − (5/6)·2² = 49/6;
    # network: 40(1 − 1/2) − b ι λ_max(Γ⁻¹kᵀkΓ⁻¹) = 20 − 3·2·(3·3/4) = 20 − 13.5 = 6.5.
    got = _by(printed_terms(_case_A(), P_A))
    want = {("k", None): 2.0, ("final", 2): 19.5, ("filter", 1): 3.0,
            ("observer", 2): 49 / 6, ("network", 2): 6.5}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12), key


def test_case_A_rigorous_terms_and_kappa():
    # λ_max(Δ) = 3: consensus = 2(10 − (1 + 1)/2)/3 = 6; final 2·19.5 = 39; filter 2·3 = 6;
    # observer: P = 2 scalar, μ = S/P = (49/6)/2 = 49/12;
    # network: 2[40(1/2 − (1/2)/(2·1)) − 13.5] = 2(10 − 13.5) = −7 (printed +6.5).
    terms = rigorous_terms(_case_A(), P_A, 3.0)
    got = _by(terms)
    want = {("consensus", 1): 6.0, ("final", 2): 39.0, ("filter", 1): 6.0,
            ("observer", 2): 49 / 12, ("network", 2): -7.0}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12), key
    value, binding = kappa(terms)
    assert value == pytest.approx(-7.0) and binding.term == "network"
    value, binding = kappa(printed_terms(_case_A(), P_A))
    assert value == 2.0 and binding.term == "k"


def test_kappa_ties_take_the_first():
    terms = [Term("filter", 1, 1, 1.0, "a"), Term("final", 1, 2, 1.0, "b"), Term("k", 1, None, 3.0, "c")]
    assert kappa(terms) == (1.0, terms[0])
    with pytest.raises(DesignError):
        kappa([])


def test_c1_is_consensus_rate_at_least_k():
    # C1: λ_min(C¹) = 10 >= (k/2)·3 + (1 + 1)/2. With λ_max(Δ) = 3 the consensus rate is 6:
    # k = 6 gives rhs = 9 + 1 = 10 (holds, equality), k = 6.01 fails.
    for k, holds in [(2.0, True), (6.0, True), (6.01, False)]:
        cond = c1_condition(replace(_case_A(), k=k), 3.0)
        assert cond.name == "C1" and cond.lhs == 10.0
        assert cond.rhs == pytest.approx(k / 2 * 3 + 1)
        assert cond.holds is holds
        rate = _by(rigorous_terms(replace(_case_A(), k=k), P_A, 3.0))[("consensus", 1)]
        assert (rate >= k) is holds


# Case B: m = 1, n = 3, r = 2; observer on q = 1 without a network (c = 1/a), network on
# q = 3 without an observer (no b-sum); λ̄³ unknown (NaN) and not needed.
#   K = [[−3, 1], [−2, 0]], Q = diag(6, 2), P = [[p, s], [s, t]]. KᵀP + PK =
#   [[−6p − 4s, p − 3s − 2t], [p − 3s − 2t, 2s]] = −Q gives s = −1, p = (6 + 4)/6 = 5/3,
#   t = (p − 3s)/2 = 7/3.
P_B = np.array([[5 / 3, -1.0], [-1.0, 7 / 3]])


def _case_B(**extra) -> AgentSpec:
    return _agent(k=1.0, C=(10, 8, 5), Upsilon=(0.5, 0.2), g_bounds=(2.0, 3.0, math.nan),
                  observer=ObserverSpec(order=2, subsystems=(1,), gains={1: (_s(3), _s(2))}),
                  network=NetworkSpec(subsystems=(3,), centers=np.array([-1.0, 0.0, 1.0]), width=1.0,
                                      learning_gain={3: _s(4)}, leakage={3: 3.0}),
                  Q={1: np.diag([6.0, 2.0])}, a={1: 8.0}, pi={3: 2.0}, **extra)


def test_case_B_hand_P_solves_15():
    K = np.array([[-3.0, 1.0], [-2.0, 0.0]])
    np.testing.assert_allclose(K.T @ P_B + P_B @ K, -np.diag([6.0, 2.0]), atol=1e-14)


def test_case_B_printed_terms():
    # k = 1; virtual q=2: 8 − (3 + 1)/2 = 6; final q=3: 5 − 1/2 = 4.5;
    # filter q=1: 1/0.5 − 1 = 1, q=2: 1/0.2 − 1 = 4;
    # observer: P² = [[34/9, −4], [−4, 58/9]], S = diag(5.5, 1.5) − P²/8
    #   = [[181/36, 1/2], [1/2, 25/36]]; λ_min = (103 − sqrt(78² + 18²))/36 = (103 − 6√178)/36;
    # network q=3: 3(1 − 1/(2·2)) = 2.25.
    terms = printed_terms(_case_B(), {1: P_B})
    got = _by(terms)
    want = {("k", None): 1.0, ("virtual", 2): 6.0, ("final", 3): 4.5, ("filter", 1): 1.0,
            ("filter", 2): 4.0, ("observer", 1): (103 - 6 * math.sqrt(178)) / 36, ("network", 3): 2.25}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-12), key
    observer = next(t for t in terms if t.term == "observer")
    assert "b_" not in observer.formula


def test_case_B_rigorous_terms():
    # λ_max(Δ) = 2: consensus = 2(10 − (2 + 1)/2)/2 = 8.5; final 9, filter q=2: 8;
    # virtual q=2 (v = 6) and filter q=1 (f = 1) share z²ᵀ(Υ¹)⁻¹ε¹ (module notes item 5), σ = 1/0.5 = 2:
    #   ρ = (v − f) + sqrt((v − f)² + σ²) = 5 + √29; v − ρ/2 = f − σ²/(2ρ) = (7 − √29)/2, doubled: 7 − √29;
    # network: 2·3(1/4 − (1/4)/(2·2)) = 6·3/16 = 1.125;
    # observer: smallest root of det(S − μP) = det(P)μ² − (s11 p22 + s22 p11 − 2 s12 p12)μ + det(S)
    #   with det P = 26/9, middle = 1267/108 + 125/108 + 1 = 125/9, det S = 4201/1296.
    A, B, C = 26 / 9, 125 / 9, 4201 / 1296
    mu = (B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    got = _by(rigorous_terms(_case_B(), {1: P_B}, 2.0))
    want = {("consensus", 1): 8.5, ("virtual", 2): 7 - math.sqrt(29), ("final", 3): 9.0,
            ("filter", 1): 7 - math.sqrt(29), ("filter", 2): 8.0, ("observer", 1): mu, ("network", 3): 1.125}
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-10), key


def _single_observer(gains: list[float], Q: list[float], a: float) -> AgentSpec:
    """m = len(gains), n = 1, r = 1 observer on q = 1: K = −diag(gains), P = Q/(2 gains)."""
    return _agent(C=(np.eye(len(gains)) * 100,), Upsilon=(), g_bounds=(1.0,),
                  observer=ObserverSpec(order=1, subsystems=(1,), gains={1: (np.diag(gains),)}),
                  Q={1: np.diag(Q)}, a={1: a})


def test_rigorous_observer_smaller_than_printed():
    # m = 1: gain 1, Q = 4 -> P = 2 (λ_max(P) = 2 > 1); a = 4: S = 4 − 1/2 − 4/4 = 2.5.
    # printed 2.5; rigorous S/P = 1.25 < 2.5.
    agent = _single_observer([1.0], [4.0], 4.0)
    assert _by(printed_terms(agent, {1: _s(2)}))[("observer", 1)] == pytest.approx(2.5)
    assert _by(rigorous_terms(agent, {1: _s(2)}, 1.0))[("observer", 1)] == pytest.approx(1.25)


def test_rigorous_observer_is_lambda_min_S_over_p_for_scalar_P():
    # m = 2: gains diag(1, 2), Q = diag(6, 12) -> P = 3 I; a = 1:
    # S = diag(6, 12) − I/2 − 9 I = diag(−3.5, 2.5); rigorous = λ_min(S)/3 = −3.5/3.
    agent = _single_observer([1.0, 2.0], [6.0, 12.0], 1.0)
    P = {1: 3 * np.eye(2)}
    assert _by(printed_terms(agent, P))[("observer", 1)] == pytest.approx(-3.5)
    assert _by(rigorous_terms(agent, P, 1.0))[("observer", 1)] == pytest.approx(-3.5 / 3)


def test_rigorous_observer_can_exceed_printed_even_if_lambda_max_P_above_1():
    # m = 2: gains diag(1, 1), Q = diag(4, 1) -> P = diag(2, 1/2); a = 4:
    # S = diag(4 − 1/2 − 1, 1 − 1/2 − 1/16) = diag(2.5, 0.4375): printed 0.4375,
    # rigorous min(2.5/2, 0.4375/0.5) = 0.875. λ_max(P) > 1 alone does not make it smaller.
    agent = _single_observer([1.0, 1.0], [4.0, 1.0], 4.0)
    P = {1: np.diag([2.0, 0.5])}
    assert _by(printed_terms(agent, P))[("observer", 1)] == pytest.approx(0.4375)
    assert _by(rigorous_terms(agent, P, 1.0))[("observer", 1)] == pytest.approx(0.875)


def _table1_agent() -> AgentSpec:
    I3 = np.eye(3)
    return _agent(k=2.0, C=(100 * I3, 200 * I3), Upsilon=(0.01 * I3,),  # Υ: an assumption
                  g_bounds=(1.0, (0.26 / 0.00112) ** 2),
                  observer=ObserverSpec(order=2, subsystems=(2,), gains={2: (100 * I3, 100 * I3)}),
                  network=NetworkSpec(subsystems=(2,), centers=np.linspace(-3, 3, 7), width=1.0,
                                      learning_gain={2: 10 * I3}, leakage={2: 2.0}),
                  Q={2: np.eye(6)}, a={2: 1.0}, b={2: 1.0}, pi={2: 1.0})


def _table1_P2() -> np.ndarray:
    # (15) for the 2x2 K = [[−100, 1], [−100, 0]], Q = I, vectorised (column-major):
    # vec(KᵀP + PK) = (I ⊗ Kᵀ + Kᵀ ⊗ I) vec(P) = −vec(I).
    K = np.array([[-100.0, 1.0], [-100.0, 0.0]])
    A = np.kron(np.eye(2), K.T) + np.kron(K.T, np.eye(2))
    P = np.linalg.solve(A, -np.eye(2).reshape(-1, order="F")).reshape(2, 2, order="F")
    return (P + P.T) / 2


def test_table1_terms():
    # Section IV / Table 1 (paper), Υ^1 = 0.01 I and Q = I, a = b = π = 1 assumed.
    # final = 200 − 1/2 = 199.5; filter = 100 − 1 = 99;
    # network printed = 2(1 − 1/2) − 1·(2 rules of k: 2·7·λ_max(0.1·100·100·0.1 = 100)) = −1399;
    # rigorous = 2[2(0.1 − 0.1/2) − 1400] = −2799.8.
    # Gains diagonal: with 𝒟̃ = [D̃ (3); D̃' (3)], K = K2 ⊗ I3 and P = P2 ⊗ I3, so the observer
    # terms are those of the 2x2 problem: printed λ_min(I/2 − 2 P2²) (c = 1/a + 1/b = 2);
    # rigorous the smallest root of det(S2 − μP2) = 0 (quadratic, as in case B).
    P2 = _table1_P2()
    S2 = np.eye(2) / 2 - 2 * P2 @ P2
    A = np.linalg.det(P2)
    B = S2[0, 0] * P2[1, 1] + S2[1, 1] * P2[0, 0] - 2 * S2[0, 1] * P2[0, 1]
    mu = (B - math.sqrt(B * B - 4 * A * np.linalg.det(S2))) / (2 * A)
    agent, P = _table1_agent(), {2: np.kron(P2, np.eye(3))}
    printed = _by(printed_terms(agent, P))
    assert printed[("k", None)] == 2.0
    assert printed[("final", 2)] == pytest.approx(199.5)
    assert printed[("filter", 1)] == pytest.approx(99.0)
    assert printed[("network", 2)] == pytest.approx(-1399.0)
    assert printed[("observer", 2)] == pytest.approx(np.linalg.eigvalsh(S2)[0], rel=1e-10)
    rigorous = _by(rigorous_terms(agent, P, 4.4142))  # λ_max(Δ) as claimed in Section IV
    assert rigorous[("consensus", 1)] == pytest.approx(2 * 99 / 4.4142)
    assert rigorous[("final", 2)] == pytest.approx(399.0)
    assert rigorous[("filter", 1)] == pytest.approx(198.0)
    assert rigorous[("network", 2)] == pytest.approx(-2799.8)
    assert rigorous[("observer", 2)] == pytest.approx(mu, rel=1e-9)
    cond = c1_condition(agent, 4.4142)  # 100 >= (2/2)·4.4142 + (1 + 1)/2 = 5.4142
    assert cond.holds and cond.rhs == pytest.approx(5.4142)


def test_table1_observer_numbers_are_negative():
    # Pinned for the report: both observer terms are negative for Q = I, a = b = 1.
    P = {2: np.kron(_table1_P2(), np.eye(3))}
    assert _by(printed_terms(_table1_agent(), P))[("observer", 2)] < 0
    assert _by(rigorous_terms(_table1_agent(), P, 4.4142))[("observer", 2)] < 0


def test_bounds_case_A():
    # B̄¹ = 2, β^{21} = 3, |W^{2*}| <= 0.5:
    # M = ½·2² + a·3² + (λπ/2)·0.5² = 2 + 18 + 20·0.25 = 25;
    # rigorous: network part times λ_max(Γ⁻¹) = 1/2 -> 2 + 18 + 2.5 = 22.5.
    # κ = 2, λ_min(L) = 0.5, λ_max(L) = 2: X = sqrt(50/(0.5·2)) = √50, printed sqrt(50/4);
    # z = W = sqrt(50/2) = 5; D = sqrt(25/(2·2)) = 2.5 (P scalar: printed equal).
    agent = _case_A(filter_bound={1: 2.0}, disturbance_bound={2: 3.0}, weight_bound={2: 0.5})
    b = ultimate_bounds([agent], {(1, 2): _s(2)}, 2.0, 0.5, 2.0)
    assert isinstance(b, Bounds) and not b.rigorous
    assert b.M == pytest.approx(25.0) and b.kappa == 2.0
    assert b.X_radius == pytest.approx(math.sqrt(50)) and b.X_radius_printed == pytest.approx(math.sqrt(12.5))
    assert b.z_radius == pytest.approx(5.0) and b.W_radius == pytest.approx(5.0)
    assert b.D_radius == pytest.approx({(1, 2): 2.5}) and b.D_radius_printed == pytest.approx({(1, 2): 2.5})
    assert ultimate_bounds([agent], {(1, 2): _s(2)}, 2.0, 0.5, 2.0, rigorous=True).M == pytest.approx(22.5)


def test_bounds_case_B_and_two_agents():
    # B̄ = (1, 2), β^{12} = 0.5, |W^{3*}| <= 2: M = ½(1 + 4) + 8·0.25 + (3·2/2)·4 = 16.5.
    # λ(P_B) = 2 ± √10/3 (trace 4, det 26/9); κ = 1: D = sqrt(16.5/(2 − √10/3)),
    # printed sqrt(16.5/(2 + √10/3)). With case A as agent 2: M = 16.5 + 25 = 41.5.
    bounds = dict(filter_bound={1: 1.0, 2: 2.0}, disturbance_bound={1: 0.5}, weight_bound={3: 2.0})
    agent = _case_B(**bounds)
    b = ultimate_bounds([agent], {(1, 1): P_B}, 1.0, 1.0, 1.0)
    assert b.M == pytest.approx(16.5)
    assert b.D_radius[(1, 1)] == pytest.approx(math.sqrt(16.5 / (2 - math.sqrt(10) / 3)))
    assert b.D_radius_printed[(1, 1)] == pytest.approx(math.sqrt(16.5 / (2 + math.sqrt(10) / 3)))
    # rigorous: network part (3·2/2)·(1/4)·4 = 3 -> M = 7.5
    assert ultimate_bounds([agent], {(1, 1): P_B}, 1.0, 1.0, 1.0, rigorous=True).M == pytest.approx(7.5)
    other = _case_A(index=2, filter_bound={1: 2.0}, disturbance_bound={2: 3.0}, weight_bound={2: 0.5})
    b2 = ultimate_bounds([agent, other], {(1, 1): P_B, (2, 2): _s(2)}, 1.0, 1.0, 1.0)
    assert b2.M == pytest.approx(41.5) and set(b2.D_radius) == {(1, 1), (2, 2)}


def test_bounds_none_when_missing_or_kappa_not_positive():
    full = dict(filter_bound={1: 2.0}, disturbance_bound={2: 3.0}, weight_bound={2: 0.5})
    P = {(1, 2): _s(2)}
    for missing in full:
        agent = _case_A(**{**full, missing: {}})
        assert ultimate_bounds([agent], P, 2.0, 0.5, 2.0) is None, missing
    assert ultimate_bounds([_case_A(**{**full, "weight_bound": {2: None}})], P, 2.0, 0.5, 2.0) is None
    for k in (0.0, -1.0):
        assert ultimate_bounds([_case_A(**full)], P, k, 0.5, 2.0) is None


def test_invalid_inputs_raise_design_error():
    with pytest.raises(DesignError, match=r"P\[2\]"):
        printed_terms(_case_A(), {})
    with pytest.raises(DesignError, match=r"\(15\)"):
        printed_terms(_case_A(), {2: _s(1)})  # −6·1 != −12
    with pytest.raises(DesignError, match="shape"):
        printed_terms(_case_A(), {2: np.eye(2)})
    with pytest.raises(DesignError, match="lambda_max_delta"):
        rigorous_terms(_case_A(), P_A, 0.0)
    with pytest.raises(DesignError, match=r"g_bounds\[2\]"):
        printed_terms(replace(_case_B(), g_bounds=(2.0, math.nan, math.nan)), {1: P_B})
    with pytest.raises(DesignError, match=r"analysis\.b\[2\]"):
        printed_terms(replace(_case_A(), analysis=replace(_case_A().analysis, b={})), P_A)
