"""Communication graphs from a design's ``[graph]`` table: a matrix, an edge list or a generator.

``[graph]`` gives the adjacency in one of three ways:

* ``adjacency = [[...], ...]``: the N x N matrix a_ij;
* ``edges = [[i, j], [i, j, w], ...]``: undirected edges, agents counted from 1,
  weight ``w`` (default ``weight``, itself default 1); with ``directed = true`` each entry
  is one link ``[from, to]``: agent ``to`` receives from agent ``from`` (a_{to,from} = w);
* ``kind = "ring" | "path" | "star" | "grid" | "random-geometric"`` with its parameters:
  ``neighbours`` (ring: each agent linked to the k nearest on each side, default 1),
  ``center`` (star, default agent 1), ``rows`` and ``cols`` (grid, rows·cols = N,
  4-neighbour), ``radius`` and ``seed`` (random-geometric: N points uniform in the unit
  square from numpy's default generator seeded with ``seed`` (default 0), linked when
  closer than ``radius``), ``weight`` (every edge, default 1).

The generators give symmetric graphs, also with ``directed = true``. ``directed = true``
lets ``adjacency`` be non-symmetric: a_ij > 0 when agent i receives from agent j (row i
lists what agent i hears, the in-neighbours its law (16) sums over).

``pinning`` is a list of N values or a table ``{ agent = h }`` (the rest 0).

Every weight and pinning gain is 0 or of magnitude 1e-12 ... 1e12
(:func:`~.values.as_magnitude`, docs/limits.md): the analysis squares and inverts
L + H, so a weight of 1e308 overflows and one of 1e-300 makes it numerically singular.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mascot.kernel.errors import DesignError
from .values import as_magnitude, as_number, as_numbers, describe

__all__ = ["build_adjacency", "build_pinning", "GRAPH_KINDS"]

GRAPH_KINDS = ("ring", "path", "star", "grid", "random-geometric")
_PARAMS = {"ring": {"neighbours"}, "path": set(), "star": {"center"}, "grid": {"rows", "cols"},
           "random-geometric": {"radius", "seed"}}
_ALL_PARAMS = {"neighbours", "center", "rows", "cols", "radius", "seed"}


def _generated(kind: str, N: int, g: Any) -> np.ndarray:
    A = np.zeros((N, N))
    w = 1.0 if g.weight is None else as_number(g.weight, "graph.weight", positive=True)
    for name in sorted(_ALL_PARAMS - _PARAMS[kind]):
        if getattr(g, name) is not None:
            raise DesignError(f"is not a parameter of kind = {kind!r} (its parameters: "
                              f"{', '.join(sorted(_PARAMS[kind])) or 'none'}, weight)", key=f"graph.{name}")
    if kind == "ring":
        k = 1 if g.neighbours is None else g.neighbours
        if 2 * k >= N:
            raise DesignError(f"expected 2·neighbours < N = {N}, found neighbours = {k}", key="graph.neighbours")
        for i in range(N):
            for d in range(1, k + 1):
                A[i, (i + d) % N] = A[(i + d) % N, i] = w
    elif kind == "path":
        for i in range(N - 1):
            A[i, i + 1] = A[i + 1, i] = w
    elif kind == "star":
        c = 1 if g.center is None else g.center
        if c > N:
            raise DesignError(f"expected an agent number in 1..{N}, found {c}", key="graph.center")
        A[c - 1, :] = A[:, c - 1] = w
        A[c - 1, c - 1] = 0.0
    elif kind == "grid":
        if g.rows is None or g.cols is None or g.rows * g.cols != N:
            raise DesignError(f"expected rows and cols with rows·cols = N = {N}, found rows = {g.rows}, cols = {g.cols}",
                              key="graph.rows")
        for r in range(g.rows):
            for c in range(g.cols):
                i = r * g.cols + c
                if c + 1 < g.cols:
                    A[i, i + 1] = A[i + 1, i] = w
                if r + 1 < g.rows:
                    A[i, i + g.cols] = A[i + g.cols, i] = w
    else:  # random-geometric
        if g.radius is None:
            raise DesignError("missing required key for kind = \"random-geometric\"", key="graph.radius")
        pts = np.random.default_rng(0 if g.seed is None else g.seed).random((N, 2))
        dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        A[(dist < g.radius) & ~np.eye(N, dtype=bool)] = w
    return A


def _edges(edges: list[list[float]], N: int, weight: float | None, directed: bool = False) -> np.ndarray:
    A = np.zeros((N, N))
    for k, e in enumerate(edges, start=1):
        key = f"graph.edges[{k}]"
        if len(e) not in (2, 3):
            raise DesignError(f"expected [i, j] or [i, j, weight], found {describe(e)}", key=key)
        i, j = e[0], e[1]
        for pos, v in ((1, i), (2, j)):
            if float(v) != int(v) or not 1 <= int(v) <= N:
                raise DesignError(f"expected an agent number in 1..{N}, found {describe(v)}", key=f"{key}[{pos}]")
        i, j = int(i), int(j)
        if i == j:
            raise DesignError(f"a self-loop at agent {i}: the graph has no loops (a_ii = 0)", key=key)
        w = as_number(e[2], f"{key}[3]", positive=True) if len(e) == 3 else (
            1.0 if weight is None else as_number(weight, "graph.weight", positive=True))
        if directed:  # [from, to]: agent j (to) receives from agent i (from)
            if A[j - 1, i - 1] != 0:
                raise DesignError(f"the link {i} → {j} is listed twice", key=key)
            A[j - 1, i - 1] = w
            continue
        if A[i - 1, j - 1] != 0:
            raise DesignError(f"the edge {i}–{j} is listed twice", key=key)
        A[i - 1, j - 1] = A[j - 1, i - 1] = w
    return A


def build_adjacency(g: Any, N: int, *, directed: bool = False) -> np.ndarray:
    """The N x N adjacency of a validated ``[graph]`` model (see the module docstring).

    ``directed``: ``edges`` entries are links ``[from, to]`` (a_{to,from} = w) instead of edges.
    """
    given = [name for name in ("adjacency", "edges", "kind") if getattr(g, name) is not None]
    if len(given) != 1:
        raise DesignError("expected exactly one of adjacency, edges, kind" + (f"; found {', '.join(given)}" if given
                                                                              else ""), key="graph")
    if g.adjacency is not None:
        for name in _ALL_PARAMS | {"weight"}:
            if getattr(g, name) is not None:
                raise DesignError("only used with kind = ... or edges", key=f"graph.{name}")
        rows = g.adjacency
        if len(rows) != N or any(len(r) != N for r in rows):
            raise DesignError(f"expected an N x N matrix with N = system.agents = {N}, found {len(rows)} rows of "
                              f"lengths {sorted({len(r) for r in rows})}", key="graph.adjacency")
        return as_numbers(rows, "graph.adjacency", tiny=False)
    if g.edges is not None:
        for name in _ALL_PARAMS:
            if getattr(g, name) is not None:
                raise DesignError("only used with kind = ...", key=f"graph.{name}")
        return _edges(g.edges, N, g.weight, directed)
    return _generated(g.kind, N, g)


def build_pinning(pinning: list[float] | dict[str, float], N: int) -> np.ndarray:
    """h as an array: a list of N values or a table ``{ agent = h }`` (the rest 0)."""
    if isinstance(pinning, dict):
        h = np.zeros(N)
        for name, v in pinning.items():
            if not name.isascii() or not name.isdigit() or not 1 <= int(name) <= N:
                raise DesignError(f"expected an agent number in 1..{N} as key, found {name!r}", key="graph.pinning")
            as_number(v, f"graph.pinning.{name}", nonnegative=True)
            h[int(name) - 1] = as_magnitude(v, f"graph.pinning.{name}")
        return h
    if len(pinning) != N:
        raise DesignError(f"expected {N} values (one per agent), found {len(pinning)}", key="graph.pinning")
    return as_numbers(pinning, "graph.pinning", tiny=False)
