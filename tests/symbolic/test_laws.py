"""Tests of the agent controller (mascot.symbolic.agent / laws / consensus / rbf / hodo).

The reference is an independent numpy transcription, written here from the paper
(Jin et al., IEEE Access 11 (2023)), of (16) z¹, ϖ = h y^d, (17)-(18) z^q, (19) the DSC
filter, (36) α¹, (45) α², (54) α^q, (63) u with the right inverse G^{nT}(G^nG^{nT})^{-1}
and ᾱ̇^{n-1}, (37)/(46)/(55)/(64) the update laws, the HODO (9)-(12) (with (10) read as
"+ D̂^{(ℓ)}", the standard HODO that gives (14)) and the Gaussian basis of (4)/(6). It
calls none of the modules under test: F^q and G^q of each design are typed in again
below by hand from the TOML text. Only the ξ layout (an API) is taken from the code.
"""

from __future__ import annotations

import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.design.loader import load_design, loads_design
from mascot.symbolic.agent import controller_function

# n = 3, m = 2, s = 3, r = 3: observer on q = 2, 3; network on q = 1, 3; weighted graph,
# agents 1 and 3 pinned; agent 3 overrides a parameter.
DESIGN3 = """
name = "laws-n3"
[system]
agents = 3
order = 3
dim = 2
inputs = 3
model = "expressions"
parameters = { a = 0.8, b = 1.5 }
[system.F]
1 = ["a*sin(x1[0]) + x1[1]", "x1[0]*x1[1]"]
2 = ["x1[0]*x2[1]", "cos(x2[0]) - x1[1]"]
3 = ["x3[0]*x2[1] - x1[0]", "b*sin(x3[1])"]
[system.G]
1 = [["2", "0.5"], ["-0.3", "1.5 + 0.1*cos(x1[0])"]]
2 = [["1 + 0.2*x1[0]**2", "0.4"], ["0.1", "2"]]
3 = [["1 + 0.1*x3[0]**2", "0.2", "0.5"], ["0.3", "1.2", "-0.4*x2[1]"]]
[graph]
adjacency = [[0, 0.7, 1.3], [0.7, 0, 0.4], [1.3, 0.4, 0]]
pinning = [0.9, 0, 1.6]
[leader]
output = ["sin(t)", "0.5*cos(2*t)"]
[controller]
k = 1.0
C = [[[3, 0.5], [0.5, 2]], [[4, -0.3], [-0.3, 5]], [[6, 1], [1, 3]]]
filter_time_constants = [[[0.05, 0.01], [0.01, 0.08]], [0.03, 0.04]]
g_bounds = [50, 50, 50]
[observer]
order = 3
subsystems = [2, 3]
gains = [[[[5, 1], [0.5, 4]], 7, [2, 3]], [[[6, 0], [1, 6]], [[9, 0.2], [0.1, 8]], 4]]
[network]
subsystems = [1, 3]
centers = { low = -1.0, high = 1.0, count = 3 }
width = 1.5
learning_gain = { 1 = [[2, 0.3], [0.3, 1]], 3 = [0.5, 2] }
leakage = { 1 = 0.5, 3 = 0.8 }
[[agents]]
initial_state = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
[[agents]]
initial_state = [0, 0, 0, 0, 0, 0]
[[agents]]
initial_state = [1, 1, 1, 1, 1, 1]
parameters = { a = 1.1 }
"""


def F3(q, x, p):
    x1, x2, x3 = x
    return {1: np.array([p["a"] * np.sin(x1[0]) + x1[1], x1[0] * x1[1]]),
            2: np.array([x1[0] * x2[1], np.cos(x2[0]) - x1[1]]),
            3: np.array([x3[0] * x2[1] - x1[0], p["b"] * np.sin(x3[1])])}[q]


def G3(q, x, p):
    x1, x2, x3 = x
    return {1: np.array([[2, 0.5], [-0.3, 1.5 + 0.1 * np.cos(x1[0])]]),
            2: np.array([[1 + 0.2 * x1[0] ** 2, 0.4], [0.1, 2]]),
            3: np.array([[1 + 0.1 * x3[0] ** 2, 0.2, 0.5], [0.3, 1.2, -0.4 * x2[1]]])}[q]


