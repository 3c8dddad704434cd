"""The structure Lemma 4 needs of a graph, checked when a design is loaded.

An undirected graph with a finite, symmetric, non-negative adjacency with zero
diagonal, N >= 2 finite pinning gains h_i >= 0, and a pinned agent in every connected
component: then L~ = L + H is positive definite (Lemma 4; :mod:`mascot.verify.lemma4`
computes its spectrum). A directed graph (``[graph] directed = true``) may be
non-symmetric (a_ij > 0: agent i receives from j) and needs a spanning tree rooted at
the leader: every agent is reached from a pinned agent along links j → i. Then L + H is
a nonsingular M-matrix (:mod:`mascot.verify.digraph`). Every message names the key
(``graph.adjacency``, ``graph.pinning``) and the entry, agents counted from 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from mascot.kernel.errors import DesignError

__all__ = ["graph_structure", "components", "square_matrix", "validate_graph", "unreachable"]


def _entry(name: str, i: int, j: int, n: int) -> str:
    """Name of entry (i, j) (0-based in, 1-based out): ``a_12``, or ``a_1,12`` if n >= 10."""
    return f"{name}_{i + 1}{j + 1}" if n < 10 else f"{name}_{i + 1},{j + 1}"


def _short(value: object, width: int = 60) -> str:
    """A one-line repr of a user value, shortened to ``width`` characters."""
    try:
        text = " ".join(repr(value).split())
    except ValueError:  # an integer too long to print
        text = f"a {type(value).__name__} holding a huge integer"
    return text if len(text) <= width else text[: width - 3] + "..."


def square_matrix(matrix: ArrayLike, key: str | None, what: str) -> np.ndarray:
    """``matrix`` as a finite square float array, or DesignError naming ``what``."""
    try:
        a = np.array(matrix, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise DesignError(f"expected {what} as a square matrix of numbers; found {_short(matrix)}", key=key) from None
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise DesignError(f"expected {what} as a square N x N matrix; found shape {a.shape}", key=key)
    if (bad := np.argwhere(~np.isfinite(a))).size:
        i, j = bad[0]
        raise DesignError(f"expected finite entries in {what}; found {_entry('a', i, j, len(a))} = {a[i, j]}", key=key)
    return a


def graph_structure(adjacency: ArrayLike, pinning: ArrayLike, *,
                    directed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Validate everything but leader reachability; return (A, h) as float arrays.

    ``directed``: a_ij may differ from a_ji (otherwise the first asymmetric pair is an error).
    """
    adj, pin = "graph.adjacency", "graph.pinning"
    a = square_matrix(adjacency, adj, "the adjacency matrix")
    try:
        h = np.array(pinning, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise DesignError(f"expected a vector of pinning gains h_i; found {_short(pinning)}", key=pin) from None
    if h.ndim != 1:
        raise DesignError(f"expected a vector of N pinning gains h_i; found shape {h.shape}", key=pin)
    n = h.shape[0]
    if a.shape != (n, n):
        raise DesignError(
            f"expected N x N with N = {n} (the number of pinning gains); found {a.shape[0]} x {a.shape[1]}", key=adj
        )

    def e(i: int, j: int) -> str:
        return f"{_entry('a', i, j, n)} = {a[i, j]:g}"

    if not directed and (bad := np.argwhere(np.triu(a != a.T))).size:
        raise DesignError(f"expected a symmetric (undirected) graph; found {e(*bad[0])} but {e(*bad[0][::-1])} "
                          "(set [graph] directed = true for a directed graph)", key=adj)
    if (bad := np.argwhere(a < 0)).size:
        raise DesignError(f"expected non-negative edge weights; found {e(*bad[0])}", key=adj)
    if (bad := np.flatnonzero(np.diag(a))).size:
        raise DesignError(f"expected a zero diagonal; found {e(bad[0], bad[0])} (self-loop at agent {bad[0] + 1})",
                          key=adj)
    if (bad := np.flatnonzero(~np.isfinite(h) | (h < 0))).size:
        raise DesignError(f"expected finite pinning gains h_i >= 0; found h_{bad[0] + 1} = {h[bad[0]]:g}",
                          key=pin)
    if n < 2:
        raise DesignError(f"expected at least 2 agents; found {n}", key=adj)
    return a, h


def components(a: np.ndarray) -> tuple[int, np.ndarray]:
    """Number of connected components and the label of each agent."""
    return connected_components(csr_matrix(a > 0), directed=False)


def unreachable(a: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Agents (0-based, ascending) that no path of links from the leader reaches.

    The leader reaches agent i when h_i > 0; a link j → i exists when a_ij > 0 (agent i
    receives from j). Breadth-first search over those links from the pinned agents.
    """
    n = h.shape[0]
    seen = h > 0
    frontier = list(np.flatnonzero(seen))
    out_links = [np.flatnonzero(a[:, j] > 0) for j in range(n)]  # j → i for a_ij > 0
    while frontier:
        nxt = []
        for j in frontier:
            for i in out_links[j]:
                if not seen[i]:
                    seen[i] = True
                    nxt.append(i)
        frontier = nxt
    return np.flatnonzero(~seen)


def validate_graph(adjacency: ArrayLike, pinning: ArrayLike, *, directed: bool = False) -> None:
    """Check that a graph and its pinning gains fit Lemma 4 (directed: the digraph lemma).

    Requires a finite, symmetric, non-negative N x N adjacency matrix with zero diagonal
    (symmetry is checked exactly), N = ``len(pinning)`` >= 2 finite gains
    :math:`h_i \\ge 0`, and a pinned agent in every connected component, so that
    :math:`\\tilde L = L + H \\succ 0`.

    Parameters
    ----------
    adjacency : array_like
        Adjacency matrix :math:`\\mathcal A`, N x N.
    pinning : array_like
        Pinning gains :math:`h_1, \\dots, h_N` (the diagonal of H).
    directed : bool
        a_ij may differ from a_ji; then every agent must be reachable from the leader
        along links j → i (a_ij > 0), which makes L + H a nonsingular M-matrix.

    Raises
    ------
    DesignError
        With key ``"graph.adjacency"`` or ``"graph.pinning"``; the message says what was
        expected and what was found (entries and agents counted from 1).

    References
    ----------
    Jin et al. (2023), Lemma 4 and eq. (16).
    """
    a, h = graph_structure(adjacency, pinning, directed=directed)
    if directed:
        lost = unreachable(a, h)
        if lost.size:
            names = ", ".join(str(i + 1) for i in lost)
            who = f"agents {names} are" if lost.size > 1 else f"agent {names} is"
            raise DesignError(
                f"expected a spanning tree rooted at the leader; {who} reached from no pinned agent "
                "(h_i > 0) along links j → i (a_ij > 0: agent i receives from j)",
                key="graph.pinning" if not np.any(h > 0) else "graph.adjacency",
            )
        return
    count, labels = components(a)
    for c in range(count):
        members = np.flatnonzero(labels == c)
        if not np.any(h[members] > 0):
            names = ", ".join(str(i + 1) for i in members)
            who = f"agents {names} form" if members.size > 1 else f"agent {names} forms"
            raise DesignError(
                f"expected every connected component to contain a pinned agent (h_i > 0); "
                f"found {who} a component with no link to the leader (every h_i = 0)",
                key="graph.pinning",
            )
