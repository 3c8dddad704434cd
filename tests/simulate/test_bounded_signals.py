"""The signals M's constants bound, along a run: computed by CasADi, checked against finite differences.

Reference: α_i^q = ᾱ + Υᾱ̇ sampled along a simulated run and differentiated in time with
numpy's central differences (np.gradient), independent of the automatic differentiation
(jtimes) in mascot.simulate.bounded_signals.
"""

from __future__ import annotations


import numpy as np
import pytest

from mascot.design.loader import loads_design
from mascot.simulate.bounded_signals import check_bounds_along
from mascot.simulate.simulation import simulate
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.lyapunov import lyapunov_terms
from _paths import DESIGNS

SCALAR = (DESIGNS / "feasible_scalar.toml").read_text(encoding="utf-8")


def _run(text: str):
    design = loads_design(text)
    loop = build_closed_loop(design, None, observer=True, network=True)
    lyap = lyapunov_terms(design, loop)
    res = simulate(loop, 0.5, 1e-4, output_step=1e-4)
    return design, loop, lyap, res


def _bounds(filter_: float, disturbance: float = 1e9, weight: float = 1e9) -> str:
    return SCALAR.replace("filter = 1.0\ndisturbance = 0.5\nweight = 2.0",
                          f"filter = {filter_!r}\ndisturbance = {disturbance!r}\nweight = {weight!r}")


def _filter_fd(design, loop, res) -> np.ndarray:
    """|B_1^1| = |α̇| of agent 1 by central differences of α = ᾱ + Υᾱ̇ sampled along the run."""
    lay, agent = loop.layout[0], design.agents[0]
    sl = lay.alpha_bar[1]
    f = np.array([np.asarray(loop.rhs(t, w)).ravel()[sl] for t, w in zip(res.t, res.w)])
    alpha = res.w[:, sl] + f @ np.atleast_2d(agent.Upsilon[0]).T
    return np.abs(np.gradient(alpha[:, 0], res.t))


KEY = "agents[1].analysis.bounds.filter[1]"


def test_the_filter_signal_matches_finite_differences():
    design, loop, lyap, res = _run(_bounds(1.0))
    along = check_bounds_along(design, loop, lyap, res.t, res.w)
    B = _filter_fd(design, loop, res)[5:-5]  # interior samples
    assert along.checked == 9 and along.worst[KEY] == pytest.approx(B.max() / 1.0, rel=2e-2)
    # the test design's own bound B̄ = 1 does not hold along its run: |B| reaches about 9.9 at t = 0
    assert not along.holds and along.first["t"] == 0.0 and along.first["key"] == KEY


def test_generous_bounds_hold_and_a_tight_one_is_reported_with_its_first_time():
    design, loop, lyap, res = _run(_bounds(1e9))
    assert check_bounds_along(design, loop, lyap, res.t, res.w).holds
    B = _filter_fd(design, loop, res)
    tight = float(np.max(B[5:-5])) / 2
    design, loop, lyap, res = _run(_bounds(tight))
    along = check_bounds_along(design, loop, lyap, res.t, res.w)
    first_fd = float(res.t[int(np.argmax(B > tight * 1.02))])  # first sample clearly over, by differences
    assert not along.holds and along.first["key"].endswith(".analysis.bounds.filter[1]")  # B̄ is every agent's
    assert along.first["value"] > tight and along.first["t"] <= first_fd  # no later than agent 1 crosses it


def test_the_audit_says_where_the_run_leaves_the_bounds():
    """run_audit adds the first exit from [analysis.bounds] to its notes (the scalar design's B̄ = 1 at t = 0)."""
    from mascot.simulate.lyapunov_audit import run_audit

    design, loop, lyap, res = _run(_bounds(1.0))
    notes = run_audit(design, loop, res.t, res.w).notes
    assert any(n.startswith("from t = 0 s the run leaves the set where M holds: agents[1].analysis.bounds.filter[1]")
               for n in notes), notes
    design, loop, lyap, res = _run(_bounds(1e9))
    assert any("stay within them along the run" in n for n in run_audit(design, loop, res.t, res.w).notes)


@pytest.mark.slow
def test_run_maxima_are_the_smallest_bounds_and_hold_for_the_rigorous_paper_design(rigorous_paper):
    """synth --gains --rigorous on the paper example (rate-only, M unknown without bounds): with the
    bounds run_maxima measures along a 2 s run (rounded up by 1 %), check_design computes the rigorous M
    of (77), and V̇ ≤ −κV + M holds on every sample of that run (V, V̇ from the symbolic V of (68), M from
    verify.theorem1: two independent paths). The maxima are the bounds: 1 % below them is exceeded."""
    import re

    from mascot.simulate.bounded_signals import run_maxima
    from mascot.simulate.lyapunov_audit import run_audit

    _, code, out = rigorous_paper
    assert code == 1  # the rate is sound, but no region holds the paper's initial states: rate-only
    text = out.read_text(encoding="utf-8")
    design = loads_design(text)
    loop = build_closed_loop(design, None, observer=True, network=True)
    res = simulate(loop, 2.0, 1e-4, output_step=1e-3)
    need = run_maxima(design, loop, lyapunov_terms(design, loop), res.t, res.w)
    assert set(need) == {"filter[1]", "disturbance[2]", "weight[2]", "leader"}

    def with_bounds(scale: float) -> str:
        b = ", ".join(f"{k.split('[')[0]} = {v * scale!r}" for k, (v, _) in need.items())
        new, count = re.subn(r"(?m)^(pi = .*)$", lambda m: m.group(1) + f"\nbounds = {{ {b} }}", text, count=1)
        assert count == 1
        return new

    rig = loads_design(with_bounds(1.01))
    audit = run_audit(rig, loop, res.t, res.w)
    rigorous = audit.check("rigorous")
    assert rig.name and rigorous.M_known and rigorous.holds and rigorous.fraction == 0.0
    assert any("stay within them" in n for n in audit.notes)
    tight = run_audit(loads_design(with_bounds(0.99)), loop, res.t, res.w)
    assert any("leaves the set where M holds" in n for n in tight.notes)