# n = 4, m = 1, s = 2, r = 2: exercises (54) (q = 3), an observer on q = 1 and on q = n.
DESIGN4 = """
name = "laws-n4"
[system]
agents = 2
order = 4
dim = 1
inputs = 2
model = "expressions"
parameters = { c = 0.6 }
[system.F]
1 = ["c*x1[0]"]
2 = ["sin(x2[0])*x1[0]"]
3 = ["x3[0]*x3[0] - x2[0]"]
4 = ["cos(x4[0]) + x1[0]*x3[0]"]
[system.G]
1 = [["1.5"]]
2 = [["2 + sin(x1[0])"]]
3 = [["1.2 + 0.1*x3[0]**2"]]
4 = [["1 + 0.2*x4[0]**2", "0.7"]]
[graph]
adjacency = [[0, 1.5], [1.5, 0]]
pinning = [0.7, 0]
[leader]
output = ["cos(t)"]
[controller]
k = 1.0
C = [2, 3, 4, 5]
filter_time_constants = [0.05, 0.04, 0.03]
g_bounds = [5, 10, 10, 10]
[observer]
order = 2
subsystems = [1, 4]
gains = [[3, 2], [5, 6]]
[network]
subsystems = [2, 4]
centers = [-2.0, 0.0, 2.0, 3.0]
width = 0.8
learning_gain = 3.0
leakage = 0.4
[[agents]]
initial_state = [0, 0, 0, 0]
[[agents]]
initial_state = [1, 0, 0, 0]
"""


def F4(q, x, p):
    x1, x2, x3, x4 = (v[0] for v in x)
    return np.array([{1: p["c"] * x1, 2: np.sin(x2) * x1, 3: x3 * x3 - x2, 4: np.cos(x4) + x1 * x3}[q]])


def G4(q, x, p):
    x1, x2, x3, x4 = (v[0] for v in x)
    return {1: np.array([[1.5]]), 2: np.array([[2 + np.sin(x1)]]), 3: np.array([[1.2 + 0.1 * x3**2]]),
            4: np.array([[1 + 0.2 * x4**2, 0.7]])}[q]


# n = 1, m = 2, s = 2: the documented first-order control.
DESIGN1 = """
name = "laws-n1"
[system]
agents = 2
order = 1
dim = 2
inputs = 2
model = "expressions"
[system.F]
1 = ["x1[1]", "-sin(x1[0])"]
[system.G]
1 = [["1", "0.3"], ["0.2", "2"]]
[graph]
adjacency = [[0, 2.0], [2.0, 0]]
pinning = [1.2, 0.3]
[leader]
output = ["1", "t"]
[controller]
k = 1.0
C = 2.5
[observer]
order = 2
subsystems = [1]
gains = [[4, 3]]
[network]
subsystems = [1]
centers = [-1.0, 1.0]
width = 1.0
learning_gain = 2.0
leakage = 0.1
[[agents]]
initial_state = [0, 0]
[[agents]]
initial_state = [1, 0]
"""


def F1(q, x, p):
    return np.array([x[0][1], -np.sin(x[0][0])])


def G1(q, x, p):
    return np.array([[1, 0.3], [0.2, 2]])


def F2(q, x, p):
    # Section IV: F^1 = 0, F^2 = [θ'ψ'(Iθ-Iψ)/Iφ, φ'ψ'(Iψ-Iφ)/Iθ, θ'φ'(Iφ-Iθ)/Iψ].
    if q == 1:
        return np.zeros(3)
    w = x[1]
    Ix, Iy, Iz = p["I_phi"], p["I_theta"], p["I_psi"]
    return np.array([w[1] * w[2] * (Iy - Iz) / Ix, w[0] * w[2] * (Iz - Ix) / Iy, w[1] * w[0] * (Ix - Iy) / Iz])


def G2(q, x, p):
    # Section IV: G^1 = I, G^2 = diag(l/Iφ, l/Iθ, l/Iψ).
    if q == 1:
        return np.eye(3)
    return np.diag([p["arm"] / p["I_phi"], p["arm"] / p["I_theta"], p["arm"] / p["I_psi"]])


