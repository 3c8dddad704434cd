"""The three verdicts: certified, printed-only, not feasible (docs/check.md, "Verdicts").

References are the designs' own hand-checkable facts: y^d ≡ 0 makes the leader term
ϖ_i = h_i y^d vanish, so the laws and the proof agree and nothing is left unbounded;
with y^d = 0.5 sin t and agent 1 pinned, ϖ_1 ≠ 0 and the variant decides which term of
V̇ the proof leaves out (mascot.verify.proof_gaps).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mascot.design.loader import load_design, loads_design
from mascot.verify.check import VERDICTS, check_design
from mascot.verify.proof_gaps import leader_coupled_agents, leader_is_zero, unbounded_terms

DESIGNS = Path(__file__).parent / "data" / "designs"
SCALAR = (DESIGNS / "feasible_scalar.toml").read_text(encoding="utf-8")  # n = 2, tracking, y^d = 0.5 sin t


def _variant(text: str, variant: str, leader: str | None = None) -> str:
    text = text.replace('variant = "tracking"', f'variant = "{variant}"')
    return text if leader is None else text.replace('output = ["0.5*sin(t)"]', f'output = ["{leader}"]')


def test_the_leader_term_decides_what_is_left_unbounded():
    assert leader_is_zero(loads_design(_variant(SCALAR, "tracking", "0")))
    assert leader_is_zero(loads_design(_variant(SCALAR, "tracking", "sin(t) - sin(t)")))  # simplifies to 0
    assert not leader_is_zero(loads_design(SCALAR))
    assert unbounded_terms(loads_design(_variant(SCALAR, "tracking", "0"))) == []
    assert unbounded_terms(loads_design(_variant(SCALAR, "as-printed", "0"))) == []
    # n = 2 as printed: ϖᵀG¹z² is bounded by Young (theorem1 item 6), only agent 1 is pinned
    assert unbounded_terms(loads_design(_variant(SCALAR, "as-printed"))) == []
    assert leader_coupled_agents(loads_design(_variant(SCALAR, "as-printed"))) == {1: 1.0}
    assert leader_coupled_agents(loads_design(_variant(SCALAR, "as-printed", "0"))) == {}
    (gap,) = unbounded_terms(loads_design(SCALAR))
    assert gap.startswith("(z_i¹ + ϖ_i)ᵀC_i¹ϖ_i and ϖ_iᵀ(Γ⁻¹W̃ ⊙ Φ) for agents 1 (variant tracking")  # network on q = 1


@pytest.mark.parametrize("variant, leader, verdict", [
    ("tracking", "0", "certified"),          # both κ > 0 (test_cli_check), nothing unbounded
    ("tracking", None, "printed-only"),      # κ > 0 both ways, but (z¹ + ϖ)ᵀC¹ϖ is unbounded
    ("as-printed", None, "certified"),       # ϖᵀG¹z² bounded into half the final rate and M
])
def test_verdicts_of_the_scalar_design(variant, leader, verdict):
    rep = check_design(loads_design(_variant(SCALAR, variant, leader)))
    assert rep.feasible and rep.feasible_rigorous  # the rates do not depend on y^d
    assert rep.verdict == verdict and rep.certified is (verdict == "certified")


def test_the_paper_example_is_not_feasible_and_the_verdicts_are_three():
    assert VERDICTS == ("certified", "printed-only", "not feasible")
    rep = check_design(load_design())
    assert rep.verdict == "not feasible" and not rep.feasible and not rep.certified


def test_check_exits_0_only_for_certified_and_json_carries_the_verdict(tmp_path):
    for variant, leader, code in (("tracking", "0", 0), ("tracking", None, 1)):
        p = tmp_path / f"{variant}{leader}.toml"
        p.write_text(_variant(SCALAR, variant, leader), encoding="utf-8")
        r = subprocess.run([sys.executable, "-m", "mascot", "check", str(p), "--json"], capture_output=True,
                           text=True, timeout=120)
        doc = json.loads(r.stdout)
        assert r.returncode == code and doc["verdict"] == ("certified" if code == 0 else "printed-only"), r.stderr
        assert {"feasible", "feasible_rigorous", "verdict", "certified", "unbounded_terms"} <= doc.keys()
        r = subprocess.run([sys.executable, "-m", "mascot", "check", str(p), "--printed"], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0  # --printed: the paper's inequality alone


def test_the_leader_coupling_halves_the_final_rate_and_enters_M():
    """Hand derivation for the scalar design (C² = 10, λ̄¹ = 1 since G¹ = 1, h_1 = 1, agents 2, 3 unpinned):
    the final coefficient v = 10 − 1/2 = 9.5, rate 2v = 19 without the term; with it ρ = v and the rate is
    v = 9.5 for agent 1 only; M gains λ̄¹h²Ȳ²/(2ρ) = 0.25/19 with Ȳ = 0.5 = sup|0.5 sin t|."""
    text = _variant(SCALAR, "as-printed")
    rep = check_design(loads_design(text))
    final = {t.agent: t.value for t in rep.terms_rigorous if t.term == "final"}
    assert final == {1: pytest.approx(9.5), 2: pytest.approx(19.0), 3: pytest.approx(19.0)}
    assert rep.bounds_rigorous is None  # bounds given, but not Ȳ: M cannot be computed
    with_y = check_design(loads_design(text.replace("weight = 2.0", "weight = 2.0\nleader = 0.5")))
    tracking = check_design(loads_design(_variant(SCALAR, "tracking").replace("weight = 2.0",
                                                                               "weight = 2.0\nleader = 0.5")))
    assert with_y.kappa_rigorous == pytest.approx(rep.kappa_rigorous)
    # M is a sum of constants that does not depend on κ: the tracking variant has no leader term in it
    assert with_y.bounds_rigorous is not None and tracking.bounds_rigorous is not None
    assert with_y.bounds_rigorous.M - tracking.bounds_rigorous.M == pytest.approx(0.25 / 19, rel=1e-9)
