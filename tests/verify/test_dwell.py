"""The dwell-time certificate (docs/check.md §5c) and synth for a dwell time (docs/synth.md), issue 30.

References, by hand: the first-order pinned pair tests/data/designs/switching_pair.toml (L̃₁ = [[2, −1], [−1, 2]]
linked, L̃₂ = I unlinked; n = 1, so only z¹ jumps and V_σ = ½EᵀL̃_σE with E continuous) has the jump
factors λ_max(L̃₂, L̃₁) = 1/λ_min(L̃₁) = 1 and λ_max(L̃₁, L̃₂) = λ_max(L̃₁) = 3 over its two directions, so
μ = 3 for the class; its rate is 2(C − 1)λ_min(L̃_σ) = 2(C − 1) in both graphs; y^d = 0 and no disturbance
give M = 0, so τ(p) = ln μ/κ on every level p > μV₀: τ_min = ln 3/(2(C − 1)) exactly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mascot.design.loader import load_design, loads_design
from mascot.verify.check import check_design
from _cli import run_mascot
from _paths import DESIGNS, ROOT

PAIR = (DESIGNS / "switching_pair.toml").read_text()


def _pair(C: float) -> str:
    return PAIR.replace("C = [10]", f"C = [{C}]")


def test_the_pair_by_hand():
    """C = 10: μ = 3 over both directions, κ = 18, τ_min = ln 3/18; the level is the first grid level above
    3V₀ and, with M = 0, the ultimate bound is 0."""
    dw = check_design(loads_design(_pair(10))).dwell
    assert dw.modes == 2 and dw.mu == pytest.approx(3.0, rel=1e-9) and dw.kappa == pytest.approx(18.0, rel=1e-12)
    assert dw.certified and dw.tau_min == pytest.approx(math.log(3) / 18, rel=1e-9)
    V0 = 0.5 * np.array([0.3, 0.3]) @ np.array([[2, -1], [-1, 2]]) @ np.array([0.3, 0.3])
    assert dw.V0 == pytest.approx(V0, rel=1e-9)
    assert 3 * V0 < dw.p <= 3 * V0 * 10 ** (1 / 8) * (1 + 1e-9)
    assert max(dw.tracking_bound) == pytest.approx(math.sqrt(2 * dw.p), rel=1e-9)  # [L̃₂⁻¹]_ii = 1 is the largest
    assert max(dw.tracking_bound_final) == 0.0


def test_a_dwell_time_below_tau_min_is_refused():
    from mascot.verify.dwell import dwell_certificate

    d = loads_design(_pair(10))
    below = dwell_certificate(d, check=check_design, tau=0.9 * math.log(3) / 18)
    assert not below.certified and "below the smallest certified" in below.reason
    above = dwell_certificate(d, check=check_design, tau=1.1 * math.log(3) / 18)
    assert above.certified and above.tau == pytest.approx(1.1 * math.log(3) / 18)


def test_the_class_of_the_meeting_example_is_not_certified():
    """examples/switching_meets.toml: its one switch has μ = 7.22 (certified, §5b), both directions 28.9, and
    μM(p)/(p − μV₀) ≥ κ on every level: no dwell time (docs/check.md §5c)."""
    rep = check_design(load_design(ROOT / "examples" / "switching_meets.toml"))
    assert rep.certified
    assert rep.dwell.mu > max(mu for *_, mu in rep.switching.jumps)
    assert not rep.dwell.certified and "at every level p tried" in rep.dwell.reason
    assert math.isinf(rep.dwell.tau_min)


def test_synth_finds_the_gain_for_a_dwell_time(tmp_path):
    """C = 2 (τ_min = ln 3/2 = 0.549 s) asked for 0.1 s: C¹ × 2 gives ln 3/6 = 0.183 s, C¹ × 4 gives
    ln 3/14 = 0.0785 s (by hand, module notes), so synth writes C = 8 and check on the file agrees."""
    src = tmp_path / "pair.toml"
    src.write_text(_pair(2))
    out = tmp_path / "out.toml"
    done = run_mascot("synth", str(src), "--rigorous", "--dwell", "0.1", "-o", str(out), "--json")
    assert done.returncode == 0, done.stderr
    s = json.loads(done.stdout)
    assert s["dwell"]["certified"] and s["dwell"]["scale"] == 4.0 and s["dwell"]["gains"] == "C¹"
    tried = {(t["gains"], t["scale"]): t["tau_min"] for t in s["dwell"]["tried"]}
    assert tried[("the design's gains", 1.0)] == pytest.approx(math.log(3) / 2, rel=1e-9)
    assert tried[("C¹", 2.0)] == pytest.approx(math.log(3) / 6, rel=1e-9)
    assert s["dwell"]["certificate"]["tau_min"] == pytest.approx(math.log(3) / 14, rel=1e-9)
    written = load_design(out)
    assert float(np.asarray(written.agents[0].C[0]).ravel()[0]) == 8.0
    assert check_design(written).dwell.tau_min <= 0.1


@pytest.mark.parametrize("args, key", [(["--dwell", "0.1"], "--rigorous"),
                                       (["--rigorous", "--gains", "--dwell", "0.1"], "--gains"),
                                       (["--rigorous", "--dwell", "0"], "--dwell")])
def test_bad_dwell_options(tmp_path, args, key):
    src = tmp_path / "pair.toml"
    src.write_text(_pair(2))
    done = run_mascot("synth", str(src), *args)
    assert done.returncode == 2 and "--dwell" in done.stderr and key in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


def test_dwell_needs_a_schedule(tmp_path):
    src = tmp_path / "fixed.toml"
    src.write_text(_pair(2).split("[[faults]]")[0])
    done = run_mascot("synth", str(src), "--rigorous", "--dwell", "0.1")
    assert done.returncode == 2 and "no schedule of graphs" in done.stderr, done.stderr


def test_check_prints_both_certificates(tmp_path):
    """The text output of a certified schedule (it used to stop with an internal error: the region line read
    consensus bounds the switching certificate did not give)."""
    done = run_mascot("check", str(ROOT / "examples" / "switching_meets.toml"))
    assert done.returncode == 0, done.stderr
    assert "the schedule is certified" in done.stdout and "dwell time (docs/check.md §5c)" in done.stdout
    assert "|z_i¹| ≤" in done.stdout