def reference(d, F, G, i, x, xn, yd, xi, lay, variant, observer, network):
    """u and ξ̇ of agent i from the paper's equations, in numpy."""
    n, m, N = d.system.order, d.system.dim, d.system.agents
    ag = d.agents[i - 1]
    p = ag.parameters
    xs = [x[q * m:(q + 1) * m] for q in range(n)]
    Fq = {q: F(q, xs, p) for q in range(1, n + 1)}
    Gq = {q: G(q, xs, p) for q in range(1, n + 1)}
    inv = np.linalg.inv
    a = d.graph.adjacency[i - 1]
    h = d.graph.pinning[i - 1]
    nbrs = [j for j in range(N) if a[j] > 0]
    z1 = sum((a[j] * (xs[0] - xn[k * m:(k + 1) * m]) for k, j in enumerate(nbrs)), np.zeros(m))  # (16)
    if h > 0:
        z1 = z1 + h * (xs[0] - yd)
    ze = z1 + h * yd if (variant == "as-printed" and h > 0) else z1  # ζ = z¹ + ϖ or z¹
    NN, phib, W = {}, {}, {}
    if network and ag.network:
        net = ag.network
        for q in net.subsystems:
            phib[q] = np.exp(-((xs[q - 1][None, :] - net.centers[:, None]) ** 2).sum(axis=1) / net.width**2)
            W[q] = xi[lay.W[q]].reshape(m, -1)  # row l = W_l
            NN[q] = inv(net.learning_gain[q]) @ (W[q] @ phib[q])  # Γ⁻¹(W ⊙_m Φ)
    Dh = {}
    if observer and ag.observer:
        for q in ag.observer.subsystems:
            eta = xi[lay.eta[q]].reshape(-1, m)
            Dh[q] = [eta[l] + k @ xs[q - 1] for l, k in enumerate(ag.observer.gains[q])]  # (9), (11)
    nn = lambda q: NN.get(q, np.zeros(m))  # noqa: E731
    dh = lambda q: Dh[q][0] if q in Dh else np.zeros(m)  # noqa: E731
    C, Ups = ag.C, ag.Upsilon
    abar = {q: xi[lay.alpha_bar[q]] for q in range(1, n)}
    z, al = {1: z1}, {}
    if n == 1:
        Gn = Gq[1]
        u = -Gn.T @ inv(Gn @ Gn.T) @ (C[0] @ ze + Fq[1] + nn(1) + dh(1))
    else:
        for q in range(1, n):
            if q == 1:
                al[1] = -inv(Gq[1]) @ (C[0] @ ze + Fq[1] + nn(1) + dh(1))  # (36)
            else:
                z[q] = xs[q - 1] - abar[q - 1]  # (17)
                e = ze if q == 2 else z[q - 1]  # (45) / (54)
                al[q] = -inv(Gq[q]) @ (C[q - 1] @ z[q] + Gq[q - 1].T @ e + Fq[q] + nn(q) + dh(q))
        z[n] = xs[n - 1] - abar[n - 1]  # (18)
        abd = inv(Ups[n - 2]) @ (al[n - 1] - abar[n - 1])  # (19)
        e = z1 if n == 2 else z[n - 1]  # (63) as printed
        Gn = Gq[n]
        u = -Gn.T @ inv(Gn @ Gn.T) @ (C[n - 1] @ z[n] + Gq[n - 1].T @ e + Fq[n] + nn(n) - abd + dh(n))  # (63)
    dxi = np.full(lay.size, np.nan)
    for q, D in Dh.items():
        drive = u if q == n else xs[q]
        f = Fq[q] + Gq[q] @ drive + nn(q)
        ks = ag.observer.gains[q]
        rows = [-k @ (f + D[0]) + (D[l + 1] if l + 1 < len(ks) else 0) for l, k in enumerate(ks)]  # (10), (12)
        dxi[lay.eta[q]] = np.concatenate(rows)
    for q in NN:
        e = ze if q == 1 else z[q]
        rate = inv(ag.network.learning_gain[q]) @ (np.outer(e, phib[q]) - ag.network.leakage[q] * W[q])
        dxi[lay.W[q]] = rate.ravel()  # (37), (46), (55), (64)
    for q in range(1, n):
        dxi[lay.alpha_bar[q]] = inv(Ups[q - 1]) @ (al[q] - abar[q])  # (19)
    return u, dxi


CASES = [(DESIGN3, F3, G3), (DESIGN4, F4, G4), (DESIGN1, F1, G1), (None, F2, G2)]
IDS = ["n3-m2-s3-r3", "n4-m1-s2-r2", "n1-m2", "paper-n2"]


@pytest.fixture(scope="module", params=range(len(CASES)), ids=IDS)
def case(request):
    text, F, G = CASES[request.param]
    return (load_design() if text is None else loads_design(text)), F, G


