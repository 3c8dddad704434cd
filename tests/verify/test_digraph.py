"""Directed graphs (issue 30): the M-matrix lemma, the weighted V and its rate (docs/check.md §1b, §4f).

References: the 3-agent chain leader → 1 → 2 → 3 has L̃ = [[1, 0, 0], [−1, 1, 0], [0, −1, 1]], so
p = L̃⁻ᵀ1 solves p₃ = 1, p₂ − p₃ = 1, p₁ − p₂ = 1: p = (3, 2, 1), and Q = PL̃ + L̃ᵀP is worked out by
hand below; a first-order version of it has the rate of its comparison matrix in closed form (the
eigenvalues of a tridiagonal matrix with one diagonal value); V̇ ≤ −κV is then checked at random
states along the closed loop's own derivative (CasADi), independently of the comparison matrix.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mascot.design.loader import load_design, loads_design
from mascot.kernel.errors import DesignError
from mascot.verify.check import check_design
from mascot.verify.digraph import check_digraph
from _cli import run_mascot
from _paths import DESIGNS

CHAIN = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)  # a_21 = a_32 = 1: 1 → 2 → 3

FIRST_ORDER = """
name = "directed-chain3-first-order"
[system]
agents = 3
order = 1
dim = 1
model = "expressions"
F = {{ 1 = ["0"] }}
G = {{ 1 = [["1"]] }}
[graph]
directed = true
adjacency = {adjacency}
pinning = [1, 0, 0]
[leader]
output = ["0"]
[controller]
variant = "tracking"
k = 1.0
C = [{C}]
[agents_default]
initial_state = [0.3]
[simulation]
t_final = 5.0
step = 1e-3
"""


def test_the_chain_lemma_by_hand():
    """p = (3, 2, 1); PL̃ = [[3, 0, 0], [−2, 2, 0], [0, −1, 1]], so Q = [[6, −2, 0], [−2, 4, −1], [0, −1, 2]],
    Q1 = Ph + 1 = (4, 1, 1); L̃ is triangular with unit diagonal: every eigenvalue is 1; w = p ⊙ diag(L̃) = p."""
    dg = check_digraph(CHAIN, [1, 0, 0])
    assert np.allclose(dg.p, [3, 2, 1], rtol=0, atol=1e-14)
    assert np.allclose(dg.Q, [[6, -2, 0], [-2, 4, -1], [0, -1, 2]], rtol=0, atol=1e-13)
    assert np.allclose(dg.Q @ np.ones(3), [4, 1, 1])
    assert np.allclose(dg.eigenvalues, 1.0)
    assert np.allclose(dg.weights, [3, 2, 1])
    assert dg.holds and dg.m_matrix and dg.cholesky and dg.unreachable == ()


def test_random_digraphs_two_ways():
    """For seeded random digraphs with a spanning tree from the leader: the M-matrix property by the eigenvalues of
    L̃ and Q ≻ 0 by Cholesky agree with the closed form, Q is a Z-matrix and Q1 = Ph + 1 (the lemma's proof);
    cutting the leader off an agent's only path makes L̃ singular, and both checks say so."""
    rng = np.random.default_rng(30)
    for _ in range(40):
        N = int(rng.integers(3, 9))
        A = (rng.random((N, N)) < 0.3) * rng.uniform(0.2, 3.0, (N, N))
        np.fill_diagonal(A, 0.0)
        order = rng.permutation(N)
        for k in range(1, N):  # a spanning tree: each agent hears an earlier one
            A[order[k], order[rng.integers(0, k)]] = rng.uniform(0.2, 3.0)
        h = np.zeros(N)
        h[order[0]] = rng.uniform(0.5, 2.0)
        dg = check_digraph(A, h)
        assert dg.holds, (A, h)
        assert np.all(dg.eigenvalues.real > 0)
        off = dg.Q - np.diag(np.diag(dg.Q))
        assert np.all(off <= 1e-12)
        assert np.allclose(dg.Q @ np.ones(N), dg.p * h + 1.0)
    A = CHAIN.copy()
    A[2, 1] = 0.0  # agent 3 hears nobody and is not pinned
    dg = check_digraph(A, [1, 0, 0])
    assert not dg.m_matrix and not dg.holds and dg.unreachable == (3,)


def test_the_chain_rate_by_hand():
    """First order (n = 1), G = 1, y^d = 0, no observer: agent i's only entry is 2L̃_ii c with c = C − (1 + 1)/2 and
    L̃_ii = 1. T = L̃ᵀP has T_12 = −p₂ = −2, T_23 = −p₃ = −1, so the comparison matrix is
    [[2c, −2C/√6, 0], [−2C/√6, 2c, −C/√2], [0, −C/√2, 2c]], whose smallest eigenvalue is 2c − C√(4/6 + 1/2)."""
    for C in (4.0, 10.0, 40.0):
        d = loads_design(FIRST_ORDER.format(adjacency="[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", C=C))
        rep = check_design(d, region=False)
        assert rep.lemma4 is None and rep.kappa is None  # no printed κ for a digraph
        assert rep.kappa_rigorous == pytest.approx(2 * (C - 1) - C * math.sqrt(7 / 6), rel=1e-12)


def test_the_weighted_V_decays_at_the_rate():
    """Along the loop's own derivative (CasADi), V = ½Σ p_i |z_i¹|² (p from the graph by hand) and
    V̇ + κV ≤ 0 at 2000 random states of the first-order chain (M = 0: no signal enters it). The samples are
    sharp: the smallest −V̇/V they see is within 2 % of the exact decay rate of this V, C λ_min(Q, P) (for
    n = 1, V̇ = −C z¹ᵀPL̃z¹ = −(C/2) z¹ᵀQz¹; scipy's generalised eigenvalues), so a κ above it would fail here."""
    import scipy.linalg

    from mascot.symbolic.closed_loop import build_closed_loop
    from mascot.symbolic.lyapunov import lyapunov_terms

    d = loads_design(FIRST_ORDER.format(adjacency="[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", C=10.0))
    kappa = check_design(d, region=False).kappa_rigorous
    loop = build_closed_loop(d, None)
    lyap = lyapunov_terms(d, loop)
    rng = np.random.default_rng(4)
    worst = -np.inf
    for _ in range(2000):
        w = rng.uniform(-5, 5, loop.size)
        x = np.array([w[lay.x.start] for lay in loop.layout])
        z = np.array([x[0], x[1] - x[0], x[2] - x[1]])  # (16) with y^d = 0: z₁ = h₁x₁, z_i = x_i − x_{i−1}
        V = float(lyap.terms(0.0, w)[5])
        assert V == pytest.approx(0.5 * (3 * z[0] ** 2 + 2 * z[1] ** 2 + z[2] ** 2), rel=1e-12)
        worst = max(worst, (float(lyap.Vdot(0.0, w)) + kappa * V) / max(V, 1e-12))
    assert worst <= 1e-9
    Q = np.array([[6, -2, 0], [-2, 4, -1], [0, -1, 2]], dtype=float)
    exact = 10.0 * scipy.linalg.eigh(Q, np.diag([3.0, 2.0, 1.0]), eigvals_only=True)[0]
    assert kappa <= exact
    assert kappa - worst == pytest.approx(exact, rel=0.02)


def test_a_symmetric_graph_keeps_the_undirected_V():
    """directed = true on a symmetric graph changes nothing: Lemma 4 and the rate of the paper's V, which is no
    worse than the digraph form (for region_scalar's graph L̃ = I the two coincide in the z¹ entries)."""
    text = (DESIGNS / "path5_diverges.toml").read_text()
    plain = check_design(loads_design(text), region=False)
    directed = check_design(loads_design(text.replace("[graph]", "[graph]\ndirected = true", 1)), region=False)
    assert directed.lemma4 is not None and directed.digraph is None
    assert directed.kappa_rigorous == plain.kappa_rigorous
    assert directed.kappa == plain.kappa


def test_unreachable_agents_are_refused_by_name():
    bad = FIRST_ORDER.format(adjacency="[[0, 0, 0], [1, 0, 0], [0, 0, 0]]", C=10.0)
    with pytest.raises(DesignError, match=r"agent 3 is reached from no pinned agent") as exc:
        loads_design(bad)
    assert exc.value.key == "graph.adjacency"
    undirected = FIRST_ORDER.format(adjacency="[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", C=10.0).replace(
        "directed = true\n", "")
    with pytest.raises(DesignError, match="directed = true"):
        loads_design(undirected)


def test_directed_edges_are_from_to():
    text = FIRST_ORDER.format(adjacency="[[0, 0, 0], [1, 0, 0], [0, 1, 0]]", C=10.0).replace(
        "adjacency = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]", "edges = [[1, 2], [2, 3, 0.5]]")
    d = loads_design(text)
    assert np.array_equal(d.graph.adjacency, [[0, 0, 0], [1, 0, 0], [0, 0.5, 0]])


def test_a_link_weight_fault_keeps_the_direction():
    from mascot.design.faults import Fault, topology_at

    f = Fault(kind="link-weight", start=0.0, end=1.0, agents=(1, 2), weight=5.0)
    A, _ = topology_at(0.5, CHAIN, np.array([1.0, 0, 0]), [f])
    assert A[1, 0] == 5.0 and A[0, 1] == 0.0


def test_the_directed_chain_is_certified_and_its_run_stays_inside(tmp_path):
    """tests/data/designs/directed_chain3.toml: certified for the weighted V; `mascot simulate` fails (exit 4) when a
    certified run leaves its region, so exit 0 is the run agreeing with the certificate."""
    d = load_design(DESIGNS / "directed_chain3.toml")
    rep = check_design(d)
    assert rep.verdict == "certified", rep.reasons
    bounds = rep.region.tracking_bound
    assert bounds[0] < bounds[1] < bounds[2]  # [R⁻¹]_ii grows down the chain
    done = run_mascot("simulate", str(DESIGNS / "directed_chain3.toml"), "--json", "--out", str(tmp_path / "run"))
    assert done.returncode == 0, done.stderr


def test_refute_finds_nothing_against_the_certified_digraph_rate():
    """`mascot refute`'s default budget (the one that refutes the paper's printed rate, tests/simulate/test_refute.py)
    finds no state breaking V̇ ≤ −κV + M(t, w) for the weighted V of the certified directed chain."""
    from mascot.simulate.refute import refute

    out = refute(load_design(DESIGNS / "directed_chain3.toml"), rates=("rigorous",))
    assert out.rates["rigorous"].status == "not refuted"
    assert out.rates["rigorous"].kappa == pytest.approx(check_design(
        load_design(DESIGNS / "directed_chain3.toml"), region=False).kappa_rigorous)


def test_graph_weights_are_every_agent_or_none_and_only_for_a_digraph():
    text = (DESIGNS / "directed_chain3.toml").read_text()
    with pytest.raises(DesignError, match="agent 2 has none") as exc:
        loads_design(text + "\n[[agents]]\nindex = 1\nanalysis = { graph_weight = 2.0 }\n")
    assert exc.value.key == "analysis.graph_weight"
    sym = (DESIGNS / "region_scalar.toml").read_text().replace("[analysis]", "[analysis]\ngraph_weight = 1.0", 1)
    with pytest.raises(DesignError, match="only a directed, non-symmetric graph"):
        loads_design(sym)
    given = check_design(loads_design(text.replace("[analysis]", "[analysis]\ngraph_weight = 1.0", 1)),
                         region=False)
    assert np.array_equal(given.digraph.p, [1, 1, 1]) and not given.digraph.closed_form
    # P = I on the chain: Q = L̃ + L̃ᵀ = [[2, −1, 0], [−1, 2, −1], [0, −1, 2]], λ_min = 2 − √2 (hand: a path's spectrum)
    assert given.digraph.q_min == pytest.approx(2 - math.sqrt(2), rel=1e-12)


def test_synth_chooses_P_and_the_filter_weight_and_the_check_agrees(tmp_path):
    """From ρ_B = 100 (rate-only) `mascot synth --rigorous -o` writes P and ρ_B for which `mascot check` certifies;
    the closed-form P gives the smaller tracking bound here, the largest-margin P the larger rate (both candidates
    are listed)."""
    import json

    src = tmp_path / "chain.toml"
    src.write_text((DESIGNS / "directed_chain3.toml").read_text().replace("filter_weight = 1900.0",
                                                                           "filter_weight = 100.0"))
    assert check_design(load_design(src)).verdict == "rate-only"
    out = tmp_path / "out.toml"
    done = run_mascot("synth", str(src), "--rigorous", "-o", str(out), "--json")
    assert done.returncode == 0, done.stderr
    s = json.loads(done.stdout)
    tried = s["digraph"]["tried"]
    assert len({t["p"] for t in tried}) == 2
    margin = [t for t in tried if t["p"].startswith("largest margin")]
    closed = [t for t in tried if t["p"].startswith("closed form")]
    assert max(t["kappa_rigorous"] for t in margin) > max(t["kappa_rigorous"] for t in closed)
    rep = check_design(load_design(out))
    assert rep.verdict == "certified"
    assert max(rep.region.tracking_bound) == pytest.approx(min(t["tracking_bound"] for t in tried
                                                               if t["tracking_bound"] is not None), rel=1e-9)
    for flag in ("--gains", ""):
        bad = run_mascot("synth", str(src), *([flag, "--rigorous"] if flag else []))
        assert bad.returncode == 2 and ("--gains" in bad.stderr or "--rigorous" in bad.stderr), bad.stderr
