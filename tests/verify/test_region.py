"""Region certificates (issue 27): an invariant sublevel set of V holding the initial states, and its ultimate bound.

References: a design whose laws are linear (tests/data/designs/region_scalar.toml) has every supremum, V₀,
the invariant level, the ultimate level and the error bounds in closed form (the docstrings derive them);
the suprema of a nonlinear design are checked against 10⁵ states of the sublevel set evaluated by CasADi
(numbers, not intervals); runs from states inside a certified region must stay inside (the integrator,
not the certificate, decides); and a design certified before this issue whose simulation diverges must not
be certified now.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from mascot.design.loader import load_design
from mascot.verify.check import check_design
from mascot.verify.region import region_certificate, region_model
from _paths import DESIGNS



@pytest.fixture(scope="module")
def scalar():
    d = load_design(DESIGNS / "region_scalar.toml")
    return d, check_design(d)


def test_the_linear_design_by_hand(scalar):
    """region_scalar: two unlinked pinned agents (L + H = I), n = 2, m = 1, F = 0, G = 1, C = (2, 2), Υ = 0.01,
    ρ_B = 100, observer r = 1 (k = 10, Q = 1, a = 10), d² = 0.2 sin t, y^d = 0.5 sin t (tracking).

    Rates: consensus c = 2 − 1 = 1, halved by −z¹ᵀẏ^d (ρ = c): 2·½/λ_max(Δ) = 1; final 2(2 − ½) = 3; filter
    2(100 − ½ − 50) = 99; observer P = Q/(2k) = 0.05, S = 1 − ½ − 0.1·0.05², S/P = 9.995: κ = 1.
    Per agent α¹ = −2e, so B = −α̇¹ = 2(x² − ẏ^d) = 2(z² + ε − 2e) − 2ẏ^d: sup over {V ≤ p} is
    2·0.5 + 2√(2² + 2)·√(2p) (the mean value form is exact for a linear map over an ellipsoid).
    D = d: β = sup|ḋ| = 0.2. M(p) = 2[B̄(p)²/(2·100) + 10·0.2² + 0.5²/(2·1)].
    V₀: e = 0.3, z² = −α¹(0) = 0.6, ε = 0, D̃ = 0 (D̂(0) = 0 = d(0)): V₀ = 2(0.3²/2 + 0.6²/2) = 0.45.
    M(p) = p with s = √p: 0.52 s² − 0.138564 s − 1.06 = 0, p* = s² = 2.456068; |e| ≤ √(2p*)."""
    d, rep = scalar
    assert rep.kappa_rigorous == pytest.approx(1.0)
    r = rep.region
    assert r.certified and r.V0 == pytest.approx(0.45, rel=1e-12)
    assert r.p0 >= r.V0
    B0 = 1 + 2 * math.sqrt(6) * math.sqrt(2 * r.p0)
    got = {(b.kind, b.agent): b.value for b in r.bounds0}
    assert got[("filter", 1)] == pytest.approx(B0, rel=1e-9) and got[("filter", 2)] == pytest.approx(B0, rel=1e-9)
    assert got[("disturbance", 1)] == pytest.approx(0.2, rel=1e-9)
    assert got[("leader_rate", 1)] == pytest.approx(0.5, rel=1e-9)
    M0 = 2 * (B0 ** 2 / 200 + 0.4 + 0.125)
    assert M0 <= r.kappa * r.p0  # invariant, by hand
    s = (0.138564 + math.sqrt(0.138564 ** 2 + 4 * 0.52 * 1.06)) / (2 * 0.52)
    p_star = s * s
    assert p_star <= r.p_final <= p_star * (1 + 1e-5)  # never below the fixed point, within the last step
    assert r.tracking_bound == pytest.approx((math.sqrt(2 * r.p_final),) * 2, rel=1e-9)
    assert r.consensus_bound == pytest.approx((math.sqrt(2 * r.p_final),) * 2, rel=1e-9)
    assert rep.verdict == "certified" and rep.certified


def _ellipsoid(rng, W: np.ndarray, p: float, n: int) -> np.ndarray:
    """n points of {½ξᵀWξ ≤ p}: half on its boundary, half inside (ξ = √(2p) r L⁻ᵀu, W = LLᵀ)."""
    u = rng.standard_normal((n, W.shape[0]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.where(np.arange(n) % 2 == 0, 1.0, rng.uniform(0, 1, n) ** (1 / W.shape[0]))
    L = np.linalg.cholesky((W + W.T) / 2)
    return math.sqrt(2 * p) * r[:, None] * np.linalg.solve(L.T, u.T).T


@pytest.mark.slow
@pytest.mark.parametrize("name", ["region_scalar.toml", "feasible_scalar.toml"])
def test_the_suprema_hold_at_every_sampled_state(name):
    """10⁵ states of Ω_p (t in [0, 10³]) never exceed s̄(p): the signals evaluated there by CasADi (numbers) at
    w = Ψ(t, ξ), against the interval and mean value enclosures of verify.enclosure."""
    d = load_design(DESIGNS / name)
    rep = check_design(d, region=False)
    model = region_model(d, rep)
    ec, p = model.coordinates, 0.7
    sup = model.suprema([p])[:, 0]
    rng = np.random.default_rng(7)
    n = 100_000
    xi = _ellipsoid(rng, ec.weight, p, n)
    assert np.all(0.5 * np.einsum("ij,jk,ik->i", xi, ec.weight, xi) <= p * (1 + 1e-9))
    t = rng.uniform(0, 1e3, n)
    w = np.asarray(ec.function().map(n)(t[None, :], xi.T), dtype=float)
    from mascot.symbolic.bounded_signals import bounded_signals
    from mascot.verify.proof_gaps import perturbations

    ts, ws = ca.MX.sym("t"), ca.MX.sym("w", model.loop.size)
    per = {i: [(q.kind, q.subsystem) for q in ps] for i, ps in perturbations(d).items()}
    sig = bounded_signals(d, model.loop, model.lyap, ts, ws, per)
    assert [(s.kind, s.agent, s.subsystem) for s in sig] == model.signals
    norms = ca.Function("norms", [ts, ws], [ca.vertcat(*[ca.sqrt(s.norm2) for s in sig])]).expand()
    values = np.asarray(norms.map(n)(t[None, :], w), dtype=float)
    assert np.all(np.isfinite(values))
    worst = values.max(axis=1)
    assert np.all(worst <= sup), (worst, sup)
    assert np.any(worst > 0.3 * sup)  # the sampled states do reach into the region (the test can fail)


def test_runs_from_states_inside_a_certified_region_stay_inside(scalar):
    """Five initial states ξ₀ of Ω_{p₀} (w₀ = Ψ(0, ξ₀)) integrated over 20 s (RK4, 1 ms): V(t) ≤ p₀ on every sample,
    as invariance says (V(t) ≤ max(V₀, M(p₀)/κ) ≤ p₀)."""
    from mascot.simulate.fault_run import shifted_loop
    from mascot.simulate.simulation import simulate

    d, rep = scalar
    model = region_model(d, rep)
    ec, p0 = model.coordinates, rep.region.p0
    rng = np.random.default_rng(11)
    for xi0 in _ellipsoid(rng, ec.weight, p0, 5):
        w0 = np.asarray(ec.function()(0.0, xi0), dtype=float).ravel()
        res = simulate(shifted_loop(model.loop, 0.0, w0), 20.0, 1e-3, output_step=1e-2)
        assert not res.diverged
        V = np.asarray(model.lyap.terms.map(res.t.size)(res.t[None, :], res.w.T)[5], dtype=float).ravel()
        assert V[0] == pytest.approx(0.5 * xi0 @ ec.weight @ xi0, rel=1e-9)
        assert V.max() <= p0 * (1 + 1e-9), (V.max(), p0)


@pytest.mark.slow
def test_a_design_certified_before_that_diverges_is_not_certified_now():
    """path5_diverges.toml: written by synth --gains --rigorous; check called it CERTIFIED before this issue
    (rigorous rate 1, nothing unbounded) and its simulation diverges at t = 0.042 s. Now: rate-only, with the
    reason, and the run still diverges (the python backend here)."""
    from mascot.simulate.backends import simulate_design

    d = load_design(DESIGNS / "path5_diverges.toml")
    rep = check_design(d)
    assert rep.rate_sound and rep.kappa_rigorous == pytest.approx(1.0, rel=1e-6)
    assert rep.verdict == "rate-only" and not rep.certified
    assert "no level p ≥ V₀" in rep.region.reason
    run = simulate_design(d, variant=None, observer=True, network=True, t_final=0.1, step=1e-4, output_step=1e-3)
    assert run.result.diverged and run.result.diverged_at < 0.1


def test_no_region_without_a_positive_rate():
    rep = check_design(load_design())  # the paper example: rigorous rate −2799.8
    assert rep.region is None and rep.verdict == "not feasible"
    r = region_certificate(load_design(), rep)
    assert not r.certified and "not positive" in r.reason


def test_the_coordinates_invert_the_state_map(scalar):
    """Ξ(t, Ψ(t, ξ)) = ξ: symbolic.lyapunov's coordinates of a state (the forward map) against
    symbolic.error_coordinates' state of coordinates (the inverse), at random points of the paper's
    4-agent loop after synth --gains --rigorous (tracking) and of the scalar design."""
    for d in (scalar[0], load_design(DESIGNS / "path5_diverges.toml")):
        model = region_model(d, check_design(d, region=False))
        rng = np.random.default_rng(5)
        for _ in range(3):
            xi, t = rng.normal(size=model.loop.size), rng.uniform(0, 10)
            w = np.asarray(model.coordinates.function()(t, xi), dtype=float).ravel()
            back = np.asarray(model.lyap.coordinates(t, w), dtype=float).ravel()
            assert np.max(np.abs(back - xi)) <= 1e-9 * (1 + np.max(np.abs(xi)))


def test_leaving_a_certified_region_is_reported_as_a_contradiction(scalar):
    """A run whose V exceeds p₀ names the time and the largest part of V there (here z_2² component 1, by
    construction of the state); a run inside is no contradiction; simulate turns one into exit 4."""
    from mascot.kernel.errors import ContradictionError
    from mascot.simulate.lyapunov_audit import region_contradiction
    from mascot.simulate_cmd import _contradictions

    d, rep = scalar
    model = region_model(d, rep)
    ec, p0 = model.coordinates, rep.region.p0
    xi = np.zeros(model.loop.size)
    k = ec.names.index("z_2² component 1")
    xi[k] = math.sqrt(2 * 3 * p0)  # V = 3 p₀, all of it in that entry
    w = np.asarray(ec.function()(1.5, xi), dtype=float).ravel()
    t = np.array([0.0, 1.5])
    W = np.stack([np.asarray(model.loop.w0, dtype=float), w])
    V = np.asarray(model.lyap.terms.map(2)(t[None, :], W.T)[5], dtype=float).ravel()
    msg = region_contradiction(d, model.loop, model.lyap, t, V, W, p0)
    assert msg.startswith("contradiction: the run leaves the certified region") and "t = 1.5 s" in msg
    assert "z_2² component 1" in msg
    assert region_contradiction(d, model.loop, model.lyap, t[:1], V[:1], W[:1], p0) is None
    with pytest.raises(ContradictionError, match="t = 1.5 s"):
        _contradictions({"lyapunov": {"contradiction": msg}, "out": "somewhere"})
    with pytest.raises(ContradictionError, match="diverges at t = 0.042 s"):
        _contradictions({"lyapunov": {"verdict": "certified"}, "diverged": True, "diverged_at": 0.042,
                         "diverged_agent": 5, "message": "state beyond 1e6", "out": "somewhere"})