@pytest.mark.parametrize("variant", ["as-printed", "tracking"])
@pytest.mark.parametrize("observer,network", [(True, True), (False, True), (True, False), (False, False)])
def test_controller_matches_numpy_transcription(case, variant, observer, network) -> None:
    d, F, G = case
    m, n, s = d.system.dim, d.system.order, d.system.inputs
    rng = np.random.default_rng(hash((variant, observer, network)) % 2**32)
    for ag in d.agents:
        c = controller_function(d, ag, variant=variant, observer=observer, network=network)
        lay = c.layout
        has_obs, has_net = observer and ag.observer is not None, network and ag.network is not None
        r, iota = (ag.observer.order if ag.observer else 0), (ag.network.rules if ag.network else 0)
        assert set(lay.eta) == (set(ag.observer.subsystems) if has_obs else set())
        assert set(lay.W) == (set(ag.network.subsystems) if has_net else set())
        assert all(sl.stop - sl.start == m * r for sl in lay.eta.values())
        assert all(sl.stop - sl.start == m * iota for sl in lay.W.values())
        assert sorted(lay.alpha_bar) == list(range(1, n))
        assert lay.size == len(lay.eta) * m * r + len(lay.W) * m * iota + (n - 1) * m
        f = c.function
        assert f.name().startswith("mascot_")
        assert f.name_in() == (["x", "xn", "yd", "xi"] if c.pinned else ["x", "xn", "xi"])
        assert f.name_out() == ["u", "dxi"]
        assert f.size1_out(0) == s and f.size1_in(1) == m * len(c.neighbours)
        for _ in range(3):
            x = rng.normal(scale=0.7, size=n * m)
            xn = rng.normal(scale=0.7, size=m * len(c.neighbours))
            yd = rng.normal(size=m)
            xi = rng.normal(scale=0.5, size=lay.size)
            args = dict(x=x, xn=xn, xi=xi, **({"yd": yd} if c.pinned else {}))
            out = f(**args)
            u_ref, dxi_ref = reference(d, F, G, ag.index, x, xn, yd, xi, lay, variant, observer, network)
            u, dxi = np.array(out["u"]).ravel(), np.array(out["dxi"]).ravel()
            np.testing.assert_allclose(u, u_ref, rtol=1e-9, atol=1e-9 * (1 + np.abs(u_ref).max(initial=0)))
            np.testing.assert_allclose(dxi, dxi_ref, rtol=1e-9, atol=1e-9 * (1 + np.abs(dxi_ref).max(initial=0)))


@pytest.mark.parametrize("variant", ["as-printed", "tracking"])
def test_initial_internal_state(case, variant) -> None:
    # Documented: η^{qℓ}(0) = -k^{qℓ} x^q(0) (so D̂(0) = 0), Ŵ(0) = 0, ᾱ^q(0) = α^q(0) (19),
    # hence the reference filter rates Υ⁻¹(α - ᾱ) vanish at ξ(0).
    d, F, G = case
    m, n = d.system.dim, d.system.order
    rng = np.random.default_rng(5)
    for ag in d.agents:
        c = controller_function(d, ag, variant=variant)
        x = rng.normal(scale=0.7, size=n * m)
        xn, yd = rng.normal(size=m * len(c.neighbours)), rng.normal(size=m)
        xi0 = np.array(c.init(**dict(x=x, xn=xn, **({"yd": yd} if c.pinned else {})))["xi0"]).ravel()
        for q, sl in c.layout.eta.items():
            want = np.concatenate([-k @ x[(q - 1) * m:q * m] for k in ag.observer.gains[q]])
            np.testing.assert_allclose(xi0[sl], want, rtol=1e-14, atol=1e-14)
        for sl in c.layout.W.values():
            assert np.all(xi0[sl] == 0)
        _, dxi = reference(d, F, G, ag.index, x, xn, yd, xi0, c.layout, variant, True, True)
        for q, sl in c.layout.alpha_bar.items():
            np.testing.assert_allclose(dxi[sl], 0, atol=1e-10 * (1 + np.abs(xi0[sl]).max()))


def test_identical_agents_share_one_function() -> None:
    # DESIGN4: different weights pattern? Both agents have one neighbour with a = 1.5 but
    # h_1 = 0.7 > 0 = h_2: two Functions. The paper example: agents 2 and 4 (one neighbour,
    # a = 1, unpinned) are identical, agents 1 and 3 are not.
    d = loads_design(DESIGN4)
    f1, f2 = (controller_function(d, a, variant="tracking").function for a in d.agents)
    assert f1 is not f2
    p = load_design()
    fs = [controller_function(p, a, variant="as-printed").function for a in p.agents]
    assert fs[1] is fs[3] and len({id(f) for f in fs}) == 3
    # A parameter override makes agent 3 of DESIGN3 differ even with equal gains.
    d3 = loads_design(DESIGN3)
    assert d3.agents[2].parameters["a"] == 1.1


def test_unknown_variant_is_a_design_error() -> None:
    d = load_design()
    with pytest.raises(DesignError) as err:
        controller_function(d, d.agents[0], variant="verbatim")
    assert err.value.key == "controller.variant"
    assert "as-printed" in str(err.value) and "tracking" in str(err.value)
