"""Tests of mascot.design.graphs and of designs without N tables: generators, edge lists, sparse
pinning, [agents_default].

References: the Laplacian spectra of the ring, path and star graphs in closed form
(e.g. F. Chung, Spectral Graph Theory; ring: 2 − 2cos(2πk/N); path: 2 − 2cos(πk/N);
star: 0, 1 (N − 2 times), N).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from mascot.kernel.errors import DesignError
from mascot.design.loader import load_design, loads_design
from mascot.verify.check import check_design
from _paths import DESIGNS, ROOT

BASE = (DESIGNS / "scalar_n4.toml").read_text()


def with_graph(graph: str, agents: int = 5, extra: str = "") -> str:
    head, rest = BASE.split("[graph]", 1)
    rest = rest.split("[leader]", 1)[1]
    head = head.replace("agents = 5", f"agents = {agents}")
    body = head + "[graph]\n" + graph + "\n[leader]" + rest
    if agents != 5 or extra:
        body = body.split("[[agents]]", 1)[0] + "[agents_default]\ninitial_state = [0, 0, 0, 0]\n" + extra
    return body


def laplacian_eigs(d) -> np.ndarray:
    A = d.graph.adjacency
    return np.sort(np.linalg.eigvalsh(np.diag(A.sum(1)) - A))


@pytest.mark.parametrize("N", [5, 8])
def test_ring_path_star_spectra(N):
    k = np.arange(N)
    ring = loads_design(with_graph('kind = "ring"\npinning = { 1 = 1.0 }', N))
    np.testing.assert_allclose(laplacian_eigs(ring), np.sort(2 - 2 * np.cos(2 * np.pi * k / N)), atol=1e-12)
    path = loads_design(with_graph('kind = "path"\npinning = { 1 = 1.0 }', N))
    np.testing.assert_allclose(laplacian_eigs(path), np.sort(2 - 2 * np.cos(np.pi * k / N)), atol=1e-12)
    star = loads_design(with_graph('kind = "star"\ncenter = 2\npinning = { 2 = 1.0 }', N))
    np.testing.assert_allclose(laplacian_eigs(star), [0] + [1] * (N - 2) + [N], atol=1e-12)
    assert star.graph.adjacency[1].sum() == N - 1


def test_grid_edges_and_weights():
    g = loads_design(with_graph('kind = "grid"\nrows = 2\ncols = 3\nweight = 0.5\npinning = { 1 = 1.0 }', 6))
    A = g.graph.adjacency
    assert A.sum() == 0.5 * 2 * 7  # a 2 x 3 grid has 7 edges
    e = loads_design(with_graph('edges = [[1, 2], [2, 3, 2.5], [3, 4], [4, 5]]\npinning = { 1 = 1.0, 5 = 0.5 }'))
    assert e.graph.adjacency[1, 2] == e.graph.adjacency[2, 1] == 2.5 and e.graph.adjacency[0, 1] == 1
    np.testing.assert_array_equal(e.graph.pinning, [1, 0, 0, 0, 0.5])


def test_random_geometric_is_seeded():
    text = with_graph('kind = "random-geometric"\nradius = 0.9\nseed = 3\npinning = [1, 1, 1, 1, 1]')
    a, b = loads_design(text), loads_design(text)
    np.testing.assert_array_equal(a.graph.adjacency, b.graph.adjacency)
    assert np.array_equal(a.graph.adjacency, a.graph.adjacency.T)


@pytest.mark.parametrize("graph, key, fragment", [
    ('kind = "ring"\nadjacency = [[0]]\npinning = { 1 = 1.0 }', "graph", "exactly one of"),
    ('kind = "ring"\nrows = 2\npinning = { 1 = 1.0 }', "graph.rows", "not a parameter"),
    ('kind = "grid"\nrows = 2\ncols = 2\npinning = { 1 = 1.0 }', "graph.rows", "rows·cols = N = 5"),
    ('edges = [[1, 1]]\npinning = { 1 = 1.0 }', "graph.edges[1]", "self-loop"),
    ('edges = [[1, 9]]\npinning = { 1 = 1.0 }', "graph.edges[1][2]", "1..5"),
    ('edges = [[1, 2], [2, 1]]\npinning = { 1 = 1.0 }', "graph.edges[2]", "twice"),
    ('kind = "path"\npinning = { 7 = 1.0 }', "graph.pinning", "1..5"),
    ('edges = [[1, 2]]\npinning = { 1 = 1.0 }', "graph.pinning", "no link to the leader"),
    ('kind = "random-geometric"\npinning = { 1 = 1.0 }', "graph.radius", "missing"),
])
def test_graph_errors(graph, key, fragment):
    with pytest.raises(DesignError) as info:
        loads_design(with_graph(graph))
    assert info.value.key == key and fragment in info.value.message, str(info.value)


def test_agents_default_and_indexed_overrides():
    extra = "\n[[agents]]\nindex = 3\ninitial_state = [1, 2, 3, 4]\ncontroller = { k = 0.5 }\n"
    d = loads_design(with_graph('kind = "ring"\npinning = { 1 = 1.0 }', 5, extra))
    np.testing.assert_array_equal(d.agents[2].initial_state, [1, 2, 3, 4])
    np.testing.assert_array_equal(d.agents[1].initial_state, [0, 0, 0, 0])
    assert d.agents[2].k == 0.5 and d.agents[0].k == 1.0
    per = with_graph('kind = "ring"\npinning = { 1 = 1.0 }', 5, "\n").replace(
        "initial_state = [0, 0, 0, 0]", "initial_state = [[0,0,0,0],[1,0,0,0],[2,0,0,0],[3,0,0,0],[4,0,0,0]]")
    assert [a.initial_state[0] for a in loads_design(per).agents] == [0, 1, 2, 3, 4]
    with pytest.raises(DesignError, match="listed twice"):
        loads_design(with_graph('kind = "ring"\npinning = { 1 = 1.0 }', 5, extra + extra))
    with pytest.raises(DesignError) as info:
        loads_design(with_graph('kind = "ring"\npinning = { 1 = 1.0 }', 5, "\n[[agents]]\nindex = 9\n"))
    assert info.value.key == "agents[1].index"


@pytest.mark.slow
def test_thousand_agents_without_tables():
    t0 = time.perf_counter()
    d = load_design(ROOT / "examples" / "uav_ring1000.toml")
    r = check_design(d)
    elapsed = time.perf_counter() - t0  # not asserted (bench/ measures speed); printed for the log
    print(f"1000-agent load + check: {elapsed:.2f} s")
    # one pinned agent on a 1000-ring: λ_min(L + H) is tiny, so C1 fails everywhere (λ_max(Δ) ≈ 1e5)
    assert len(d.agents) == 1000 and r.lemma4.positive_definite and r.lemma4.identity_verified
    assert r.lemma4.lambda_max_delta > 1e5 and not any(c.holds for c in r.conditions)
    assert len({id(o.check) for o in r.observers}) == 1  # identical observer blocks solved once
