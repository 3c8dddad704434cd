"""Tests of mascot.verify.check: the whole verdict for designs with known answers.

Every reference value is derived by hand in the comment beside it (or computed here
with plain numpy from the printed formulas, independently of mascot's modules).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mascot.design.loader import load_design, loads_design
from mascot.verify.check import check_design
from _paths import DESIGNS



def terms_by(report, rigorous=False):
    out = {}
    for t in report.terms_rigorous if rigorous else report.terms:
        out.setdefault((t.term, t.subsystem), []).append(t.value)
    return out


def test_paper_example_verdict():
    r = check_design(load_design())
    # λ(L + H) for Section IV: roots of s⁴ − 7s³ + 14s² − 8s + 1 (hand expansion of det(sI − L − H))
    lam = np.sort(np.roots([1, -7, 14, -8, 1]).real)
    assert r.lemma4.positive_definite and r.lemma4.identity_verified
    assert r.lemma4.lambda_max_delta == pytest.approx(1 / lam[0], rel=1e-10)
    t = terms_by(r)
    assert t[("final", 2)] == pytest.approx([199.5] * 4)  # 200 − 1/2
    assert t[("filter", 1)] == pytest.approx([99.0] * 4)  # 1/0.01 − 1
    assert t[("network", 2)] == pytest.approx([-1399.0] * 4)  # 2(1 − 1/2) − 1·2·7·(100/10)²
    # observer: each axis is K = [[-100, 1], [-100, 0]]; solve Kᵀ P + P K = −I by the Kronecker form
    K = np.array([[-100.0, 1.0], [-100.0, 0.0]])
    P = np.linalg.solve(np.kron(np.eye(2), K.T) + np.kron(K.T, np.eye(2)), -np.eye(2).reshape(-1)).reshape(2, 2)
    assert t[("observer", 2)] == pytest.approx([np.linalg.eigvalsh(0.5 * np.eye(2) - 2 * P @ P).min()] * 4)
    assert not r.feasible and r.kappa == pytest.approx(-1399.0)
    assert r.binding.term == "network"
    assert all(c.holds for c in r.conditions)  # C1: 100 ≥ 5.7834 + 1
    claims = {c.name: c for c in r.claims}
    assert not claims["lambda_max_delta"].agrees  # 4.4142 is not 1/λ_min(L + H) = 5.7834
    assert claims["C1_holds"].agrees
    assert all(o.check.hurwitz and o.check.residual < 1e-10 for o in r.observers)


def test_feasible_scalar_design_by_hand():
    r = check_design(load_design(DESIGNS / "feasible_scalar.toml"))
    t = terms_by(r)
    # k = 1; final: 10 − 1/2; filter: 1/0.05 − 1; observer: K = −10, P = 1/20, c = 1/a (no network on q = 2):
    # 1 − 1/2 − 0.1/400; network on q = 1 without observer: 4 (1 − 1/4)
    assert t[("k", None)] == pytest.approx([1.0] * 3)
    assert t[("final", 2)] == pytest.approx([9.5] * 3)
    assert t[("filter", 1)] == pytest.approx([19.0] * 3)
    assert t[("observer", 2)] == pytest.approx([0.5 - 0.1 / 400] * 3)
    assert t[("network", 1)] == pytest.approx([3.0] * 3)
    assert r.feasible and r.kappa == pytest.approx(0.5 - 0.1 / 400)
    rig = terms_by(r, rigorous=True)
    # rigorous: observer (S, P) = (0.49975, 0.05); network 2·4(1/2 − (1/2)/(2·2)) with Γ⁻¹ = 1/2
    assert rig[("observer", 2)] == pytest.approx([(0.5 - 0.1 / 400) / 0.05] * 3)
    assert rig[("network", 1)] == pytest.approx([3.0] * 3)
    # consensus: c = 20 − (1 + 1)/2 = 19, halved by Young against −z¹ᵀẏ^d (tracking, y^d = 0.5 sin t:
    # docs/check.md §4c): 2 (19/2)/λ_max(Δ); L + H of the pinned path = [[2,-1,0],[-1,2,-1],[0,-1,1]]
    lam_min = np.linalg.eigvalsh(np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 1]])).min()
    assert rig[("consensus", 1)] == pytest.approx([19 * lam_min] * 3)
    assert r.kappa_rigorous == pytest.approx(3.0)
    # M per agent: ½·1² + a β² + (λπ/2) |W*|² = 0.5 + 10·0.25 + 4·4 = 19, three agents
    assert r.bounds.M == pytest.approx(57.0)
    assert r.bounds.z_radius == pytest.approx(math.sqrt(2 * 57.0 / r.kappa))


def test_non_hurwitz_observer_gains():
    text = (DESIGNS / "feasible_scalar.toml").read_text().replace("gains = [[10]]", "gains = [[-10]]")
    r = check_design(loads_design(text))
    assert not r.feasible and r.kappa is None
    assert not any(o.check.hurwitz for o in r.observers)
    assert r.observers[0].check.max_real_eig == pytest.approx(10.0)
    assert any("not Hurwitz" in why for why in r.reasons)
    assert r.to_json()["kappa"] is None


def test_heterogeneous_agent_fails_c1():
    # agent 3 gets C^1 = 2: C1 needs 2 ≥ (1/2) λ_max(Δ) + 1 with λ_max(Δ) = 1/λ_min > 2 for this path
    text = (DESIGNS / "feasible_scalar.toml").read_text().replace(
        "initial_state = [0.2, 0]", "initial_state = [0.2, 0]\ncontroller = { C = [2, 10] }"
    )
    r = check_design(loads_design(text))
    failing = [c.agent for c in r.conditions if not c.holds]
    assert failing == [3]
    assert not r.feasible
    assert any("C1 fails for agent 3" in why for why in r.reasons)


def test_higher_order_designs_have_the_right_terms():
    r = check_design(load_design(DESIGNS / "scalar_n4.toml"))
    t = terms_by(r)
    # n = 4: virtual terms q = 2, 3 with λ̄ = 1: 10 − 1; final: 10 − 1/2; filters q = 1..3: 1/0.05 − 1
    assert t[("virtual", 2)] == pytest.approx([9.0] * 5) and t[("virtual", 3)] == pytest.approx([9.0] * 5)
    assert t[("final", 4)] == pytest.approx([9.5] * 5)
    assert sorted(q for (name, q) in t if name == "filter") == [1, 2, 3]
    assert r.feasible and r.kappa == pytest.approx(1.0)  # bound by k

    r3 = check_design(load_design(DESIGNS / "chain3_expressions.toml"))
    assert {(o.agent, o.subsystem) for o in r3.observers} == {(i, q) for i in (1, 2, 3) for q in (2, 3)}
    assert all(o.check.P.shape == (6, 6) for o in r3.observers)  # m r = 2·3
    assert not r3.feasible  # the observer/network coupling b Σ ι λ_max(...) dominates
    assert r3.binding.term in ("network", "observer")


def test_json_has_the_documented_keys():
    j = check_design(load_design()).to_json()
    for key in ("design", "feasible", "kappa", "kappa_rigorous", "lemma4", "conditions", "kappa_terms", "observers", "claims"):
        assert key in j
    assert set(j["lemma4"]) >= {"positive_definite", "lambda_min", "lambda_max_delta", "identity_verified"}
    assert set(j["conditions"][0]) >= {"name", "agent", "lhs", "rhs", "holds"}
    assert set(j["kappa_terms"][0]) >= {"term", "agent", "subsystem", "value"}
    assert set(j["observers"][0]) >= {"agent", "subsystem", "hurwitz", "max_real_eig", "P_min_eig", "P_max_eig", "residual"}
    assert set(j["claims"][0]) >= {"name", "claimed", "computed", "agrees"}
    assert j["observers"][0]["agent"] == 1 and j["observers"][0]["subsystem"] == 2  # counted from 1


def test_weights_beyond_double_precision_are_not_certified_and_say_why():
    """h = (1e-12, 1e12) is inside the magnitude limits but λ_min = 1e-12 is below the rounding bound of λ_max = 1e12:
    the check does not claim Lemma 4 fails, it says the definiteness cannot be certified, and why."""
    from mascot.design.loader import loads_design

    text = (DESIGNS / "region_scalar.toml").read_text().replace("pinning = [1, 1]", "pinning = [1e-12, 1e12]")
    rep = check_design(loads_design(text), region=False)
    assert rep.verdict == "not feasible" and rep.kappa_rigorous is None
    assert any("cannot be certified positive definite" in r and "rounding bound" in r for r in rep.reasons)
    assert not any("Lemma 4 fails" in r for r in rep.reasons)
