"""The three verdicts: certified, printed-only, not feasible (docs/check.md, "Verdicts").

References are the designs' own hand-checkable facts: y^d ≡ 0 makes the leader term
ϖ_i = h_i y^d vanish, so the laws and the proof agree and nothing is left unbounded;
with y^d = 0.5 sin t and agent 1 pinned, ϖ_1 ≠ 0 and the variant decides which term of
V̇ the proof leaves out (mascot.verify.proof_gaps).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from mascot.design.loader import load_design, loads_design
from mascot.verify.check import VERDICTS, check_design
from mascot.verify.proof_gaps import leader_coupled_agents, leader_is_zero, perturbations, unbounded_terms
from _paths import DESIGNS, ROOT

SCALAR = (DESIGNS / "feasible_scalar.toml").read_text(encoding="utf-8")  # n = 2, tracking, y^d = 0.5 sin t


def _variant(text: str, variant: str, leader: str | None = None) -> str:
    text = text.replace('variant = "tracking"', f'variant = "{variant}"')
    return text if leader is None else text.replace('output = ["0.5*sin(t)"]', f'output = ["{leader}"]')


def _mixed(text: str) -> str:
    """Agent 2 runs the laws as printed, agents 1 and 3 the tracking variant."""
    marker = "[[agents]]\ninitial_state = [-0.1, 0]"
    assert marker in text
    return text.replace(marker, marker + '\ncontroller = { variant = "as-printed" }')


def test_the_leader_term_decides_what_is_left_unbounded():
    assert leader_is_zero(loads_design(_variant(SCALAR, "tracking", "0")))
    assert leader_is_zero(loads_design(_variant(SCALAR, "tracking", "sin(t) - sin(t)")))  # simplifies to 0
    assert not leader_is_zero(loads_design(SCALAR))
    for variant in ("tracking", "as-printed"):  # one variant for every agent: every term is bounded
        assert unbounded_terms(loads_design(_variant(SCALAR, variant, "0"))) == []
        assert unbounded_terms(loads_design(_variant(SCALAR, variant))) == []
    # n = 2 as printed: ϖᵀG¹z² is bounded by Young (theorem1 item 6), only agent 1 is pinned
    assert leader_coupled_agents(loads_design(_variant(SCALAR, "as-printed"))) == {1: 1.0}
    assert leader_coupled_agents(loads_design(_variant(SCALAR, "as-printed", "0"))) == {}
    # tracking: −z_i¹ᵀẏ^d for every agent (the first part of V is ½Eᵀ𝓛E), nothing else
    kinds = {i: [(p.kind, p.subsystem) for p in ps] for i, ps in perturbations(loads_design(SCALAR)).items()}
    assert kinds == {1: [("leader_rate", 1)], 2: [("leader_rate", 1)], 3: [("leader_rate", 1)]}
    assert perturbations(loads_design(_variant(SCALAR, "tracking", "2.5"))) == {}  # a constant leader: ẏ^d ≡ 0
    (gap,) = unbounded_terms(loads_design(_mixed(SCALAR)))
    assert gap.startswith("agents 2 run the laws as printed and agents 1, 3 the tracking variant")
    assert unbounded_terms(loads_design(_mixed(_variant(SCALAR, "tracking", "0")))) == []  # y^d ≡ 0: both agree


@pytest.mark.parametrize("name, verdict", [
    # the rates are positive and nothing is unbounded, but no invariant region holds the initial states:
    # the filter term ½B̄² of M grows ~10⁹ times faster than κp (tests/verify/test_region.py)
    ("tracking, y^d = 0", "rate-only"),
    ("tracking", "rate-only"),           # −z¹ᵀẏ^d bounded into half the consensus rate and M
    ("as-printed", "rate-only"),         # ϖᵀG¹z² bounded into half the final rate and M
    ("mixed", "printed-only"),           # two first parts of V: unbounded
    ("region", "certified"),             # region_scalar.toml: an invariant region (test_region.py, by hand)
])
def test_verdicts_of_the_scalar_designs(name, verdict):
    text = {"tracking, y^d = 0": _variant(SCALAR, "tracking", "0"), "tracking": SCALAR,
            "as-printed": _variant(SCALAR, "as-printed"), "mixed": _mixed(SCALAR),
            "region": (DESIGNS / "region_scalar.toml").read_text(encoding="utf-8")}[name]
    rep = check_design(loads_design(text))
    assert rep.feasible and rep.feasible_rigorous  # the rates do not depend on y^d
    assert rep.verdict == verdict and rep.certified is (verdict == "certified")
    assert rep.rate_sound is (verdict in ("certified", "rate-only"))


def test_the_paper_example_is_not_feasible_and_the_verdicts_are_four():
    assert VERDICTS == ("certified", "rate-only", "printed-only", "not feasible")
    rep = check_design(load_design())
    assert rep.verdict == "not feasible" and not rep.feasible and not rep.certified


@pytest.mark.subprocess
@pytest.mark.slow
def test_check_exits_0_only_for_certified_and_json_carries_the_verdict(tmp_path):
    region = (DESIGNS / "region_scalar.toml").read_text(encoding="utf-8")
    for name, text, code, verdict in (("region", region, 0, "certified"), ("zero", _variant(SCALAR, "tracking", "0"),
                                                                          1, "rate-only"),
                                      ("mixed", _mixed(SCALAR), 1, "printed-only")):
        p = tmp_path / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        r = subprocess.run([sys.executable, "-m", "mascot", "check", str(p), "--json"], capture_output=True,
                           text=True, timeout=120)
        doc = json.loads(r.stdout)
        assert r.returncode == code and doc["verdict"] == verdict, r.stderr
        assert {"feasible", "feasible_rigorous", "verdict", "certified", "unbounded_terms", "region"} <= doc.keys()
        r = subprocess.run([sys.executable, "-m", "mascot", "check", str(p), "--printed"], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0  # --printed: the paper's inequality alone


def _bounds(text: str, extra: str) -> str:
    assert "weight = 2.0" in text
    return text.replace("weight = 2.0", "weight = 2.0\n" + extra)


def test_the_leader_coupling_halves_the_final_rate_and_enters_M():
    """Hand derivation for the scalar design (C² = 10, λ̄¹ = 1 since G¹ = 1, h_1 = 1, agents 2, 3 unpinned):
    the final coefficient v = 10 − 1/2 = 9.5, rate 2v = 19 without the term; with it ρ = v and the rate is
    v = 9.5 for agent 1 only; M gains λ̄¹h²Ȳ²/(2ρ) = 0.25/19 with Ȳ = 0.5 = sup|0.5 sin t|."""
    text = _variant(SCALAR, "as-printed")
    rep = check_design(loads_design(text))
    final = {t.agent: t.value for t in rep.terms_rigorous if t.term == "final"}
    assert final == {1: pytest.approx(9.5), 2: pytest.approx(19.0), 3: pytest.approx(19.0)}
    assert rep.bounds_rigorous is None  # bounds given, but not Ȳ: M cannot be computed
    with_y = check_design(loads_design(_bounds(text, "leader = 0.5")))
    zero_y = check_design(loads_design(_bounds(text, "leader = 0.0")))
    assert with_y.kappa_rigorous == pytest.approx(rep.kappa_rigorous)
    # M is a sum of constants that does not depend on κ: Ȳ enters only through this term
    assert with_y.bounds_rigorous.M - zero_y.bounds_rigorous.M == pytest.approx(0.25 / 19, rel=1e-9)


def test_the_tracking_variant_by_hand():
    """Hand derivation (docs/check.md §4c) for the scalar design with ζ = z¹: c = λ_min(C¹) − (λ̄¹ + 1)/2 = 20 − 1
    = 19 for every agent; −z_i¹ᵀẏ^d by Young with ρ = c leaves c/2 = 9.5, so the consensus rate is
    2·9.5/λ_max(Δ) = 19 λ_min(L + H). L + H of the path 1 – 2 – 3 pinned at 1 is tridiag(−1; 2, 2, 1; −1),
    whose eigenvalues are 2 − 2cos((2k − 1)π/7), k = 1, 2, 3: λ_min = 2 − 2cos(π/7). M gains
    Σ_i Ȳ₁²/(2ρ) = 3 · 0.5²/38 with Ȳ₁ = sup|d(0.5 sin t)/dt| = 0.5."""
    rep = check_design(loads_design(SCALAR))
    lam = 2 - 2 * math.cos(math.pi / 7)
    consensus = {t.agent: t.value for t in rep.terms_rigorous if t.term == "consensus"}
    assert consensus == {i: pytest.approx(19 * lam, rel=1e-9) for i in (1, 2, 3)}
    zero = check_design(loads_design(_bounds(SCALAR, "leader_rate = 0.0")))
    half = check_design(loads_design(_bounds(SCALAR, "leader_rate = 0.5")))
    assert rep.bounds_rigorous is None  # bounds given but not Ȳ₁: M cannot be computed
    assert half.bounds_rigorous.M - zero.bounds_rigorous.M == pytest.approx(3 * 0.25 / 38, rel=1e-9)
    # without the leader's motion (y^d constant) nothing is halved: 2·19/λ_max(Δ)
    still = check_design(loads_design(_variant(SCALAR, "tracking", "0.3")))
    assert [t.value for t in still.terms_rigorous if t.term == "consensus"] == pytest.approx([38 * lam] * 3, rel=1e-9)


def test_the_tracking_lyapunov_function_measures_the_tracking_error():
    """V's first part for a tracking loop is ½Eᵀ𝓛E, E = X¹ − 1⊗y^d(t) (numpy at a random state), and its
    derivative along the loop is z¹ᵀ(ẋ¹ − ẏ^d) with z¹ = 𝓛E (the sum written out with numpy)."""
    import casadi as ca
    import numpy as np

    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms

    design = loads_design(SCALAR)
    loop = build_closed_loop(design, None)
    lyap = lyapunov_terms(design, loop)
    rng = np.random.default_rng(3)
    w, t = rng.normal(size=loop.size), 0.7
    X = np.array([w[lay.x][0] for lay in loop.layout])
    L = np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 1]])  # L + H of the path, h = (1, 0, 0)
    E = X - 0.5 * math.sin(t)
    assert float(lyap.terms(t, w)[0]) == pytest.approx(0.5 * E @ L @ E, rel=1e-12)
    dx1 = np.asarray(loop.rhs(t, w)).ravel()[[lay.x.start for lay in loop.layout]]
    ts, ws = ca.MX.sym("t"), ca.MX.sym("w", loop.size)
    V1 = lyap.terms(ts, ws)[0]
    first = ca.Function("v1", [ts, ws], [ca.jacobian(V1, ts) + ca.jtimes(V1, ws, loop.rhs(ts, ws))])
    assert float(first(t, w)) == pytest.approx((L @ E) @ (dx1 - 0.5 * math.cos(t)), rel=1e-10)


def test_an_unobserved_disturbance_enters_the_rate_and_M():
    """A 6-agent ring (n = 2) with d¹ = [50 sin t, 20, 0] on q = 1 and the observer on q = 2 only: z¹ᵀD¹ stays
    in V̇ (no D̂¹). By hand: it shares the ρ = c of −z¹ᵀẏ^d on q = 1 (the consensus rate is halved once), and
    M gains (Ȳ₁ + D̄)²/(2c) − Ȳ₁²/(2c) per agent, c = λ_min(C¹) − (λ̄¹ + 1)/2 = 100 − 1 with G¹ = I."""
    ring = (ROOT / "examples" / "uav_ring1000.toml").read_text(encoding="utf-8")
    six = ring.replace("agents = 1000", "agents = 6")
    loud = six.replace(
        'disturbance = { 2 = ["2*sin(t) + 15", "2*cos(t) + 15", "2*cos(2*t) + 15"] }',
        'disturbance = { 1 = ["50*sin(t)", "20", "0"], 2 = ["2*sin(t) + 15", "2*cos(t) + 15", "2*cos(2*t) + 15"] }')
    assert loud != six
    kinds = {(p.kind, p.subsystem) for ps in perturbations(loads_design(loud)).values() for p in ps}
    assert kinds == {("leader_rate", 1), ("unobserved", 1)}
    assert {(p.kind, p.subsystem) for ps in perturbations(loads_design(six)).values() for p in ps} == {
        ("leader_rate", 1)}
    a, b = check_design(loads_design(six)), check_design(loads_design(loud))
    assert [t.value for t in a.terms_rigorous if t.term == "consensus"] == pytest.approx(
        [t.value for t in b.terms_rigorous if t.term == "consensus"])
    # M (theorem1's one definition; Table 1's gains give no positive rate, so check reports none) by hand
    from mascot.verify.m_constant import design_bound, evaluate_M, m_contributions

    bounds = "\n[analysis.bounds]\nfilter = 1.0\ndisturbance = 1.0\nweight = 1.0\nleader_rate = 0.5\n"

    def M(unobserved: str) -> float:
        d = loads_design(loud.replace("[simulation]", bounds + f"unobserved = {{ 1 = {unobserved} }}\n\n[simulation]"))
        per = perturbations(d)
        parts = [c for ag in d.agents for c in m_contributions(ag, rigorous=True, perturbations=per[ag.index])]
        return evaluate_M(parts, design_bound(d.agents))

    c = 100 - 1.0
    assert M("53.86") - M("0.0") == pytest.approx(6 * ((0.5 + 53.86) ** 2 - 0.25) / (2 * c), rel=1e-9)


def test_a_coefficient_at_or_below_zero_has_no_young_split():
    """ρ ≤ 0 (docs/check.md §4b): with λ_min(C²) = 0.4 the final coefficient v = 0.4 − 1/2 = −0.1 ≤ 0. No ρ > 0
    turns it positive: the final entry stays 2v = −0.2 (not halved) for every agent, the rigorous rate is not
    positive, and so there is no M and no radius."""
    text = _variant(SCALAR, "as-printed").replace("C = [20, 10]", "C = [20, 0.4]")
    rep = check_design(loads_design(_bounds(text, "leader = 0.5")))
    final = {t.agent: t.value for t in rep.terms_rigorous if t.term == "final"}
    assert final == {1: pytest.approx(-0.2), 2: pytest.approx(-0.2), 3: pytest.approx(-0.2)}
    assert not rep.feasible_rigorous and rep.bounds_rigorous is None and not rep.certified


def test_an_unobserved_disturbance_halves_the_rate_where_it_enters():
    """The scalar design as printed, agent 2 with d¹ = 0.3 sin t on q = 1 (no observer there): its consensus
    coefficient c = 19 is halved by Young (ρ = c), the others keep theirs: 2c/λ_max(Δ) = 38 λ_min(L + H) for
    agents 1, 3 and 19 λ_min(L + H) for agent 2 (λ_min = 2 − 2cos(π/7), as above)."""
    text = _variant(SCALAR, "as-printed")
    marker = "[[agents]]\ninitial_state = [-0.1, 0]"
    rep = check_design(loads_design(text.replace(marker, marker + '\ndisturbance = { 1 = ["0.3*sin(t)"] }')))
    lam = 2 - 2 * math.cos(math.pi / 7)
    consensus = {t.agent: t.value for t in rep.terms_rigorous if t.term == "consensus"}
    assert consensus == pytest.approx({1: 38 * lam, 2: 19 * lam, 3: 38 * lam}, rel=1e-9)
    assert rep.rate_sound and rep.bounds_rigorous is None  # the design gives no D̄: M is not computed
