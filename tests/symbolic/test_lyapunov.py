"""Tests of mascot.symbolic.lyapunov (V of (68), V̇) and mascot.simulate.lyapunov_audit.

References, independent of the code under test: a central finite difference of V along a
scipy DOP853 trajectory (for V̇ by AD); the identity (20) ½X¹ᵀL(L̃)X¹ = ½Σ(z_i¹+ϖ_i)ᵀx_i¹ with
z¹ from the closed loop's own signals (16); D̃ = −D̂ by hand from (9), (11) when D ≡ 0; weights
constructed by hand as an exact combination of the basis (4), (6); P from
verify.check_design (a second route to (15)); hand-made V, V̇ arrays with violations placed
by hand (Jin et al., IEEE Access 11 (2023)).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mascot.design.loader import loads_design
from mascot.simulate.lyapunov_audit import audit, audit_values, violation_intervals
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.lyapunov import TERM_NAMES, LyapunovFunctions, fit_optimal_weights, lyapunov_terms
from mascot.verify.check import check_design

SMALL = """
name = "lyapunov-small"
[system]
agents = 3
order = 2
dim = 1
model = "expressions"
F = {{ 1 = ["0"], 2 = ["-x2[0]"] }}
G = {{ 1 = [["1"]], 2 = [["2"]] }}
[graph]
adjacency = [[0, 1, 0], [1, 0, 1], [0, 1, 0]]
pinning = [1, 0, 0]
[leader]
output = ["0.5*sin(t)"]
[controller]
variant = "{variant}"
k = 1.0
C = [2, 3]
filter_time_constants = [0.2]
[observer]
order = 2
subsystems = [2]
gains = [[6, 9]]
[network]
subsystems = [2]
centers = {{ low = -1.0, high = 1.0, count = 3 }}
width = 1.0
learning_gain = 2.0
leakage = 0.5
[analysis]
Q = 1.0
a = 1.0
b = 1.0
pi = 1.0
[[agents]]
initial_state = [0.3, 0]
{extra1}
[[agents]]
initial_state = [-0.2, 0.1]
{extra2}
[[agents]]
initial_state = [0.1, -0.1]
"""
SMOOTH = SMALL.format(
    variant="as-printed",
    extra1='uncertainty = { 2 = ["0.2*sin(x2[0]) + 0.1*x1[0]"] }\ndisturbance = { 2 = ["0.3*sin(t) + 0.1"] }',
    extra2='uncertainty = { 2 = ["0.1*x2[0]**2"] }\ndisturbance = { 2 = ["0.2*cos(0.5*t)"] }')
CLEAN = SMALL.format(variant="tracking", extra1="", extra2="")


def _call(f: ca.Function, t: float, w: np.ndarray) -> list[np.ndarray]:
    return [np.array(v).ravel() for v in f(t, w)] if f.n_out() > 1 else [np.array(f(t, w)).ravel()]


def test_vdot_matches_a_finite_difference_along_a_trajectory() -> None:
    d = loads_design(SMOOTH)
    loop = build_closed_loop(d)
    lyap = lyapunov_terms(d, loop)
    assert [lyap.terms.name(), lyap.Vdot.name(), lyap.disturbance.name()] == [
        "mascot_lyapunov_terms", "mascot_lyapunov_vdot", "mascot_lyapunov_disturbance"]
    assert lyap.terms.name_out() == list(TERM_NAMES)
    f = loop.rhs.expand()
    sol = solve_ivp(lambda t, w: np.array(f(t, w)).ravel(), (0.0, 3.0), loop.w0, method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    assert sol.status == 0
    V = lambda t: float(lyap.terms(t, sol.sol(t))[5])  # noqa: E731
    for t in (0.2, 0.7, 1.5, 2.6):
        w = sol.sol(t)
        parts = _call(lyap.terms, t, w)
        assert parts[5][0] == pytest.approx(sum(p[0] for p in parts[:5]), rel=1e-12)
        assert parts[2][0] > 0 and parts[3][0] > 0 and parts[4][0] > 0  # ε, W̃, D̃ all active
        ad = float(lyap.Vdot(t, w))
        # Richardson-extrapolated central difference: error O(h^4) + interpolation noise
        c = lambda h: (V(t + h) - V(t - h)) / (2 * h)  # noqa: E731
        fd = (4 * c(5e-4) - c(1e-3)) / 3
        assert ad == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_consensus_part_is_identity_20() -> None:
    d = loads_design(SMOOTH)
    loop = build_closed_loop(d)
    lyap = lyapunov_terms(d, loop)
    rng = np.random.default_rng(7)
    h = np.asarray(d.graph.pinning, dtype=float)
    for _ in range(5):
        t, w = float(rng.uniform(0, 5)), rng.normal(size=loop.size)
        y, yd, z1, _ = (np.array(v).ravel() for v in loop.signals(t, w))
        ref = 0.5 * float(np.sum((z1 + h * yd[0]) * y))  # (20), m = 1, ϖ_i = h_i y^d
        assert float(lyap.terms(t, w)[0]) == pytest.approx(ref, rel=1e-12)
    assert float(lyap.terms(0.0, loop.w0)[2]) == pytest.approx(0.0, abs=1e-20)  # ᾱ(0) = α(0): ε(0) = 0


def test_no_uncertainty_no_disturbance_no_network_gives_minus_dhat() -> None:
    d = loads_design(CLEAN)
    loop = build_closed_loop(d, network=False)
    lyap = lyapunov_terms(d, loop)
    assert lyap.fits == () and lyap.blocks == ((1, 2), (2, 2), (3, 2))
    rng = np.random.default_rng(3)
    w = rng.normal(size=loop.size)
    D, Dt = _call(lyap.disturbance, 1.3, w)
    np.testing.assert_array_equal(D, 0)  # D = 0 and its total derivative 0
    want = []
    for lay in loop.layout:  # (9), (11): D̂^(ℓ−1) = η^{2ℓ} + k^{2ℓ} x^2, k = (6, 9)
        eta, x2 = w[lay.eta[2]], w[lay.x][1]
        want += [-(eta[0] + 6 * x2), -(eta[1] + 9 * x2)]
    np.testing.assert_allclose(Dt, want, rtol=1e-14)
    assert float(lyap.terms(1.3, w)[3]) == 0.0  # no network in the loop: no W̃ part
    # V_D with P of check_design (another route to (15)) is the same.
    P = {(o.agent, o.subsystem): o.check.P for o in check_design(d).observers}
    other = lyapunov_terms(d, loop, P=P)
    for k in P:
        np.testing.assert_allclose(other.P[k], lyap.P[k], rtol=1e-10, atol=1e-12)
    assert float(other.terms(1.3, w)[4]) == pytest.approx(float(lyap.terms(1.3, w)[4]), rel=1e-10)
    manual = sum(float(Dt[2 * b:2 * b + 2] @ P[k] @ Dt[2 * b:2 * b + 2]) for b, k in enumerate(lyap.blocks))
    assert float(lyap.terms(1.3, w)[4]) == pytest.approx(manual, rel=1e-12)


BASIS = """
name = "exact-basis"
[system]
agents = 2
order = 1
dim = 2
inputs = 2
model = "expressions"
F = {{ 1 = ["0", "0"] }}
G = {{ 1 = [["1", "0"], ["0", "1"]] }}
[graph]
adjacency = [[0, 1], [1, 0]]
pinning = [1, 0]
[leader]
output = ["0", "0"]
[controller]
k = 1.0
C = [2]
[network]
subsystems = [1]
centers = [-1.0, 0.0, 1.0]
width = 1.5
learning_gain = [4.0, 8.0]
leakage = 1.0
[[agents]]
initial_state = [0, 0]
uncertainty = {{ 1 = ["{f0}", "{f1}"] }}
[[agents]]
initial_state = [0, 0]
"""


def test_weight_fit_recovers_an_exact_basis_combination() -> None:
    # Δf_l = Γ_l⁻¹ Σ_j c_lj Φ̄_j(Z), Φ̄_j = exp(-|Z - c_j 1|²/μ²), Z = x^1 (2-D), by hand.
    c = np.array([[0.7, -1.2, 2.5], [-0.4, 0.9, 1.1]])
    gam, centres = (4.0, 8.0), (-1.0, 0.0, 1.0)
    phi = [f"exp(-((x1[0] - ({s}))**2 + (x1[1] - ({s}))**2)/2.25)" for s in centres]
    f = [f"({' + '.join(f'({c[l, j]})*{phi[j]}' for j in range(3))})/{gam[l]}" for l in range(2)]
    d = loads_design(BASIS.format(f0=f[0], f1=f[1]))
    fit = fit_optimal_weights(d, d.agents[0], 1)
    np.testing.assert_allclose(fit.W, c.ravel(), rtol=0, atol=1e-8)  # layout [W_1; W_2]
    assert fit.residual < 1e-10 and fit.box == (-1.0, 1.0) and fit.samples == 64**2
    # Δf linear, as in Section IV: not in the span; the residual is the fit's max error.
    d_lin = loads_design(BASIS.format(f0="0.5*x1[0]", f1="0"))
    lin = fit_optimal_weights(d_lin, d_lin.agents[0], 1)
    assert lin.residual > 1e-3 and lin.rms <= lin.residual


def _fake() -> LyapunovFunctions:
    """A LyapunovFunctions whose V and V̇ are tabulated in w: w = [V_part; V̇]."""
    t, w = ca.MX.sym("t"), ca.MX.sym("w", 2)
    parts = [w[0] / 5] * 5
    terms = ca.Function("mascot_fake_terms", [t, w], [*parts, w[0]], ["t", "w"], list(TERM_NAMES))
    vdot = ca.Function("mascot_fake_vdot", [t, w], [w[1]])
    dist = ca.Function("mascot_fake_disturbance", [t, w], [ca.MX(0, 1), ca.MX(0, 1)])
    return LyapunovFunctions(terms, vdot, dist, 2, (), (), {})


def test_audit_on_hand_made_violations() -> None:
    t = np.arange(11) / 10
    V = np.full(11, 1.0)
    Vdot = np.full(11, -2.0)
    Vdot[[2, 3, 10]] = [0.0, 0.5, 5.0]  # κ = 2, M = 1: bound −2·1 + 1 = −1
    a = audit(_fake(), t, np.c_[V, Vdot], 2.0, 4.0, 1.0, M_rigorous=1.0)
    pr, rg = a.check("printed"), a.check("rigorous")
    np.testing.assert_allclose(pr.bound, -1.0)
    np.testing.assert_array_equal(np.flatnonzero(pr.exceeds), [2, 3, 10])
    assert pr.fraction == pytest.approx(3 / 11) and pr.intervals == ((0.2, 0.3), (1.0, 1.0))
    assert pr.M_required == pytest.approx(7.0) and not pr.holds and pr.M_known
    assert rg.M_required == pytest.approx(9.0)  # max(V̇ + 4V)
    assert rg.intervals == ((0.0, 1.0),)  # bound −3: every sample (V̇ = −2 > −3)
    np.testing.assert_allclose(a.components["V_D"], 0.2)
    assert a.notes == ()
    # M unknown: bound −κV and a note; κ ≤ 0 noted; the rigorous check skipped.
    b = audit_values(t, V, Vdot, -1.0, None, None)
    assert len(b.checks) == 1 and b.M is None and not b.checks[0].M_known
    np.testing.assert_array_equal(b.checks[0].exceeds, Vdot > 1.0)
    assert any("≤ 0: (77) then claims no decay" in n for n in b.notes)
    # the rigorous rate is checked against its own M (M_rigorous), never the printed M
    d = audit_values(t, V, Vdot, 2.0, 4.0, 1.0, M_rigorous=None)
    assert d.check("printed").M_known and not d.check("rigorous").M_known and d.check("rigorous").M == 0.0
    assert any("M of the rigorous rate is unknown" in n for n in d.notes)
    e = audit_values(t, V, Vdot, 2.0, 4.0, None, M_rigorous=3.0)
    assert not e.check("printed").M_known and e.check("rigorous").M == 3.0
    # non-finite samples are violations
    Vn = V.copy()
    Vn[5] = np.nan
    c = audit_values(t, Vn, Vdot, 2.0, None, 10.0)
    assert c.checks[0].intervals == ((0.5, 0.5),) and c.checks[0].M_required == pytest.approx(7.0)
    assert violation_intervals(t, np.zeros(11, bool)) == ()
    with pytest.raises(ValueError):
        audit(_fake(), t, np.c_[V, Vdot, V], 2.0, None, None)
