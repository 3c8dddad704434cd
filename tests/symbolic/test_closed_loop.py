"""Tests of mascot.symbolic.closed_loop (with plant.py and the shared agent controllers).

References: the layout and sizes counted by hand from the paper's Section IV example
(N = 4, n = 2, m = 3, r = 2, ι = 7); a plain-numpy reassembly of the network from the
per-agent Functions and the hand-typed y^d of Section IV; the exact HODO error dynamics
(14) (with D^{(r)} = 0 the error decays like exp(K t)); and two equilibria derived by hand
in the comments from (16), (19), (36), (63) (Jin et al., IEEE Access 11 (2023)).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mascot.kernel.errors import DesignError
from mascot.design.loader import default_design_text, load_design, loads_design
from mascot.symbolic.agent import controller_function
from mascot.symbolic.closed_loop import build_closed_loop
from mascot.symbolic.plant import plant_function


def _simulate(cl, t_final: float, rtol: float = 1e-10, atol: float = 1e-12):
    f = cl.rhs.expand()  # SX: faster to call from scipy
    sol = solve_ivp(lambda t, w: np.array(f(t, w)).ravel(), (0.0, t_final), cl.w0, method="DOP853",
                    rtol=rtol, atol=atol)
    assert sol.status == 0, sol.message
    return sol.t[-1], sol.y[:, -1]


def test_paper_example_sizes_and_finite_rhs() -> None:
    d = load_design()
    cl = build_closed_loop(d)
    # Hand count per agent: x 2·3 = 6, η^2 3·2 = 6, Ŵ^2 3·7 = 21, ᾱ^1 3: 36; N = 4: 144.
    assert cl.size == 144 and cl.w0.shape == (144,) and cl.rhs.size1_in(1) == 144
    assert cl.variant == "as-printed" and cl.observer and cl.network
    at = 0
    for i, lay in enumerate(cl.layout):
        assert lay.x == slice(at, at + 6)
        assert lay.eta == {2: slice(at + 6, at + 12)}
        assert lay.W == {2: slice(at + 12, at + 33)}
        assert lay.alpha_bar == {1: slice(at + 33, at + 36)}
        np.testing.assert_array_equal(cl.w0[lay.x], d.agents[i].initial_state)
        np.testing.assert_array_equal(cl.w0[lay.W[2]], 0)  # Ŵ(0) = 0 (paper)
        # η(0) = -k x^2(0) with k^{21} = 100 I (Table 1); x^2(0) = 0, so η(0) = 0.
        np.testing.assert_array_equal(cl.w0[lay.eta[2]], -100 * np.tile(d.agents[i].initial_state[3:], 2))
        at += 36
    dw = np.array(cl.rhs(0.0, cl.w0)).ravel()
    assert dw.shape == (144,) and np.all(np.isfinite(dw))
    for lay in cl.layout:  # ᾱ(0) = α(0): the filter starts at rest (19)
        np.testing.assert_allclose(dw[lay.alpha_bar[1]], 0, atol=1e-9)
    y, yd, z1, u = (np.array(v).ravel() for v in cl.signals(0.0, cl.w0))
    assert (y.size, yd.size, z1.size, u.size) == (12, 3, 12, 12)
    assert cl.rhs.name().startswith("mascot_") and cl.signals.name().startswith("mascot_")
    # Switches: no η, no Ŵ: 6 + 3 per agent.
    assert build_closed_loop(d, observer=False, network=False).size == 4 * 9
    assert build_closed_loop(d, observer=False).size == 4 * 30


def test_identical_agents_share_one_controller_function() -> None:
    # The paper's agents 1..4 have degrees 2, 1, 2, 1: on a 4-ring every agent has two
    # unit-weight neighbours, so agents with the same h_i are identical.
    text = re.sub(r"adjacency = \[\[.*?\]\]", "adjacency = [[0,1,0,1],[1,0,1,0],[0,1,0,1],[1,0,1,0]]",
                  default_design_text(), flags=re.S)
    ring = loads_design(re.sub(r"pinning = \[.*?\]", "pinning = [1, 0, 1, 0]", text))
    fs = [controller_function(ring, a, variant="as-printed").function for a in ring.agents]
    assert fs[0] is fs[2] and fs[1] is fs[3] and fs[0] is not fs[1]
    all_pinned = loads_design(re.sub(r"pinning = \[.*?\]", "pinning = [1, 1, 1, 1]", text))
    assert len({id(controller_function(all_pinned, a, variant="tracking").function)
                for a in all_pinned.agents}) == 1
    assert build_closed_loop(all_pinned).size == 144


def test_unknown_variant() -> None:
    with pytest.raises(DesignError) as err:
        build_closed_loop(load_design(), "exact")
    assert err.value.key == "controller.variant" and "as-printed, tracking" in str(err.value)


def _paper_yd(t: float) -> np.ndarray:
    # Section IV: y^d = [sin(0.4t + π), cos(0.3t + 0.5π), sin(0.5t + 0.6π)].
    return np.array([np.sin(0.4 * t + np.pi), np.cos(0.3 * t + 0.5 * np.pi), np.sin(0.5 * t + 0.6 * np.pi)])


@pytest.mark.parametrize("variant", ["as-printed", "tracking"])
def test_rhs_equals_numpy_reassembly(variant: str) -> None:
    d = load_design()
    cl = build_closed_loop(d, variant)
    A, h, m = d.graph.adjacency, d.graph.pinning, 3
    rng = np.random.default_rng(11)
    for _ in range(3):
        t, w = float(rng.uniform(0, 10)), rng.normal(size=cl.size)
        yd = _paper_yd(t)
        X1 = [w[lay.x][:m] for lay in cl.layout]
        dw, us, z1 = np.full(cl.size, np.nan), [], []
        for i, (ag, lay) in enumerate(zip(d.agents, cl.layout)):
            c = controller_function(d, ag, variant=variant)
            nb = [j for j in range(4) if A[i, j] > 0]
            assert c.neighbours == tuple(j + 1 for j in nb)
            x, xi = w[lay.x], w[lay.x.stop:lay.x.stop + c.layout.size]
            args = dict(x=x, xn=np.concatenate([X1[j] for j in nb]), xi=xi, **({"yd": yd} if h[i] > 0 else {}))
            out = c.function(**args)
            u = np.array(out["u"]).ravel()
            dw[lay.x] = np.array(plant_function(d, ag)(t, x, u)).ravel()
            dw[lay.x.stop:lay.x.stop + c.layout.size] = np.array(out["dxi"]).ravel()
            us.append(u)
            z1.append(sum(A[i, j] * (X1[i] - X1[j]) for j in nb) + h[i] * (X1[i] - yd))  # (16)
        got = np.array(cl.rhs(t, w)).ravel()
        np.testing.assert_allclose(got, dw, rtol=1e-12, atol=1e-9)
        y_s, yd_s, z1_s, u_s = (np.array(v).ravel() for v in cl.signals(t, w))
        np.testing.assert_allclose(y_s, np.concatenate(X1), rtol=0, atol=0)
        np.testing.assert_allclose(yd_s, yd, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(z1_s, np.concatenate(z1), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(u_s, np.concatenate(us), rtol=1e-12, atol=1e-9)


def test_plant_of_the_paper_example() -> None:
    # (1) with Section IV: x1' = x2, x2' = F2 + G2 u + 0.1 i x2 + d_i(t); agent 1, d = 2 sin t + 15, ...
    d = load_design()
    p = d.agents[0].parameters
    rng = np.random.default_rng(2)
    x, u, t = rng.normal(size=6), rng.normal(size=3), 0.7
    w = x[3:]
    Ix, Iy, Iz, l = p["I_phi"], p["I_theta"], p["I_psi"], p["arm"]
    F2 = np.array([w[1] * w[2] * (Iy - Iz) / Ix, w[0] * w[2] * (Iz - Ix) / Iy, w[1] * w[0] * (Ix - Iy) / Iz])
    dist = np.array([2 * np.sin(t) + 15, 2 * np.cos(t) + 15, 2 * np.cos(2 * t) + 15])
    want = np.concatenate([w, F2 + np.array([l / Ix, l / Iy, l / Iz]) * u + 0.1 * w + dist])
    f = plant_function(d, d.agents[0])
    assert f.name_in() == ["t", "x", "u"] and f.name_out() == ["xdot"]
    np.testing.assert_allclose(np.array(f(t, x, u)).ravel(), want, rtol=1e-13)


OBSERVER_DESIGN = """
name = "hodo-polynomial-disturbance"
[system]
agents = 2
order = {n}
dim = 1
model = "expressions"
[system.F]
{F}
[system.G]
{G}
[graph]
adjacency = [[0, 1], [1, 0]]
pinning = [1, 0]
[leader]
output = ["0.5*sin(t)"]
[controller]
k = 1.0
C = {C}
{ups}
[observer]
order = 3
subsystems = [{n}]
gains = [[9, 27, 27]]    # K of (14) has characteristic polynomial (s + 3)^3
[[agents]]
initial_state = {x0a}
disturbance = {{ {n} = ["0.5 + 0.2*t + 0.1*t**2"] }}
[[agents]]
initial_state = {x0b}
disturbance = {{ {n} = ["-0.3 + 0.4*t - 0.05*t**2"] }}
"""


@pytest.mark.parametrize("n", [1, 2])
def test_observer_recovers_a_polynomial_disturbance(n: int) -> None:
    # No network and Δf = 0, so D = d; with r = 3 and d quadratic, D^(3) = 0 and (14) is
    # dD̃/dt = K D̃ exactly: D̂^(ℓ) -> d^(ℓ) like t² e^{-3t} (about 1e-8 at t = 8).
    if n == 1:
        text = OBSERVER_DESIGN.format(n=1, F='1 = ["-x1[0]"]', G='1 = [["1"]]', C="2", ups="",
                                      x0a="[0.5]", x0b="[-0.5]")
    else:
        text = OBSERVER_DESIGN.format(n=2, F='1 = ["0"]\n2 = ["-x1[0] - x2[0]"]', G='1 = [["1"]]\n2 = [["1"]]',
                                      C="[2, 4]", ups="filter_time_constants = [0.05]",
                                      x0a="[0.5, 0]", x0b="[-0.5, 0]")
    cl = build_closed_loop(loads_design(text), "tracking", network=False)
    t, w = _simulate(cl, 8.0, rtol=1e-11)
    truth = [np.array([0.5 + 0.2 * t + 0.1 * t**2, 0.2 + 0.2 * t, 0.2]),
             np.array([-0.3 + 0.4 * t - 0.05 * t**2, 0.4 - 0.1 * t, -0.1])]
    for lay, D in zip(cl.layout, truth):
        d_hat = w[lay.eta[n]] + np.array([9.0, 27.0, 27.0]) * w[lay.x][n - 1]  # (9), (11)
        np.testing.assert_allclose(d_hat, D, rtol=0, atol=1e-6)


CONSENSUS_DESIGN = """
name = "constant-leader"
[system]
agents = 3
order = 2
dim = 2
model = "expressions"
[system.F]
1 = ["0", "0"]
2 = ["-x2[0] + 0.5*sin(x1[1])", "0.2*x1[0]*x2[1]"]
[system.G]
1 = [["1", "0.2"], ["0", "1"]]
2 = [["2", "0.5"], ["0.3", "1.5"]]
[graph]
adjacency = [[0, 2, 0], [2, 0, 1], [0, 1, 0]]
pinning = [2, 0, 0]
[leader]
output = ["1", "-0.5"]
[controller]
k = 1.0
C = [8, 15]
filter_time_constants = [0.05]
[observer]
order = 2
subsystems = [2]
gains = [[6, 9]]
[network]
subsystems = [2]
centers = { low = -3.0, high = 3.0, count = 7 }
width = 1.0
learning_gain = 1.0
leakage = 2.0
[[agents]]
initial_state = [0, 0, 0, 0]
[[agents]]
initial_state = [0.5, 1, 0, 0]
[[agents]]
initial_state = [-1, 0.5, 0, 0]
"""


def test_tracking_variant_reaches_exact_consensus_on_a_constant_leader() -> None:
    # Zero Δf and d. Equilibrium of the tracking variant (hand): Ŵ = 0, D̂ = 0, x² = 0,
    # ᾱ¹ = α¹ = -(G¹)⁻¹C¹z¹ and x² = ᾱ¹ + z², ẋ¹ = G¹x² = 0 give z¹ = 0, i.e. x_i¹ = y^d.
    cl = build_closed_loop(loads_design(CONSENSUS_DESIGN), "tracking")
    t, w = _simulate(cl, 8.0)
    y, yd, z1, _ = (np.array(v).ravel() for v in cl.signals(t, w))
    np.testing.assert_allclose(yd, [1.0, -0.5])
    assert np.abs(z1).max() < 1e-6 and np.abs(y - np.tile(yd, 3)).max() < 1e-6


def test_as_printed_variant_does_not_track_a_constant_leader() -> None:
    # The as-printed laws with n = 2 (hand): at rest x² = 0, ᾱ¹ = α¹ = -(G¹)⁻¹C¹ζ_i with
    # ζ_i = z_i¹ + ϖ_i = (L̃X)_i (Lemma 4), so z² = (G¹)⁻¹C¹ζ; ẋ² = 0 and (63) (which couples
    # G^{1T}z¹ = G^{1T}(ζ - ϖ)) give C²z² + G^{1T}(ζ - ϖ) = 0, i.e. ζ_i = M ϖ_i with
    # M = (C²(G¹)⁻¹C¹ + G^{1T})⁻¹G^{1T}. Then L̃X = (I ⊗ M)ϖ, and since L̃ 1 = H 1, every
    # agent rests at X_i = M y^d, not at y^d (for Table 1, M = I/20001: practically 0).
    cl = build_closed_loop(loads_design(CONSENSUS_DESIGN), "as-printed")
    t, w = _simulate(cl, 8.0)
    y, yd, _, _ = (np.array(v).ravel() for v in cl.signals(t, w))
    G1, C1, C2 = np.array([[1, 0.2], [0, 1]]), 8 * np.eye(2), 15 * np.eye(2)
    M = np.linalg.solve(C2 @ np.linalg.inv(G1) @ C1 + G1.T, G1.T)
    np.testing.assert_allclose(y, np.tile(M @ yd, 3), rtol=0, atol=1e-6)
    assert np.abs(y - np.tile(yd, 3)).max() > 0.9
